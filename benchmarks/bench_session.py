"""Closed-loop simulated session: real-time factor and host-loop compute with logging off and on,
plus the CAN bus load of the configuration (issue #8).

Figures:
- ``log_off`` / ``log_on``: a lockstep ``runner.run_session`` of the default scenario (firmware
  on the sim port + plant + host pipeline over the lockstep bus), without and with the MCAP log:
  ``realtime_factor`` (simulated s per wall s; target ≥ 5 logging on, docs/TARGETS.md), host-cycle
  compute ``median_us`` / ``p99_us`` (this scenario uses the analytic sphere), ``deadline_misses``;
  each beside ``baseline``, the previous implementation (BASELINE_ENV and python-can's virtual
  bus) in the same run, and ``speedup``, the ratio of the two real-time factors. Full runs
  alternate 3 blocks of each and give each its best block (``blocks_realtime_factor`` lists all).
- ``bus_load_pct``: palp_protocol.budget for 6 links both ways, FD 1M/5M at 1 kHz (target ≤ 40 %)
  and classic 1M at 200 Hz (target ≤ 50 %).

Timings are wall clock on a shared machine; p99 is noisy.

``--parts`` prints instead where the time goes: CPU per simulated ms in the firmware tick, the
plant, the host cycle, the logging and the writer process (``parts()``).

    python benchmarks/bench_session.py [--quick | --parts]
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

# The previous implementation, switched back on in the same run: the plant's plain-Python
# sub-step, the numpy host cycle, mcap's own add_message with the stdlib's JSON, the firmware's
# kernels as CPython bytecode and python-can's virtual bus.
BASELINE_ENV = {"PALP_SIM_KERNEL": "python", "PALP_HOST_KERNEL": "python", "PALP_LOG_WRITER": "stock",
                "PALP_FW_KERNEL": "python"}
BASELINE_SIM_BUS = "virtual"


def _session(duration_s: float, log: bool, baseline: bool = False) -> dict:
    import os

    from palp_host.session.runner import RunOptions, run_session

    saved = {k: os.environ.get(k) for k in BASELINE_ENV}
    if baseline:
        os.environ.update(BASELINE_ENV)
    try:
        with tempfile.TemporaryDirectory() as d:
            opts = RunOptions(sim=True, duration=duration_s, log_path=Path(d) / "bench.mcap" if log else None,
                              sim_bus=BASELINE_SIM_BUS if baseline else "lockstep")
            s = run_session(opts)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    if not s["ok"]:
        raise RuntimeError(f"session failed: {s['error']}")
    c = s["compute"]
    return {"simulated_s": s["simulated_s"], "wall_s": s["wall_s"], "realtime_factor": s["realtime_factor"],
            "cycles": s["cycles"], "median_us": round(c["median_us"], 1), "p99_us": round(c["p99_us"], 1),
            "deadline_misses": s["deadline_misses"]}


def bus_loads() -> dict:
    from palp_protocol.budget import bus_load

    fd = bus_load(1000.0, fd=True, bitrate=1e6, data_bitrate=5e6)
    classic = bus_load(200.0, fd=False, bitrate=1e6)
    return {"fd_1k_1M_5M_pct": fd["load_pct"], "fd_target_pct": 40.0,
            "classic_200_1M_pct": classic["load_pct"], "classic_target_pct": 50.0}


TARGET_REALTIME_FACTOR = 5.0


def run(quick: bool) -> dict:
    """Sessions with logging off and on, each beside the previous implementation, in alternating
    blocks (1 quick, 3 full); each variant's figure is its best block (a shared machine only ever
    slows a run down, as timeit takes its minimum), and every block is printed beside it."""
    duration = 1.5 if quick else 6.0
    blocks = 1 if quick else 3
    _session(0.2, log=True)  # load and compile everything once, outside the figures
    out = {}
    for key, log in (("log_off", False), ("log_on", True)):
        bases, news = [], []
        for _ in range(blocks):
            bases.append(_session(duration, log=log, baseline=True))
            news.append(_session(duration, log=log))
        base = max(bases, key=lambda r: r["realtime_factor"])
        new = dict(max(news, key=lambda r: r["realtime_factor"]))
        new["blocks_realtime_factor"] = [r["realtime_factor"] for r in news]
        base["blocks_realtime_factor"] = [r["realtime_factor"] for r in bases]
        new["baseline"] = base
        new["speedup"] = round(new["realtime_factor"] / base["realtime_factor"], 3)
        out[key] = new
    out["bus_load"] = bus_loads()
    out["target_realtime_factor"] = TARGET_REALTIME_FACTOR
    out["met"] = {"log_on_realtime_factor": out["log_on"]["realtime_factor"] >= TARGET_REALTIME_FACTOR}
    return out


def parts(duration_s: float = 4.0) -> dict:
    """Where a session's time goes: CPU (``time.thread_time``) of the loop thread per simulated ms
    in the firmware tick, the plant step, the host cycle without its logging, and the logging,
    with logging off and on; and the writer process's CPU (it is a child: ``RUSAGE_CHILDREN``).
    The parts are timed by wrapping the methods that run them, which adds ~1 µs to each."""
    import inspect
    import resource
    import time

    import palp_host.session.loop as loop
    import palp_host.session.simboard as simboard
    from palp_host.session.runner import RunOptions, run_session

    tt = time.thread_time_ns
    acc = dict.fromkeys(("firmware_tick", "plant_step", "host_cycle", "logging"), 0)
    session_cls = next(c for _, c in inspect.getmembers(loop, inspect.isclass) if hasattr(c, "_log_cycle"))
    saved = (simboard.SimBoard.step, session_cls._cycle, session_cls._log_cycle)

    def step(self):
        t0 = tt()
        self.board.tick()
        t1 = tt()
        self.plant.step(self.dt_s)
        acc["firmware_tick"] += t1 - t0
        acc["plant_step"] += tt() - t1

    def timed(fn, key):
        def wrapper(self, *a, **kw):
            t0 = tt()
            try:
                return fn(self, *a, **kw)
            finally:
                acc[key] += tt() - t0
        return wrapper

    simboard.SimBoard.step = step
    session_cls._cycle = timed(saved[1], "host_cycle")
    session_cls._log_cycle = timed(saved[2], "logging")
    out = {}
    try:
        _session(0.2, log=True)  # load and compile everything once, outside the figures
        for key, log in (("log_off", False), ("log_on", True)):
            for k in acc:
                acc[k] = 0
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            with tempfile.TemporaryDirectory() as d:
                s = run_session(RunOptions(sim=True, duration=duration_s,
                                           log_path=Path(d) / "parts.mcap" if log else None))
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            ms = s["simulated_s"] * 1e3
            acc["host_cycle"] -= acc["logging"]  # the logging runs inside the cycle
            out[key] = {f"{k}_us_per_ms": round(v / 1e3 / ms, 1) for k, v in acc.items()}
            out[key]["writer_process_us_per_ms"] = round(
                (c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime) * 1e6 / ms, 1)
            out[key]["realtime_factor"] = s["realtime_factor"]
    finally:
        simboard.SimBoard.step, session_cls._cycle, session_cls._log_cycle = saved
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short sessions (seconds)")
    ap.add_argument("--parts", action="store_true",
                    help="instead: CPU per simulated ms in each part of a session (firmware tick, plant, "
                         "host cycle, logging, writer process), logging off and on")
    args = ap.parse_args()
    print(json.dumps(parts() if args.parts else run(args.quick), indent=1))
