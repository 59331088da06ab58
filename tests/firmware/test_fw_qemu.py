"""The firmware on bare-metal MicroPython for Cortex-M: MicroPython's qemu port built from the
source beside the project with palp_fw frozen (tests/firmware/mpy_toolchain.py,
benchmarks/qemu/), run under qemu-system-arm -icount shift=0 (one instruction per ns of virtual
time) over the raw REPL.

- the tick gates: instructions for one tick with one SETPOINT6 received and decoded from a CAN
  frame and one TELEMETRY6 encoded and sent, heap locked, stay under TICK_INSTRUCTION_CEILING (a
  regression gate just above the figure measured when it was set), and heap unlocked, as the
  stm32 port runs it, within issue 13's budget TARGET; the same tick with a soft direction
  (issue 16: the 56-byte SETPOINT6, its check, the servo's soft branch) within
  SOFT_TICK_CEILING, heap locked, allocating nothing;
- 0 bytes allocated per tick under micropython.heap_lock(), the CAN path included;
- the heap-locked count repeats between runs (to the 1 us clock's phase: tens of instructions);
- selftest.py passes on the Cortex-M4F build;
- there, the viper kernels and native glue give what the plain modules give, bit for bit.

The source absent: skipped (set PALP_MICROPYTHON_SRC). The source present but the ARM cross
compiler or qemu missing: skipped, or failed under PALP_REQUIRE_MICROPYTHON=1 (CI, whose .ci/run
installs them). A failed build fails.
"""
from __future__ import annotations

import mpy_toolchain as mt
import pytest
from fw_paths import FIRMWARE

pytestmark = pytest.mark.micropython

# Regression gate, instructions per tick with the heap locked (frames on the C stack), for either
# build: that figure repeats to tens of instructions wherever it runs (54,384-54,420 here, 54,406
# in CI). The unlocked figure, as the stm32 port runs the tick, is what issue 13's budget is
# about, but it depends on the heap's layout: bytecode frames over 11 words come from the heap,
# and MicroPython's map lookup cache and gc_alloc's first-fit scan follow addresses that a
# conservative GC leaves to chance. It measured 53,807-53,820 here and 57,160 in one CI run of
# the same tree, so it is gated by the budget, not by the ceiling. Set on 2026-12-15 above the
# measured 54,384 (MPS2_AN500, Cortex-M7) and 54,420 (MPS2_AN386, Cortex-M4F) of the integrated
# tree: viper kernels, native glue (was 420,000 over 406,835 and 409,659 with the bytecode
# firmware). Lower it as the firmware gets faster.
TICK_INSTRUCTION_CEILING = 56_000
# issue 13's budget (0.54 ms on an F405 at CPI 1.5): met; its next step: missed
TARGET = 60_000
# Issue 16's soft direction, heap locked: set on 2026-12-15 at issue 13's budget, over the
# measured 55,690 (MPS2_AN386) and 55,664 (MPS2_AN500) with the plain tick at 51,985 / 51,961
# (docs/results/firmware-tick.md): the soft direction costs about 3,700 instructions (x1.07).
SOFT_TICK_CEILING = 60_000
NEXT_STEP = 35_000

BOARDS = list(mt.QEMU_BOARDS)
TICKS = 300


def _need(exc: Exception) -> None:
    if mt.require_tools():
        pytest.fail(f"PALP_REQUIRE_MICROPYTHON=1 but {exc}")
    pytest.skip(str(exc))


@pytest.fixture(scope="module")
def toolchain() -> mt.Toolchain:
    try:
        return mt.Toolchain()
    except mt.SourceMissing as exc:
        pytest.skip(str(exc))
    except mt.BuildError as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def firmware_elf(toolchain):
    elves = {}

    def build(board: str):
        if board not in elves:
            try:
                elves[board] = toolchain.qemu(board, mt.QEMU_DATA / "manifest.py")
            except mt.ToolMissing as exc:
                _need(exc)
            except mt.BuildError as exc:
                pytest.fail(f"the qemu port {board} did not build from {toolchain.origin}: {exc}")
        return elves[board]

    return build


def _harness(firmware_elf, board: str, **kw) -> dict:
    elf = firmware_elf(board)
    try:
        r = mt.run_tick_harness(elf, mt.QEMU_BOARDS[board]["machine"], **kw)
    except mt.ToolMissing as exc:
        _need(exc)
    assert r["done"], f"{board}: the tick harness did not finish:\n{r['stderr']}\n{r['stdout'][-2000:]}"
    return r


@pytest.fixture(scope="module")
def measured(firmware_elf):
    cache = {}

    def get(board: str) -> dict:
        if board not in cache:
            cache[board] = _harness(firmware_elf, board, n_ticks=TICKS, heap_ticks=TICKS, split_ticks=0)
        return cache[board]

    return get


@pytest.mark.parametrize("board", BOARDS)
def test_every_measured_tick_decodes_its_setpoint_and_sends_telemetry(measured, board):
    # what the gate counts must be the work it claims: each tick applied the SETPOINT6 injected
    # before it and sent a TELEMETRY6, and no fault took the board out of POSITION mode
    r = measured(board)
    bad = {k: r[k] for k in ("unlocked_bad_setpoint", "unlocked_bad_telemetry", "locked_bad_setpoint",
                             "locked_bad_telemetry", "unlocked_latched", "locked_latched") if r[k]}
    assert not bad, f"{board}: {bad}"


