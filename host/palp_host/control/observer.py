"""External-load estimation: the sensorless per-link disturbance observer (seed 1 §III-B) and the
F/T-sensor path (seed 2). Both give F_e (6,) N per link and w_ext = −Jᵀ F_e (docs/ARCHITECTURE.md).

Sensorless. Per link, Eq. 4 reads F_g = p1·A1 − p2·A2 = m ℓ̈ + b ℓ̇ + F_e (F_e > 0 compresses the
link). The observer estimates F̂_e = Q(s)·[F_g − (m s² + b s) ℓ] with the first-order filter
Q = 1/(T_q s + 1). The ℓ̈ term is never formed: with v = ℓ̇,
    Q·m s v = (m/T_q)(v − Q v)
so F̂_e = Q[F_g − (b − m/T_q) v] − (m/T_q) v: one filter state per link, discretised exactly
(zero-order hold, α = e^{−dt/T_q}), with v the backward difference of the encoder ℓ.

``tare(J)`` (platform at rest, nobody touching) takes the current estimate as the zero: it holds
the platform's weight (and pressure-sensor offsets). Given J at the tare pose, the offset is kept
as a *wrench*, g_w = Jᵀ F̂ (about the hand origin), and mapped back through the current pose's J
each cycle, offset(h) = J(h)⁻ᵀ g_w. The weight is a constant world-frame force, and its moment
about the hand origin only changes with rotation, which stays position-controlled; so this is
exact under translation, where a per-link offset is not: kept per link, the weight of this rig's
0.3 kg platform would read as 0.16 N of push 10 mm below home and 0.54 N at 30 mm, and as 0.2 N
sideways 10 mm off-centre, enough to move the Eq. 9 contact point by millimetres. Without J the
offset is per link (sensor offsets only, or a fixed pose).

F/T. ``FTWrench`` turns the board's measured wrench (sensor frame = platform frame at the sensor
origin; the wrench the operator applies to the model) into the world-axis wrench about the hand
origin, generalised like Jᵀ F (torques conjugate to φ, θ, ψ), and F_e = −J⁻ᵀ w_ext.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from palp_common.config import ConfigError, require_range
from palp_common.rig import RigConfig
from palp_host.control.kinematics import (
    cartesian_to_generalised_torque,
    load_cycle_kernels,
    rotation_rpy,
    solve_transposed,
)
from palp_host.control.lowpass import FirstOrderLowPass

KPA_MM2_TO_N = 1e-3  # 1 kPa · 1 mm² = 1e3 Pa · 1e-6 m² = 1e-3 N
KG_MM_S2_TO_N = 1e-3  # 1 kg · mm/s² = 1e-3 N


@dataclass(frozen=True)
class ObserverConfig:
    """Link model of Eq. 4 and the observer filter.

    mass_kg: equivalent mass per cylinder m (platform + model share + piston), kg.
    viscous_n_s_per_mm: viscous coefficient b, N·s/mm.
    filter_time_constant_s: T_q of Q = 1/(T_q s + 1), s.
    """

    mass_kg: float = 0.1  # nominal: the 0.3 kg platform + model reflected onto a link along z (M / (JᵀJ)_zz)
    viscous_n_s_per_mm: float = 0.0005
    filter_time_constant_s: float = 0.01

    def validate(self, where: str) -> None:
        require_range(where, "mass_kg", self.mass_kg, 0.0, 100.0)
        require_range(where, "viscous_n_s_per_mm", self.viscous_n_s_per_mm, 0.0, 10.0)
        require_range(where, "filter_time_constant_s", self.filter_time_constant_s, 1e-4, 10.0)


@dataclass(frozen=True)
class FTConfig:
    """Where the F/T sensor sits: its origin in the platform frame (mm); axes = platform axes.

    filter_time_constant_s: first-order low-pass on the sensor wrench (0 = none). Sensor noise
    moves the Eq. 9 line by σ_τ/|f| (0.5 N·mm at 1 N is 0.5 mm); 5 ms cuts that ~3× at a lag
    well inside G_r's.
    """

    sensor_origin_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    filter_time_constant_s: float = 0.005

    def validate(self, where: str) -> None:
        if len(self.sensor_origin_mm) != 3:
            raise ConfigError(f"{where}.sensor_origin_mm: expected [x, y, z] mm")
        require_range(where, "filter_time_constant_s", self.filter_time_constant_s, 0.0, 10.0)


def link_force_n(p1_kpa: np.ndarray, p2_kpa: np.ndarray, a1_mm2: float, a2_mm2: float) -> np.ndarray:
    """F_g = p1·A1 − p2·A2 (N) per link, Eq. 4's left side."""
    return (np.asarray(p1_kpa, dtype=float) * a1_mm2 - np.asarray(p2_kpa, dtype=float) * a2_mm2) * KPA_MM2_TO_N


