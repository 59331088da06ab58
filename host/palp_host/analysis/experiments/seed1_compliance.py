"""Seed 1, Figs. 11 and 12: compliance display by a round trip across Eq. 17's most rigid point.

Shared by ``seed1_fig11`` (K_max 1.0, K_min 0.5 N/mm at (−40, 0, 75.5) mm, trip along y) and
``seed1_fig12`` (K_max − K_min = 0.1 N/mm at (0, −40, 75.5) mm, trip along x). Sensorless,
servo valve, the paper's Eq. 12–16 allocation. The model stiffness is Eq. 17 at the plant's
true contact point; the realized one is the plant's truth, |true force| / |true displacement from
the platform's true unloaded home| (``true_stiffness``), with the host's own |f_t|/|Δ| (logged)
beside it.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics, rendering
from palp_host.control.tissue import eq17_stiffness

S_P_MM4 = 200.0
FORCE_N = 1.0
MIN_FORCE_N = 0.6
TRIM_S = 0.3  # cut from both ends of each pressing run: the force ramps, where |Δ| → 0
SMOOTH_SAMPLES = 51  # 51 ms running median on the realized stiffness (the paper plots it filtered)


@dataclass(frozen=True)
class Trip:
    name: str
    peak_mm: tuple[float, float, float]
    k_max: float
    k_min: float
    axis: int  # 0 = x, 1 = y: the direction of the round trip
    half_length_mm: float = 15.0
    speed_mm_s: float = 10.0


def scenario(trip: Trip, quick: bool, calibration: str = "auto") -> str:
    p = np.asarray(trip.peak_mm)
    half = trip.half_length_mm * (0.7 if quick else 1.0)
    a, b = p[:2].copy(), p[:2].copy()
    a[trip.axis] -= half
    b[trip.axis] += half
    start = p + 20.0 * p / np.linalg.norm(p)
    start[trip.axis] -= half
    trip_s = 4 * half / trip.speed_mm_s
    return f"""