@pytest.mark.parametrize("board", BOARDS)
def test_locked_tick_instructions_stay_under_the_regression_ceiling(measured, board):
    r = measured(board)
    instr = r["locked_instr"]
    line = (f"{board}: {instr:,} instructions per tick, heap locked (unlocked {r['unlocked_instr']:,}); "
            f"ceiling {TICK_INSTRUCTION_CEILING:,}")
    print(line)
    assert r["kernels_viper"] and r["ticker_native"], f"{board}: the viper kernels or the native glue did not run"
    assert instr <= TICK_INSTRUCTION_CEILING, line


@pytest.mark.parametrize("board", BOARDS)
def test_unlocked_tick_instructions_stay_within_the_issue_13_budget(measured, board):
    r = measured(board)
    instr = r["unlocked_instr"]
    nxt = "met" if instr <= NEXT_STEP else "missed"
    line = (f"{board}: {instr:,} instructions per tick, heap unlocked as the stm32 port runs it; "
            f"issue 13 budget {TARGET:,} ({instr / TARGET:.2f}x), next step {NEXT_STEP:,}: {nxt}")
    print(line)
    assert instr <= TARGET, line


@pytest.fixture(scope="module")
def measured_soft(firmware_elf):
    cache = {}

    def get(board: str) -> dict:
        if board not in cache:
            cache[board] = _harness(firmware_elf, board, n_ticks=TICKS, heap_ticks=TICKS, split_ticks=0, soft=True)
        return cache[board]

    return get


@pytest.mark.parametrize("board", BOARDS)
def test_the_tick_with_a_soft_direction_stays_within_its_ceiling_and_allocates_nothing(measured, measured_soft,
                                                                                      board):
    r = measured_soft(board)
    plain = measured(board)["locked_instr"]
    instr = r["locked_instr"]
    line = (f"{board}: {instr:,} instructions per tick with a soft direction, heap locked "
            f"({instr / plain:.3f}x the tick without one, {plain:,}); ceiling {SOFT_TICK_CEILING:,}")
    print(line)
    assert r["soft"] == 1 and r["kernels_viper"] and r["ticker_native"], f"{board}: not the soft viper tick"
    bad = {k: r[k] for k in ("unlocked_bad_setpoint", "unlocked_bad_telemetry", "locked_bad_setpoint",
                             "locked_bad_telemetry", "unlocked_latched", "locked_latched") if r[k]}
    assert not bad, f"{board}: {bad}"
    assert (r["heap_alloc_bytes"], r["heap_memory_errors"]) == (0, 0), f"{board}: {r['heap_alloc_bytes']} bytes"
    assert instr <= SOFT_TICK_CEILING, line


@pytest.mark.parametrize("board", BOARDS)
def test_tick_allocates_nothing_under_heap_lock_with_the_can_path(measured, board):
    r = measured(board)
    assert (r["heap_alloc_bytes"], r["heap_memory_errors"]) == (0, 0), (
        f"{board}: {r['heap_alloc_bytes']} bytes allocated over {r['heap_ticks']} ticks, "
        f"{r['heap_memory_errors']} MemoryErrors (first at tick {r['heap_first_error_tick']})")


# Two runs execute the same instructions, but the REPL busy-polls the UART while the code
# arrives, so the 1 us clock's phase at the start differs, and the mean of the 1 us-quantised
# ticks moves by a few tens of instructions (observed: 30). The median, in whole us, is not
# compared: a tick near a half us (52,500 instructions) flips it between runs. A heap- or cache-dependent tick
# moves by thousands (observed: 20k-75k before the harness held the plant still and locked the
# heap for the split).
REPEAT_TOLERANCE = 100


def test_instruction_counts_repeat_between_runs(firmware_elf):
    board = "MPS2_AN386"
    a = _harness(firmware_elf, board, n_ticks=100, heap_ticks=100, split_ticks=0)
    b = _harness(firmware_elf, board, n_ticks=100, heap_ticks=100, split_ticks=0)
    # the locked figure only: the unlocked one follows the heap's layout (see the ceiling)
    assert abs(a["locked_instr"] - b["locked_instr"]) <= REPEAT_TOLERANCE, (a["locked_instr"], b["locked_instr"])


def test_selftest_passes_on_the_cortex_m4f_build(firmware_elf):
    elf = firmware_elf("MPS2_AN386")
    try:
        with mt.RawRepl(elf, mt.QEMU_BOARDS["MPS2_AN386"]["machine"]) as repl:
            out, err = repl.exec((FIRMWARE / "selftest.py").read_text(), timeout=900)
    except mt.ToolMissing as exc:
        _need(exc)
    last = out.strip().splitlines()[-1] if out.strip() else ""
    assert last.startswith("selftest: PASS") and last.endswith("alloc_bytes=0"), out + err


def test_viper_kernels_and_native_glue_match_the_plain_modules_on_the_cortex_m4f(firmware_elf):
    # tests/firmware/fw_mp_twins.py on the 32-bit target: the viper kernels and the native glue
    # against the plain modules, side by side, over 5,200 ticks of every mode, valve type and
    # fault, and 1,500 random calls of every kernel; every state word and every byte sent
    elf = firmware_elf("MPS2_AN386")
    try:
        with mt.RawRepl(elf, mt.QEMU_BOARDS["MPS2_AN386"]["machine"], icount=False) as repl:
            out, err = repl.exec((FIRMWARE.parent / "tests" / "firmware" / "fw_mp_twins.py").read_text(), timeout=900)
    except mt.ToolMissing as exc:
        _need(exc)
    lines = out.strip().splitlines()
    assert lines and lines[0] == "twins viper palp_fw.ticker_native ticks 5200 kernel_calls 24000 mismatches 0", out + err
