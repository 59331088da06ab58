"""Seed 2, Fig. 7: contact-point detection over the breast model's 10 mm lattice, the force
applied normal to the surface, the F/T sensor at (40, 50) mm; in F/T mode and sensorless.

One session per sensing mode pressing the lattice points one after the other (1.2 N along
−normal, neighbour to neighbour). The error is |detected − true contact point| of every sample
with the true force ≥ 1 N. Metrics: the lattice maximum as the 99th percentile of those samples
(``LATTICE_PERCENTILE``; the plain maximum and the per-point medians beside it), the mean, and the
force error in % RMS of the push, against docs/TARGETS.md's ≤ 0.5 mm (F/T) and ≤ 1.0 mm
(sensorless) and ≤ 5 % (sensorless force). The full run presses every other lattice point (31 of 61, a checkerboard
that keeps the paper's three named points (40, 60), (20, 60), (60, 20)) to stay within a couple
of minutes; ``ALL_POINTS = True`` presses all 61.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics, seed2_common
from palp_host.analysis.experiments.base import Experiment, result, row

FORCE_N = 1.2
MIN_FORCE_N = 1.0
TISSUE_N_PER_MM = 0.3  # stiff enough that 1.2 N stays within the stroke at the slanted edge points
NAMED = ((40.0, 60.0), (20.0, 60.0), (60.0, 20.0))  # the paper's (b), (c), (d)
ALL_POINTS = False
TARGETS_MM = {"ft": 0.5, "sensorless": 1.0}
UNCALIBRATED = "sensorless-uncalibrated"
VARIANTS = (("ft", "ft", "auto"), ("sensorless", "sensorless", "auto"), (UNCALIBRATED, "sensorless", "none"))
"""(key, sensing, [calibration] mode) of the sessions; the calibrated sensorless run is the target."""
LATTICE_PERCENTILE = 99.0  # "max over the lattice" = this percentile of the samples at >= MIN_FORCE_N
TARGET_FORCE_PCT = 5.0  # sensorless force error, RMS in % of the push


def chosen_points(quick: bool) -> tuple[np.ndarray, np.ndarray]:
    pts, normals = seed2_common.lattice()
    fx = np.array([seed2_common.file_xy(p) for p in pts])
    if quick:
        keep = np.array([any(np.allclose(q, n) for n in NAMED) for q in fx])
    elif ALL_POINTS:
        keep = np.ones(len(pts), bool)
    else:
        keep = (np.round((fx[:, 0] + fx[:, 1]) / 10.0).astype(int) % 2) == 0
    pts, normals, fx = pts[keep], normals[keep], fx[keep]
    order = serpentine(fx)
    return pts[order], normals[order]


def serpentine(xy: np.ndarray) -> np.ndarray:
    """Index order visiting the lattice row by row (y), alternating x direction, so each hop is to
    a neighbour: the finger moves between presses in a straight line, and a hop across the
    whole dome would cut through the model."""
    rows = sorted(set(np.round(xy[:, 1], 6)))
    order = []
    for i, y in enumerate(rows):
        idx = np.flatnonzero(np.isclose(xy[:, 1], y))
        idx = idx[np.argsort(xy[idx, 0])]
        order += list(idx[::-1] if i % 2 else idx)
    return np.asarray(order, dtype=int)


def scenario(sensing: str, pts: np.ndarray, normals: np.ndarray, calibration: str = "auto") -> str:
    per_point = 0.3 + 0.4 + 0.2 + 1.1
    start = pts[0] + 10.0 * normals[0]
    text = seed2_common.header(f"seed 2 Fig. 7: lattice, {sensing}", len(pts) * per_point + 1.0, sensing=sensing) + f"""
[tissue]
background_n_per_mm = {TISSUE_N_PER_MM}
[stiffness]
mode = "eq16"
ratio_xyz = [1.0, 1.0, 1.0]
[finger]
start_mm = [{start[0]:.2f}, {start[1]:.2f}, {start[2]:.2f}]
approach_speed_mm_s = 100.0
touch_speed_mm_s = 30.0
"""
    for p, n in zip(pts, normals, strict=False):
        text += f"""
