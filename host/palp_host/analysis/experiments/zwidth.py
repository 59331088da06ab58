"""Z-width: the stiffness × damping region the rig renders without a sustained oscillation at the
finger, for the three render modes, F/T (seed 2's rig) and sensorless (seed 1's rig), noise on, on the
plant's default (non-nominal) rig unit.

One press per point: the finger pushes with ``FORCE_N`` along the normal at the model's top and
holds. The rendered damping of a point is the virtual damping of its render mode: the fast model
renders m_v s² + 2ζ√(K m_v) s + K, so ζ sweeps the damping; the paper's G_r renders
K (1 + (B/C) s + (A/C) s² + s³/C), damping K·B/C, fixed by K; the board mode renders K and
b = 2ζ√(K m) along the soft direction, ζ swept, with the cap on k_soft raised to the wire's
limit (``BOARD_K_SOFT_MAX_N_MM``) so that the stiff points are what is commanded. A point oscillates when the true
finger force, detrended, has more than ``OSC_LIMIT_N`` RMS above ``OSC_BAND_HZ`` over the last
``WINDOW_S`` of the hold (the paper mode's floor is a few mN), or when the board faults.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, rendering, seed2_common
from palp_host.analysis.experiments.base import Experiment, result, row

FORCE_N = 0.5
HOLD_S = 2.5
RAMP_S = 0.5
WINDOW_S = 1.2
OSC_BAND_HZ = 3.0
OSC_LIMIT_N = 0.01
STIFFNESS = (0.03, 0.15, 0.5, 1.0, 3.0, 30.0)
ZETAS = (0.25, 1.0)
MASSES_KG = (0.03, 0.1, 0.3)
QUICK_STIFFNESS = (0.03, 1.0)
QUICK_ZETAS = (1.0,)
BOARD_ZETAS = (0.1, 0.3, 1.0)
QUICK_BOARD_ZETAS = (0.3,)
QUICK_MASSES_KG = (0.3,)
PAPER_B_OVER_C_S = 410.0 / 1400.0
PAPER_A_OVER_C_S2 = 38.0 / 1400.0
DEVICE_LIMITS_N_PER_MM = {"Touch": 0.4, "PHANTOM Desktop": 1.0}
R_SHELL_MM = 85.4
BOARD_K_SOFT_MAX_N_MM = 6.5  # SETPOINT6 carries at most 6.5535 N/mm (palp_protocol.frames)


def scenario(rig: str, k: float, mode: str, zeta: float, mass_kg: float = rendering.FAST_MASS_KG) -> str:
    """One press at stiffness k (N/mm): rig "ft" (seed 2: breast model on the F/T sensor) or
    "sensorless" (seed 1: hemisphere, servo valves)."""
    dur = RAMP_S + HOLD_S + 2.2
    name = f"Z-width {rig} {mode} K={k:g} zeta={zeta:g} m_v={mass_kg:g}"
    if rig == "ft":
        top = seed2_common.TOP_MM
        head = seed2_common.header(name, dur)
        ctl = _control(mode, rendering.MODEL_MASS_KG, zeta, mass_kg)
    elif rig == "sensorless":
        top = (0.0, 0.0, R_SHELL_MM)
        head = f"""
