"""The pure host cycle: decoded telemetry in → everything the set-point and the log need out.

One ``Pipeline.step(tel, dt_s)`` per telemetry frame (1 kHz):

  FK(ℓ) → h, J                       kinematics (Newton, warm-started from the last pose)
  p1, p2, ℓ → F_e, w_ext = −Jᵀ F_e    observer (sensorless) — or the F/T wrench (seed 2)
  w_ext → Eq. 9 line in the platform frame → contact point, normal    contact
  contact → K_d                      tissue
  K_d → K⁻¹ (3×3)                    stiffness (Eq. 12–16 or normal-aligned)
  H_r = H_d + K⁻¹ f_t                compliance (smoothed, rate-limited)
  G_r(H_r) → h_cmd, ḣ_cmd             reference model (shapes the closed loop, Eq. 5)
  IK(h_cmd) → ℓ_ref, J(h_cmd)·ḣ_cmd → velocity feed-forward, force feed-forward

Board render mode (``[control] render_mode = "board"``, control/board.py): after the allocation
the cycle holds ℓ_ref = IK(H_d) with no velocity feed-forward and computes the board servo's soft
direction û, k_soft and d_soft instead of the compliance and reference-model steps
(``_board_cycle``, the same for the numpy and the numba cycle).

No I/O, no logging, no clock: the session (#7) owns those. Deterministic: the same telemetry
sequence and dt give the same Cycle outputs bit for bit (replay depends on it).

w_ext's torque part is generalised like Jᵀ F (conjugate to φ, θ, ψ); ``Cycle.wrench_world``
holds the Cartesian torque about world x, y, z, which is what Eq. 9 and the logs use.

Tare: the sensorless estimate holds the platform's weight until ``tare()``; until then the
cycle reports no contact and holds H_d (position control). From ``auto_tare_after_cycles``
(default 200) after start the pipeline tares by itself, once a whole window of telemetry shows
rest (``[tare]``, control/rest.py); after ``tare.attempts`` windows without rest it refuses
(``tare_refused`` says why). The tare survives ``reset()``. Errors: bad
telemetry raises PipelineError, an FK failure KinematicsError (the session decides what to do;
a failed step changes nothing but the FK warm start).

Force feed-forward: with ``control.gravity_ff`` (default off), the tare offset mapped to the
current pose (the links' static load: the platform's weight; see observer.py for why the tare is
kept as a wrench); plus ``force_ff_gain`` × F_e (default 0: the board's servo rejects the
operator's load itself; raising it makes the servo stiffer against it, at the observer's noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from palp_common.config import ConfigError, require_range
from palp_common.rig import RigConfig
from palp_host.control import board
from palp_host.control.compliance import Compliance, ComplianceConfig, realized_stiffness
from palp_host.control.contact import Contact, ContactConfig, ContactDetector
from palp_host.control.kinematics import (
    Kinematics,
    KinematicsError,
    generalised_to_cartesian_torque,
    load_cycle_kernels,
    rotation_rpy,
)
from palp_host.control.observer import DisturbanceObserver, FTConfig, FTWrench, ObserverConfig
from palp_host.control.refmodel import ReferenceModel, RefModelConfig
from palp_host.control.rest import RestConfig, RestMonitor
from palp_host.control.stiffness import StiffnessAllocator, StiffnessConfig
from palp_host.control.tissue import TissueConfig, TissueModel

SENSING = ("sensorless", "ft", "auto")

__all__ = ["ControlConfig", "Cycle", "Pipeline", "PipelineConfig", "PipelineError", "KinematicsError"]


class PipelineError(ValueError):
    """Telemetry the cycle cannot use (wrong shape, missing wrench in F/T mode, bad dt)."""


_BOARD_RANGES = (  # [control] board_* keys: (name, min, max)
    ("board_zeta", 0.0, 10.0),
    ("board_mass_kg", 0.0, 10.0),
    ("board_free_zeta", 0.0, 10.0),
    ("board_k_soft_max_n_mm", 1e-4, 40.0),
    ("board_d_soft_max_n_s_mm", 0.0, 1.0),
    ("board_kp_n_mm", 0.0, 40.0),
    ("board_hold_time_constant_s", 0.05, 1e4),
    ("board_soft_within_mm", 1e-3, 100.0),
    ("board_direction_time_constant_s", 0.0, 10.0),
    ("board_sensorless_direction_time_constant_s", 0.0, 10.0),
    ("board_secant_min_mm", 1e-3, 100.0),
    ("board_direction_gate_deg", 1.0, 180.0),
    ("board_friction_comp", 0.0, 1.0),
    ("board_travel_mm", 1.0, 100.0),
    ("board_wall_n_mm", 0.0, 10.0),
    ("board_cross_time_constant_s", 0.0, 1e4),
    ("board_cross_limit_n", 0.0, 15.0),
)


@dataclass(frozen=True)
class ControlConfig:
    """``[control]``: Eq. 5's A, B, C, the home pose H_d and the compliance smoothing limits."""

    a: float = 38.0
    b: float = 410.0
    c: float = 1400.0
    home_mm_rad: list[float] = field(default_factory=lambda: [0.0] * 6)
    k_inv_time_constant_s: float = 0.02
    max_rate_mm_s: float = 200.0
    max_offset_mm: float = 35.0
    force_ff_gain: float = 0.0
    # Send the links' static load (the tare offset at the current pose) as force feed-forward.
    # Off by default: the board's position servo already holds the weight with its integrator,
    # and a feed-forward that appears at the tare steps the platform (+1.4 mm measured in the
    # default session before this was off).
    gravity_ff: bool = False
    # Rendering (docs/RENDERING.md): "paper" steps K⁻¹f through Eq. 5's G_r (a, b, c); "fast"
    # through a second-order model with render_omega_rad_s and render_zeta.
    render_mode: str = "paper"
    render_omega_rad_s: float = 80.0
    render_zeta: float = 1.0
    # Virtual mass (kg) that schedules the fast model's ω = √(K/m) ≤ render_omega_rad_s; 0 = fixed ω.
    # 0.3 kg is the lightest that held at 0.03–30 N/mm on both rigs (the Z-width experiment).
    render_mass_kg: float = 0.3
    # Mass between the force sensing and the finger (kg) whose inertia the force reading carries
    # (the model above the F/T sensor): added back as m·ḧ_cmd before the compliance, 0 = off.
    inertia_comp_kg: float = 0.0
    # Acceleration feed-forward to the link servos: this mass per link (kg) × J·ḧ_cmd, 0 = off.
    accel_ff_kg: float = 0.0
    # Board mode (render_mode = "board", docs/RENDERING.md): the board's servo renders the
    # stiffness along one soft link direction at its tick rate; the host sends û, k_soft, d_soft.
    # Task damping along the soft direction b = 2 ζ √(K m): this ζ and this mass (kg).
    board_zeta: float = 0.3
    board_mass_kg: float = 0.3
    # ζ while no contact is reported: the untouched platform springing back from a release
    # should settle, not ring (no finger damps it then).
    board_free_zeta: float = 1.0
    # Caps on what is sent (link space): above the cap the board's own servo gain is the stiffer.
    board_k_soft_max_n_mm: float = 0.6
    board_d_soft_max_n_s_mm: float = 0.05
    # The load along û that the board's stiff servo carried in its proportional term when the soft
    # direction starts (the integral keeps only its own share): this kp (N/mm, the board's
    # x_kp_n_mm) × the link error along û, sent as force feed-forward, then integrated along û
    # with the integral gain k_soft / board_hold_time_constant_s while nobody touches (no contact,
    # and the force below half the contact's off threshold), so the untouched platform rests at
    # H_d however the weight's share along û changes (stable for a time constant well above
    # m/d_soft, ~0.1 s).
    board_kp_n_mm: float = 0.6
    board_hold_time_constant_s: float = 0.3
    # The soft direction starts once the tared platform rests within this of H_d (mm; the
    # session's home_tolerance_mm by default): the stiff servo's integral has then taken the
    # weight, and what its proportional term still carries along û is small.
    board_soft_within_mm: float = 0.1
    # The soft task direction s (the admittance's direction K⁻¹d for a push along d, d below) goes
    # through a first-order filter with this time constant (s; 0 = none); û is the secant from the
    # rest pose along s, at least this far (mm; control/board.secant_link_direction).
    # d in contact: "normal" (the contact's surface normal: a lateral push, the pad's friction,
    # meets the stiff servo) or "push" (opposite the operator's force).
    # Sensorless, the direction closes a loop: the estimated force moves the detected point, its
    # normal turns û, the servo's stiff gain across û changes the pressures the estimate reads.
    # With 0.1 s the platform vibrated at ~30 Hz on the servo-valve rig (0.11 / 0.15 mm RMS in x / z
    # at 10-50 Hz, 2.6 kPa in p1, the contact point 17 mm RMS off on the 5 mm lump); 0.25 s held it
    # (0.45 kPa, 3.1 mm), as still as the fast mode's: board_sensorless_direction_time_constant_s.
    # With an F/T sensor the point moves only with the finger, and 0.25 s there cost the quick
    # 5 mm lump run its every pass (the direction still turning when the finger reached the lump).
    board_direction: str = "normal"
    board_direction_time_constant_s: float = 0.1
    board_sensorless_direction_time_constant_s: float = 0.25
    board_secant_min_mm: float = 1.0
    # A push direction further than this from the filtered one (deg) is not followed: a real push
    # turns through the filter, while the inertia an F/T sensor reads in a rebound can point
    # anywhere.
    board_direction_gate_deg: float = 45.0
    # Friction compensation along the soft direction: this fraction of the calibrated unit's
    # Coulomb (and Stribeck) friction at the observer's filtered link speed, as force
    # feed-forward (an impedance display feels the cylinders' friction; 0 = off, and off
    # without a calibration).
    board_friction_comp: float = 0.7
    # Travel: beyond this push along s (mm), or before a link's error along û reaches 18 mm or the
    # error along û 30 mm (the board clamps its spring's inputs at 20 and 32.8 mm), a wall of this
    # stiffness (N/mm, task) adds to K, so a soft tissue bottoms out instead of the platform
    # running into its stroke once the board's spring force saturates.
    board_travel_mm: float = 25.0
    board_wall_n_mm: float = 0.3
    # The host's integral across û (control/board.cross_hold_n): the link error across the soft
    # direction, integrated with gain board_kp_n_mm / this time constant (s; 0 = off) into force
    # feed-forward, each link clamped to board_cross_limit_n (N). The board's own integral there
    # takes 1.2 s (x_kp / x_ki), and until it has, its 0.6 N/mm a link yields to the push: seed 1's
    # 1 N/mm peak showed as 0.867 N/mm without this, 0.90 with it.
    board_cross_time_constant_s: float = 0.1
    board_cross_limit_n: float = 5.0

    def refmodel_config(self) -> RefModelConfig:
        return RefModelConfig(self.a, self.b, self.c, self.render_mode, self.render_omega_rad_s, self.render_zeta,
                              self.render_mass_kg)

    def validate(self, where: str) -> None:
        self.refmodel_config().validate(where, prefix="render_")
        ComplianceConfig(list(self.home_mm_rad), self.k_inv_time_constant_s, self.max_rate_mm_s,
                         self.max_offset_mm).validate(where)
        require_range(where, "force_ff_gain", self.force_ff_gain, 0.0, 1.0)
        require_range(where, "inertia_comp_kg", self.inertia_comp_kg, 0.0, 10.0)
        require_range(where, "accel_ff_kg", self.accel_ff_kg, 0.0, 10.0)
        for key, lo, hi in _BOARD_RANGES:
            require_range(where, key, getattr(self, key), lo, hi)
        if self.board_direction not in ("normal", "push"):
            raise ConfigError(f"{where}.board_direction: {self.board_direction!r} is not one of normal, push")