[[finger.script]]
kind = "press"
point_mm = [{p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}]
direction = [{-n[0]:.5f}, {-n[1]:.5f}, {-n[2]:.5f}]
force_n = {FORCE_N}
ramp_s = 0.3
hold_s = 0.4
release_s = 0.2
standoff_mm = 4.0
"""
    return text + common.calibration_table(calibration)


def per_point_errors(s: common.Series, pts: np.ndarray) -> list[dict]:
    """Median detection error at each lattice point, from the samples pushing with ≥ MIN_FORCE_N,
    assigned to the nearest lattice point of the true contact point."""
    fmag = np.linalg.norm(s.true_force_n, axis=1)
    sel = (fmag >= MIN_FORCE_N) & np.all(np.isfinite(s.true_point_mm), axis=1)
    d = np.linalg.norm(s.true_point_mm[:, None, :] - pts[None, :, :], axis=2)
    nearest = np.argmin(np.where(np.isfinite(d), d, np.inf), axis=1)
    err = np.linalg.norm(s.point_mm - s.true_point_mm, axis=1)
    out = []
    for j, p in enumerate(pts):
        m = sel & (nearest == j)
        e = err[m]
        detected = np.isfinite(e)
        fx, fy = seed2_common.file_xy(p)
        out.append({"x_file_mm": fx, "y_file_mm": fy, "samples": int(m.sum()),
                    "detected_fraction": float(detected.mean()) if m.any() else 0.0,
                    "median_error_mm": float(np.median(e[detected])) if detected.any() else float("nan"),
                    "p95_error_mm": float(np.percentile(e[detected], 95)) if detected.any() else float("nan"),
                    "offset_to_nominal_mm": float(np.nanmedian(np.linalg.norm(s.true_point_mm[m] - p, axis=1)))
                    if m.any() else float("nan")})
    return out


def pushing(s: common.Series) -> np.ndarray:
    """Samples with the true force ≥ MIN_FORCE_N on a true contact point."""
    fmag = np.linalg.norm(s.true_force_n, axis=1)
    return (fmag >= MIN_FORCE_N) & np.all(np.isfinite(s.true_point_mm), axis=1)


def lattice_percentile_mm(err_mm: np.ndarray, pct: float) -> float:
    """The ``pct``-th percentile of the detection error over the pushing samples, where a sample
    with no contact detected (NaN) counts as an error larger than any: leaving it out would let
    a detector that gives up on its hard samples score better. +inf when more than
    (100 − pct) % of the samples went undetected."""
    e = np.asarray(err_mm, float)
    if e.size == 0:
        return math.nan
    e = np.sort(np.where(np.isfinite(e), e, np.inf))
    rank = (pct / 100.0) * (e.size - 1)  # numpy's default (linear) definition
    lo, hi = int(math.floor(rank)), int(math.ceil(rank))
    if not math.isfinite(e[hi]):
        return math.inf
    return float(e[lo] + (e[hi] - e[lo]) * (rank - lo))


def summarise(points: list[dict], s: common.Series) -> dict:
    """The lattice over samples (percentile, max, mean of every sample at ≥ 1 N) and over points
    (the max of the per-point medians, as earlier results stated it)."""
    e = np.array([p["median_error_mm"] for p in points], float)
    ok = np.isfinite(e)
    worst = int(np.nanargmax(e)) if ok.any() else None
    sel = pushing(s)
    err = np.linalg.norm(s.point_mm[sel] - s.true_point_mm[sel], axis=1)
    over = metrics.error_percentile(err, LATTICE_PERCENTILE)
    p99 = lattice_percentile_mm(err, LATTICE_PERCENTILE)
    # "p99_mm" names what it is; "max_mm" is the same figure under the key that sweep specs
    # written before the rename collect (data/sweeps/*.toml, docs/results/unit-study.md).
    return {"p99_mm": p99, "max_mm": p99, "percentile": LATTICE_PERCENTILE, "sample_max_mm": over["max"],
            "mean_mm": over["mean"], "samples": int(sel.sum()), "samples_detected": over["n"],
            "samples_undetected": int(sel.sum()) - over["n"],
            "max_of_point_medians_mm": float(e[ok].max()) if ok.any() else float("nan"),
            "mean_of_point_medians_mm": float(e[ok].mean()) if ok.any() else float("nan"),
            "points": len(points), "points_missed": int((~ok).sum()),
            "worst_point_file_mm": None if worst is None else [points[worst]["x_file_mm"], points[worst]["y_file_mm"]]}


def draw(runs: dict, pts: np.ndarray, out: Path) -> str:
    plt = common.figure()
    fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 4.2), squeeze=False)
    for ax, (sensing, (s, points, summ)) in zip(axes[0], runs.items(), strict=False):
        fx = np.array([[p["x_file_mm"], p["y_file_mm"]] for p in points])
        e = np.array([p["median_error_mm"] for p in points])
        sc = ax.scatter(fx[:, 0], fx[:, 1], c=e, cmap="viridis", s=120, vmin=0, vmax=max(1.0, np.nanmax(e)))
        for (x, y), v in zip(fx, e, strict=False):
            ax.annotate(f"{v:.2f}", (x, y), fontsize=6, ha="center", va="center", color="w")
        ax.plot([40], [50], "r^", ms=9, label="F/T sensor (40, 50)")
        pushing = np.linalg.norm(s.true_force_n, axis=1) >= MIN_FORCE_N
        det = s.point_mm[pushing & np.isfinite(s.point_mm[:, 0])]
        ax.plot(det[::5, 0] + 40.0, det[::5, 1] + 50.0, ".", color="C3", ms=0.5, alpha=0.3)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm] (model file)")
        ax.set_ylabel("y [mm]")
        ax.set_title(f"{sensing}: p{summ['percentile']:g} {summ['p99_mm']:.2f} mm, mean {summ['mean_mm']:.2f} mm "
                     "(samples ≥ 1 N)", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
        fig.colorbar(sc, ax=ax, label="median error [mm]")
    fig.suptitle("Fig. 7 (seed 2): static contact point detection on the 10 mm lattice, pushes of 1.2 N", fontsize=10)
    return common.save_figure(fig, out / "seed2-fig7.png")


def run(out: Path, quick: bool) -> dict:
    pts, normals = chosen_points(quick)
    runs, logs, sessions, summaries = {}, [], [], {}
    for key, sensing, mode in VARIANTS:
        log = out / f"seed2-fig7-{key}.mcap"
        sessions.append(common.run_scenario(scenario(sensing, pts, normals, mode), log))
        s = common.read_series(log)
        points = per_point_errors(s, pts)
        summ = summarise(points, s)
        if key != UNCALIBRATED:
            runs[sensing] = (s, points, summ)
        sel = pushing(s)
        summ["force_error_n"] = metrics.error_stats(s.force_world_n[sel], s.true_force_n[sel])
        summ["force_error_pct"] = metrics.relative_rms_pct(s.force_world_n[sel], s.true_force_n[sel])["rms_pct"]
        summaries[key] = summ | {"per_point": points, "calibration": common.read_calibration(log)}
        logs.append(str(log))
    fig = draw(runs, pts, out)
    rows = []
    for sensing, label in (("ft", "F/T"), ("sensorless", "sensorless")):
        summ = summaries[sensing]
        lim = TARGETS_MM[sensing]
        fe = summ["force_error_n"]
        why = (f"the {label} force estimate is off by {fe['rms']:.3f} N RMS ({fe['max']:.2f} N max) while pushing "
               "1.2 N, and Eq. 9's line moves with it (a torque error over |f| shifts the line sideways). Worst "
               f"point {summ['worst_point_file_mm']} mm (file coordinates)."
               + (" With the F/T wrench the same mesh query is within "
                  f"{summaries['ft']['p99_mm']:.2f} mm, so the error is the observer's estimate, not the contact "
                  "query; the pressure sensor noise alone (0.2 kPa × 68 mm² ≈ 0.014 N a chamber) is far smaller, "
                  "so it is the observer's model error that remains (calibrated: what the fit leaves of the "
                  "unit's friction, areas and sensor errors)." if sensing == "sensorless" and "ft" in summaries
                  else ""))
        pct = f"p{LATTICE_PERCENTILE:g}"
        rows.append(row(f"{label}: lattice max ({pct} of samples ≥ {MIN_FORCE_N:g} N)", summ["p99_mm"], "mm",
                        paper="2 (max, F/T, far from the sensor)" if sensing == "ft" else "—",
                        target=f"≤ {lim:g} mm", met=bool(summ["p99_mm"] <= lim and summ["points_missed"] == 0),
                        why=why))
        rows.append(row(f"{label}: lattice max, every sample", summ["sample_max_mm"], "mm"))
        rows.append(row(f"{label}: max of per-point medians", summ["max_of_point_medians_mm"], "mm"))
        rows.append(row(f"{label}: error mean over samples", summ["mean_mm"], "mm"))
        fe_pct = summ["force_error_pct"]
        if sensing == "sensorless":
            rows.append(row(f"{label}: force error while pushing, RMS % of the push", fe_pct, "%",
                            target=f"≤ {TARGET_FORCE_PCT:g} %", met=bool(fe_pct <= TARGET_FORCE_PCT),
                            why=f"{fe['rms']:.3f} N RMS while pushing {FORCE_N} N."))
        else:
            rows.append(row(f"{label}: force error while pushing, RMS % of the push", fe_pct, "%"))
        rows.append(row(f"{label}: force error while pushing, RMS", fe["rms"], "N"))
        rows.append(row(f"{label}: points never detected", summ["points_missed"], f"of {summ['points']}"))
        rows.append(row(f"{label}: samples ≥ {MIN_FORCE_N:g} N with no contact detected", summ["samples_undetected"],
                        f"of {summ['samples']}"))
    u = summaries[UNCALIBRATED]
    rows.append(row(f"sensorless uncalibrated: lattice max (p{LATTICE_PERCENTILE:g} of samples ≥ {MIN_FORCE_N:g} N)",
                    u["p99_mm"], "mm"))
    rows.append(row("sensorless uncalibrated: max of per-point medians", u["max_of_point_medians_mm"], "mm"))
    rows.append(row("sensorless uncalibrated: error mean over samples", u["mean_mm"], "mm"))
    rows.append(row("sensorless uncalibrated: force error while pushing, RMS % of the push", u["force_error_pct"], "%"))
    return result(EXPERIMENT, quick=quick, rows=rows, metrics=summaries | {"rig_unit": common.rig_unit(summaries["sensorless"]["calibration"])},
                  figures=[fig], logs=logs, sessions=sessions,
                  notes=[f"{len(pts)} lattice points; the lattice max is the {LATTICE_PERCENTILE:g}th percentile of "
                         f"the error over every sample with the true force ≥ {MIN_FORCE_N} N, a sample with no contact "
                         "detected counting as a miss (the per-point medians, "
                         "as earlier results took the max of, are in per_point); reference = the plant's true contact "
                         "point (the pad's, within ~0.5 mm of the nominal lattice point, see offset_to_nominal_mm).",
                         f"Tissue {TISSUE_N_PER_MM} N/mm so 1.2 N pushes stay inside the stroke.",
                         "Sensorless twice on the same unit: calibrated (the target) and uncalibrated "
                         "([calibration] mode = \"none\"), to show what calibration buys; F/T on the same unit.",
                         common.unit_note(summaries["sensorless"]["calibration"])])


EXPERIMENT = Experiment("seed2-fig7", "seed 2, Fig. 7", "Contact point detection on the 10 mm lattice, F/T and sensorless", run)
