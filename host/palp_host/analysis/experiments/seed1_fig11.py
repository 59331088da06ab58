"""Seed 1, Fig. 11: round trip across the most rigid point (−40.0, 0.0, 75.5) mm, Eq. 17 with
K_max 1.0, K_min 0.5 N/mm, s_p 200. Metrics: realized vs model stiffness error, the peak, and
the lag.

The realized stiffness is taken from the plant's ground truth (the finger's true force over the
platform's true displacement), for the three render modes (paper G_r, fast and board,
docs/RENDERING.md) and both sensings: sensorless (the paper's rig) and F/T (the same rig with the sensor fitted under
the shell). The lag is searched over ``LAG_WINDOW_S``, far wider than any lag found, and a lag at
the window's edge is reported as such rather than as a number.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics, rendering
from palp_host.analysis.experiments.base import Experiment, result, row
from palp_host.analysis.experiments.seed1_compliance import (
    SMOOTH_SAMPLES,
    Trip,
    draw,
    model_stiffness,
    pressing,
    scenario,
)

TRIP = Trip("seed 1 Fig. 11: round trip across Eq. 17's peak", (-40.0, 0.0, 75.5), 1.0, 0.5, axis=1)
LAG_WINDOW_S = 2.0
TARGET_PEAK_N_PER_MM = 0.9
TARGET_LAG_S = 0.1
RUNS = (("sensorless", "paper"), ("sensorless", "fast"), ("sensorless", "board"), ("ft", "paper"), ("ft", "fast"),
        ("ft", "board"))


def scenario_for(quick: bool, sensing: str, mode: str) -> str:
    text = scenario(TRIP, quick)
    if sensing == "ft":
        text = text.replace('sensing = "sensorless"', 'sensing = "ft"').replace(
            'valve = "servo"', 'valve = "servo"\nft_fitted = true')
    return text + rendering.control_table(mode)


def measured_lag(t_s: np.ndarray, realized: np.ndarray, model: np.ndarray) -> float:
    """best_lag over LAG_WINDOW_S; NaN when the best shift is the window's edge (not measured)."""
    lag = metrics.best_lag(t_s, realized, model, max_lag_s=LAG_WINDOW_S)
    dt = float(np.median(np.diff(t_s))) if len(t_s) > 1 else 0.0
    return float("nan") if lag >= LAG_WINDOW_S - dt else lag


def run_one(out: Path, quick: bool, sensing: str, mode: str) -> dict:
    stem = f"seed1-fig11-{sensing}-{mode}"
    log = out / f"{stem}.mcap"
    try:
        summary = common.run_scenario(scenario_for(quick, sensing, mode), log)
    except common.ExperimentError as exc:
        if mode != "board":
            raise
        nan = float("nan")  # the session failed: NaN metrics with the reason, the other runs still report
        return {"summary": {"error": str(exc)}, "log": None, "series": None, "peak_raw": nan, "peak_smooth": nan,
                "peak_eq12": nan, "cos_delta_r_hat": nan,
                "lag_s": nan, "lag_kd_s": nan, "error": {"rms_pct": nan}, "error_host": {"rms_pct": nan},
                "failed": str(exc)}
    s = common.read_series(log)
    sel = pressing(s)
    if sel.sum() < 100:
        raise common.ExperimentError(f"{stem}: only {int(sel.sum())} samples with the finger pressing in contact")
    k_model = model_stiffness(TRIP, s.true_point_mm)
    home = rendering.true_home_mm(s, log)
    k_true = np.where(sel, rendering.truth_stiffness(s.true_force_n, s.true_h, home), np.nan)
    k_smooth = metrics.moving_median(k_true, SMOOTH_SAMPLES)
    kd = np.where(sel, s.k_target, np.nan)
    # Eq. 12's own measure, |f| / |Δ·R̂| (R̂ the contact point's direction from the hand origin):
    # Eq. 16's K = diag(c, c, 1.87c) moves the platform off R̂, so |f|/|Δ| under-reads it by the cosine
    delta = s.true_h[:, :3] - home
    with np.errstate(invalid="ignore", divide="ignore"):
        r_hat = s.true_point_mm / np.linalg.norm(s.true_point_mm, axis=1)[:, None]
        along = np.abs(np.sum(delta * r_hat, axis=1))
        k_eq12 = np.where(sel & (along >= 0.05), np.linalg.norm(s.true_force_n, axis=1) / along, np.nan)
        cosine = along / np.linalg.norm(delta, axis=1)
    return {"summary": summary, "log": str(log), "series": s, "sel": sel, "k_model": k_model, "k_true": k_true,
            "k_smooth": k_smooth,
            "peak_raw": float(np.nanmax(k_true[sel])), "peak_smooth": float(np.nanmax(k_smooth[sel])),
            "lag_s": measured_lag(s.t_s[sel], k_true[sel], k_model[sel]),
            "lag_kd_s": measured_lag(s.t_s[sel], kd[sel], k_model[sel]),
            "peak_eq12": float(np.nanmax(metrics.moving_median(k_eq12, SMOOTH_SAMPLES)[sel])),
            "cos_delta_r_hat": float(np.nanmedian(cosine[sel])),
            "error": metrics.relative_error(k_smooth, k_model),
            "error_host": metrics.relative_error(metrics.moving_median(np.where(sel, s.k_realized, np.nan),
                                                                       SMOOTH_SAMPLES), k_model)}


