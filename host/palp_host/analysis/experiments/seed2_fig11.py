"""Seed 2, Fig. 11: the reference stiffness varied sinusoidally between 0.03 and 0.15 N/mm while
the finger holds a constant push, at 0.1–3 Hz. F/T sensing, K_x = K_y = K_z.

K_d(t) = 0.09 − 0.06 cos(2π f τ), whole cycles per frequency, one frequency after the other in
one press. The tissue model has no time-varying field, so the experiment swaps in a
``TimedTissue`` through a schedule (see common.run_scenario). Metrics per frequency: amplitude
ratio and phase of the realized stiffness |f|/|Δ| against K_d, both fitted at f; the −3 dB
frequency; the amplitude error at 0.5 Hz (target ≤ 10 %).

Realized stiffness from the plant's ground truth (the finger's true force over the platform's
true displacement), for the three render modes (paper G_r, fast and board, docs/RENDERING.md) and
both sensings (F/T and sensorless) on the same scripts: six sessions. Each session also gives the
stiffness the finger meets at the touch, before the host detects the contact (``touch``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from palp_host.analysis.experiments import common, metrics, rendering, seed2_common
from palp_host.analysis.experiments.base import Experiment, result, row

K_LO, K_HI = 0.03, 0.15
FORCE_N = 0.5
LEAD_S = 2.0  # touch, ramp and settle at K_LO before the first cycle
TARE_MARGIN_S = 4.5  # the plan starts at the tare, which waits for measured rest (2.4–2.6 s measured)
FULL_PLAN = ((0.1, 1), (0.25, 2), (0.5, 3), (1.0, 3), (2.0, 4), (3.0, 6))
QUICK_PLAN = ((0.5, 2), (2.0, 3))
TARGET_ERR_PCT = 10.0
TARGET_F3DB_HZ = 2.0
RUNS = (("ft", "paper"), ("ft", "fast"), ("ft", "board"), ("sensorless", "paper"), ("sensorless", "fast"),
        ("sensorless", "board"))


def plan_times(plan) -> list[tuple[float, float, float]]:
    """(f_hz, start_s, end_s) per frequency, times since the script started."""
    out, t = [], LEAD_S
    for f, cycles in plan:
        out.append((f, t, t + cycles / f))
        t += cycles / f
    return out


def k_ref(plan_t, t_s: float) -> float:
    """Reference K_d (N/mm) at time t_s of the plan (K_LO outside it)."""
    for f, a, b in plan_t:
        if a <= t_s < b:
            return 0.5 * (K_LO + K_HI) - 0.5 * (K_HI - K_LO) * math.cos(2.0 * math.pi * f * (t_s - a))
    return K_LO


class TimedTissue:
    """A uniform tissue whose stiffness the schedule sets (N/mm); same call as TissueModel."""

    def __init__(self, k: float):
        self.k = k

    def stiffness_at(self, point_mm, depth_mm: float = 0.0, direction=None) -> float:
        return self.k


def make_schedule(plan_t):
    tissue = TimedTissue(K_LO)

    def schedule(pipeline, t_s: float) -> None:
        pipeline.tissue = tissue
        tissue.k = k_ref(plan_t, t_s)
    return schedule


def scenario(plan_t, sensing: str = "ft", mode: str = "paper") -> str:
    top = seed2_common.TOP_MM
    end = plan_t[-1][2]
    ctl = rendering.control_table(mode, rendering.MODEL_MASS_KG if sensing == "ft" else 0.0)
    return seed2_common.header(f"seed 2 Fig. 11: sinusoidal stiffness ({sensing}, {mode})", end + TARE_MARGIN_S,
                               sensing=sensing) + ctl + rendering.uniform_press(top, K_LO, FORCE_N, 0.5, end + 5.0)


def analyse(s: common.Series, plan_t, skip_first: bool = True, k_realized: np.ndarray | None = None) -> list[dict]:
    """Gain and phase per frequency of ``k_realized`` (default the host's |f|/|Δ|) against K_d.
    The plan's clock starts at the tare, which is where the schedule first ran: the first cycle
    whose K_d is logged."""
    t_tare = _tare_time(s)
    k_real = s.k_realized if k_realized is None else k_realized
    out = []
    for f, a, b in plan_t:
        a_fit = a + (1.0 / f if skip_first and (b - a) * f >= 3 else 0.0)
        sel = (s.t_s - t_tare >= a_fit) & (s.t_s - t_tare < b) & np.isfinite(k_real) & np.isfinite(s.k_target)
        if sel.sum() < 50:
            out.append({"f_hz": f, "gain": math.nan, "phase_deg": math.nan, "error_pct": math.nan, "n": int(sel.sum())})
            continue
        tt = s.t_s[sel] - t_tare - a
        real = metrics.sine_fit(tt, k_real[sel], f)
        ref = metrics.sine_fit(tt, s.k_target[sel], f)
        gain = real["amplitude"] / ref["amplitude"]
        phase = math.degrees(metrics.wrap_phase(real["phase_rad"] - ref["phase_rad"]))
        rms = float(np.sqrt(np.mean((k_real[sel] - s.k_target[sel]) ** 2)))
        out.append({"f_hz": f, "gain": gain, "phase_deg": phase, "error_pct": 100.0 * abs(gain - 1.0),
                    "rms_error_pct_of_amplitude": 100.0 * rms / ref["amplitude"],
                    "mean_realized": real["mean"], "n": int(sel.sum())})
    return out


def _tare_time(s: common.Series) -> float:
    """Log time of the schedule's t = 0 (the tare, which waits for measured rest, so its cycle
    varies): K_d holds K_LO for LEAD_S after it and first rises one cycle after LEAD_S, so t = 0 is
    that first rise minus LEAD_S and one cycle."""
    k = np.nan_to_num(s.k_target, nan=K_LO)
    up = np.flatnonzero(k > K_LO + 1e-9)
    if up.size == 0:
        raise common.ExperimentError("seed 2 Fig. 11: K_d never left K_LO (did the schedule run?)")
    i = int(up[0])
    return float(s.t_s[i] - LEAD_S - (s.t_s[i] - s.t_s[i - 1] if i > 0 else 0.0))


def draw(runs: dict, plan_t, out: Path) -> str:
    """Top: the F/T runs' time series at 0.5 and 2 Hz, both modes; bottom: gain and phase of all
    four runs. ``runs`` maps (sensing, mode) to (series, k_true, results)."""
    plt = common.figure()
    fig = plt.figure(figsize=(11, 6.5))
    shown = [f for f in (0.5, 2.0) if any(p[0] == f for p in plan_t)] or [plan_t[0][0]]
    for i, f in enumerate(shown[:2]):
        ax = fig.add_subplot(2, 2, i + 1)
        _, a, b = next(p for p in plan_t if p[0] == f)
        for (sensing, mode), (s, k_true, _) in runs.items():
            if sensing != "ft" or s is None:
                continue
            t_tare = _tare_time(s)
            sel = (s.t_s - t_tare >= a) & (s.t_s - t_tare < b)
            tt = s.t_s[sel] - t_tare - a
            if mode == "paper":
                ax.plot(tt, s.k_target[sel], "k-", lw=1.2, label="reference K_d")
            ax.plot(tt, k_true[sel], rendering.MODE_COLOURS[mode] + "-", lw=0.8, label=f"realized (truth), {mode}")
        ax.set_ylim(0, 0.22)
        ax.set_title(f"{f:g} Hz, F/T", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("stiffness [N/mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axg, axp = fig.add_subplot(2, 2, 3), fig.add_subplot(2, 2, 4)
    for (sensing, mode), (_, _, res) in runs.items():
        f = [r["f_hz"] for r in res]
        style = rendering.MODE_COLOURS[mode] + ("o-" if sensing == "ft" else "s--")
        axg.semilogx(f, [20 * math.log10(r["gain"]) if r["gain"] and r["gain"] > 0 else math.nan for r in res],
                     style, label=f"{sensing}, {mode}")
        axp.semilogx(f, [r["phase_deg"] for r in res], style, label=f"{sensing}, {mode}")
    axg.axhline(-3, color="0.5", ls="--", lw=0.8)
    axg.axvline(TARGET_F3DB_HZ, color="0.5", ls=":", lw=0.8)
    axg.set_xlabel("frequency [Hz]")
    axg.set_ylabel("gain [dB]")
    axp.set_xlabel("frequency [Hz]")
    axp.set_ylabel("phase [deg]")
    for ax in (axg, axp):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 11 (seed 2): stiffness varied 0.03 ↔ 0.15 N/mm; realized from the plant's truth", fontsize=10)
    fig.subplots_adjust(hspace=0.45, wspace=0.3)
    return common.save_figure(fig, out / "seed2-fig11.png")


def touch(s: common.Series, home_mm: np.ndarray) -> dict:
    """What the finger met before the host saw it: at the first cycle the host reports the contact,
    the plant's true force, displacement from the true home and their ratio (N, mm, N/mm)."""
    i = np.flatnonzero(s.in_contact)
    if i.size == 0:
        return {"force_n": math.nan, "displacement_mm": math.nan, "k_true_n_per_mm": math.nan}
    i = int(i[0])
    f = float(np.linalg.norm(np.nan_to_num(s.true_force_n[i])))
    d = float(np.linalg.norm(s.true_h[i, :3] - np.asarray(home_mm)[:3]))
    return {"force_n": f, "displacement_mm": d, "k_true_n_per_mm": f / d if d > 0 else math.nan}


