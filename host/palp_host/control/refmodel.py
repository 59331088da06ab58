"""The position reference model G_r = C/(s³ + A s² + B s + C) of seed 1's Eq. 5, per hand axis.

Design decision (docs/ARCHITECTURE.md, "Control split"): the *host's* reference model shapes
G_r. Each cycle the compliance reference H_r goes through G_r (all six axes, rotation included,
with A = 38, B = 410, C = 1400 by default: close to ω_n = 8 rad/s, ζ = 1, seed 1 Fig. 8) and
gives h_cmd and ḣ_cmd. The board's link servo is fast and stiff and only has to track
ℓ_ref = IK(h_cmd) with the velocity feed-forward J·ḣ_cmd; it is not what sets G_r. So the
closed loop H/H_r follows G_r as long as the board tracks well inside its own bandwidth.

The model is discretised exactly for a piecewise-constant input (zero-order hold): with the
controllable canonical state x = [y, ẏ, ÿ], x_{k+1} = A_d x_k + B_d u_k, A_d = e^{A_c T} and
B_d = ∫₀ᵀ e^{A_c τ} dτ B_c, both from one matrix exponential of the augmented 4×4 matrix.
The step dt comes from telemetry; (A_d, B_d) are cached per distinct dt so replay is bit-exact.

Render modes (``mode``). ``"paper"`` is Eq. 5 as above: the display's stiffness can change only as
fast as G_r moves the platform (ω_n = 8 rad/s). ``"fast"`` is a second-order model
G_f = ω²/(s² + 2ζω s + ω²) with ω = ``omega_rad_s`` (or scheduled below it, see below). Applied to
H_r − H_d = K⁻¹ f it renders the impedance f/Δ = K (1 + 2ζ s/ω + s²/ω²): the spring K plus a
virtual damping 2ζK/ω and a virtual mass K/ω², both passive, where the paper's third-order G_r
adds a jerk term K s³/C that is not. The fast model keeps the same three-row state so that one
kernel steps both: its third row is the commanded acceleration ÿ = ω²(u − y) − 2ζω ẏ at the
end of the step (exact, a linear map of the ZOH update), which the pipeline uses for its
feed-forward terms.

Scheduled ω (``mass_kg`` > 0). The display is an admittance: the force reading goes through
K⁻¹ (33 mm/N at 0.03 N/mm) and the model before the platform moves, and the masses that ride on
the force sensing (the model above the F/T sensor, the finger) close a loop through it whose gain
at their coupled resonance scales like K⁻¹ ω². So ω follows the applied stiffness:
ω = √(K/m_v), at most ``omega_rad_s``, where K = 1/‖K⁻¹‖∞ of the previous cycle's applied K⁻¹
(no contact: ω_max). The rendered impedance is then m_v s² + 2ζ√(K m_v) s + K: a constant
virtual mass m_v and a damping that scales with √K, as a haptic admittance controller's. ω is
rounded to a 2 % grid so that the ZOH matrices can be cached per (ω, dt) and replay stays
bit-exact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from palp_common.config import ConfigError, require_range

MODES = ("paper", "fast", "board")  # board: no model is stepped (control/board.py)
OMEGA_GRID_PER_E = 50.0  # scheduled ω is rounded to e^(n/50): steps of 2 %


@dataclass(frozen=True)
class RefModelConfig:
    """Coefficients of Eq. 5 (1/s, 1/s², 1/s³) for ``mode = "paper"``; ω (rad/s) and ζ of the
    second-order model for ``mode = "fast"``."""

    a: float = 38.0
    b: float = 410.0
    c: float = 1400.0
    mode: str = "paper"
    omega_rad_s: float = 40.0
    zeta: float = 1.0
    mass_kg: float = 0.0  # virtual mass m_v that schedules ω (fast mode); 0 = fixed ω

    def validate(self, where: str, prefix: str = "") -> None:
        """``prefix`` is prepended to the key names (``render_`` in ``[control]``)."""
        if self.mode not in MODES:
            raise ConfigError(f"{where}.{prefix}mode: {self.mode!r} is not one of {', '.join(MODES)}")
        for name in ("a", "b", "c"):
            require_range(where, name, getattr(self, name), 1e-9)
        # Routh–Hurwitz for s³ + A s² + B s + C: stable iff A, B, C > 0 and A·B > C
        if self.a * self.b <= self.c:
            raise ConfigError(f"{where}: reference model is unstable (needs a·b > c, got {self.a * self.b:g} <= {self.c:g})")
        # ω T well below π at any telemetry period the pipeline accepts (< 1 s) is not checkable
        # here; 500 rad/s keeps the fast model inside a 1 kHz loop's Nyquist band (3142 rad/s).
        require_range(where, f"{prefix}omega_rad_s", self.omega_rad_s, 0.1, 500.0)
        require_range(where, f"{prefix}zeta", self.zeta, 0.1, 10.0)
        require_range(where, f"{prefix}mass_kg", self.mass_kg, 0.0, 100.0)


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-12 Taylor series (small, well-scaled M).

    Used at set-up only (a handful of 4×4 matrices); accurate to ~1e-15 relative here.
    """
    norm = float(np.abs(M).sum(axis=1).max())
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0)
    A = M / (2.0**squarings)
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 13):
        term = term @ A / k
        E = E + term
    for _ in range(squarings):
        E = E @ E
    return E


