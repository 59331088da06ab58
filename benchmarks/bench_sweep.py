"""A sweep serially and on a 2-worker Dask local cluster: the speed-up, measured in one run (issue #18).

Figures (dict from run()):
  runs, session_s            the sweep: N points of the default scenario (session.seed = 1..N), each
                             session_s of board time, the ground-truth metrics collected from each log
  serial_s                   the sweep run one after the other in this process (``--serial``), wall s
  parallel_s                 the same sweep on a fresh 2-worker LocalCluster (127.0.0.1), wall s,
                             cluster start-up included
  startup_s                  of which starting the cluster (scheduler, two worker processes)
  speedup                    serial_s / parallel_s (start-up included); target ≥ 1.8 (docs/SWEEPS.md)
  speedup_excl_startup       serial_s / (parallel_s − startup_s)
  cpus, load_before          the machine: a shared 2-core machine loaded by others measures lower
  cpu_s                      summed over the runs (``cpu_s`` of the rows: user + system of the
                             process that ran each, its session log writer process included)
  writers                    with --log-writer MODE (repeatable): the same sweep again, serially and
                             on 2 workers, with every session's log written by ``PALP_LOG_WRITER=MODE``
                             (``thread``: in the session's own process, no writer process); the
                             ratios are to the serial baseline above (the default writer process),
                             measured in the same run

    python benchmarks/bench_sweep.py [--quick] [--log-writer thread]
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import tempfile
import textwrap
from pathlib import Path

# (runs, board seconds each): quick, full
SIZES = {True: (4, 1.5), False: (12, 3.0)}


def _spec(n: int, session_s: float) -> str:
    return textwrap.dedent(f"""\
        name = "bench"
        [base]
        scenario = "scenarios/default.toml"
        [set]
        "session.duration_s" = {session_s}
        [grid]
        "session.seed" = {list(range(1, n + 1))}
        [metrics]
        collect = ["cycles", "contact_fraction", "truth.force_error_rms_n", "truth.pose_error_rms_mm"]
        """)


@contextlib.contextmanager
def _log_writer(mode: str | None):
    """``PALP_LOG_WRITER`` for the sessions of this process and of the workers it starts meanwhile."""
    old = os.environ.get("PALP_LOG_WRITER")
    if mode is not None:
        os.environ["PALP_LOG_WRITER"] = mode
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("PALP_LOG_WRITER", None)
        else:
            os.environ["PALP_LOG_WRITER"] = old


def _pair(sweep, plan, folder: Path, n: int, writer: str | None) -> tuple:
    with _log_writer(writer):
        serial = sweep.run_sweep(plan, folder / "serial", serial=True, progress=False)
        parallel = sweep.run_sweep(plan, folder / "parallel", workers=2, progress=False)
    for name, rep in (("serial", serial), ("parallel", parallel)):
        if rep.counts["ok"] != n:
            raise RuntimeError(f"{name} sweep ({writer or 'default'} log writer): {rep.counts}")
    cpu = [sum(sweep.read_results(r.out)[0]["cpu_s"]) for r in (serial, parallel)]
    return serial, parallel, cpu


def run(quick: bool = False, writers: tuple[str, ...] = ()) -> dict:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return {"skipped": "dask distributed is not installed (pip install 'palp[sweep]')"}
    from palp_host.analysis import sweep

    n, session_s = SIZES[bool(quick)]
    plan = sweep.load_spec(text=_spec(n, session_s))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    with tempfile.TemporaryDirectory() as d:
        serial, parallel, cpu = _pair(sweep, plan, Path(d) / "default", n, None)
        others = {w: _pair(sweep, plan, Path(d) / w, n, w) for w in writers}
    work = parallel.wall_s - parallel.startup_s
    out = {"runs": n, "session_s": session_s, "serial_s": round(serial.wall_s, 2),
           "parallel_s": round(parallel.wall_s, 2), "startup_s": round(parallel.startup_s, 2),
           "speedup": round(serial.wall_s / parallel.wall_s, 2),
           "speedup_excl_startup": round(serial.wall_s / work, 2) if work > 0 else None,
           "cpu_s": {"serial": round(cpu[0], 1), "parallel": round(cpu[1], 1)},
           "cpus": os.cpu_count(), "load_before": None if load is None else round(load, 2)}
    if writers:
        out["writers"] = {}
        for w, (ser, par, c) in others.items():
            work_w = par.wall_s - par.startup_s
            out["writers"][w] = {"serial_s": round(ser.wall_s, 2), "parallel_s": round(par.wall_s, 2),
                                 "startup_s": round(par.startup_s, 2),
                                 "speedup_vs_default_serial": round(serial.wall_s / par.wall_s, 2),
                                 "speedup_vs_default_serial_excl_startup":
                                     round(serial.wall_s / work_w, 2) if work_w > 0 else None,
                                 "speedup_vs_own_serial": round(ser.wall_s / par.wall_s, 2),
                                 "cpu_s": {"serial": round(c[0], 1), "parallel": round(c[1], 1)}}
        out["load_after"] = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--log-writer", action="append", default=[], choices=("thread", "process", "stock"),
                    help="also run the sweep with PALP_LOG_WRITER=MODE (repeatable)")
    a = ap.parse_args()
    print(json.dumps(run(a.quick, tuple(a.log_writer)), indent=1))
