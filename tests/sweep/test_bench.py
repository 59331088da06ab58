"""benchmarks/bench_sweep.py has the other benchmarks' ``run(quick) -> dict`` shape and measures
both sweeps in the same run (here shrunk to two tiny sessions)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sweep.py"


def test_bench_sweep_reports_serial_parallel_and_their_ratio(monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_sweep", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setitem(mod.SIZES, True, (2, 0.3))
    r = mod.run(True)
    assert r["runs"] == 2 and r["serial_s"] > 0 and r["parallel_s"] > r["startup_s"] > 0
    assert abs(r["speedup"] - r["serial_s"] / r["parallel_s"]) < 0.02


def test_bench_sweep_measures_another_log_writer_against_the_same_runs_baseline(monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_sweep", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setitem(mod.SIZES, True, (2, 0.3))
    r = mod.run(True, ("thread",))
    t = r["writers"]["thread"]
    assert t["serial_s"] > 0 and t["parallel_s"] > t["startup_s"] > 0
    assert abs(t["speedup_vs_default_serial"] - r["serial_s"] / t["parallel_s"]) < 0.02
    assert r["cpu_s"]["serial"] > 0 and t["cpu_s"]["parallel"] > 0