@dataclass(frozen=True)
class PipelineConfig:
    """The host cycle's configuration; every sub-table optional. Load with ``from_dict``."""

    sensing: str = "sensorless"
    # The force estimate holds the platform's weight until tared: until then there is no contact
    # (K⁻¹ = 0, position control). The pipeline tares itself after this many cycles from start
    # or reset (the rig must be at rest, untouched); 0 = only an explicit tare().
    auto_tare_after_cycles: int = 200
    # From that cycle on, the auto-tare waits for measured rest ([tare]: link speed and pressure
    # rate over a window), trying window after window; after [tare] attempts it refuses.
    tare: RestConfig = field(default_factory=RestConfig)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    ft: FTConfig = field(default_factory=FTConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    tissue: TissueConfig = field(default_factory=TissueConfig)
    stiffness: StiffnessConfig = field(default_factory=StiffnessConfig)
    control: ControlConfig = field(default_factory=ControlConfig)

    def validate(self, where: str) -> None:
        if self.sensing not in SENSING:
            raise ConfigError(f"{where}.sensing: {self.sensing!r} is not one of {', '.join(SENSING)}")
        require_range(where, "auto_tare_after_cycles", self.auto_tare_after_cycles, 0, 10**7)


@dataclass
class Cycle:
    """One host cycle's results. Frames: h, w_ext, wrench_world, k_*, h_r, h_cmd in world axes;
    contact (point, normal, force) in the platform frame. Units mm, rad, N, N·mm, N/mm, s."""

    seq: int
    t_us: int
    h: np.ndarray  # (6,) FK pose
    fk_iterations: int
    J: np.ndarray  # (6,6) at h
    F_e: np.ndarray  # (6,) N, per-link external load (positive compresses)
    w_ext: np.ndarray  # (6,) −Jᵀ F_e: N, N·mm per rad of φ, θ, ψ
    wrench_world: np.ndarray  # (6,) f (N) and τ about world x, y, z (N·mm), hand origin
    contact: Contact | None
    k_target: float  # K_d (N/mm), NaN without contact
    k_xyz: np.ndarray  # (3,) diagonal of the allocated K (N/mm), NaN without contact
    k_inv: np.ndarray  # (3,3) applied (smoothed) K⁻¹, mm/N
    realized_stiffness: float  # |f_t|/|Δ| N/mm, NaN when undefined
    depth_mm: float
    h_r: np.ndarray  # (6,) compliance reference
    h_cmd: np.ndarray  # (6,) reference-model output
    hdot_cmd: np.ndarray  # (6,) its rate (mm/s, rad/s)
    ref_mm: np.ndarray  # (6,) ℓ_ref = IK(h_cmd), clipped to the soft stroke
    vel_mm_s: np.ndarray  # (6,) J(h_cmd)·ḣ_cmd
    force_ff_n: np.ndarray  # (6,)
    saturated: bool  # a link reference was clipped to the soft stroke
    tared: bool  # False: the force estimate still holds the weight; no contact is reported
    # board mode only (None / NaN otherwise): the set-point's soft direction û (6,) in link space,
    # its link-space stiffness (N/mm) and damping (N·s/mm); the task direction s (3,, world axes)
    # and the task stiffness along it (N/mm) they render
    soft_dir: np.ndarray | None = None
    k_soft_n_mm: float = math.nan
    d_soft_n_s_mm: float = math.nan
    soft_task_dir: np.ndarray | None = None
    k_soft_task_n_mm: float = math.nan


def _vec6(tel, name: str) -> np.ndarray:
    v = getattr(tel, name, None)
    if v is None:
        raise PipelineError(f"telemetry has no {name}")
    a = np.asarray(v, dtype=float)
    if a.shape != (6,):
        raise PipelineError(f"telemetry {name}: expected 6 values, got shape {a.shape}")
    return a


class Pipeline:
    """The host cycle (see the module doc). ``surface``: a SphereSurface, MeshSurface or None."""

    def __init__(self, rig: RigConfig, cfg: PipelineConfig | None = None, surface=None):
        self.rig = rig
        self.cfg = cfg or PipelineConfig()
        c = self.cfg
        self.kin = Kinematics(rig)
        self.observer = DisturbanceObserver(rig, c.observer)
        self.ft = FTWrench(c.ft)
        self.detector = ContactDetector(surface, c.contact)
        self.tissue = TissueModel(c.tissue)
        self.allocator = StiffnessAllocator(c.stiffness, self.kin.jacobian(np.zeros(6)))
        cc = c.control
        self.compliance = Compliance(
            ComplianceConfig(list(cc.home_mm_rad), cc.k_inv_time_constant_s, cc.max_rate_mm_s, cc.max_offset_mm)
        )
        self.refmodel = ReferenceModel(cc.refmodel_config(), n=6)
        self.h_d = np.asarray(cc.home_mm_rad, dtype=float)
        why = self.kin.workspace_violation(self.h_d)
        if why is not None:
            raise ConfigError(f"control.home_mm_rad: the home pose H_d is outside the workspace: {why}")
        g = rig.geometry
        self.ref_lo = g.soft_margin_mm
        self.ref_hi = g.stroke_mm - g.soft_margin_mm
        self.gravity_ff_n = np.zeros(6)
        self._h = self.h_d.copy()
        self._started = False
        self.tared = False
        self._cycles = 0
        self._rest: RestMonitor | None = None
        self.watch_rest = True  # keep the rest window going after the tare (the session's settle check)
        self.tare_info: dict | None = None  # the tare's residual (see _try_auto_tare)
        self.tare_attempts: list[str] = []  # why each failed attempt was not rest
        self.tare_refused: str | None = None
        self._nan3 = np.full(3, math.nan)
        self.board = cc.render_mode == "board"
        self._board_hold: tuple[np.ndarray, np.ndarray] | None = None  # last contact's (K⁻¹ world, normal platform)
        self._board_default: tuple[np.ndarray, np.ndarray] | None = None  # the surface under the hand origin
        self._board_load: np.ndarray | None = None  # force feed-forward along û (N, per link), see board_kp_n_mm
        self._board_cross: np.ndarray | None = None  # force feed-forward across û (N, per link), cross_hold_n
        self.board_soft = False  # the soft direction is on (latched once the tared rig rests at H_d)
        self._board_dir: np.ndarray | None = None  # filtered direction (world), see _board_direction
        self._board_g0: np.ndarray | None = None  # the static load per link when the soft direction started
        self._board_dir_dt = math.nan
        self._board_dir_alpha = 1.0
        self._sensorless = self.cfg.sensing != "ft"  # this cycle's sensing (step() resolves "auto")
        if self.board:
            ref, self._J_rest = self.kin.ik_with_jacobian(self.h_d)
            self._ell_rest = ref.copy()
            self._ref_rest = np.clip(ref, self.ref_lo, self.ref_hi)
            self._rest_saturated = bool((self._ref_rest != ref).any())
        # compiled kernels for the sensorless cycle (numba; None: the numpy code below)
        self._nb = load_cycle_kernels() if self.kin.compiled else None
        if self._nb is not None:
            self._Q = np.array([0.0, 0.0, 0.0, 0.0, cc.max_offset_mm, self.kin.retracted_mm, self.ref_lo,
                                self.ref_hi])
            self._zero33 = np.zeros((3, 3))
            self._len6 = np.empty(6)
            self._J_cmd = np.empty((6, 6))
            self._warm_kernels()

    def use_calibration(self, calibration) -> None:
        """Estimate with this rig unit's observer model (calibration.py; None: the nominal one).
        Before the first cycle: the observer starts afresh, untared."""
        self.observer = DisturbanceObserver(self.rig, self.cfg.observer, calibration)
        self.tared = False

    @property
    def calibration(self):
        return self.observer.calibration

    @property
    def surface(self):
        return self.detector.surface

    def reset(self, h: np.ndarray | None = None) -> None:
        """Forget all dynamic state; the next FK starts from h (default H_d), the reference model at rest there."""
        self._h = self.h_d.copy() if h is None else np.asarray(h, dtype=float).copy()
        self.refmodel.reset(self._h)
        self.compliance.reset()
        self.observer.reset()
        self.ft.reset()
        self.detector.reset()
        self._board_hold = None
        self._board_load = None
        self._board_cross = None
        self.board_soft = False
        self._board_dir = None
        self._board_g0 = None
        self._started = h is not None
        self._cycles = 0
        self._rest = None

    def tare(self, estimate_n: np.ndarray | None = None) -> np.ndarray:
        """Zero the force estimate at rest (nobody touching): the observer's offset (also the
        F/T sensor's, when one reports). ``estimate_n``: the untared estimate to zero (the auto-
        tare passes its window's mean), default the current one. Returns the per-link static
        load (N), which becomes the gravity feed-forward."""
        self.observer.tare(self.kin.jacobian(self._h), estimate_n)
        if self.tare_info is None or self.tare_info.get("cycle") != self._cycles:
            self.tare_info = {"cycle": self._cycles, "auto": False}
        self.gravity_ff_n = self.observer.offset_now_n
        self.ft.tare()
        self.detector.reset()
        self.tared = True
        return self.gravity_ff_n.copy()

    def _note_rest(self, ell, p1, p2) -> None:
        if self.watch_rest or not self.tared:
            self._rest.push(ell, p1, p2, self.observer.raw_n)

    def _try_auto_tare(self) -> None:
        """One attempt per whole window from ``auto_tare_after_cycles`` on: tare when the window
        was rest, else note why; after ``tare.attempts`` windows, refuse (``tare_refused``)."""
        rest = self._rest
        if (self._cycles - self.cfg.auto_tare_after_cycles) % rest.n:
            return
        verdict = rest.judge()
        if not verdict.at_rest:
            why = verdict.why_not(self.cfg.tare)
            self.tare_attempts.append(why)
            if rest.attempts >= self.cfg.tare.attempts:
                self.tare_refused = (f"the rig did not settle for the tare: {rest.attempts} windows of "
                                     f"{rest.n * rest.dt_s:g} s, none at rest (last: {why}); nobody may "
                                     "touch the platform, and the supply must be steady")
            return
        spread = rest.estimate_spread_n()
        mean = rest.estimate_mean_n()
        self.tare_info = {"cycle": self._cycles, "auto": True, "attempts": rest.attempts,
                          "link_speed_mm_s": verdict.link_speed_mm_s,
                          "pressure_rate_kpa_s": verdict.pressure_rate_kpa_s,
                          "estimate_spread_n": [float(v) for v in spread],
                          "estimate_drift_n": [float(v) for v in self.observer.raw_n - mean]}
        self.tare(mean)  # the window's mean: one sample would carry its noise into every reading

    def rest_now(self):
        """The rest verdict over the last window (None before the first cycle)."""
        if self._rest is None:
            return None
        return self._rest.peek()

    def step(self, tel, dt_s: float) -> Cycle:
        if not (0.0 < dt_s < 1.0):
            raise PipelineError(f"cycle time step must be in (0, 1) s, got {dt_s!r}")
        ell = _vec6(tel, "link_mm")
        if self._rest is None:
            self._rest = RestMonitor(self.cfg.tare, dt_s, self.cfg.auto_tare_after_cycles)
        if not self.tared and self.tare_refused is None and self._cycles >= self.cfg.auto_tare_after_cycles > 0:
            self._try_auto_tare()  # with the previous cycles' samples, before this cycle uses them
        self._cycles += 1
        h, iters, J = self.kin.fk_with_jacobian(ell, self._h)
        self._h = h
        if not self._started:
            self.refmodel.reset(h)
            self._started = True

        # --- external wrench
        wrench = getattr(tel, "wrench", None)
        use_ft = self.cfg.sensing == "ft" or (self.cfg.sensing == "auto" and wrench is not None)
        if use_ft == self._sensorless:
            self._sensorless = not use_ft
            self._board_dir_dt = math.nan  # the direction filter's α is for the other time constant
        p1, p2 = _vec6(tel, "p1_kpa"), _vec6(tel, "p2_kpa")
        if not math.isfinite(float(p1.sum() + p2.sum())):
            raise PipelineError(f"telemetry pressures are not finite: p1 = {p1.tolist()}, p2 = {p2.tolist()}")
        if not use_ft and self._nb is not None:
            return self._step_compiled(tel, dt_s, ell, h, iters, J, p1, p2)
        R = rotation_rpy(float(h[3]), float(h[4]), float(h[5]))
        if use_ft:
            if wrench is None:
                raise PipelineError("sensing = 'ft' but the telemetry carries no wrench (is the F/T sensor fitted?)")
            wrench = _vec6(tel, "wrench")
            if not math.isfinite(float(wrench.sum())):
                raise PipelineError(f"telemetry wrench is not finite: {wrench.tolist()}")
            F_e, w_ext = self.ft.update(wrench, h, J, dt_s)
            self.observer.update(p1, p2, ell, dt_s, J)
        else:
            F_e = self.observer.update(p1, p2, ell, dt_s, J)
            w_ext = -(J.T @ F_e)
        self._note_rest(ell, p1, p2)
        if self.tared:
            self.gravity_ff_n = self.observer.offset_now_n
        f_world = w_ext[:3]
        tau_world = generalised_to_cartesian_torque(w_ext[3:], h)
        wrench_world = np.concatenate((f_world, tau_world))

        # --- contact, tissue, allocation (platform frame for the surface)
        f_p = R.T @ f_world
        contact = self.detector.update(f_p, R.T @ tau_world, dt_s) if self.tared else None
        delta = h[:3] - self.h_d[:3]
        depth = 0.0
        if contact is not None:
            normal_w = R @ contact.normal
            depth = max(0.0, -float(delta @ normal_w))
            fn = math.sqrt(float(f_p @ f_p))
            k_d = self.tissue.stiffness_at(contact.point_mm, depth, f_p / fn)
            alloc = self.allocator.allocate(k_d, R @ contact.point_mm, normal_w, delta, f_world)
            k_inv_target = alloc.k_inv
            k_target, k_xyz = alloc.k_target, alloc.k_xyz
        else:
            k_inv_target = None
            k_target, k_xyz = math.nan, self._nan3

        if self.board:
            return self._board_cycle(tel, dt_s, ell, h, iters, J, F_e, w_ext, wrench_world, contact, k_inv_target,
                                     k_target, k_xyz, R, depth,
                                     realized_stiffness(f_world, delta) if contact is not None else math.nan)

        # --- compliance, reference model, set-point
        k_inv_prev = self.compliance.k_inv.copy()
        h_r = self.compliance.update(self._compensated(f_world), k_inv_target, dt_s)
        h_cmd, hdot_cmd = self.refmodel.step(h_r, dt_s, k_inv_prev)
        ell_cmd, J_cmd = self.kin.ik_with_jacobian(h_cmd)
        vel = J_cmd @ hdot_cmd
        saturated = not (self.ref_lo <= ell_cmd.min() and ell_cmd.max() <= self.ref_hi)
        ref = ell_cmd
        if saturated:
            ref = np.clip(ell_cmd, self.ref_lo, self.ref_hi)
            vel[ref != ell_cmd] = 0.0
        force_ff = self._force_ff(F_e, J_cmd)

        return Cycle(
            seq=int(getattr(tel, "seq", 0)),
            t_us=int(getattr(tel, "t_us", 0)),
            h=h.copy(),
            fk_iterations=iters,
            J=J,
            F_e=F_e,
            w_ext=w_ext,
            wrench_world=wrench_world,
            contact=contact,
            k_target=k_target,
            k_xyz=k_xyz.copy(),
            k_inv=self.compliance.k_inv.copy(),
            realized_stiffness=realized_stiffness(f_world, delta) if contact is not None else math.nan,
            depth_mm=depth,
            h_r=h_r,
            h_cmd=h_cmd,
            hdot_cmd=hdot_cmd,
            ref_mm=ref,
            vel_mm_s=vel,
            force_ff_n=force_ff,
            saturated=saturated,
            tared=self.tared,
        )

    def _compensated(self, f_world: np.ndarray) -> np.ndarray:
        """The compliance's force input: f_t plus the inertia the reading carries, m·ḧ_cmd of the
        previous cycle (``inertia_comp_kg``; kg·mm/s² = 1e-3 N)."""
        m = self.cfg.control.inertia_comp_kg
        if m == 0.0:
            return f_world
        return f_world + (m * 1e-3) * self.refmodel.x[2, :3]

    def _force_ff(self, F_e: np.ndarray, J_cmd: np.ndarray) -> np.ndarray:
        """Per-link force feed-forward (N): force_ff_gain·F_e, the static load with gravity_ff, and
        accel_ff_kg·J(h_cmd)·ḧ_cmd (translation and rotation rows alike)."""
        cc = self.cfg.control
        # before the tare F_e holds the platform's weight, which the servo's integrator carries
        force_ff = cc.force_ff_gain * F_e if self.tared else np.zeros(6)
        if cc.gravity_ff:
            force_ff = force_ff + self.gravity_ff_n
        if cc.accel_ff_kg != 0.0:
            force_ff = force_ff + (cc.accel_ff_kg * 1e-3) * (J_cmd @ self.refmodel.x[2])
        return force_ff

    def _board_direction(self, target: np.ndarray, dt_s: float) -> np.ndarray:
        """The direction the soft direction is rendered about (world, unit): ``target`` through a
        first-order filter (``board_direction_time_constant_s``), renormalised; it starts at the
        target. The contact's push direction is noisy (sensorless, a mesh's faces), and each
        jump of û would move the platform across the old line against the stiff servo."""
        d = self._board_dir
        cc = self.cfg.control
        tau = cc.board_sensorless_direction_time_constant_s if self._sensorless else cc.board_direction_time_constant_s
        if d is not None and float(d @ target) < math.cos(math.radians(cc.board_direction_gate_deg)):
            target = d  # not a push this display follows (see board_direction_gate_deg)
        if d is None or tau <= 0.0:
            d = target.copy()
        else:
            if dt_s != self._board_dir_dt:
                self._board_dir_alpha = 1.0 - math.exp(-dt_s / tau)
                self._board_dir_dt = dt_s
            d = d + self._board_dir_alpha * (target - d)
            d = d / math.sqrt(float(d @ d))
        self._board_dir = d
        return d

    def _untouched(self, wrench_world) -> bool:
        """Nobody touches: the operator's force under half the contact's off threshold."""
        f = wrench_world
        lim = 0.5 * self.cfg.contact.off_threshold_n
        return float(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) < lim * lim

    def _estimates(self, tel, h, iters: int, J, F_e, w_ext, wrench_world, contact, k_target: float, k_xyz,
                   realized: float, depth: float) -> dict:
        """The Cycle's fields up to the set-point (the compiled and the board cycles')."""
        return dict(seq=int(getattr(tel, "seq", 0)), t_us=int(getattr(tel, "t_us", 0)), h=h.copy(), fk_iterations=iters,
                    J=J, F_e=F_e, w_ext=w_ext, wrench_world=wrench_world, contact=contact, k_target=k_target,
                    k_xyz=k_xyz.copy(), k_inv=self.compliance.k_inv.copy(), realized_stiffness=realized,
                    depth_mm=depth)

    def _board_target(self, contact, k_inv_target, R, f_world) -> tuple[np.ndarray, np.ndarray]:
        """The compliance (3×3 mm/N, world) the board mode renders and the outward direction
        (world) it is rendered about: in contact, the allocator's K⁻¹ about the contact's normal
        (``board_direction = "normal"``, the default) or about the direction opposite the
        operator's push (``"push"``: the admittance's direction for an isotropic K⁻¹, but the
        pad's friction tilts it, which walked the platform sideways on the 5 mm lump); without contact, the last contact's (the finger comes back
        where it left); before any contact, the surface under the hand origin (the first
        crossing of the vertical line through it, coming from above) with the tissue's stiffness
        there, rank 1 along its normal, so that the finger meets the tissue, not a hard skin,
        before the contact is detected."""
        if contact is not None and k_inv_target is not None:
            if self.cfg.control.board_direction == "normal":
                return k_inv_target, R @ contact.normal
            fx, fy, fz = float(f_world[0]), float(f_world[1]), float(f_world[2])
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
            return k_inv_target, np.array([-fx / fn, -fy / fn, -fz / fn])
        if self._board_hold is not None:
            k_inv, d_p = self._board_hold
            return k_inv, R @ d_p
        if self._board_default is None:
            hit = None if self.surface is None else self.surface.intersect(np.zeros(3), np.array([0.0, 0.0, -1.0]))
            if hit is None:
                self._board_default = (np.zeros(3), np.array([0.0, 0.0, 1.0]))
            else:
                self._board_default = (np.asarray(hit[0], dtype=float), np.asarray(hit[1], dtype=float))
        p0, n0 = self._board_default
        k_d = max(float(self.tissue.stiffness_at(p0, 0.0, -n0)), self.cfg.stiffness.min_n_per_mm)
        n_w = R @ n0
        return np.outer(n_w, n_w) / k_d, n_w

    def _board_cycle(self, tel, dt_s: float, ell, h, iters: int, J, F_e, w_ext, wrench_world, contact, k_inv_target,
                     k_target: float, k_xyz, R, depth: float, realized: float) -> Cycle:
        """The board render mode's set-point (control/board.py), the same for the python and the
        compiled cycle: the link reference is the rest pose IK(H_d), no velocity feed-forward, and
        the applied K⁻¹ (filtered as in the other modes) gives the soft direction, k_soft, d_soft.
        Before the tare, and until the tared rig rests at H_d (``board_soft_within_mm``): no soft
        direction (the board's plain position servo, as the other modes)."""
        cc = self.cfg.control
        comp = self.compliance
        soft = None
        ks = ds = kt = math.nan
        s_task = None
        if self.tared and not self.board_soft:
            verdict = self.rest_now()
            off = h[:3] - self.h_d[:3]
            self.board_soft = (float(off @ off) <= cc.board_soft_within_mm ** 2 and verdict is not None
                               and verdict.at_rest)
        if self.board_soft:
            target, d_target = self._board_target(contact, k_inv_target, R, wrench_world)
            if not comp.k_inv.any():
                comp.k_inv = target.copy()  # the first soft cycle: no ramp from zero compliance (infinite K)
            else:
                comp.filter_k_inv(target, dt_s)
            sk = board.soft_task_direction(comp.k_inv, d_target)
            if sk is not None:
                s_task = self._board_direction(sk[0], dt_s)
                if contact is not None and k_inv_target is not None:
                    self._board_hold = (k_inv_target, R.T @ d_target)
                k_task = board.stiffness_along_push(comp.k_inv, s_task, d_target)
            if sk is not None and math.isfinite(k_task):
                b = board.task_damping_n_s_mm(k_task, cc.board_mass_kg,
                                              cc.board_zeta if contact is not None else cc.board_free_zeta)
                u = board.secant_link_direction(self.kin.ik, self.h_d, self._ell_rest, s_task, h[:3] - self.h_d[:3],
                                                cc.board_secant_min_mm)
                k_task = board.travel_limited_stiffness(k_task, u, float(s_task @ (h[:3] - self.h_d[:3])),
                                                        cc.board_travel_mm, cc.board_wall_n_mm)
                soft, ks, ds = board.link_soft_direction(J, s_task, k_task, b, u)
                ks = min(ks, cc.board_k_soft_max_n_mm)
                ds = min(ds, cc.board_d_soft_max_n_s_mm)
                kt = board.task_stiffness_along(u, ks)
                self._board_load = board.hold_load_n(self._board_load, soft, self._ref_rest - ell,
                                                     cc.board_kp_n_mm, ks * dt_s / cc.board_hold_time_constant_s,
                                                     contact is None and self._untouched(wrench_world))
                if cc.board_cross_time_constant_s > 0.0:
                    self._board_cross = board.cross_hold_n(
                        self._board_cross, soft, self._ref_rest - ell,
                        cc.board_kp_n_mm * dt_s / cc.board_cross_time_constant_s, cc.board_cross_limit_n)
        force_ff = self._force_ff(F_e, self._J_rest)
        if self._board_load is not None:
            # + the static load's change since the soft direction started (the tare wrench through
            # J(h)⁻ᵀ, now and at the start): the integral holds the links' shares of the weight at
            # the rest pose; 18 mm lower they need ~0.5 N more, a negative stiffness of about
            # W/ℓ ≈ 0.03 N/mm that would sink the platform at the softest tissue
            if self._board_g0 is None:
                self._board_g0 = self.gravity_ff_n.copy()
            force_ff = force_ff + self._board_load + (self.gravity_ff_n - self._board_g0)
            if self._board_cross is not None:
                force_ff = force_ff + self._board_cross
            cal = self.observer.calibration
            if cc.board_friction_comp > 0.0 and cal is not None:
                force_ff = force_ff + board.friction_comp_n(soft, self.observer.link_speed_mm_s, cal,
                                                            cc.board_friction_comp)
        return Cycle(
            **self._estimates(tel, h, iters, J, F_e, w_ext, wrench_world, contact, k_target, k_xyz, realized, depth),
            h_r=self.h_d.copy(),
            h_cmd=self.h_d.copy(),
            hdot_cmd=np.zeros(6),
            ref_mm=self._ref_rest.copy(),
            vel_mm_s=np.zeros(6),
            force_ff_n=force_ff,
            saturated=self._rest_saturated,
            tared=self.tared,
            soft_dir=soft,
            k_soft_n_mm=ks,
            d_soft_n_s_mm=ds,
            soft_task_dir=s_task,
            k_soft_task_n_mm=kt,
        )

    def _warm_kernels(self) -> None:
        """Compile (or load from numba's cache) every kernel of the cycle now, with the argument
        types of the cycle: a first compilation inside the 1 kHz loop would stall it for seconds."""
        nb = self._nb
        J = self.kin.jacobian(np.zeros(6))
        z6 = np.zeros(6)
        out = np.empty((4, 6))
        P = np.array([1.0, 1.0, 0.5, 0.0, 0.0, 1.0, 1.0])
        nb.observer_step(z6, z6, z6, z6, z6, J, np.ones(6), z6, P, out, np.empty((6, 7)), np.empty((6, 6)))
        wk = np.empty(27)
        nb.wrench_maps(out[3], J, z6, wk)
        o = np.empty((5, 6))
        nb.setpoint_chain(wk[6:9], self._zero33, self._Q, np.zeros((3, 3)), np.zeros(3), z6, np.eye(3), np.zeros(3),
                          np.zeros((3, 6)), self.kin._pc, self.kin._bc, o, np.empty((6, 6)), self._len6)

    def _step_compiled(self, tel, dt_s: float, ell, h, iters: int, J, p1, p2) -> Cycle:
        """The sensorless cycle after FK through the _cycle_nb kernels: the same steps as
        :meth:`step` (observer, wrench, contact, tissue, allocation, compliance, G_r, IK)."""
        nb = self._nb
        F_e = self.observer.update(p1, p2, ell, dt_s, J)
        self._note_rest(ell, p1, p2)
        if self.tared:
            self.gravity_ff_n = self.observer.offset_now_n
        wk = np.empty(27)
        nb.wrench_maps(F_e, J, h, wk)
        w_ext = wk[0:6]
        wrench_world = wk[6:12]
        f_world = wk[6:9]
        f_p = wk[12:15]
        R = wk[18:27].reshape(3, 3)
        contact = self.detector.update(f_p, wk[15:18], dt_s) if self.tared else None
        dx, dy, dz = float(h[0] - self.h_d[0]), float(h[1] - self.h_d[1]), float(h[2] - self.h_d[2])
        depth = 0.0
        if contact is not None:
            normal_w = R @ contact.normal
            delta = np.array([dx, dy, dz])
            depth = max(0.0, -(dx * float(normal_w[0]) + dy * float(normal_w[1]) + dz * float(normal_w[2])))
            fx, fy, fz = float(f_p[0]), float(f_p[1]), float(f_p[2])
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
            k_d = self.tissue.stiffness_at(contact.point_mm, depth, (fx / fn, fy / fn, fz / fn))
            alloc = self.allocator.allocate(k_d, R @ contact.point_mm, normal_w, delta, f_world)
            k_inv_target = alloc.k_inv
            k_target, k_xyz = alloc.k_target, alloc.k_xyz
            realized = realized_stiffness(f_world, delta)
        else:
            k_inv_target = None
            k_target, k_xyz = math.nan, self._nan3
            realized = math.nan

        if self.board:
            return self._board_cycle(tel, dt_s, ell, h, iters, J, F_e, w_ext, wrench_world, contact, k_inv_target,
                                     k_target, k_xyz, R, depth, realized)
        comp = self.compliance
        Q = self._Q
        Q[0] = 0.0 if k_inv_target is None else 1.0
        smooth = comp.cfg.k_inv_time_constant_s > 0.0
        Q[1] = 1.0 if smooth else 0.0
        Q[2] = comp.alpha_for(dt_s) if smooth else 0.0
        Q[3] = comp.cfg.max_rate_mm_s * dt_s
        rm = self.refmodel
        Ad, Bd = rm._matrices(dt_s, rm.scheduled_omega(comp.k_inv) if rm.cfg.mode == "fast" else None)
        out = np.empty((5, 6))
        saturated = nb.setpoint_chain(self._compensated(f_world), self._zero33 if k_inv_target is None else k_inv_target,
                                      Q, comp.k_inv, comp.offset_mm, comp.h_d, Ad, Bd, self.refmodel.x, self.kin._pc,
                                      self.kin._bc, out, self._J_cmd, self._len6)
        force_ff = self._force_ff(F_e, self._J_cmd)
        return Cycle(
            **self._estimates(tel, h, iters, J, F_e, w_ext, wrench_world, contact, k_target, k_xyz, realized, depth),
            h_r=out[0],
            h_cmd=out[1],
            hdot_cmd=out[2],
            ref_mm=out[3],
            vel_mm_s=out[4],
            force_ff_n=force_ff,
            saturated=bool(saturated),
            tared=self.tared,
        )