name = "{trip.name}"
sensing = "sensorless"
[session]
duration_s = {trip_s + 3.0:.2f}
seed = 1
[model]
surface = "sphere"
sphere_radius_mm = 85.4
mesh = "meshes/hemisphere.stl"
[tissue]
background_n_per_mm = {trip.k_min}
[[tissue.fields]]
kind = "eq17"
k_max_n_per_mm = {trip.k_max}
k_min_n_per_mm = {trip.k_min}
s_p_mm4 = {S_P_MM4}
peak_mm = [{p[0]}, {p[1]}, {p[2]}]
[stiffness]
mode = "eq16"
[plant]
valve = "servo"
[finger]
start_mm = [{start[0]:.2f}, {start[1]:.2f}, {start[2]:.2f}]
[[finger.script]]
kind = "round_trip"
points_mm = [[{a[0]}, {a[1]}], [{b[0]}, {b[1]}]]
speed_mm_s = {trip.speed_mm_s}
force_n = {FORCE_N}
ramp_s = 0.5
release_s = 0.3
""" + common.calibration_table(calibration)


def model_stiffness(trip: Trip, points_mm: np.ndarray) -> np.ndarray:
    """Eq. 17 (N/mm) at each row of points (NaN rows stay NaN)."""
    out = np.full(len(points_mm), np.nan)
    for i, q in enumerate(points_mm):
        if np.all(np.isfinite(q)):
            out[i] = eq17_stiffness(q, trip.peak_mm, trip.k_max, trip.k_min, S_P_MM4)
    return out


def pressing(s: common.Series) -> np.ndarray:
    """Samples with the finger pressing steadily and the host in contact (ramps excluded)."""
    fmag = np.linalg.norm(s.true_force_n, axis=1)
    ok = (fmag >= MIN_FORCE_N) & s.in_contact & np.isfinite(s.k_realized)
    return trimmed(ok, int(TRIM_S / float(np.median(np.diff(s.t_s)))))


def trimmed(mask: np.ndarray, n: int) -> np.ndarray:
    """``mask`` with n samples cut from both ends of every run of True (drops ramp transients)."""
    out = np.zeros_like(mask, dtype=bool)
    for a, b in metrics.segments(mask):
        if b - a > 2 * n:
            out[a + n:b - n] = True
    return out


def run_trip(trip: Trip, out: Path, quick: bool, stem: str, calibration: str = "auto", mode: str = "paper"):
    """One round trip (``[calibration] mode`` = ``calibration``, render mode ``mode``: the
    scenario's default G_r for "paper", else rendering.control_table), logged to ``out/<stem>.mcap``."""
    log = out / f"{stem}.mcap"
    text = scenario(trip, quick, calibration) + ("" if mode == "paper" else rendering.control_table(mode))
    summary = common.run_scenario(text, log)
    s = common.read_series(log)
    sel = pressing(s)
    if sel.sum() < 100:
        raise common.ExperimentError(f"{stem}: only {int(sel.sum())} samples with the finger pressing in contact")
    k_model = model_stiffness(trip, s.true_point_mm)
    k_real = np.where(sel, s.k_realized, np.nan)
    k_smooth = metrics.moving_median(k_real, SMOOTH_SAMPLES)
    return summary, log, s, sel, k_model, k_real, k_smooth


def true_stiffness(s: common.Series, sel: np.ndarray, h_d_mm) -> tuple[np.ndarray, np.ndarray, dict]:
    """The realized stiffness from the plant's truth on the samples ``sel``: raw, its
    SMOOTH_SAMPLES running median, and the true home it is measured from (common.true_home of the
    host's home ``h_d_mm``)."""
    home = common.true_home(s, h_d_mm)
    k = np.where(sel, common.true_realized_stiffness(s, home["home_mm"]), np.nan)
    return k, metrics.moving_median(k, SMOOTH_SAMPLES), home


def draw(trip: Trip, s, sel, k_model, k_real, k_smooth, out: Path, stem: str, title: str,
         k_true_smooth: np.ndarray | None = None, k_label: str = "host's |f|/|Δ|") -> str:
    """``k_label`` names what ``k_real`` is: the host's own estimate, or the plant's truth."""
    plt = common.figure()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    ax = axes[0]
    ax.plot(s.true_point_mm[:, 0], s.true_point_mm[:, 1], "k-", lw=1.0, label="actual (plant)")
    pts = np.where(sel[:, None], s.point_mm, np.nan)
    ax.plot(pts[:, 0], pts[:, 1], "C3.", ms=0.8, label="estimated")
    ax.plot([trip.peak_mm[0]], [trip.peak_mm[1]], "k+", ms=10)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal", "datalim")
    ax.set_title("(b) Locus of contact point", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    ax.plot(s.t_s, k_real, ".", color="0.75", ms=0.6, label=f"{k_label} (raw)")
    ax.plot(s.t_s, k_smooth, "C3:", lw=1.6, label=f"{k_label} (51 ms median)")
    if k_true_smooth is not None:
        ax.plot(s.t_s, k_true_smooth, "C2-", lw=1.2, label="realized, plant truth (51 ms median)")
    ax.plot(s.t_s, np.where(sel, k_model, np.nan), "k-", lw=1.2, label="model Eq. 17 (true point)")
    ax.plot(s.t_s, metrics.moving_median(np.where(sel, s.k_target, np.nan), SMOOTH_SAMPLES), "C0-", lw=0.8,
            label="K_d at detected point (51 ms median)")
    shown = np.concatenate([k_smooth[sel], k_model[sel]] + ([] if k_true_smooth is None else [k_true_smooth[sel]]))
    shown = shown[np.isfinite(shown)]
    dk = trip.k_max - trip.k_min
    lo = min(trip.k_min - 0.3 * dk, float(np.percentile(shown, 1)) - 0.05 * dk) if shown.size else trip.k_min - dk
    hi = max(trip.k_max + 0.5 * dk, float(np.percentile(shown, 99)) + 0.05 * dk) if shown.size else trip.k_max + dk
    ax.set_ylim(max(0.0, lo), hi)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("stiffness [N/mm]")
    ax.set_title("(c) Realized stiffness", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    return common.save_figure(fig, out / f"{stem}.png")
