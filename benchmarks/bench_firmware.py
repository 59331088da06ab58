"""Firmware tick cost: microseconds per Board.tick() under CPython and under MicroPython (wasm).

    python benchmarks/bench_firmware.py [--quick]

Figures (dict from run()):
  cpython_us_per_tick        Board.tick() alone, stub port, POSITION mode, FD telemetry every tick
  cpython_soft_us_per_tick   the same with a soft direction in every set-point (issue 16)
  cpython_jit_us_per_tick    the first figure with the sim port's kernels (palp_host/session/firmware_jit.py:
                             the same kernels compiled by numba), and jit_speedup, the ratio of the
                             two, measured in the same run (None without numba)
  cpython_sim_us_per_tick    one lockstep step on the sim port: tick + palp_sim plant.step + CAN
  sim_realtime_factor        simulated seconds per wall second for that closed loop
  micropython_us_per_tick    Board.tick() under the npm WebAssembly MicroPython (selftest.py's figure)
  micropython_alloc_bytes    steady-state allocation measured there (must be 0)
A board (STM32F405, 168 MHz) runs bytecode roughly 30-60x slower than the wasm port on a desktop;
check it there with `mpremote run firmware/selftest.py`.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware"))


def _cpython_tick(n: int, soft: bool = False, kernels=None) -> float:
    from palp_fw import layout as L
    from palp_fw.board import Board
    from palp_fw.control import MODE_POSITION
    from palp_fw.stub import StubPlant, StubPort

    port = StubPort(StubPlant())
    board = Board(port, kernels=kernels)
    board.arm()
    total = 0
    for k in range(n):
        for i in range(6):
            board.sp_ref[i] = 25000
            board.sp_soft[i] = 6689 if soft else 0     # (1, ..., 1) / sqrt(6) in Q14
        board.sp[L.B_KS] = 1000 if soft else 0          # 0.1 N/mm along it
        board.sp[L.B_SON] = 1 if soft else 0
        board.stage_setpoint((k + 1) & 0xFFFF, MODE_POSITION, 0)
        t0 = time.perf_counter_ns()
        board.tick()
        total += time.perf_counter_ns() - t0
        port.advance()
    return total / n / 1000.0


def _cpython_sim(n: int) -> tuple[float, float]:
    import can

    from palp_common.rig import load_rig
    from palp_fw.board import Board
    from palp_fw.control import MODE_POSITION
    from palp_fw.ports.sim import SimPort
    from palp_sim import Plant, PlantConfig

    plant = Plant(PlantConfig(), load_rig(), seed=1)
    bus = can.Bus(interface="virtual", channel="bench-firmware", receive_own_messages=False)
    try:
        board = Board(SimPort(plant, bus))
        board.arm()
        t0 = time.perf_counter()
        for k in range(n):
            for i in range(6):
                board.sp_ref[i] = 25000
            board.stage_setpoint((k + 1) & 0xFFFF, MODE_POSITION, 0)
            board.tick()
            plant.step(1e-3)
        wall = time.perf_counter() - t0
    finally:
        bus.shutdown()
    return wall / n * 1e6, (n * 1e-3) / wall


def _micropython() -> tuple[float | None, int | None]:
    node = shutil.which("node")
    runner = ROOT / "tests" / "firmware" / "mp_runner.mjs"
    if node is None:
        return None, None
    r = subprocess.run([node, str(runner), "--file", str(ROOT / "firmware" / "selftest.py")],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    m = re.search(r"selftest: PASS ticks=\d+ us_per_tick=([\d.]+) alloc_bytes=(\d+)", r.stdout)
    if not m:
        return None, None
    return float(m.group(1)), int(m.group(2))


def run(quick: bool) -> dict:
    n = 2000 if quick else 20000
    out = {"cpython_us_per_tick": round(_cpython_tick(n), 2),
           "cpython_soft_us_per_tick": round(_cpython_tick(n, soft=True), 2)}
    try:
        from palp_host.session import firmware_jit

        jit = firmware_jit.compile_kernels()
    except ImportError:
        jit = None
    if jit is not None:
        _cpython_tick(50, kernels=jit)  # compile (or load from numba's cache) outside the figure
        plain, fast = [], []
        for _ in range(3):  # alternating blocks: the machine's load falls on both alike
            plain.append(_cpython_tick(n // 3))
            fast.append(_cpython_tick(n // 3, kernels=jit))
        out["cpython_jit_us_per_tick"] = round(min(fast), 2)
        out["jit_speedup"] = round(min(plain) / min(fast), 2)
    else:
        out["cpython_jit_us_per_tick"] = out["jit_speedup"] = None
    us, rtf = _cpython_sim(n // 2)
    out["cpython_sim_us_per_tick"] = round(us, 2)
    out["sim_realtime_factor"] = round(rtf, 2)
    mp_us, mp_alloc = _micropython()
    out["micropython_us_per_tick"] = mp_us
    out["micropython_alloc_bytes"] = mp_alloc
    return out


if __name__ == "__main__":
    figures = run("--quick" in sys.argv[1:])
    for k, v in figures.items():
        print(f"{k:28s} {v if v is not None else 'n/a (node or the npm MicroPython missing)'}")
