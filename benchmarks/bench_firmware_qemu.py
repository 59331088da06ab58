"""Firmware tick cost in instructions on bare-metal MicroPython for Cortex-M (qemu, -icount shift=0).

    python benchmarks/bench_firmware_qemu.py [--quick] [--json]

Builds MicroPython's qemu port from the source beside the project (tests/firmware/mpy_toolchain.py:
$PALP_MICROPYTHON_SRC, ../shared/toolchains/ or /work/shared/toolchains/; cached in
~/.cache/palp-micropython/) with palp_fw frozen (benchmarks/qemu/manifest.py), for an MPS2_AN500
(Cortex-M7) and an MPS2_AN386 (Cortex-M4F, board folder benchmarks/qemu/boards/), runs
benchmarks/qemu/tick_harness.py over the raw REPL and reports, per CPU build:

  instructions_per_tick      one Board.tick() with one SETPOINT6 received and decoded from a CAN
                             frame and one TELEMETRY6 encoded and sent, heap unlocked (as the stm32
                             port runs it today, from micropython.schedule)
  instructions_per_tick_heap_locked
                             the same tick under micropython.heap_lock(): bytecode frames on the C
                             stack instead of the heap
  soft_heap_locked           the same locked tick with a soft direction in every SETPOINT6 (issue
                             16: the 56-byte frame, its check and the servo's soft branch), and
                             soft_ratio, that over the tick without one
  parts                      the locked tick split by part (control, setpoint apply, comms/codec,
                             safety, HAL, and the glue between them): each call the tick makes
                             timed alone with the tick's arguments, the glue the rest
                             (benchmarks/qemu/tick_harness.py, run_parts)
  kernels, glue              which modules ran: "viper"/"python" kernels (palp_fw.kern), the
                             native or the plain glue (palp_fw/ticker_native.py, ticker.py)
  alloc_bytes_per_tick       bytes allocated per tick under heap_lock (must be 0), memory_errors
  ratio_to_target            instructions_per_tick / 60k (issue 13's budget; next step 35k)
  f405_ms, h743_ms           the tick on an STM32F405 at 168 MHz / H743 at 480 MHz, CPI 1.0-1.5
                             (docs/TARGETS.md: qemu models no wait states, caches or pipeline)

Under -icount shift=0 one guest instruction is one ns of virtual time, so time.ticks_us() reads
thousands of instructions; figures are the mean of the ticks within 1 us of the median (drops
heartbeat ticks and the port's 1000 us step-backs) and are deterministic run to run.
When the source is absent the figures are None with the reason under "skipped".
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "firmware"))

import mpy_toolchain as mt  # noqa: E402

TARGET_INSTR = 60_000        # issue 13: at most 60k instructions a tick
NEXT_STEP_INSTR = 35_000     # issue 13: the next step
# docs/TARGETS.md: instructions available in a 1 ms tick at CPI 1.5 .. 1.0
BUDGETS = {"f405": (168e6, "STM32F405 @ 168 MHz"), "h743": (480e6, "STM32H743 @ 480 MHz")}
PART_LABELS = {"control": "control maths (measure, loops)", "setpoint": "set-point apply",
               "comms": "comms and codec (poll, decode, stage, status, pack)", "safety": "safety checks",
               "hal": "HAL (stub port calls, CAN copies)", "glue": "the tick's own lines (ticker.tick)"}


def _board_figures(tc: mt.Toolchain, board: str, quick: bool) -> dict:
    info = mt.QEMU_BOARDS[board]
    t0 = time.perf_counter()
    elf = tc.qemu(board, mt.QEMU_DATA / "manifest.py")
    build_s = time.perf_counter() - t0
    n = 200 if quick else 1000
    t0 = time.perf_counter()
    r = mt.run_tick_harness(elf, info["machine"], n_ticks=n, heap_ticks=n, split_ticks=n)
    if not r["done"]:
        raise RuntimeError(f"{board}: the tick harness did not finish: {r['stderr'].strip()[-800:]}")
    rs = mt.run_tick_harness(elf, info["machine"], n_ticks=n, heap_ticks=n, split_ticks=0, soft=True)
    run_s = time.perf_counter() - t0
    if not rs["done"]:
        raise RuntimeError(f"{board}: the soft tick harness did not finish: {rs['stderr'].strip()[-800:]}")
    instr = r["unlocked_instr"]
    locked = r["locked_instr"]
    out = {
        "cpu": info["cpu"],
        "firmware": r["banner"],
        "kernels": "viper" if r.get("kernels_viper") else "python",
        "glue": "native" if r.get("ticker_native") else "bytecode",
        "instructions_per_tick": instr,
        "instructions_per_tick_median": r["unlocked_median_us"] * 1000,
        "instructions_per_tick_heap_locked": locked,
        "heap_frame_cost": instr - locked,
        "soft_heap_locked": rs["locked_instr"],
        "soft_unlocked": rs["unlocked_instr"],
        "soft_ratio": round(rs["locked_instr"] / locked, 3),
        "soft_alloc_bytes_total": rs["heap_alloc_bytes"],
        "parts": {p: r[f"part_{p}_instr"] for p in ("control", "setpoint", "comms", "safety", "hal", "glue")},
        "parts_sum": r["split_sum_instr"],
        "alloc_bytes_per_tick": r["heap_alloc_bytes"] / max(1, r["heap_ticks"]),
        "alloc_bytes_total": r["heap_alloc_bytes"],
        "memory_errors": r["heap_memory_errors"] + r.get("split_memory_errors", 0),
        "heap_free_bytes": r["heap_free_bytes"],
        "ticks": n,
        "bad_ticks": sum(x[k] for x in (r, rs) for k in ("unlocked_bad_setpoint", "unlocked_bad_telemetry",
                                                          "locked_bad_setpoint", "locked_bad_telemetry")),
        "fault_latched": r["unlocked_latched"] | r["locked_latched"] | rs["unlocked_latched"] | rs["locked_latched"],
        "ratio_to_target": round(instr / TARGET_INSTR, 2),
        "meets_target": instr <= TARGET_INSTR,
        "build_s": round(build_s, 1),
        "run_s": round(run_s, 1),
        "warnings": r["warnings"],
    }
    for key, (hz, _label) in BUDGETS.items():
        out[f"{key}_ms"] = [round(instr * cpi / hz * 1e3, 3) for cpi in (1.0, 1.5)]
        out[f"{key}_budget_fraction"] = [round(instr * cpi / (hz / 1000), 2) for cpi in (1.0, 1.5)]
    return out


def run(quick: bool) -> dict:
    """Figures per CPU build; None figures and a reason when the MicroPython source is absent."""
    out: dict = {"target_instructions": TARGET_INSTR, "next_step_instructions": NEXT_STEP_INSTR}
    try:
        tc = mt.Toolchain()
    except mt.SourceMissing as exc:
        out.update(instructions_per_tick=None, skipped=str(exc))
        return out
    out["micropython"] = tc.commit
    boards = ["MPS2_AN386"] if quick else list(mt.QEMU_BOARDS)
    for b in boards:
        out[b] = _board_figures(tc, b, quick)
    out["instructions_per_tick"] = max(out[b]["instructions_per_tick"] for b in boards)
    out["build_seconds"] = tc.recorded_build_seconds()
    return out


def format_figures(f: dict) -> str:
    if f.get("instructions_per_tick") is None:
        return f"skipped: {f.get('skipped')}"
    lines = [f"MicroPython {f['micropython']} qemu port, palp_fw frozen, -icount shift=0 "
             f"(1 instruction = 1 ns); target {f['target_instructions']:,} instructions a tick "
             f"(next step {f['next_step_instructions']:,})"]
    for b in mt.QEMU_BOARDS:
        if b not in f:
            continue
        d = f[b]
        verdict = "meets" if d["meets_target"] else "MISSES"
        lines += [
            f"\n{b} ({d['cpu']}): {d['firmware']}; {d['kernels']} kernels, {d['glue']} glue",
            f"  instructions per tick   {d['instructions_per_tick']:>9,}   {d['ratio_to_target']:.2f}x the "
            f"{f['target_instructions'] // 1000}k target: {verdict} it",
            f"  heap locked             {d['instructions_per_tick_heap_locked']:>9,}   (frames from the heap "
            f"cost {d['heap_frame_cost']:,} when unlocked)",
            f"  soft direction, locked  {d['soft_heap_locked']:>9,}   ({d['soft_ratio']:.3f}x the tick without "
            f"one; unlocked {d['soft_unlocked']:,}, {d['soft_alloc_bytes_total']} bytes allocated)",
            "  by part (heap locked; each part timed alone, the glue the rest):",
        ]
        for p, v in d["parts"].items():
            lines.append(f"    {PART_LABELS[p]:<48s} {v:>9,}  {100 * v / max(1, d['parts_sum']):4.1f} %")
        lines.append(f"    {'sum of parts':<48s} {d['parts_sum']:>9,}")
        for key, (_hz, label) in BUDGETS.items():
            ms = d[f"{key}_ms"]
            frac = d[f"{key}_budget_fraction"]
            lines.append(f"  {label}: {ms[0]:.2f}-{ms[1]:.2f} ms a tick at CPI 1.0-1.5 = "
                         f"{frac[0]:.2f}-{frac[1]:.2f} of a 1 kHz tick")
        lines.append(f"  allocated per tick under heap_lock: {d['alloc_bytes_per_tick']:g} bytes, "
                     f"{d['memory_errors']} MemoryErrors ({d['ticks']} ticks); heap free {d['heap_free_bytes']:,} B")
        if d["bad_ticks"] or d["fault_latched"]:
            lines.append(f"  WARNING: {d['bad_ticks']} ticks without their set-point or telemetry, "
                         f"fault bits 0x{d['fault_latched']:x}")
        for w in d["warnings"]:
            lines.append(f"  warning: {w}")
        lines.append(f"  build {d['build_s']} s (incremental), run {d['run_s']} s")
    lines.append(f"\nlast full builds (s): {f['build_seconds']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    figures = run("--quick" in argv)
    print(json.dumps(figures, indent=1) if "--json" in argv else format_figures(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