name = "{name}"
sensing = "sensorless"
[session]
duration_s = {dur:.2f}
seed = 1
[model]
surface = "sphere"
sphere_radius_mm = {R_SHELL_MM}
mesh = "meshes/hemisphere.stl"
[plant]
valve = "servo"
"""
        ctl = _control(mode, 0.0, zeta, mass_kg)
    else:
        raise ValueError(f"rig {rig!r}: expected ft or sensorless")
    return head + ctl + rendering.uniform_press(top, k, FORCE_N, RAMP_S, HOLD_S)


def _control(mode: str, ft_model_mass_kg: float, zeta: float, mass_kg: float) -> str:
    if mode == "board":
        return rendering.board_table(zeta, mass_kg, BOARD_K_SOFT_MAX_N_MM)
    return rendering.control_table(mode, ft_model_mass_kg, zeta, mass_kg)


def oscillation(t_s: np.ndarray, true_force_n: np.ndarray, band_hz: float = OSC_BAND_HZ) -> float:
    """RMS (N) of |f| above band_hz after removing a linear trend (uniform sampling assumed)."""
    f = np.linalg.norm(np.asarray(true_force_n, float), axis=1)
    t = np.asarray(t_s, float)
    ok = np.isfinite(f)
    if ok.sum() < 32:
        return math.nan
    t, f = t[ok], f[ok]
    f = f - np.polyval(np.polyfit(t, f, 1), t)
    X = np.fft.rfft(f)
    fr = np.fft.rfftfreq(f.size, float(np.median(np.diff(t))))
    power = np.abs(X[fr > band_hz]) ** 2
    return float(math.sqrt(2.0 * power.sum()) / f.size)


def hold_window(s: common.Series) -> np.ndarray:
    """The last WINDOW_S of the hold, timed from the first touch."""
    fmag = np.linalg.norm(s.true_force_n, axis=1)
    touched = np.flatnonzero(fmag > 0.1 * FORCE_N)
    if touched.size == 0:
        return np.zeros(len(s), dtype=bool)
    t_end = s.t_s[touched[0]] + RAMP_S + HOLD_S
    return (s.t_s >= t_end - WINDOW_S) & (s.t_s < t_end)


def measure(rig: str, k: float, mode: str, zeta: float, out: Path, mass_kg: float = rendering.FAST_MASS_KG) -> dict:
    stem = f"zwidth-{rig}-{mode}-k{k:g}-z{zeta:g}-m{mass_kg:g}"
    log = out / f"{stem}.mcap"
    point = {"rig": rig, "mode": mode, "k_n_per_mm": k, "zeta": zeta,
             "mass_kg": mass_kg if mode != "paper" else k * 1e3 * PAPER_A_OVER_C_S2,
             "damping_n_s_per_mm": damping(mode, k, zeta, mass_kg)}
    try:
        summary = common.run_scenario(scenario(rig, k, mode, zeta, mass_kg), log)
    except common.ExperimentError as e:
        return {**point, "oscillation_n": math.nan, "stable": False, "fault": str(e), "summary": None}
    s = common.read_series(log)
    win = hold_window(s)
    osc = oscillation(s.t_s[win], s.true_force_n[win])
    k_true = rendering.truth_stiffness(s.true_force_n[win], s.true_h[win], rendering.true_home_mm(s, log))
    log.unlink(missing_ok=True)  # 40 logs of presses: keep the numbers, not the files
    return {**point, "oscillation_n": osc, "stable": bool(osc < OSC_LIMIT_N), "fault": "",
            "realized_true_n_per_mm": float(np.nanmedian(k_true)) if np.isfinite(k_true).any() else math.nan,
            "summary": summary}


def damping(mode: str, k: float, zeta: float, mass_kg: float = rendering.FAST_MASS_KG) -> float:
    """Rendered virtual damping (N·s/mm) of a render mode at stiffness k (N/mm)."""
    if mode == "paper":
        return k * PAPER_B_OVER_C_S
    if mode == "board":
        return 2.0 * zeta * math.sqrt(1e3 * k * mass_kg) * 1e-3
    w = min(rendering.FAST_OMEGA_MAX_RAD_S, math.sqrt(1e3 * k / mass_kg))
    return 2.0 * zeta * k / w


def largest_stable(points: list[dict], rig: str, mode: str, mass_kg: float | None = None) -> dict:
    """The largest K (commanded) below which every K tried had a stable point at some damping, and
    the largest realized (true) stiffness among the stable points."""
    mine = [p for p in points if p["rig"] == rig and p["mode"] == mode
            and (mass_kg is None or mode == "paper" or p["mass_kg"] == mass_kg)]
    best = math.nan
    for k in sorted({p["k_n_per_mm"] for p in mine}):
        if any(p["stable"] for p in mine if p["k_n_per_mm"] == k):
            best = k
        else:
            break
    real = [p["realized_true_n_per_mm"] for p in mine if p["stable"] and p.get("realized_true_n_per_mm") == p.get(
        "realized_true_n_per_mm")]
    return {"k_commanded": best, "realized_max": max(real) if real else math.nan}


def draw(points: list[dict], out: Path) -> str:
    plt = common.figure()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    markers = {m: mk for m, mk in zip(MASSES_KG, ("v", "o", "^", "D"), strict=False)}
    for ax, rig in zip(axes, ("sensorless", "ft"), strict=True):
        for p in points:
            if p["rig"] != rig:
                continue
            colour = "C2" if p["stable"] else "C3"
            if p["mode"] == "paper":
                ax.loglog(p["k_n_per_mm"], p["damping_n_s_per_mm"], "s", ms=8, mfc="none", color=colour)
            elif p["mode"] == "board":
                ax.loglog(p["k_n_per_mm"], p["damping_n_s_per_mm"], "*", ms=10, color=colour)
            else:
                ax.loglog(p["k_n_per_mm"], p["damping_n_s_per_mm"], markers.get(p["mass_kg"], "o"), ms=6,
                          color=colour)
        for name, k in DEVICE_LIMITS_N_PER_MM.items():
            ax.axvline(k, color="0.5", ls=":", lw=0.8)
            ax.text(k, 3e-4, f" {name}", rotation=90, fontsize=7, va="bottom", ha="right")
        ax.set_xlabel("commanded stiffness K [N/mm]")
        ax.set_title(f"{rig} ({'seed 1 rig, servo valves' if rig == 'sensorless' else 'seed 2 rig, regulators'})",
                     fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("rendered damping [N·s/mm]")
    h = [axes[1].plot([], [], "s", mfc="none", color="0.3", label="paper G_r (damping K·B/C)")[0]]
    h += [axes[1].plot([], [], markers[m], color="0.3", label=f"fast, m_v = {m:g} kg")[0] for m in MASSES_KG]
    h += [axes[1].plot([], [], "*", ms=10, color="0.3", label="board (damping 2ζ√(K m))")[0]]
    h += [axes[1].plot([], [], "o", color="C2", label="stable")[0], axes[1].plot([], [], "o", color="C3",
                                                                                label="oscillates")[0]]
    axes[1].legend(handles=h, fontsize=7, loc="upper left")
    fig.suptitle("Z-width: stiffness × damping rendered without sustained oscillation at the finger "
                 "(noise on, non-nominal unit)", fontsize=10)
    return common.save_figure(fig, out / "zwidth.png")


REUSE_ENV = "PALP_ZWIDTH_REUSE"
"""An earlier zwidth JSON whose paper and fast points are taken instead of rerun (those modes are
bit-identical across this change; the board points are always measured)."""


def _reusable_points(quick: bool) -> tuple[dict, str]:
    import json
    import os

    path = os.environ.get(REUSE_ENV)
    if not path:
        return {}, ""
    old = json.loads(Path(path).read_text(encoding="utf-8"))
    if bool(old.get("quick")) != quick:
        return {}, ""
    pts = {}
    for p in old["metrics"]["points"]:
        if p["mode"] in ("paper", "fast"):
            p = {k: (math.nan if v is None else v) for k, v in p.items()}
            pts[(p["rig"], p["mode"], p["k_n_per_mm"], p["zeta"], p["mass_kg"] if p["mode"] == "fast" else None)] = p
    # where the points were measured: the reused run's own provenance when it reused them too
    measured = f"the earlier run in {Path(path).name}"
    for note in old.get("notes", []):
        m = re.search(r"commit ([0-9a-f]{7,40})", note) if note.startswith("The paper and fast points") else None
        if m:
            measured = f"the full run at commit {m.group(1)}, every point measured there"
    return pts, (f"The paper and fast points ({len(pts)}) are those of {measured} ({REUSE_ENV}): both modes "
                 "are bit-identical across the board mode's changes since; the board points were measured "
                 "in this run.")


def run(out: Path, quick: bool) -> dict:
    ks = QUICK_STIFFNESS if quick else STIFFNESS
    zetas = QUICK_ZETAS if quick else ZETAS
    board_zetas = QUICK_BOARD_ZETAS if quick else BOARD_ZETAS
    masses = QUICK_MASSES_KG if quick else MASSES_KG
    points, sessions = [], []
    reused, reuse_note = _reusable_points(quick)
    for rig in ("sensorless", "ft"):
        for k in ks:
            plan = ([("paper", 1.0, 0.0)] + [("fast", z, m) for m in masses for z in zetas]
                    + [("board", z, rendering.BOARD_MASS_KG) for z in board_zetas])
            for mode, z, m in plan:
                key = (rig, mode, k, z, m if mode == "fast" else None)
                if key in reused:
                    points.append(reused[key])
                    continue
                p = measure(rig, k, mode, z, out, m if mode != "paper" else rendering.FAST_MASS_KG)
                if p.pop("summary", None) is not None:
                    sessions.append({"scenario": f"{rig} {mode} K={k:g} zeta={z:g} m_v={m:g}"})
                points.append(p)
    fig = draw(points, out)
    rows = []
    for rig in ("sensorless", "ft"):
        for mode, m in [("paper", None)] + [("fast", m) for m in masses] + [("board", rendering.BOARD_MASS_KG)]:
            ls = largest_stable(points, rig, mode, m)
            label = f"{rig}, {mode}" + (f" m_v = {m:g} kg" if mode == "fast" else "")
            mine = [p for p in points if p["rig"] == rig and p["mode"] == mode
                    and (m is None or p["mass_kg"] == m)]
            rows.append(row(f"{label}: stable points", f"{sum(p['stable'] for p in mine)} of {len(mine)}", ""))
            rows.append(row(f"{label}: largest stable realized stiffness (plant truth)", ls["realized_max"], "N/mm",
                            paper="Touch 0.4, Desktop 1.0 (CHAI3D)", target="report"))
    return result(EXPERIMENT, quick=quick, rows=rows, metrics={"points": points, "osc_limit_n": OSC_LIMIT_N},
                  figures=[fig], logs=[], sessions=sessions,
                  notes=[f"Oscillation = RMS of the true finger force above {OSC_BAND_HZ:g} Hz over the last "
                         f"{WINDOW_S:g} s of a {HOLD_S:g} s hold at {FORCE_N:g} N; stable below {OSC_LIMIT_N:g} N.",
                         "An admittance display holds any commanded K (at high K it is position control); what "
                         "it realizes is capped by the link servos' own stiffness in series, so the largest "
                         "stable stiffness is the largest realized one among the stable points.",
                         "Plant noise on, the plant's default non-nominal rig unit, calibrated by the default [calibration] mode = \"auto\"."]
                  + ([reuse_note] if reuse_note else []))


EXPERIMENT = Experiment("zwidth", "issue 16", "Z-width: stiffness × damping rendered without sustained oscillation", run)