def zoh_discretise(a: float, b: float, c: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d (3,3), B_d (3,)) of C/(s³+As²+Bs+C) for step dt_s, state [y, ẏ, ÿ]."""
    Ac = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-c, -b, -a]])
    Bc = np.array([0.0, 0.0, c])
    M = np.zeros((4, 4))
    M[:3, :3] = Ac * dt_s
    M[:3, 3] = Bc * dt_s
    E = expm(M)
    return E[:3, :3].copy(), E[:3, 3].copy()


def zoh_discretise_fast(omega_rad_s: float, zeta: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d (3,3), B_d (3,)) of ω²/(s² + 2ζω s + ω²) for step dt_s, state [y, ẏ, ÿ]; rows 0–1
    are the exact ZOH update of [y, ẏ], row 2 gives ÿ = ω²(u − y) − 2ζω ẏ at the end of the step
    (ÿ at the start does not enter: column 2 is zero)."""
    w2, d = omega_rad_s * omega_rad_s, 2.0 * zeta * omega_rad_s
    M = np.zeros((3, 3))
    M[:2, :2] = np.array([[0.0, 1.0], [-w2, -d]]) * dt_s
    M[1, 2] = w2 * dt_s
    E = expm(M)
    Ad = np.zeros((3, 3))
    Bd = np.zeros(3)
    Ad[:2, :2] = E[:2, :2]
    Bd[:2] = E[:2, 2]
    Ad[2, :2] = -w2 * Ad[0, :2] - d * Ad[1, :2]
    Bd[2] = w2 - w2 * Bd[0] - d * Bd[1]
    return Ad, Bd


class ReferenceModel:
    """G_r applied independently to each of the ``n`` axes; state is (3, n) = [y; ẏ; ÿ]."""

    def __init__(self, cfg: RefModelConfig | None = None, n: int = 6):
        self.cfg = cfg or RefModelConfig()
        self.n = n
        self.x = np.zeros((3, n))
        self._cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        self.omega_rad_s = self.cfg.omega_rad_s if self.cfg.mode == "fast" else math.nan
        """The fast model's ω in use (rad/s, after scheduling); NaN in paper mode."""

    def reset(self, y0: np.ndarray) -> None:
        """Rest at output y0 (n,): zero velocity and acceleration."""
        self.x[:] = 0.0
        self.x[0] = np.asarray(y0, dtype=float)

    def scheduled_omega(self, k_inv: np.ndarray | None) -> float:
        """ω (rad/s) for the applied K⁻¹ (3,3) mm/N: √(K/m_v) on a 2 % grid, at most omega_rad_s,
        at least 1 rad/s (see the module doc); omega_rad_s when not scheduled; NaN in paper mode."""
        cfg = self.cfg
        if cfg.mode != "fast":
            return math.nan
        if cfg.mass_kg <= 0.0 or k_inv is None:
            return cfg.omega_rad_s
        a_mm_n = float(np.abs(k_inv).sum(axis=1).max())
        if a_mm_n <= 0.0:
            return cfg.omega_rad_s
        w = math.sqrt(1e3 / (a_mm_n * cfg.mass_kg))  # K in N/m over m_v in kg
        if w >= cfg.omega_rad_s:
            return cfg.omega_rad_s
        return math.exp(round(math.log(max(w, 1.0)) * OMEGA_GRID_PER_E) / OMEGA_GRID_PER_E)

    def _matrices(self, dt_s: float, omega_rad_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(A_d, B_d) for dt_s; in fast mode for ``omega_rad_s`` (default: the configured ω)."""
        cfg = self.cfg
        fast = cfg.mode == "fast"
        w = (cfg.omega_rad_s if omega_rad_s is None else omega_rad_s) if fast else 0.0
        key = (dt_s, w)
        m = self._cache.get(key)
        if m is None:
            if not (dt_s > 0.0 and dt_s < 1.0):
                raise ValueError(f"reference model: time step must be in (0, 1) s, got {dt_s!r}")
            if len(self._cache) > 512:  # jittery dt from a real board: keep the cache bounded
                self._cache.clear()
            m = zoh_discretise_fast(w, cfg.zeta, dt_s) if fast else zoh_discretise(cfg.a, cfg.b, cfg.c, dt_s)
            self._cache[key] = m
        if fast:
            self.omega_rad_s = w
        return m

    def step(self, u: np.ndarray, dt_s: float, k_inv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Advance by dt_s with input u (n,) held; returns (y (n,), ẏ (n,)) at the end of the step.
        ``k_inv``: the applied K⁻¹ that schedules ω (fast mode with mass_kg > 0)."""
        Ad, Bd = self._matrices(dt_s, self.scheduled_omega(k_inv) if self.cfg.mode == "fast" else None)
        self.x = Ad @ self.x + Bd[:, None] * u
        return self.x[0].copy(), self.x[1].copy()

    @property
    def output(self) -> np.ndarray:
        return self.x[0].copy()

    @property
    def acceleration(self) -> np.ndarray:
        """The commanded acceleration ÿ (n,) at the end of the last step (mm/s², rad/s²)."""
        return self.x[2].copy()