def run(out: Path, quick: bool) -> dict:
    runs = {key: run_one(out, quick, *key) for key in RUNS}
    shown = "board" if runs[("sensorless", "board")]["series"] is not None else "fast"
    r0 = runs[("sensorless", shown)]
    fig = draw(TRIP, r0["series"], r0["sel"], r0["k_model"], r0["k_true"], r0["k_smooth"], out, "seed1-fig11",
               f"Fig. 11 (seed 1): compliance display, K 0.5–1.0 N/mm, sensorless, {shown} render mode (plant truth)",
               k_label="realized, plant truth")
    rows = []
    for (sensing, mode), r in runs.items():
        lag_txt = r["lag_s"] if r["lag_s"] == r["lag_s"] else f"> {LAG_WINDOW_S:g}"
        why_peak = (f"the peak shows as {r['peak_smooth']:.3f} N/mm; K_d at the detected point lags the model by "
                    f"{r['lag_kd_s']:.3f} s (the detection part) and the realized stiffness by {r['lag_s']:.3f} s, "
                    "while Eq. 17's peak (s_p^¼ = 3.8 mm) takes 0.38 s to cross at 10 mm/s")
        if r.get("failed"):
            why_peak = r["failed"]
        rows += [
            row(f"{sensing}, {mode}: peak realized stiffness (51 ms median)", r["peak_smooth"], "N/mm",
                paper="≈ 1.0 (K_max)", target=f"≥ {TARGET_PEAK_N_PER_MM:g}",
                met=r["peak_smooth"] >= TARGET_PEAK_N_PER_MM, why=why_peak),
            row(f"{sensing}, {mode}: lag of realized behind model", lag_txt, "s", paper="a response lag is confirmed",
                target=f"≤ {TARGET_LAG_S:g}", met=bool(r["lag_s"] <= TARGET_LAG_S), why=why_peak),
            row(f"{sensing}, {mode}: lag of K_d at the detected point (detection part)", r["lag_kd_s"], "s"),
            row(f"{sensing}, {mode}: realized vs model error, RMS (51 ms median)", r["error"]["rms_pct"], "%",
                paper="almost satisfactory"),
            row(f"{sensing}, {mode}: peak of Eq. 12's |f|/|Δ·R̂| (plant truth, 51 ms median)", r["peak_eq12"], "N/mm"),
            row(f"{sensing}, {mode}: cosine of Δ to R̂, median", r["cos_delta_r_hat"], ""),
        ]
    keep = ("peak_raw", "peak_smooth", "lag_s", "lag_kd_s", "error", "error_host", "peak_eq12", "cos_delta_r_hat")
    return result(EXPERIMENT, quick=quick, rows=rows,
                  metrics={f"{k[0]}/{k[1]}": {n: r[n] for n in keep} for k, r in runs.items()}
                  | {"smooth_samples": SMOOTH_SAMPLES, "lag_window_s": LAG_WINDOW_S},
                  figures=[fig], logs=[r["log"] for r in runs.values() if r["log"]], sessions=[r["summary"] for r in runs.values()],
                  notes=["Model = Eq. 17 at the plant's true contact point; realized = the plant's true finger "
                         "force over the platform's true displacement; samples with the true force ≥ 0.6 N and a "
                         "detected contact (press ramps excluded).",
                         "Eq. 12 defines the displayed stiffness along R̂, the contact point's direction from the "
                         "hand origin: (K_d Δ·R̂)² = Σ (K_i Δ_i)². Eq. 16's K = diag(c, c, 1.87c) (this rig's JᵀJ "
                         "ratio) moves the platform off R̂, so an exact admittance reads |f|/|Δ| = K_d·cos(Δ, R̂); "
                         "the target is held to |f|/|Δ| all the same, with Eq. 12's measure and the cosine beside it.",
                         "paper = Eq. 5's G_r; fast = the scheduled second-order model; board = the board's "
                         "servo soft along one link direction (docs/RENDERING.md); "
                         "plant noise on, default (non-nominal) rig unit, calibrated by the default [calibration] mode = \"auto\"."])


EXPERIMENT = Experiment("seed1-fig11", "seed 1, Fig. 11", "Compliance display across Eq. 17's peak (0.5–1.0 N/mm)", run)