def wrench_from_link_loads(J: np.ndarray, F_e: np.ndarray) -> np.ndarray:
    """w_ext = −Jᵀ F_e (N; N·mm per rad of φ, θ, ψ): Eq. 1 with ARCHITECTURE.md's sign."""
    return -(J.T @ F_e)


class DisturbanceObserver:
    """Sensorless per-link external load estimate (6 links). Deterministic; no clock inside.

    ``calibration`` (a :class:`palp_host.control.calibration.ObserverCalibration`): the rig
    unit's own model (sensor zeros and gains, areas, friction, mass, filtered link speed) instead
    of the drawing's; None keeps the nominal observer above exactly.
    """

    def __init__(self, rig: RigConfig, cfg: ObserverConfig | None = None, calibration=None):
        self.cfg = cfg or ObserverConfig()
        self.calibration = calibration
        self._vf = np.zeros(6)  # filtered link speed (calibrated model), mm/s
        if calibration is not None:
            self._init_calibrated(calibration)
        self.a1_mm2 = rig.cylinder.head_area_mm2
        self.a2_mm2 = rig.cylinder.rod_area_mm2
        self.m_n_s2_per_mm = self.cfg.mass_kg * KG_MM_S2_TO_N  # m in N per (mm/s²)
        self.b = self.cfg.viscous_n_s_per_mm
        self._z = np.zeros(6)  # filter state Q[F_g − (b − m/T_q) v]
        self._ell_prev: np.ndarray | None = None
        self.offset_n = np.zeros(6)
        self.offset_now_n = self.offset_n
        self._tare_wrench: np.ndarray | None = None
        self.raw_n = np.zeros(6)  # last untared estimate
        self._alpha_dt = math.nan
        self._alpha = 0.0
        self._ku = 0.0
        self._ky = 0.0
        self._nb = load_cycle_kernels()
        if self._nb is not None:
            self._P = np.array([self.a1_mm2, self.a2_mm2, 0.0, 0.0, 0.0, 0.0, 0.0])
            self._work = np.empty((6, 7))
            self._JT = np.empty((6, 6))
            self._zeros = np.zeros(6)

    def _init_calibrated(self, cal) -> None:
        c = cal
        k1 = np.asarray(c.head_area_mm2, float) / np.asarray(c.p1_gain, float) * KPA_MM2_TO_N
        k2 = np.asarray(c.rod_area_mm2, float) / np.asarray(c.p2_gain, float) * KPA_MM2_TO_N
        self._C = np.zeros((9, 6))
        C = self._C
        C[0], C[1], C[2], C[3] = k1, c.p1_offset_kpa, k2, c.p2_offset_kpa
        C[4], C[5], C[6] = c.link_offset_n, c.coulomb_n, c.stribeck_n
        self._cal_m = np.asarray(c.mass_kg, float) * KG_MM_S2_TO_N
        self._cal_b = np.asarray(c.viscous_n_s_per_mm, float)
        self._S = np.array([0.0, 0.0, 0.0, 1.0 / c.friction_velocity_mm_s, 1.0 / c.stribeck_velocity_mm_s, 0.0, 0.0])
        self._S_dt = math.nan

    def _cal_coefficients(self, dt_s: float) -> None:
        if dt_s == self._S_dt:
            return
        if not dt_s > 0.0:
            raise ValueError(f"observer: time step must be > 0 s, got {dt_s!r}")
        Tq = self.cfg.filter_time_constant_s
        alpha = math.exp(-dt_s / Tq)
        S = self._S
        S[0], S[1], S[2] = alpha, math.exp(-dt_s / self.calibration.velocity_filter_s), 1.0 / dt_s
        m_over_T = self._cal_m / Tq
        self._C[7] = (1.0 - alpha) * (self._cal_b - m_over_T)
        self._C[8] = m_over_T
        self._S_dt = dt_s

    def _update_calibrated(self, p1_kpa, p2_kpa, ell: np.ndarray, dt_s: float, J) -> np.ndarray:
        """update() with the calibrated model: compiled when numba and J are at hand, else the
        same element-wise maths in numpy (the reference)."""
        has_prev = self._ell_prev is not None
        if has_prev:
            self._cal_coefficients(dt_s)
        p1 = np.asarray(p1_kpa, dtype=float)
        p2 = np.asarray(p2_kpa, dtype=float)
        S, C = self._S, self._C
        S[5] = 1.0 if has_prev else 0.0
        has_tare = self._tare_wrench is not None and J is not None
        S[6] = 1.0 if has_tare else 0.0
        if self._nb is not None and J is not None:
            out = np.empty((5, 6))
            ok = self._nb.observer_step_calibrated(p1, p2, ell, self._ell_prev if has_prev else ell, self._z,
                                                   self._vf, J, self._tare_wrench if has_tare else self._zeros,
                                                   self.offset_n, C, S, out, self._work, self._JT)
            if not ok:
                raise np.linalg.LinAlgError("Singular matrix")
            self._z, self.raw_n, self._vf = out[0], out[1], out[4]
            self.offset_now_n = out[2] if has_tare else self.offset_n
            self._ell_prev = ell
            return out[3]
        fg = (p1 - C[1]) * C[0] - (p2 - C[3]) * C[2] - C[4]
        if has_prev:
            alpha, beta = S[0], S[1]
            v = beta * self._vf + (1.0 - beta) * ((ell - self._ell_prev) * S[2])
            th = np.tanh(v * S[3])
            x = v * S[4]
            fr = C[5] * th + C[6] * th * np.exp(-x * x)
            self._z = alpha * self._z + (1.0 - alpha) * (fg - fr) - C[7] * v
            self.raw_n = self._z - C[8] * v
            self._vf = v
        else:
            self._z = fg
            self.raw_n = fg
            self._vf = np.zeros(6)
        self._ell_prev = ell
        self.offset_now_n = np.linalg.solve(J.T, self._tare_wrench) if has_tare else self.offset_n
        return self.raw_n - self.offset_now_n

    @property
    def link_speed_mm_s(self) -> np.ndarray:
        """The calibrated model's filtered link speed (6,) mm/s (zeros for the nominal observer)."""
        return self._vf

    def reset(self) -> None:
        """Forget the filter state and the previous ℓ (keeps the tare offset)."""
        self._vf = np.zeros(6)
        self._z = np.zeros(6)
        self._ell_prev = None
        self.raw_n = np.zeros(6)

    def update(self, p1_kpa, p2_kpa, ell_mm, dt_s: float, J: np.ndarray | None = None) -> np.ndarray:
        """One observer step; returns the tared F_e (6,) N (positive compresses the link).

        J: the Jacobian at the current pose, needed to map a wrench tare (see :meth:`tare`).
        ``offset_now_n`` holds the offset subtracted this cycle: the links' static load, i.e.
        the gravity feed-forward at this pose.
        """
        ell = np.asarray(ell_mm, dtype=float)
        if self.calibration is not None:
            return self._update_calibrated(p1_kpa, p2_kpa, ell, dt_s, J)
        if self._nb is not None and J is not None:
            return self._update_compiled(p1_kpa, p2_kpa, ell, dt_s, J)
        F_g = link_force_n(p1_kpa, p2_kpa, self.a1_mm2, self.a2_mm2)
        if self._ell_prev is None:
            # first sample: start the filter at the static estimate instead of ramping from 0
            self._z = F_g
            self.raw_n = F_g
        else:
            if dt_s != self._alpha_dt:
                if not dt_s > 0.0:
                    raise ValueError(f"observer: time step must be > 0 s, got {dt_s!r}")
                Tq = self.cfg.filter_time_constant_s
                self._alpha = math.exp(-dt_s / Tq)
                self._alpha_dt = dt_s
                m_over_T = self.m_n_s2_per_mm / Tq
                # v = Δℓ/dt enters u with −(b − m/T_q) and the output with −m/T_q
                self._ku = (1.0 - self._alpha) * (self.b - m_over_T) / dt_s
                self._ky = m_over_T / dt_s
            dl = ell - self._ell_prev
            self._z = self._alpha * self._z + (1.0 - self._alpha) * F_g - self._ku * dl
            self.raw_n = self._z - self._ky * dl
        self._ell_prev = ell
        if J is None or self._tare_wrench is None:
            self.offset_now_n = self.offset_n
        else:
            self.offset_now_n = np.linalg.solve(J.T, self._tare_wrench)
        return self.raw_n - self.offset_now_n

    def _coefficients(self, dt_s: float) -> None:
        if dt_s != self._alpha_dt:
            if not dt_s > 0.0:
                raise ValueError(f"observer: time step must be > 0 s, got {dt_s!r}")
            Tq = self.cfg.filter_time_constant_s
            self._alpha = math.exp(-dt_s / Tq)
            self._alpha_dt = dt_s
            m_over_T = self.m_n_s2_per_mm / Tq
            self._ku = (1.0 - self._alpha) * (self.b - m_over_T) / dt_s
            self._ky = m_over_T / dt_s

    def _update_compiled(self, p1_kpa, p2_kpa, ell: np.ndarray, dt_s: float, J: np.ndarray) -> np.ndarray:
        """update() in one compiled call (_cycle_nb.observer_step: the same element-wise maths)."""
        has_prev = self._ell_prev is not None
        if has_prev:
            self._coefficients(dt_s)
        P = self._P
        P[2], P[3], P[4] = self._alpha, self._ku, self._ky
        P[5] = 1.0 if has_prev else 0.0
        has_tare = self._tare_wrench is not None
        P[6] = 1.0 if has_tare else 0.0
        out = np.empty((4, 6))
        ok = self._nb.observer_step(np.asarray(p1_kpa, dtype=float), np.asarray(p2_kpa, dtype=float), ell,
                                    self._ell_prev if has_prev else ell, self._z, J,
                                    self._tare_wrench if has_tare else self._zeros, self.offset_n, P, out,
                                    self._work, self._JT)
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        self._z = out[0]
        self.raw_n = out[1]
        self.offset_now_n = out[2] if has_tare else self.offset_n
        self._ell_prev = ell
        return out[3]

    def tare(self, J: np.ndarray | None = None, estimate_n: np.ndarray | None = None) -> np.ndarray:
        """Take the current (untared) estimate as the zero: weight and offsets (see module doc).

        J: the Jacobian at the current pose (keeps the offset as a wrench), or None (per link).
        estimate_n: the untared estimate to zero instead of the current one (the mean over a
        window at rest: a single sample carries the sensors' noise into every later reading).
        Returns the per-link offset (N) at the current pose.
        """
        raw = self.raw_n if estimate_n is None else np.asarray(estimate_n, dtype=float)
        self.offset_n = raw.copy()
        self.offset_now_n = self.offset_n
        self._tare_wrench = None if J is None else J.T @ raw
        return self.offset_n.copy()


