"""Seed 1, Fig. 12: as Fig. 11 but K_max − K_min = 0.1 N/mm at (0.0, −40.0, 75.5) mm (trip along
x). Metric: whether the 0.1 N/mm step stands out of the realized stiffness's noise, the realized
stiffness taken from the plant's truth (true force over true displacement), the host's own
|f_t|/|Δ| beside it, for the paper's G_r (calibrated and not) and the fast and board render modes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics
from palp_host.analysis.experiments.base import Experiment, result, row
from palp_host.analysis.experiments.seed1_compliance import (
    S_P_MM4,
    SMOOTH_SAMPLES,
    Trip,
    draw,
    run_trip,
    true_stiffness,
)

TRIP = Trip("seed 1 Fig. 12: 0.1 N/mm contrast", (0.0, -40.0, 75.5), 0.6, 0.5, axis=0)
VISIBLE_CONTRAST = 2.0


def analyse(s, sel, k_model, k_real, k_smooth, h_d_mm) -> dict:
    """Contrast and errors of one trip: the realized stiffness from the plant's truth, the host's
    |f|/|Δ| and K_d at the detected point beside it."""
    k_true, k_true_smooth, home = true_stiffness(s, sel, h_d_mm)
    dk = TRIP.k_max - TRIP.k_min
    near = sel & (k_model >= TRIP.k_min + 0.75 * dk)
    far = sel & (k_model <= TRIP.k_min + 0.1 * dk)
    c = metrics.contrast(k_true_smooth[near], k_true_smooth[far])
    return {"contrast_smoothed": c, "contrast_raw": metrics.contrast(k_true[near], k_true[far]),
            "contrast_host": metrics.contrast(k_smooth[near], k_smooth[far]),
            "visible": bool(np.isfinite(c["contrast"]) and c["contrast"] >= VISIBLE_CONTRAST),
            "error": metrics.relative_error(k_true_smooth, k_model),
            "error_host": metrics.relative_error(k_smooth, k_model),
            "k_d_at_detected_point_error": metrics.relative_error(
                metrics.moving_median(np.where(sel, s.k_target, np.nan), SMOOTH_SAMPLES), k_model),
            "true_home": home, "point_error_mm": metrics.error_stats(s.point_mm[sel], s.true_point_mm[sel]),
            "near_samples": int(near.sum()), "far_samples": int(far.sum()), "k_true_smooth": k_true_smooth}


RUNS = (("paper", "calibrated"), ("paper", "uncalibrated"), ("fast", "calibrated"), ("board", "calibrated"))
"""(render mode, calibration): the paper's G_r calibrated and not, to show what calibration buys,
and the two faster render modes of docs/RENDERING.md calibrated."""


def _why(c: dict, err: dict, err_kd: dict, pt: dict) -> str:
    width = S_P_MM4 ** 0.25
    return (f"the realized stiffness (plant truth) differs by {c['difference']:.3f} N/mm between the peak and the "
            f"flank against a noise of {c['noise']:.3f} N/mm. Sensorless, the detected contact point scatters by "
            f"{pt['rms']:.1f} mm RMS (max {pt['max']:.0f} mm) about the true one, wider than Eq. 17's peak "
            f"(s_p^¼ = {width:.1f} mm), so K_d at the detected point follows the peak only roughly (RMS "
            f"{err_kd['rms_pct']:.0f} % off the model), and the realized stiffness is {err['rms_pct']:.0f} % RMS off "
            f"the model (bias {err['mean_pct']:+.0f} %), more than the 0.1/0.5 = 20 % step it should show.")


def run(out: Path, quick: bool) -> dict:
    runs, logs, sessions, figures = {}, [], [], []
    cal_modes = dict(common.CALIBRATIONS)
    for mode, label in RUNS:
        stem = "seed1-fig12" + ("" if mode == "paper" else f"-{mode}") + ("" if label == "calibrated" else f"-{label}")
        summary, log, s, sel, k_model, k_real, k_smooth = run_trip(TRIP, out, quick, stem, cal_modes[label], mode)
        sc = common.read_scenario(log)
        m = analyse(s, sel, k_model, k_real, k_smooth, sc.pipeline.control.home_mm_rad)
        k_true_smooth = m.pop("k_true_smooth")
        if mode != "fast":
            figures.append(draw(TRIP, s, sel, k_model, k_real, k_smooth, out, stem,
                                f"Fig. 12 (seed 1): compliance display, K 0.5–0.6 N/mm, sensorless, {mode} render "
                                f"mode, {label}", k_true_smooth=k_true_smooth))
        runs[(mode, label)] = m | {"calibration": common.read_calibration(log)}
        logs.append(str(log))
        sessions.append(summary)
    rows = []
    for (mode, label), m in runs.items():
        c, err, err_kd, pt = m["contrast_smoothed"], m["error"], m["k_d_at_detected_point_error"], m["point_error_mm"]
        if label == "uncalibrated":
            rows += [row(f"{mode}, uncalibrated: contrast (plant truth)", c["contrast"], ""),
                     row(f"{mode}, uncalibrated: contrast, host's |f|/|Δ|", m["contrast_host"]["contrast"], ""),
                     row(f"{mode}, uncalibrated: contact point error, RMS", pt["rms"], "mm")]
            continue
        rows += [
            row(f"{mode}: realized difference near peak − far (plant truth)", c["difference"], "N/mm",
                paper="0.1 displayed"),
            row(f"{mode}: noise of realized stiffness (plant truth, 51 ms median)", c["noise"], "N/mm"),
            row(f"{mode}: contrast = difference / noise (plant truth)", c["contrast"], "",
                target=f"≥ {VISIBLE_CONTRAST:g} (visible)", met=m["visible"], why=_why(c, err, err_kd, pt)),
            row(f"{mode}: contrast, raw samples (plant truth)", m["contrast_raw"]["contrast"], ""),
            row(f"{mode}: contrast, host's |f|/|Δ|", m["contrast_host"]["contrast"], ""),
            row(f"{mode}: realized (plant truth) vs model error, RMS", err["rms_pct"], "%"),
            row(f"{mode}: realized (plant truth) vs model, bias", err["mean_pct"], "%"),
            row(f"{mode}: host's |f|/|Δ| vs model error, RMS", m["error_host"]["rms_pct"], "%"),
            row(f"{mode}: K_d at the detected point vs model, RMS", err_kd["rms_pct"], "%"),
            row(f"{mode}: contact point error, RMS", pt["rms"], "mm"),
            row(f"{mode}: platform speed in the 0.25 s before the touch", m["true_home"]["touch_speed_mm_s"], "mm/s"),
        ]
    m = runs[("paper", "calibrated")]
    return result(EXPERIMENT, quick=quick, rows=rows,
                  metrics={f"{mode}/{label}": r for (mode, label), r in runs.items()}
                  | {"rig_unit": common.rig_unit(m["calibration"])},
                  figures=figures, logs=logs, sessions=sessions,
                  notes=["near = model K within the top quarter of the step, far = within its bottom tenth.",
                         "Realized stiffness = |true force| / |true displacement| from the platform's true unloaded "
                         "home (the host's H_d plus the median error of its FK pose while untouched); the host's "
                         "own |f_t|/|Δ| (from its estimated force and FK pose) beside it.",
                         "paper = Eq. 5's G_r (the paper's rig); fast = the scheduled second-order model; board = "
                         "the board's servo soft along one link direction (docs/RENDERING.md). The paper mode runs "
                         "twice on the same unit: calibrated and uncalibrated ([calibration] mode = \"none\"), to "
                         "show what calibration buys.",
                         common.unit_note(m["calibration"])])


EXPERIMENT = Experiment("seed1-fig12", "seed 1, Fig. 12", "A 0.1 N/mm stiffness step (0.5–0.6 N/mm) made visible", run)
