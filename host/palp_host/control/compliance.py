"""Compliance: H_r = H_d + K⁻¹ f (translation only; seed 1 Fig. 3, seed 2 Fig. 6).

Rotation stays position-controlled (K⁻¹ = 0 there), so H_r's φ, θ, ψ are H_d's.

Smoothness. K⁻¹ jumps when the contact point moves onto a lump, when the target stiffness
changes, and when contact starts or ends (K⁻¹ → 0). A jump in K⁻¹ f is a jump in the position
reference, which the operator feels as a knock. So (1) the applied K⁻¹ follows its target
through a first-order filter with time constant ``k_inv_time_constant_s`` (exact, α = e^{−dt/τ}),
and (2) the offset K⁻¹ f is rate-limited to ``max_rate_mm_s`` and clamped to ``max_offset_mm``
(default 35 mm: the z range from home to the soft stroke limit is ~37 mm, and seed 2's 1 N at
0.03 N/mm needs 33 mm; beyond the stroke the link references are clipped and flagged anyway). Both are far faster than
G_r (≈ 8 rad/s), so they do not change what the operator feels in steady state.

The realized stiffness for logs (seed 1 Fig. 11) is |f_t| / |Δ| with Δ = H − H_d (translation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from palp_common.config import ConfigError, require_range


@dataclass(frozen=True)
class ComplianceConfig:
    home_mm_rad: list[float] = field(default_factory=lambda: [0.0] * 6)  # H_d
    k_inv_time_constant_s: float = 0.02
    max_rate_mm_s: float = 200.0
    max_offset_mm: float = 35.0

    def validate(self, where: str) -> None:
        if len(self.home_mm_rad) != 6:
            raise ConfigError(f"{where}.home_mm_rad: expected 6 numbers [x, y, z, φ, θ, ψ] (mm, rad)")
        require_range(where, "k_inv_time_constant_s", self.k_inv_time_constant_s, 0.0, 10.0)
        require_range(where, "max_rate_mm_s", self.max_rate_mm_s, 1e-3, 1e4)
        require_range(where, "max_offset_mm", self.max_offset_mm, 0.0, 500.0)


def realized_stiffness(force_n: np.ndarray, delta_mm: np.ndarray, eps_mm: float = 1e-3) -> float:
    """|f_t| / |Δ| (N/mm); NaN when |Δ| < eps_mm (no displacement: undefined, not infinite)."""
    d = math.sqrt(float(delta_mm @ delta_mm))
    if d < eps_mm:
        return math.nan
    return math.sqrt(float(force_n @ force_n)) / d


class Compliance:
    """Stateful H_r generator: smoothed K⁻¹, rate-limited offset. Deterministic."""

    def __init__(self, cfg: ComplianceConfig | None = None):
        self.cfg = cfg or ComplianceConfig()
        self.h_d = np.asarray(self.cfg.home_mm_rad, dtype=float).copy()
        self.k_inv = np.zeros((3, 3))  # applied (smoothed) K⁻¹, mm/N
        self.offset_mm = np.zeros(3)
        self._alpha_dt = math.nan
        self._alpha = 0.0
        self._zero = np.zeros((3, 3))

    def reset(self, h_d: np.ndarray | None = None) -> None:
        if h_d is not None:
            self.h_d = np.asarray(h_d, dtype=float).copy()
        self.k_inv[:] = 0.0
        self.offset_mm[:] = 0.0

    def alpha_for(self, dt_s: float) -> float:
        """The K⁻¹ filter's e^{−dt/τ} (cached per dt, as update() does)."""
        if dt_s != self._alpha_dt:
            self._alpha = math.exp(-dt_s / self.cfg.k_inv_time_constant_s)
            self._alpha_dt = dt_s
        return self._alpha

    def filter_k_inv(self, target: np.ndarray, dt_s: float) -> np.ndarray:
        """One step of the applied K⁻¹ towards ``target`` (3,3) mm/N through the first-order
        filter (a jump with ``k_inv_time_constant_s`` = 0); returns the new applied K⁻¹."""
        if self.cfg.k_inv_time_constant_s > 0.0:
            self.k_inv = target + self.alpha_for(dt_s) * (self.k_inv - target)
        else:
            self.k_inv = np.array(target, dtype=float)
        return self.k_inv

    def update(self, force_n: np.ndarray, k_inv_target: np.ndarray | None, dt_s: float) -> np.ndarray:
        """H_r (6,) for force f_t (3,) N world axes and target K⁻¹ (3,3) mm/N (None: no contact → 0)."""
        cfg = self.cfg
        self.filter_k_inv(self._zero if k_inv_target is None else k_inv_target, dt_s)
        want = self.k_inv @ force_n
        step = want - self.offset_mm
        n = math.sqrt(float(step @ step))
        lim = cfg.max_rate_mm_s * dt_s
        if n > lim:
            step = step * (lim / n)
        off = self.offset_mm + step
        m = math.sqrt(float(off @ off))
        if m > cfg.max_offset_mm:
            off = off * (cfg.max_offset_mm / m)
        self.offset_mm = off
        h_r = self.h_d.copy()
        h_r[:3] += off
        return h_r
