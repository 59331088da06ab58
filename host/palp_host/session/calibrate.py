"""The scripted identification session behind ``palp-host calibrate``, and the calibration a
session runs with (``[calibration]`` in the scenario, ``run --calibration FILE``).

The session: handshake, arm, hold home, then free-space motion sweeps of H_d along each of the
six axes and one of all together (the board's position loop follows them; nobody touches the
platform), disarm. Every host cycle's ℓ, p1, p2 and J go to ``calibration.fit_free_motion``,
which picks the friction model by cross-validation on the sweeps held out of the fit and writes
the per-link residual RMS beside the nominal observer's. The maths is in control/calibration.py.

Simulation: ``mode = "auto"`` identifies the simulated unit before the session, once per unit and
plant configuration (cached under ``$PALP_CACHE_DIR`` or ``~/.cache/palp``).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import signal
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from palp_common.config import ConfigError, read_text
from palp_host.control import calibration as cal_maths

MODES = ("auto", "none")
CALIBRATION_MEDIA_TYPE = "application/vnd.palp.calibration+toml"
DEFAULT_FILE_NAME = "calibration.toml"


class CalibrationError(ConfigError):
    """A calibration that cannot be used (another unit's, a bad file) or made (stopped, failed)."""


@dataclass(frozen=True)
class CalibrationConfig:
    """``[calibration]`` of a scenario.

    mode: "auto" (default): use ``file`` if given, else the file beside the rig config, else, in
      simulation, identify the simulated unit first (cached); "none": the nominal observer.
    file: a calibration TOML (relative to the scenario's folder).
    """

    mode: str = "auto"
    file: str | None = None

    def validate(self, where: str) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"{where}.mode: expected one of {', '.join(MODES)}, got {self.mode!r}")


# --------------------------------------------------------------------------- files


def default_calibration_path() -> Path:
    """The default place: beside the rig config (``data/rig/calibration.toml``)."""
    import palp_data

    return palp_data.path("rig", DEFAULT_FILE_NAME)


def load_calibration(path: Path) -> tuple[cal_maths.ObserverCalibration, str]:
    """(calibration, file text); CalibrationError naming the file."""
    text = read_text(Path(path), "calibration file")
    try:
        return cal_maths.from_toml(text, str(path)), text
    except ConfigError as exc:
        raise CalibrationError(str(exc)) from None


def check_unit(cal: cal_maths.ObserverCalibration, unit_id: str | None, source: str) -> None:
    """Refuse a calibration made for another rig unit, naming both."""
    if unit_id is not None and cal.unit_id != unit_id:
        raise CalibrationError(f"{source}: this calibration was made for rig unit {cal.unit_id!r}, but the "
                               f"board is unit {unit_id!r}; calibrate this unit with `palp-host calibrate`")


def cache_dir() -> Path:
    return Path(os.environ.get("PALP_CACHE_DIR") or Path.home() / ".cache" / "palp") / "calibration"


def cache_key(scenario, unit_id: str) -> str:
    """The unit and everything of the scenario the identification depends on (plant, home pose,
    session rates, observer filter; not the render mode, see _identification_scenario): a cached
    calibration is reused only for the same."""
    import dataclasses

    blob = json.dumps({"unit": unit_id, "plant": scenario.plant, "home": list(scenario.pipeline.control.home_mm_rad),
                       "rate": scenario.session.rate_hz,
                       "tick": scenario.session.tick_hz, "fd": scenario.session.fd,
                       "observer": dataclasses.asdict(scenario.pipeline.observer),
                       "schema": cal_maths.schema_hash(), "fit": cal_maths.FIT_VERSION,
                       "plan": dataclasses.asdict(SweepPlan())}, sort_keys=True, default=str)
    return f"{unit_id}-{hashlib.sha256(blob.encode()).hexdigest()[:12]}"


# --------------------------------------------------------------------------- the sweeps


