"""The protocol benchmark runs and reports every figure (speed itself is not asserted here)."""
import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_protocol.py"


def test_bench_protocol_run_returns_positive_rates(monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_protocol", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "_rate", lambda fn, n: (fn(), 1.0)[1])  # one call each: runs every path
    r = mod.run(quick=True)
    assert set(r) >= {"setpoint6_encode_decode_per_s", "ctrl_signed_heartbeat_pack_segment_reassemble_decode_per_s"}
    assert all(v > 0 for v in r.values())
