"""Fuzz Board.tick with CAN frames: a million under CPython, a hundred thousand under the npm
WebAssembly MicroPython (the one the tests use). The fuzzer is tests/firmware/fw_fuzz.py (its
header says what it sends); this script runs it at scale and prints its counts.

    python benchmarks/bench_fuzz.py [--frames 1000000] [--mp-frames 100000] [--seed 1] [--quick]

--quick runs 100,000 and 10,000. --mp-frames 0 skips MicroPython. The counts that must be 0:
  escaped      exceptions out of Board.tick
  caught       exceptions the tick's guard caught (a decoder that raised instead of refusing)
  violations   a valve command outside 0..4095, an applied reference outside the soft limits, or
               a soft direction in force that is neither zero nor a unit vector (issue 16)
  hangs        ticks slower than 200 ms (CPython) / 2 s (MicroPython); a tick that never returns
               is caught by the subprocess timeout (MicroPython) or shows as a run that never ends
The same seed gives the same frames under both interpreters (the fuzzer has its own PRNG), so
the two runs agree on every count but the timing. Exit status 1 when any of the four is not 0.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "protocol" / "vectors" / "golden.json"
FUZZ = ROOT / "tests" / "firmware" / "fw_fuzz.py"
RUNNER = ROOT / "tests" / "firmware" / "mp_runner.mjs"
MUST_BE_ZERO = ("escaped", "caught", "violations", "hangs")


def _parse(text: str) -> dict[str, int]:
    line = [x for x in text.splitlines() if x.startswith("fuzz: ")][-1]
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line)}


def run_cpython(frames: int, seed: int) -> tuple[dict, str | None, float]:
    sys.path.insert(0, str(ROOT / "firmware"))
    sys.path.insert(0, str(FUZZ.parent))
    import fw_fuzz

    f = fw_fuzz.Fuzzer(seed=seed, golden=json.loads(GOLDEN.read_text()))
    t0 = time.perf_counter()
    counts = f.run(frames)
    return counts, f.first_problem, time.perf_counter() - t0


_MP = """
import json, fw_fuzz
f = fw_fuzz.Fuzzer(seed=%d, golden=json.load(open('/golden.json')), hang_us=2000000)
c = f.run(%d)
print(fw_fuzz.report(c, f.first_problem))
"""


def run_micropython(frames: int, seed: int, timeout_s: float) -> tuple[dict | None, str, float]:
    node = shutil.which("node")
    if node is None:
        return None, "node is not on PATH", 0.0
    cmd = [node, str(RUNNER), "--code", _MP % (seed, frames), "--data", f"{FUZZ}=/lib/fw_fuzz.py",
           "--data", f"{GOLDEN}=/golden.json"]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"hangs": 1}, f"no answer within {timeout_s:.0f} s (a tick that never returned?)", timeout_s
    wall = time.perf_counter() - t0
    if r.returncode != 0 or "fuzz: " not in r.stdout:
        return None, (r.stderr or r.stdout)[-2000:], wall
    problem = re.search(r"fuzz-first-problem: (.*)", r.stdout)
    return _parse(r.stdout), problem.group(1) if problem else "", wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--mp-frames", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    if a.quick:
        a.frames, a.mp_frames = 100_000, 10_000
    bad = False
    sys.path.insert(0, str(FUZZ.parent))
    import fw_fuzz

    counts, problem, wall = run_cpython(a.frames, a.seed)
    print(f"cpython     {fw_fuzz.report(counts, problem)}")
    print(f"cpython     {counts['frames'] / wall:,.0f} frames/s, {wall:.1f} s")
    bad |= any(counts[k] for k in MUST_BE_ZERO)
    if a.mp_frames > 0:
        mp, info, wall = run_micropython(a.mp_frames, a.seed, timeout_s=max(120.0, a.mp_frames / 200.0))
        if mp is None:
            print(f"micropython not run: {info}")
            bad = True
        else:
            print("micropython fuzz: " + " ".join(f"{k}={v}" for k, v in mp.items()))
            if info:
                print(f"micropython fuzz-first-problem: {info}")
            print(f"micropython {mp.get('frames', 0) / wall:,.0f} frames/s, {wall:.1f} s")
            bad |= any(mp.get(k, 0) for k in MUST_BE_ZERO)
    print("RESULT", "FAIL" if bad else "PASS", "(escaped, caught, violations, hangs must all be 0)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
