"""The metrics of issue 16's experiments, on synthetic data with known answers."""
import math
import types

import numpy as np
import pytest

from palp_host.analysis.experiments import lump5, rendering, seed1_fig11, zwidth


def test_oscillation_is_the_rms_of_a_sine_above_the_band():
    t = np.arange(0.0, 1.2, 1e-3)
    f = np.column_stack((np.zeros_like(t), np.zeros_like(t), 0.5 + 0.02 * np.sin(2 * math.pi * 20.0 * t)))
    assert zwidth.oscillation(t, f) == pytest.approx(0.02 / math.sqrt(2.0), rel=0.02)


def test_oscillation_ignores_a_slow_drift():
    t = np.arange(0.0, 1.2, 1e-3)
    f = np.column_stack((np.zeros_like(t), np.zeros_like(t), 0.5 + 0.05 * t))
    assert zwidth.oscillation(t, f) < 1e-6


def test_largest_stable_stops_at_the_first_stiffness_without_a_stable_point():
    pts = [{"rig": "ft", "mode": "fast", "mass_kg": 0.3, "k_n_per_mm": k, "stable": s,
            "realized_true_n_per_mm": 0.9 * k} for k, s in ((0.1, True), (1.0, False), (3.0, True))]
    assert zwidth.largest_stable(pts, "ft", "fast", 0.3) == {"k_commanded": 0.1, "realized_max": pytest.approx(2.7)}


def test_paper_damping_is_k_times_b_over_c():
    assert zwidth.damping("paper", 1.0, 1.0) == pytest.approx(410.0 / 1400.0)


def test_fast_damping_is_two_zeta_root_k_m():
    assert zwidth.damping("fast", 0.03, 1.0, 0.3) == pytest.approx(2.0 * math.sqrt(30.0 * 0.3) / 1e3)


def test_truth_stiffness_is_force_over_displacement_and_nan_at_rest():
    f = np.array([[0.0, 0.0, -0.5], [0.0, 0.0, -0.5]])
    h = np.array([[0.0, 0.0, -10.0, 0, 0, 0], [0.0, 0.0, 0.0, 0, 0, 0]])
    k = rendering.truth_stiffness(f, h)
    assert k[0] == pytest.approx(0.05) and math.isnan(k[1])


def test_a_lag_at_the_search_windows_edge_is_not_a_measurement():
    t = np.arange(0.0, 20.0, 0.01)

    def pulse(t0):
        return np.exp(-((t - t0) / 1.0) ** 2)

    assert math.isnan(seed1_fig11.measured_lag(t, pulse(9.0), pulse(5.0)))
    assert seed1_fig11.measured_lag(t, pulse(5.3), pulse(5.0)) == pytest.approx(0.3, abs=0.011)


def test_edge_latency_is_from_the_edge_crossing_to_half_the_rise():
    t = np.arange(0.0, 2.0, 1e-3)
    x = -10.0 + 10.0 * t  # crosses the 5 mm lump's edge (x = −2.5) at t = 0.75 s
    s = types.SimpleNamespace(t_s=t, true_point_mm=np.column_stack((x, np.zeros_like(t), np.zeros_like(t))))
    k = 0.03 + 0.04 * np.clip((t - 0.8) / 0.1, 0.0, 1.0)  # rises 0.03 → 0.07 over 0.8–0.9 s
    assert lump5.edge_latency(s, k, 5.0) == [pytest.approx(0.1, abs=2e-3)]


def test_control_table_names_an_unknown_mode():
    with pytest.raises(ValueError, match="'magic'"):
        rendering.control_table("magic")


def _zwidth_json(tmp_path, notes):
    import json

    point = {"rig": "ft", "mode": "paper", "k_n_per_mm": 0.1, "zeta": 1.0, "mass_kg": 0.3, "stable": True}
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"quick": False, "metrics": {"points": [point]}, "notes": notes}), encoding="utf-8")
    return path


def test_reused_zwidth_points_keep_the_commit_they_were_measured_at(tmp_path, monkeypatch):
    old = _zwidth_json(tmp_path, ["The paper and fast points (1) are those of the full run at commit b8a0c2d, ..."])
    monkeypatch.setenv(zwidth.REUSE_ENV, str(old))
    pts, note = zwidth._reusable_points(False)
    assert len(pts) == 1
    assert "commit b8a0c2d" in note and "old.json" not in note


def test_reused_zwidth_points_without_a_provenance_name_their_file(tmp_path, monkeypatch):
    monkeypatch.setenv(zwidth.REUSE_ENV, str(_zwidth_json(tmp_path, [])))
    assert "old.json" in zwidth._reusable_points(False)[1]