def run_one(plan_t, sensing: str, mode: str, out: Path):
    log = out / f"seed2-fig11-{sensing}-{mode}.mcap"
    try:
        summary = common.run_scenario(scenario(plan_t, sensing, mode), log, make_schedule(plan_t))
    except common.ExperimentError as exc:
        if mode != "board":
            raise
        nan = math.nan  # the session failed: NaN metrics with the reason, the other runs still report
        return ({"error": str(exc), "touch": {"force_n": nan, "displacement_mm": nan, "k_true_n_per_mm": nan}},
                log, None, None, [{"f_hz": f, "gain": nan, "phase_deg": nan, "error_pct": nan, "n": 0}
                                  for f, _, _ in plan_t])
    s = common.read_series(log)
    home = rendering.true_home_mm(s, log)
    k_true = rendering.truth_stiffness(s.true_force_n, s.true_h, home)
    summary["touch"] = touch(s, home)
    return summary, log, s, k_true, analyse(s, plan_t, k_realized=k_true)


def run(out: Path, quick: bool) -> dict:
    plan_t = plan_times(QUICK_PLAN if quick else FULL_PLAN)
    runs, summaries, logs, per_run = {}, [], [], {}
    for sensing, mode in RUNS:
        summary, log, s, k_true, res = run_one(plan_t, sensing, mode, out)
        runs[(sensing, mode)] = (s, k_true, res)
        summaries.append(summary)
        if s is not None:
            logs.append(str(log))
        f3 = metrics.minus_3db_frequency([r["f_hz"] for r in res], [r["gain"] for r in res])
        per_run[f"{sensing}/{mode}"] = {"per_frequency": res, "minus_3db_hz": f3, "touch": summary["touch"]}
    fig = draw(runs, plan_t, out)
    gr = metrics.gr_frequency_response(0.5)
    rows = []
    f_max = max(p[0] for p in plan_t)
    for sensing, mode in RUNS:
        m = per_run[f"{sensing}/{mode}"]
        res, f3 = m["per_frequency"], m["minus_3db_hz"]
        for r in res:
            rows.append(row(f"{sensing}, {mode}: {r['f_hz']:g} Hz: amplitude ratio / phase",
                            f"{r['gain']:.3f} / {r['phase_deg']:.0f}°", "",
                            paper="almost realized ≤ 0.5 Hz" if r["f_hz"] <= 0.5 else "degraded"))
        at05 = next((r for r in res if r["f_hz"] == 0.5), None)
        if at05 is not None:
            why = (f"the realized stiffness follows K_d with amplitude ratio {at05['gain']:.2f} and phase "
                   f"{at05['phase_deg']:.0f}° at 0.5 Hz" + (
                       f"; G_r (Eq. 5) alone gives {gr['gain']:.2f} / {gr['phase_deg']:.0f}° there, and the "
                       "display can't change stiffness faster than its ω_n = 8 rad/s" if mode == "paper" else
                       "; the fast model's ω is scheduled to √(K/m_v), 10 rad/s at 0.03 N/mm (docs/RENDERING.md)"
                       if mode == "fast" else "; the board's servo renders K along the soft direction at its tick"))
            rows.append(row(f"{sensing}, {mode}: amplitude error at 0.5 Hz", at05["error_pct"], "%",
                            paper="almost the reference", target=f"≤ {TARGET_ERR_PCT:g} %",
                            met=at05["error_pct"] <= TARGET_ERR_PCT, why=why))
        g_top = res[-1]["gain"] if res else math.nan
        measured = metrics.gains_measured([r["gain"] for r in res])
        ok3 = (math.isfinite(f3) and f3 >= TARGET_F3DB_HZ) or (
            not math.isfinite(f3) and measured and g_top >= 1 / math.sqrt(2))
        if math.isfinite(f3):
            f3_txt = f3
        elif measured:
            f3_txt = f"> {f_max:g}"
        else:
            bad = [r["f_hz"] for r in res if not math.isfinite(r["gain"])]
            f3_txt = f"not measured (the fit at {min(bad):g} Hz failed)" if bad else "not measured"
        comp = summaries[RUNS.index((sensing, mode))].get("compute") or {}
        rows.append(row(f"{sensing}, {mode}: telemetry in → set-point out, median / p99",
                        f"{comp.get('median_us', float('nan')):.0f} / {comp.get('p99_us', float('nan')):.0f}", "µs",
                        target="report"))
        t = m["touch"]
        rows.append(row(f"{sensing}, {mode}: stiffness at the touch, before the contact is detected (plant truth)",
                        t["k_true_n_per_mm"], "N/mm", target="report",
                        why=f"{t['force_n']:.3f} N over {t['displacement_mm']:.3f} mm at the first detected cycle"))
        rows.append(row(f"{sensing}, {mode}: −3 dB frequency", f3_txt, "Hz",
                        paper="≈ 0.5 (stated)", target=f"≥ {TARGET_F3DB_HZ:g} Hz", met=ok3,
                        why=_why_3db(runs[(sensing, mode)][2], mode)))
    return result(EXPERIMENT, quick=quick, rows=rows, metrics={"runs": per_run, "force_n": FORCE_N},
                  figures=[fig], logs=logs, sessions=summaries,
                  notes=["Gain = fitted amplitude of the realized |f|/|Δ| (plant truth: the finger's force over "
                         "the platform's displacement) over that of K_d at f (the first cycle is skipped where "
                         "there are ≥ 3); phase = realized − reference.",
                         "K_d(t) injected through a schedule on the host pipeline's tissue model.",
                         "paper = Eq. 5's G_r; fast = the scheduled second-order model with feed-forward; "
                         "board = the board's servo soft along one link direction (docs/RENDERING.md); plant "
                         "noise on, default (non-nominal) rig unit.",
                         "Touch = the plant's true |f|/|Δ| at the first cycle the host reports the contact "
                         "(before it, paper and fast hold the position servo; board is soft along the normal "
                         "under the hand origin with the tissue's stiffness there)."])


def _why_3db(res: list[dict], mode: str) -> str:
    at2 = next((r for r in res if r["f_hz"] == 2.0), None)
    if at2 is None:
        return ""
    base = f"at 2 Hz the realized amplitude ratio is {at2['gain']:.2f}, phase {at2['phase_deg']:.0f}°. "
    if mode == "board":
        return base + ("The board renders K along the soft direction at its tick; what is left is the moving "
                       "mass and the servo's force loop between the spring and the finger.")
    if mode == "paper":
        return base + "G_r (ω_n = 8 rad/s) moves the platform too slowly for a 2 Hz change of Δ = f/K."
    return base + ("The host-side admittance loop (force → K⁻¹ → model → servo → platform → finger) has a gain "
                   "of K⁻¹ ω² times the masses that ride on the force sensing; at 0.03 N/mm (33 mm/N) a model "
                   "fast enough for 2 Hz oscillates near 20 Hz (Z-width experiment), so ω is held at √(K/m_v).")


EXPERIMENT = Experiment("seed2-fig11", "seed 2, Fig. 11", "Stiffness varied sinusoidally 0.03 ↔ 0.15 N/mm, 0.1–3 Hz", run)
