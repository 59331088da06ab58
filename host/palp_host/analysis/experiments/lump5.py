"""A 5 mm lump at 10 mm/s under the skin of the breast model: the smallest lump trained examiners
find routinely (3 mm is the probable limit). Seed 2's set-up otherwise (0.15 N/mm in 0.03 N/mm,
0.5 N, reciprocating along x over the model's top), its top 3 mm under the surface.

Metrics per render mode and sensing, from the plant's ground truth and raw samples: the peak
(worst pass) as % of 0.15 N/mm (target ≥ 70 %), and the contrast against the noise: the lowest
pass peak minus the background's median, over the background's standard deviation (background =
the trace ≥ 8 mm beyond the lump's edge; target ≥ 2). Also the latencies from the finger crossing
the lump's edge (true contact point) to half of the rise of the host's K_d (the command: contact
detection and tissue) and of the realized stiffness (what the finger gets).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import seed2_common
from palp_host.analysis.experiments.base import Experiment, result, row
from palp_host.analysis.experiments.seed2_fig12 import RUNS, Case, draw, run_cases, vibration_row

CASE = Case(5.0, 10.0)
TARGET_PCT = 70.0
TARGET_CONTRAST = 2.0


def edge_latency(s, k: np.ndarray, diameter_mm: float, window_s: float = 1.0, before_s: float = 0.3) -> list[float]:
    """Per entry into the lump: the time (s) from the true contact point crossing the lump's edge
    (|x − c| = r) to ``k`` first reaching half of its rise in that pass: from its median over the
    ``before_s`` before the crossing to its peak within ``window_s`` after it. NaN when there is no
    rise (or no samples) to time."""
    x = s.true_point_mm[:, 0] - seed2_common.TOP_MM[0]
    r = diameter_mm / 2.0
    inside = np.isfinite(x) & (np.abs(x) <= r)
    dt = max(1e-6, float(np.median(np.diff(s.t_s))))
    n_after, n_before = int(window_s / dt), int(before_s / dt)
    out = []
    for i in np.flatnonzero(np.diff(inside.astype(np.int8)) == 1) + 1:
        pre = k[max(0, i - n_before):i]
        post = k[i:i + n_after]
        if not (np.isfinite(pre).any() and np.isfinite(post).any()):
            out.append(math.nan)
            continue
        base, peak = float(np.nanmedian(pre)), float(np.nanmax(post))
        if not peak > base:
            out.append(math.nan)
            continue
        hit = np.flatnonzero(np.nan_to_num(post, nan=-np.inf) >= base + 0.5 * (peak - base))
        out.append(float(s.t_s[i + hit[0]] - s.t_s[i]))
    return out


def run(out: Path, quick: bool) -> dict:
    runs, logs, sessions, per_case = run_cases([CASE], out, quick)
    fig = draw(runs, out, "lump5", "A 5 mm lump at 10 mm/s, 3 mm under the skin")
    rows, metrics_out = [], {}
    for sensing, mode in RUNS:
        s, m = runs[0][1][(sensing, mode)]
        ok = s is not None and m["k_smooth"] is not None
        lat = edge_latency(s, m["k_smooth"], CASE.diameter_mm) if ok else []
        lat_kd = edge_latency(s, np.where(s.in_contact, s.k_target, np.nan), CASE.diameter_mm) if s is not None else []
        finite = [v for v in lat if v == v]
        finite_kd = [v for v in lat_kd if v == v]
        m = per_case[f"{CASE.label}, {sensing}, {mode}"] | {"edge_latency_s": lat, "edge_latency_k_d_s": lat_kd}
        metrics_out[f"{sensing}/{mode}"] = m
        why = (f"the worst pass peaks at {m['worst_peak_pct']:.0f} % of 0.15 N/mm, {m['max_abs_position_error_mm']:.1f} mm "
               f"from the centre; the lump's full-weight width is 3 mm (0.3 s at 10 mm/s), and the platform must sink "
               f"from Δ = f/K_bg = 16.7 mm toward 3.3 mm within it")
        if m.get("error"):
            why = m["error"]
        rows += [
            row(f"{sensing}, {mode}: peak (worst pass)", m["worst_peak_pct"], "% of 0.15 N/mm", paper="—",
                target=f"≥ {TARGET_PCT:g} %", met=m["worst_peak_pct"] >= TARGET_PCT, why=why),
            row(f"{sensing}, {mode}: contrast = (peak − background) / noise", m["contrast"], "",
                target=f"≥ {TARGET_CONTRAST:g}", met=bool(m["contrast"] >= TARGET_CONTRAST),
                why=f"background {m['background_median_n_per_mm']:.3f} ± {m['background_noise_n_per_mm']:.3f} N/mm"),
            row(f"{sensing}, {mode}: lump edge → half the K_d command's rise, median",
                float(np.median(finite_kd)) if finite_kd else None, "s"),
            row(f"{sensing}, {mode}: lump edge → half the realized rise, median",
                float(np.median(finite)) if finite else None, "s"),
            vibration_row(f"{sensing}, {mode}", m),
        ]
    return result(EXPERIMENT, quick=quick, rows=rows, metrics={"runs": metrics_out,
                                                                "centre_depth_mm": CASE.centre_depth_mm},
                  figures=[fig], logs=logs, sessions=sessions,
                  notes=[f"Lump centre {CASE.centre_depth_mm:g} mm under the model's top; realized = the plant's "
                         "true finger force over the platform's true displacement, raw samples.",
                         "Plant noise on, default (non-nominal) rig unit, calibrated by the default [calibration] mode = \"auto\"."])


EXPERIMENT = Experiment("lump5", "issue 16", "A 5 mm lump at 10 mm/s under the skin of the breast model", run)
