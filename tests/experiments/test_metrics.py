"""The experiments' metric functions, on synthetic signals with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_host.analysis.experiments import metrics

T = np.arange(0.0, 3.0, 0.001)


def test_reference_model_step_settles_at_the_target():
    y = metrics.reference_model_step(T, 0.2, 1.0, 11.0)
    assert y[-1] == pytest.approx(11.0, abs=1e-3)


def test_reference_model_step_holds_before_the_step():
    y = metrics.reference_model_step(T, 0.2, 1.0, 11.0)
    assert np.all(y[T <= 0.2] == 1.0)


def _rk4_step_response(t_end: float, dt: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """y''' + 38 y'' + 410 y' + 1400 y = 1400 (Eq. 5), integrated independently by RK4."""
    def f(x):
        return np.array([x[1], x[2], 1400.0 - 1400.0 * x[0] - 410.0 * x[1] - 38.0 * x[2]])
    x, ts, ys = np.zeros(3), [0.0], [0.0]
    for i in range(int(round(t_end / dt))):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        ts.append((i + 1) * dt)
        ys.append(x[0])
    return np.array(ts), np.array(ys)


def test_reference_model_step_solves_eq5():
    ts, ys = _rk4_step_response(1.0)
    t = np.arange(0.0, 1.0, 0.01)
    y = metrics.reference_model_step(t, 0.0, 0.0, 1.0)
    assert np.max(np.abs(y - np.interp(t, ts, ys))) < 1e-6


def test_step_metrics_of_the_model_itself_are_zero():
    y = metrics.reference_model_step(T, 0.2, 0.0, 10.0)
    m = metrics.step_metrics(y, y, 0.0, 10.0)
    assert m["rms_pct"] == 0.0


def test_step_metrics_rms_is_in_percent_of_the_step():
    y = metrics.reference_model_step(T, 0.2, 0.0, 10.0)
    m = metrics.step_metrics(y + 0.5, y, 0.0, 10.0)
    assert m["rms_pct"] == pytest.approx(5.0)


def test_step_metrics_overshoot_measures_beyond_the_target():
    y = np.concatenate((np.linspace(0, 10.4, 100), np.full(100, 10.0)))
    assert metrics.step_metrics(y, y, 0.0, 10.0)["overshoot_pct"] == pytest.approx(4.0)


def test_step_metrics_overshoot_of_a_downward_step():
    y = np.concatenate((np.linspace(0, -10.4, 100), np.full(100, -10.0)))
    assert metrics.step_metrics(y, y, 0.0, -10.0)["overshoot_pct"] == pytest.approx(4.0)


def test_step_metrics_reject_a_zero_step():
    with pytest.raises(ValueError, match="non-zero"):
        metrics.step_metrics(np.zeros(3), np.zeros(3), 1.0, 1.0)


def test_error_stats_max_and_rms_of_distances():
    est = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    m = metrics.error_stats(est, np.zeros((2, 3)))
    assert (m["max"], m["rms"]) == (5.0, pytest.approx(math.sqrt(12.5)))


def test_error_stats_skip_rows_with_nan():
    est = np.array([[1.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    assert metrics.error_stats(est, np.zeros((2, 3)))["n"] == 1


def test_best_lag_finds_a_known_delay():
    t = np.arange(0, 4, 0.001)
    model = np.sin(2 * np.pi * 0.5 * t)
    realized = np.sin(2 * np.pi * 0.5 * (t - 0.15))
    assert metrics.best_lag(t, realized, model, max_lag_s=0.5) == pytest.approx(0.15, abs=0.002)


def test_relative_error_of_a_ten_percent_bias():
    m = metrics.relative_error(np.full(10, 1.1), np.ones(10))
    assert m["mean_pct"] == pytest.approx(10.0)


def test_contrast_is_difference_over_noise():
    rng = np.random.default_rng(0)
    hi, lo = 0.6 + 0.01 * rng.standard_normal(5000), 0.5 + 0.01 * rng.standard_normal(5000)
    assert metrics.contrast(hi, lo)["contrast"] == pytest.approx(10.0, rel=0.05)


@settings(max_examples=30, deadline=None)
@given(amp=st.floats(0.01, 10.0), phase=st.floats(-3.0, 3.0), f=st.floats(0.1, 5.0), mean=st.floats(-5, 5))
def test_sine_fit_recovers_amplitude_and_phase(amp, phase, f, mean):
    t = np.arange(0.0, 2.0 / f, 0.002)
    x = mean + amp * np.sin(2 * np.pi * f * t + phase)
    m = metrics.sine_fit(t, x, f)
    assert m["amplitude"] == pytest.approx(amp, rel=1e-6)
    assert metrics.wrap_phase(m["phase_rad"] - phase) == pytest.approx(0.0, abs=1e-6)


def test_minus_3db_frequency_interpolates_between_points():
    f = [0.1, 1.0, 10.0]
    g = [1.0, 1.0 / math.sqrt(2.0) + 0.1, 1.0 / math.sqrt(2.0) - 0.1]
    assert metrics.minus_3db_frequency(f, g) == pytest.approx(math.sqrt(10.0))


def test_minus_3db_frequency_is_nan_when_never_reached():
    assert math.isnan(metrics.minus_3db_frequency([0.1, 1.0], [1.0, 0.9]))


def test_told_apart_needs_gaps_above_the_noise():
    a, b = {"median": 0.01, "std": 0.001}, {"median": 0.02, "std": 0.001}
    assert metrics.told_apart([a, b])


def test_not_told_apart_when_noise_swamps_the_gap():
    a, b = {"median": 0.01, "std": 0.008}, {"median": 0.02, "std": 0.008}
    assert not metrics.told_apart([a, b])


def test_peak_over_reports_the_peak_and_its_offset():
    x = np.linspace(-20, 20, 401)
    k = 0.03 + 0.12 * np.exp(-((x - 2.0) ** 2) / 10.0)
    p = metrics.peak_over(x, k, 0.0, 15.0)
    assert (p["peak"], p["position_error_mm"]) == (pytest.approx(0.15), pytest.approx(2.0))


def test_segments_finds_runs():
    assert metrics.segments(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool), min_len=2) == [(1, 3), (4, 7)]


def test_moving_median_removes_a_spike():
    x = np.ones(21)
    x[10] = 100.0
    assert metrics.moving_median(x, 5)[10] == 1.0


def test_gr_frequency_response_is_unity_at_dc():
    assert metrics.gr_frequency_response(1e-6)["gain"] == pytest.approx(1.0)


def test_gr_frequency_response_at_half_a_hertz():
    # C / ((jω)³ + A (jω)² + B jω + C) with ω = π: 1400 / (1025.0 + 1257.1j)
    assert metrics.gr_frequency_response(0.5)["gain"] == pytest.approx(1400 / abs(1025.0 + 1257.1j), rel=1e-3)


def test_error_percentile_is_a_stated_percentile_of_the_samples():
    e = np.concatenate([np.full(990, 0.5), np.full(10, 5.0)])  # 1 % outliers
    r = metrics.error_percentile(e, 99.0)
    assert r["value"] == pytest.approx(0.5 + 0.01 * 4.5, abs=0.05) and r["max"] == 5.0


def test_error_percentile_ignores_undetected_samples():
    r = metrics.error_percentile(np.array([1.0, np.nan, 3.0]), 50.0)
    assert r["n"] == 2 and r["value"] == 2.0


def test_force_error_is_relative_to_the_mean_push():
    truth = np.tile([0.0, 0.0, -1.2], (100, 1))
    est = truth + np.array([0.06, 0.0, 0.0])
    assert metrics.relative_rms_pct(est, truth)["rms_pct"] == pytest.approx(5.0)


def _series(n=1000, touch=500):
    from palp_host.analysis.experiments.common import Series

    t = np.arange(n) * 0.001
    nan3 = np.full((n, 3), np.nan)
    true_h = np.zeros((n, 6))
    true_h[:, :3] = [0.3, -0.2, 0.1]  # the true rest is not the host's home
    force = np.zeros((n, 3))
    point = nan3.copy()
    true_h[touch:, 2] -= 2.0  # pressed 2 mm down ...
    force[touch:, 2] = -0.1  # ... by 0.1 N: 0.05 N/mm
    point[touch:] = [0.0, 0.0, 40.0]
    z = np.zeros((n, 6))
    return Series(t_s=t, h=z, h_cmd=z, h_r=z, in_contact=np.zeros(n, bool), point_mm=nan3, force_world_n=nan3,
                  k_target=np.full(n, np.nan), k_realized=np.full(n, np.nan), true_h=true_h,
                  true_point_mm=point, true_force_n=force)


def test_true_home_is_the_hosts_home_plus_its_pose_error_while_untouched():
    from palp_host.analysis.experiments.common import true_home

    r = true_home(_series(), [1.0, 0.0, 0.0])
    assert np.allclose(r["home_mm"], [1.3, -0.2, 0.1]) and r["touch_speed_mm_s"] == pytest.approx(0.0, abs=1e-9)


def test_true_realized_stiffness_is_true_force_over_true_displacement():
    from palp_host.analysis.experiments.common import true_home, true_realized_stiffness

    s = _series()
    k = true_realized_stiffness(s, true_home(s, [0.0, 0.0, 0.0])["home_mm"])
    assert np.all(np.isnan(k[:500])) and np.allclose(k[500:], 0.05)


def test_lattice_percentile_counts_an_undetected_sample_as_a_miss():
    from palp_host.analysis.experiments.seed2_fig7 import lattice_percentile_mm

    detected = np.linspace(0.0, 1.0, 100)
    with_misses = np.concatenate((detected[:98], [np.nan, np.nan]))
    assert lattice_percentile_mm(with_misses, 99.0) > lattice_percentile_mm(detected[:98], 99.0)


def test_lattice_percentile_is_infinite_when_more_than_its_tail_goes_undetected():
    from palp_host.analysis.experiments.seed2_fig7 import lattice_percentile_mm

    e = np.concatenate((np.zeros(95), np.full(5, np.nan)))
    assert lattice_percentile_mm(e, 99.0) == float("inf")


def test_lattice_percentile_equals_numpys_when_every_sample_is_detected():
    from palp_host.analysis.experiments.seed2_fig7 import lattice_percentile_mm

    e = np.random.default_rng(3).random(777)
    assert lattice_percentile_mm(e, 99.0) == pytest.approx(np.percentile(e, 99.0), rel=1e-12)


def test_minus_3db_search_does_not_pass_over_a_failed_fit():
    f, g = [0.5, 1.0, 2.0, 3.0], [0.95, float("nan"), 0.5, 0.9]
    assert math.isnan(metrics.minus_3db_frequency(f, g))
    assert not metrics.gains_measured(g)
    assert math.isnan(metrics.minus_3db_frequency([0.5, 2.0, 3.0], [0.9, float("nan"), 0.8]))


def test_a_nan_after_the_crossing_does_not_hide_it():
    assert metrics.minus_3db_frequency([1.0, 10.0, 20.0], [1.0, 0.5, float("nan")]) == pytest.approx(
        metrics.minus_3db_frequency([1.0, 10.0], [1.0, 0.5]))
    assert metrics.gains_measured([1.0, 0.9])


def test_band_rms_is_the_sines_rms_inside_the_band_and_nothing_outside():
    t = np.arange(4000) * 1e-3
    x = np.column_stack([0.2 * np.sin(2 * np.pi * 30.0 * t), 5.0 * np.sin(2 * np.pi * 2.0 * t) + 3.0])
    got = metrics.band_rms(x, 1e-3, 10.0, 50.0)
    assert got[0] == pytest.approx(0.2 / math.sqrt(2.0), rel=1e-6)
    assert got[1] == pytest.approx(0.0, abs=1e-9)


def test_band_rms_of_too_few_samples_is_nan():
    assert np.isnan(metrics.band_rms(np.zeros((10, 3)), 1e-3, 10.0, 50.0)).all()