@dataclass(frozen=True)
class SweepPlan:
    """Free-space sweeps: per segment, H_d moves along ``axes`` as a two-tone sine under a taper."""

    segment_s: float = 3.0
    rest_s: float = 0.4
    lead_s: float = 4.0
    """Hold at home after arming: the chambers' common-mode pressure settles (the rod-side area fit)."""
    amplitude_mm: float = 6.0
    amplitude_rad: float = 0.05
    tones_hz: tuple = (0.35, 1.1)

    def segments(self) -> list[tuple[str, np.ndarray]]:
        out = []
        names = ("x", "y", "z", "roll", "pitch", "yaw")
        for k in range(6):
            a = np.zeros(6)
            a[k] = self.amplitude_mm if k < 3 else self.amplitude_rad
            out.append((names[k], a))
        out.append(("all", np.array([0.6, -0.5, 0.7, 0.5, -0.6, 0.5]) * np.array(
            [self.amplitude_mm] * 3 + [self.amplitude_rad] * 3)))
        return out

    @property
    def duration_s(self) -> float:
        return self.lead_s + len(self.segments()) * (self.segment_s + self.rest_s)

    def at(self, t_s: float) -> tuple[np.ndarray, int]:
        """(H_d offset, segment index; −1 between segments, −2 the hold at the start) at t_s."""
        t = t_s - self.lead_s
        if t < 0.0:
            return np.zeros(6), -2
        period = self.segment_s + self.rest_s
        k = int(t // period)
        segs = self.segments()
        if k >= len(segs):
            return np.zeros(6), -1
        u = t - k * period
        if u >= self.segment_s:
            return np.zeros(6), -1
        taper = math.sin(math.pi * u / self.segment_s) ** 2
        f1, f2 = self.tones_hz
        s = (math.sin(2 * math.pi * f1 * u) + 0.5 * math.sin(2 * math.pi * f2 * u + 0.7)) / 1.5
        return segs[k][1] * (taper * s), k


def _identification_scenario(scenario, plan: SweepPlan):
    """The session's scenario for identification: no finger (its default start, clear of the
    model), no tare (so no contact), no wait at home, the plain position servo at the session's
    home; the plant, valves, rates and observer as the session's."""
    import dataclasses

    from palp_common.config import from_dict
    from palp_host.control.pipeline import PipelineConfig

    pipe = dataclasses.asdict(scenario.pipeline)
    pipe["auto_tare_after_cycles"] = 0
    # The sweeps run under the board's plain position servo whatever the session renders with: in
    # render_mode = "board" the servo is soft along a direction from the first cycle at rest, and
    # a fit of such sweeps was three times worse than the nominal model (0.12 N against 0.04 N RMS).
    pipe["control"] = {"home_mm_rad": pipe["control"]["home_mm_rad"]}
    pipe["sensing"] = "sensorless"
    # No finger at all: one left at the script's start rests where the sweeps reach (seed 2 Fig. 11
    # starts its pad 1 mm above the model's top), and a fit of sweeps it touched was 27 mN RMS per link
    # against 8 mN untouched. The finger's default start is well clear of every model.
    finger = {}
    return dataclasses.replace(scenario, pipeline=from_dict(PipelineConfig, pipe), finger=finger,
                               faults={}).with_session(duration_s=plan.duration_s, settle_s=0.0,
                                                       home_tolerance_mm=0.0)


class _SweepPipeline:
    """Wraps a Pipeline: moves H_d along the plan, records every cycle's ℓ, p1, p2, J, segment."""

    def __init__(self, pipeline, plan: SweepPlan, dt_s: float, progress=None):
        self._p = pipeline
        self.plan = plan
        self.dt_s = dt_s
        self.home = pipeline.h_d.copy()
        self.rows: list = []
        self.k = 0
        self._seg = -2  # the last segment started (−2: the hold at home), for the progress label
        self.progress = progress

    def __getattr__(self, name):
        return getattr(self._p, name)

    def step(self, tel, dt_s):
        off, seg = self.plan.at(self.k * self.dt_s)
        h = self.home + off
        self._p.h_d = h
        self._p.compliance.h_d = h
        c = self._p.step(tel, dt_s)
        self.rows.append((np.array(tel.link_mm, float), np.array(tel.p1_kpa, float), np.array(tel.p2_kpa, float),
                          c.J.copy(), seg))
        self.k += 1
        self._seg = max(self._seg, seg)
        if self.progress is not None and self.k % 200 == 0:
            label = "holding at home" if self._seg < 0 else f"sweep {self._seg + 1}/{len(self.plan.segments())}"
            self.progress(min(1.0, self.k * self.dt_s / self.plan.duration_s), label)
        return c


def fit_data(rows, dt_s: float) -> cal_maths.FitData:
    ell = np.array([r[0] for r in rows])
    jinv_t = np.linalg.inv(np.array([r[3] for r in rows])).transpose(0, 2, 1)
    return cal_maths.FitData(dt_s=dt_s, ell_mm=ell, p1_kpa=np.array([r[1] for r in rows]),
                             p2_kpa=np.array([r[2] for r in rows]), jinv_t=jinv_t,
                             segment=np.array([r[4] for r in rows]))


HOLD_SKIP_S = 0.5  # the arming transient at the start of the hold


def fit_calibration(data: cal_maths.FitData, rig, observer_cfg, unit_id: str, method: str):
    """(calibration, fit result) from sweep data (segment −1 rows only carry the filters)."""
    a1, a2 = rig.cylinder.head_area_mm2, rig.cylinder.rod_area_mm2
    hold = np.flatnonzero(data.segment == -2)
    hold = hold[int(HOLD_SKIP_S / data.dt_s):]
    delta = (cal_maths.fit_rod_area_delta(data.p1_kpa[hold], data.p2_kpa[hold], a1, a2) if len(hold) > 100
             else np.zeros(6))
    force = cal_maths.link_force_n(data.p1_kpa, data.p2_kpa, 0.0, 0.0, 1.0, 1.0, a1, a2 + delta)
    nominal_force = cal_maths.link_force_n(data.p1_kpa, data.p2_kpa, 0.0, 0.0, 1.0, 1.0, a1, a2)
    res = cal_maths.fit_free_motion(data, force, observer_cfg.filter_time_constant_s,
                                    nominal=(nominal_force, observer_cfg.mass_kg, observer_cfg.viscous_n_s_per_mm),
                                    models=cal_maths.FRICTION_MODELS)
    return cal_maths.ObserverCalibration(
        unit_id=unit_id, created_utc=cal_maths.now_utc(), method=method,
        head_area_mm2=[a1] * 6, rod_area_mm2=(a2 + delta + res.rod_area_delta_mm2).tolist(),
        link_offset_n=res.link_offset_n.tolist(), friction_model=res.friction_model,
        coulomb_n=res.coulomb_n.tolist(), friction_velocity_mm_s=res.friction_velocity_mm_s,
        stribeck_n=res.stribeck_n.tolist(), stribeck_velocity_mm_s=res.stribeck_velocity_mm_s,
        viscous_n_s_per_mm=res.viscous_n_s_per_mm.tolist(), mass_kg=res.mass_kg.tolist(),
        gravity_wrench=res.gravity_wrench.tolist(), fit_rms_n=res.cv_rms_n.tolist(),
        nominal_rms_n=res.nominal_rms_n.tolist()), res


# --------------------------------------------------------------------------- the session


def identify(scenario, rig, *, sim: bool = True, bus_opts=None, plan: SweepPlan | None = None,
             progress=None) -> tuple[cal_maths.ObserverCalibration, dict]:
    """Run the identification session against the simulated board (or a real one: ``bus_opts``
    = dict of open_bus arguments) and fit. Returns (calibration, report). Ctrl-C stops the
    sweeps safely (the board is disarmed) and raises CalibrationError; nothing is written."""
    import can

    from palp_host.control.pipeline import Pipeline
    from palp_host.session.loop import BusLink, Session, SessionError, SimLink
    from palp_protocol.transport import Transport

    plan = plan or SweepPlan()
    ident = _identification_scenario(scenario, plan)
    dt = 1.0 / ident.session.rate_hz
    pipeline = _SweepPipeline(Pipeline(rig, ident.pipeline, None), plan, dt, progress)
    simboard = None
    bus = None
    try:
        if sim:
            from palp_host.session.simboard import SimBoard, virtual_channel

            ch = virtual_channel()
            simboard = SimBoard(ident, rig, ch)
            bus = can.Bus(interface="virtual", channel=ch, receive_own_messages=False)
            unit_id = simboard.unit_id
        else:
            from palp_host.session.busconfig import open_bus

            opts = dict(bus_opts or {})
            unit_id = opts.pop("unit_id", None) or "board"
            bus = open_bus(**opts)
        transport = Transport(bus, node=ident.session.node, fd=ident.session.fd)
        link = SimLink(simboard, transport) if simboard is not None else BusLink(transport)
        session = Session(ident, transport, pipeline, link)
        old = None
        try:
            old = signal.signal(signal.SIGINT, lambda *_: session.request_stop("interrupted (Ctrl-C)"))
        except ValueError:
            pass
        try:
            summary = session.run()
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
    except SessionError as exc:
        raise CalibrationError(f"identification session failed: {exc}") from None
    finally:
        if bus is not None:
            bus.shutdown()
        if simboard is not None:
            simboard.close()
    if session.stop_requested and session.stop_reason.startswith("interrupted"):
        raise CalibrationError("calibration stopped (Ctrl-C): the board was disarmed; nothing was written")
    if not summary["ok"]:
        raise CalibrationError(f"identification session failed: {summary['error']}")
    if progress is not None:
        progress(1.0, "fitting")
    data = fit_data(pipeline.rows, dt)
    cal, res = fit_calibration(data, rig, ident.pipeline.observer, unit_id,
                               method=f"free-space sweeps, {len(plan.segments())} segments of {plan.segment_s:g} s, "
                                      "leave-one-segment-out cross-validation")
    check_fit(res.cv_rms_n, res.nominal_rms_n)
    report = {"unit_id": unit_id, "samples": len(pipeline.rows), "friction_model": res.friction_model,
              "friction_velocity_mm_s": res.friction_velocity_mm_s,
              "cv_rms_n": [round(float(v), 5) for v in res.cv_rms_n],
              "nominal_rms_n": [round(float(v), 5) for v in res.nominal_rms_n],
              "candidates": [{"model": m, "v_s": a, "v_st": b, "cv_rms_n": round(r, 5)}
                             for m, a, b, r in res.candidates]}
    return cal, report


def cached_identification(scenario, rig, unit_id: str, progress=None) -> tuple[cal_maths.ObserverCalibration, str, Path]:
    """The simulated unit's calibration from the cache, identifying it first when absent."""
    path = cache_dir() / f"{cache_key(scenario, unit_id)}.toml"
    if path.is_file():
        cal, text = load_calibration(path)
        try:
            if any(cal.nominal_rms_n):
                check_fit(cal.fit_rms_n, cal.nominal_rms_n)
            return cal, text, path
        except CalibrationError:
            pass  # a cached fit no better than the drawing (an older version's): identify afresh
    cal, report = identify(scenario, rig, sim=True, progress=progress)
    check_unit(cal, unit_id, "identification")
    text = cal_maths.to_toml(cal, comment=report_text(report))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    except OSError as exc:
        raise CalibrationError(f"cannot cache the identified calibration in {path.parent}: "
                               f"{exc.strerror or exc} (set PALP_CACHE_DIR to a writable folder)") from None
    return cal, text, path


def check_fit(cv_rms_n, nominal_rms_n) -> None:
    """Refuse a fit that predicts the held-out sweeps no better than the drawing's model: its data
    were not free-space motion under the position servo (a hand on the platform, a load, a soft
    servo), and a session would run on garbage."""
    cv, nom = float(np.mean(cv_rms_n)), float(np.mean(nominal_rms_n))
    if not cv < nom:
        raise CalibrationError(
            f"the fitted model predicts the held-out sweeps worse than the nominal model ({cv * 1e3:.1f} mN "
            f"against {nom * 1e3:.1f} mN RMS per link): the sweeps were not free motion (was the platform touched "
            "or loaded?); nothing was written")


def report_text(report: dict) -> str:
    cv = ", ".join(f"{v * 1e3:.1f}" for v in report["cv_rms_n"])
    nom = ", ".join(f"{v * 1e3:.1f}" for v in report["nominal_rms_n"])
    return (f"unit {report['unit_id']}: {report['samples']} samples; friction model {report['friction_model']} "
            f"(v_s {report['friction_velocity_mm_s']:g} mm/s)\n"
            f"residual RMS per link on held-out sweeps, mN: calibrated {cv}\n"
            f"                                       nominal    {nom}")


def resolve(scenario, rig, *, sim: bool, unit_id: str | None, override: Path | None = None, notify=None):
    """The calibration a session runs with: (calibration or None, file text, where it came from).

    ``override``: ``run --calibration FILE``. Otherwise the scenario's [calibration]: mode
    "none" → nominal; "auto" → its ``file``, else the default file beside the rig config, else
    (simulation) the cached identification of the simulated unit, else nominal with a notice.
    """
    cfg = getattr(scenario, "calibration", None) or CalibrationConfig()
    if override is None and cfg.mode == "none":
        return None, "", "none"
    path = override
    if path is None and cfg.file:
        p = Path(cfg.file)
        path = p if p.is_absolute() or scenario.source_path is None else scenario.source_path.parent / p
    if path is None and default_calibration_path().is_file():
        path = default_calibration_path()
    if path is not None:
        cal, text = load_calibration(path)
        check_unit(cal, unit_id, str(path))
        return cal, text, str(path)
    if sim:
        if notify is not None:
            cached = (cache_dir() / f"{cache_key(scenario, unit_id)}.toml").is_file()
            notify(f"calibration: simulated unit {unit_id}'s identification, from the cache" if cached else
                   f"calibration: identifying simulated unit {unit_id} (cached for next time) ...")
        cal, text, where = cached_identification(scenario, rig, unit_id)
        return cal, text, str(where)
    if notify is not None:
        notify("calibration: none found (run `palp-host calibrate`): the nominal observer model is used")
    return None, "", "none (not found)"