class FTWrench:
    """The F/T path (seed 2): measured sensor wrench → w_ext at the hand origin, world axes."""

    def __init__(self, cfg: FTConfig | None = None):
        self.cfg = cfg or FTConfig()
        self.origin_mm = np.asarray(self.cfg.sensor_origin_mm, dtype=float)
        self.offset = np.zeros(6)  # sensor-frame tare
        self.last_sensor = np.zeros(6)
        self._filter = FirstOrderLowPass(self.cfg.filter_time_constant_s, "F/T wrench filter")

    def world_wrench(self, wrench_sensor, h: np.ndarray) -> np.ndarray:
        """Cartesian [f (N), τ about x, y, z (N·mm)] about the hand origin, world axes."""
        w = np.asarray(wrench_sensor, dtype=float)
        if w.shape != (6,):
            raise ValueError(f"F/T wrench must have 6 elements [Fx, Fy, Fz, Tx, Ty, Tz], got shape {w.shape}")
        self.last_sensor = w
        w = w - self.offset
        R = rotation_rpy(float(h[3]), float(h[4]), float(h[5]))
        f = R @ w[:3]
        # moment about the hand origin: the sensor's own moment plus (sensor origin) × force
        tau = R @ w[3:] + np.cross(R @ self.origin_mm, f)
        return np.concatenate((f, tau))

    def update(self, wrench_sensor, h: np.ndarray, J: np.ndarray, dt_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(F_e (6,) N, w_ext (6,) generalised like Jᵀ F) from the sensor wrench at pose h.

        With dt_s, the sensor wrench first goes through the configured low-pass (exact
        first-order, state in the sensor frame); without it, the raw wrench is used.
        """
        w = np.asarray(wrench_sensor, dtype=float)
        if dt_s is not None:
            w = self._filter.update(w, dt_s)
        wc = self.world_wrench(w, h)
        w_ext = np.concatenate((wc[:3], cartesian_to_generalised_torque(wc[3:], h)))
        F_e = -solve_transposed(J, w_ext)
        return F_e, w_ext

    def reset(self) -> None:
        self._filter.reset()

    def tare(self) -> np.ndarray:
        """Zero the sensor at the last reading (nobody touching); returns the sensor-frame offset."""
        self.offset = self.last_sensor.copy()
        return self.offset.copy()
