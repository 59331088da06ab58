"""Seed 2, Fig. 12: recognising a virtual lump (0.15 N/mm sphere in 0.03 N/mm tissue) by tracing
over it, reciprocating along x: 20 mm lump at 10 and 20 mm/s, and a 10 mm lump at 20 mm/s.
K_x = K_y = K_z.

Metric per case: the peak realized stiffness |f|/|Δ| over the lump, from the plant's ground truth
(the finger's true force over the platform's true displacement) and from raw samples (no running
median), as % of the lump's 0.15 N/mm (worst pass of the case), and where along x the peak falls
relative to the lump centre (the finger's true contact point). Every case runs in the three
render modes (paper G_r, fast and board, docs/RENDERING.md) and both sensings (F/T and
sensorless).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics, rendering, seed2_common
from palp_host.analysis.experiments.base import Experiment, result, row
from palp_host.analysis.experiments.seed1_compliance import trimmed
from palp_host.analysis.plot import split_passes

K_BG, K_LUMP = 0.03, 0.15
FORCE_N = 0.5
LUMP_DEPTH_MM = 8.0  # lump centre below the model's top (shallow: the press axis of a dome
# converges inward, so a deep lump would be felt from far off)
SKIN_MM = 3.0  # tissue over the top of a lump smaller than 10 mm
HALF_PATH_MM = 25.0
SMOOTH_SAMPLES = 51
TRIM_S = 0.3  # cut from both ends of every run in contact: the touch and the release
TARGET_PCT = 80.0
RUNS = (("ft", "paper"), ("ft", "fast"), ("ft", "board"), ("sensorless", "paper"), ("sensorless", "fast"),
        ("sensorless", "board"))


@dataclass(frozen=True)
class Case:
    diameter_mm: float
    speed_mm_s: float

    @property
    def label(self) -> str:
        return f"{self.diameter_mm:g} mm lump at {self.speed_mm_s:g} mm/s"

    @property
    def stem(self) -> str:
        return f"seed2-fig12-d{self.diameter_mm:g}-v{self.speed_mm_s:g}"

    @property
    def centre_depth_mm(self) -> float:
        """The lump centre below the model's top: the same 3 mm of tissue over every lump's top
        (8 mm for the 10 mm lump, as before; the 20 mm lump keeps 8 mm, the paper's case)."""
        return LUMP_DEPTH_MM if self.diameter_mm >= 10.0 else SKIN_MM + self.diameter_mm / 2.0


CASES = (Case(20.0, 10.0), Case(20.0, 20.0), Case(10.0, 20.0))
QUICK_CASES = (Case(20.0, 20.0),)


def scenario(case: Case, quick: bool, sensing: str = "ft", mode: str = "paper") -> str:
    top = seed2_common.TOP_MM
    half = 15.0 if quick else HALF_PATH_MM
    kind, reps = ("slide", 1) if quick else ("round_trip", 1)
    legs = 1 if quick else 2
    dur = legs * 2 * half / case.speed_mm_s + 2.5
    centre = (top[0], top[1], top[2] - case.centre_depth_mm)
    ctl = rendering.control_table(mode, rendering.MODEL_MASS_KG if sensing == "ft" else 0.0)
    return seed2_common.header(f"seed 2 Fig. 12: {case.label} ({sensing}, {mode})", dur, sensing=sensing) + ctl + f"""
[contact]
on_threshold_n = 0.1
off_threshold_n = 0.05
[tissue]
background_n_per_mm = {K_BG}
[[tissue.fields]]
kind = "lump"
centre_mm = [{centre[0]}, {centre[1]}, {centre[2]:.3f}]
diameter_mm = {case.diameter_mm}
stiffness_n_per_mm = {K_LUMP}
[stiffness]
mode = "eq16"
ratio_xyz = [1.0, 1.0, 1.0]
[finger]
start_mm = [{top[0] - half}, {top[1]}, {top[2] + 5.0}]
[[finger.script]]
kind = "{kind}"
points_mm = [[{top[0] - half}, {top[1]}], [{top[0] + half}, {top[1]}]]
speed_mm_s = {case.speed_mm_s}
force_n = {FORCE_N}
repeats = {reps}
ramp_s = 0.5
release_s = 0.3
"""


def passes(x_mm: np.ndarray, lo_mm: float, hi_mm: float) -> list[tuple[int, int]]:
    """Index ranges [a, b) of the passes of a reciprocating trace that cross all of [lo_mm, hi_mm].

    The turns are plot.split_passes's: a pass ends only where the path turns back by more than
    15 % of its span. The finger can stall for ~50 ms at a lump's edge and then jump a few
    millimetres; a splitter on the local travel direction cut such a pass into pieces that each
    missed part of the lump, and the run reported no pass at all."""
    x = np.asarray(x_mm, float)
    out = []
    for idx in split_passes(x):
        seg = x[idx]
        if seg.min() <= lo_mm and seg.max() >= hi_mm:
            out.append((int(idx[0]), int(idx[-1]) + 1))
    return out


def analyse(s: common.Series, case: Case, home_mm: np.ndarray | None = None) -> dict:
    """``home_mm``: the unit's true unloaded home (``rendering.true_home_mm``)."""
    fmag = np.linalg.norm(s.true_force_n, axis=1)
    touching = trimmed(s.in_contact, int(TRIM_S / float(np.median(np.diff(s.t_s)))))  # drops touch and release
    pressing = touching & (fmag >= 0.9 * FORCE_N)
    k = np.where(pressing, rendering.truth_stiffness(s.true_force_n, s.true_h, home_mm), np.nan)
    x = s.true_point_mm[:, 0]
    half = case.diameter_mm / 2.0 + 10.0
    res = []
    c, r = seed2_common.TOP_MM[0], case.diameter_mm / 2.0
    for a, b in passes(x, c - r, c + r):
        p = metrics.peak_over(x[a:b], k[a:b], seed2_common.TOP_MM[0], half)
        if np.isfinite(p["peak"]):
            res.append(p | {"peak_pct": 100.0 * p["peak"] / K_LUMP, "direction": "+x" if x[b - 1] > x[a] else "−x"})
    if not res:
        return failed(f"{case.label}: no pass over the lump with the finger pressing (≥ {0.9 * FORCE_N:g} N) in "
                      "contact", k)
    worst = min(res, key=lambda r: r["peak_pct"])
    background = k[np.isfinite(x) & (np.abs(x - c) >= r + 8.0)]
    background = background[np.isfinite(background)]
    bg_median = float(np.median(background)) if background.size else float("nan")
    bg_noise = float(np.std(background)) if background.size > 1 else float("nan")
    peaks = np.array([p["peak"] for p in res])
    return {"passes": res, "worst_peak_pct": worst["peak_pct"],
            "max_abs_position_error_mm": max(abs(r["position_error_mm"]) for r in res), "k_smooth": k,
            "background_median_n_per_mm": bg_median, "background_noise_n_per_mm": bg_noise,
            "contrast": float((peaks.min() - bg_median) / bg_noise) if bg_noise > 0 else float("nan")}


def failed(why: str, k: np.ndarray | None = None) -> dict:
    """The metrics of a run that gave none (a session that faulted, no pass over the lump): NaN,
    with the reason, so the other runs still report (a miss is a result)."""
    nan = float("nan")
    return {"passes": [], "worst_peak_pct": nan, "max_abs_position_error_mm": nan, "k_smooth": k,
            "background_median_n_per_mm": nan, "background_noise_n_per_mm": nan, "contrast": nan, "error": why}


def draw(runs, out: Path, name: str = "seed2-fig12", title: str = "Fig. 12 (seed 2): recognition of a virtual lump") -> str:
    """One column per case: (i) the realized stiffness (plant truth, raw) of every run, (ii) the
    finger's trajectory. ``runs``: [(case, {(sensing, mode): (series, analysis)})]."""
    plt = common.figure()
    fig, axes = plt.subplots(2, len(runs), figsize=(4.5 * len(runs), 5.5), squeeze=False)
    style = {("ft", "paper"): "C0", ("ft", "fast"): "C3", ("ft", "board"): "C2", ("sensorless", "paper"): "C9",
             ("sensorless", "fast"): "C1", ("sensorless", "board"): "C8"}
    for j, (case, by_run) in enumerate(runs):
        ax = axes[0, j]
        for key, (s, m) in by_run.items():
            if s is None or m["k_smooth"] is None:
                continue
            ax.plot(s.t_s, m["k_smooth"], "-", color=style.get(key, "k"), lw=0.6, label=f"{key[0]}, {key[1]}")
        ax.axhline(K_LUMP, color="k", ls="--", lw=0.8)
        ax.axhline(0.8 * K_LUMP, color="0.5", ls=":", lw=0.8)
        ax.set_ylim(0, 0.25)
        ax.set_title(f"(i) {case.label}: realized (truth, raw)", fontsize=9)
        ax.set_ylabel("stiffness [N/mm]")
        ax.legend(fontsize=6)
        ax.grid(alpha=0.3)
        ax = axes[1, j]
        s = next(v[0] for v in by_run.values() if v[0] is not None)
        ax.plot(s.t_s, s.true_point_mm[:, 0], "k-", lw=1.0, label="finger x (true)")
        ax.axhspan(-case.diameter_mm / 2, case.diameter_mm / 2, color="C0", alpha=0.15, label="lump")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("x [mm]")
        ax.set_title("(ii) finger-tip trajectory", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return common.save_figure(fig, out / f"{name}.png")


VIBRATION_BAND_HZ = (10.0, 50.0)
"""The band of the platform's vibration row: above the tracing's own motion, around the ~30 Hz the
sensorless board display once rang at (docs/RENDERING.md, the soft direction's filter)."""


def vibration_mm(s) -> list[float]:
    """RMS (mm) of the platform's true x, y, z in VIBRATION_BAND_HZ over the samples in contact
    (first to last), NaN without a session."""
    if s is None or not s.in_contact.any():
        return [math.nan] * 3
    i = np.flatnonzero(s.in_contact)
    dt = float(np.median(np.diff(s.t_s)))
    return [float(v) for v in metrics.band_rms(s.true_h[i[0]:i[-1] + 1, :3], dt, *VIBRATION_BAND_HZ)]


def vibration_row(label: str, m: dict) -> dict:
    """The report row of a run's ``vibration_mm``."""
    v = m.get("vibration_mm") or [math.nan] * 3
    return row(f"{label}: platform vibration {VIBRATION_BAND_HZ[0]:g}–{VIBRATION_BAND_HZ[1]:g} Hz in contact, "
               "RMS x / y / z (plant truth)", " / ".join(f"{x:.3f}" for x in v), "mm")


def run_cases(cases, out: Path, quick: bool) -> tuple[list, list, list, dict]:
    """Every case in every (sensing, mode) of RUNS: (runs for draw, logs, sessions, metrics)."""
    runs, logs, sessions, per_case = [], [], [], {}
    for case in cases:
        by_run = {}
        for sensing, mode in RUNS:
            log = out / f"{case.stem}-{sensing}-{mode}.mcap"
            try:
                sessions.append(common.run_scenario(scenario(case, quick, sensing, mode), log))
            except common.ExperimentError as exc:
                if mode != "board":
                    raise
                by_run[(sensing, mode)] = (None, failed(str(exc)))
                per_case[f"{case.label}, {sensing}, {mode}"] = {k: v for k, v in by_run[(sensing, mode)][1].items()
                                                               if k != "k_smooth"}
                continue
            s = common.read_series(log)
            m = analyse(s, case, rendering.true_home_mm(s, log)) | {"vibration_mm": vibration_mm(s)}
            by_run[(sensing, mode)] = (s, m)
            logs.append(str(log))
            per_case[f"{case.label}, {sensing}, {mode}"] = {k: v for k, v in m.items() if k != "k_smooth"}
        runs.append((case, by_run))
    return runs, logs, sessions, per_case


def run(out: Path, quick: bool) -> dict:
    cases = QUICK_CASES if quick else CASES
    runs, logs, sessions, per_case = run_cases(cases, out, quick)
    fig = draw(runs, out)
    rows = []
    for case in cases:
        for sensing, mode in RUNS:
            m = per_case[f"{case.label}, {sensing}, {mode}"]
            paper = "satisfactory" if case.speed_mm_s <= 10 else ("degraded" if case.diameter_mm < 20 else "—")
            why = (f"the realized stiffness lags the finger (peak up to {m['max_abs_position_error_mm']:.1f} mm from "
                   f"the lump centre); crossing the {case.diameter_mm:g} mm lump takes "
                   f"{case.diameter_mm / case.speed_mm_s:.1f} s, too short for the platform to sink to the lump's "
                   "smaller displacement before the finger is past it"
                   + (" (G_r, ω_n = 8 rad/s)." if mode == "paper" else
                      " (the fast model's ω = √(K/m_v) is 10–22 rad/s over 0.03–0.15 N/mm)." if mode == "fast" else
                      " (board: the servo's soft direction follows K_d at once; what lags is contact detection "
                      "and the moving mass)."))
            if m.get("error"):
                why = m["error"]
            rows.append(row(f"{case.label}, {sensing}, {mode}: peak (worst pass)", m["worst_peak_pct"],
                            "% of 0.15 N/mm", paper=paper, target=f"≥ {TARGET_PCT:g} %",
                            met=m["worst_peak_pct"] >= TARGET_PCT, why=why))
            rows.append(row(f"{case.label}, {sensing}, {mode}: peak position error (max)",
                            m["max_abs_position_error_mm"], "mm"))
            rows.append(vibration_row(f"{case.label}, {sensing}, {mode}", m))
    return result(EXPERIMENT, quick=quick, rows=rows, metrics={"cases": per_case, "force_n": FORCE_N,
                                                                "lump_depth_mm": LUMP_DEPTH_MM},
                  figures=[fig], logs=logs, sessions=sessions,
                  notes=[f"Lump centre {LUMP_DEPTH_MM:g} mm under the model's top; trace ±{HALF_PATH_MM:g} mm along x "
                         f"there and back with {FORCE_N} N; position error = true contact x at the peak − lump x.",
                         "Realized = the plant's true finger force over the platform's true displacement, raw "
                         "samples; plant noise on, default (non-nominal) rig unit."])


EXPERIMENT = Experiment("seed2-fig12", "seed 2, Fig. 12", "Virtual lump recognition while tracing (10/20 mm, 10/20 mm/s)", run)
