"""Pneumatics: ISO 6358 orifice flow, polytropic chambers, the two valve models; cylinder friction.

Scalar float functions (6 cylinders are faster in plain floats than in numpy). Pressures here are
ABSOLUTE kPa, volumes mm³, mass flow kg/s, time s.
"""
from __future__ import annotations

import math

RHO_ANR_KG_M3 = 1.185
"""Air density at ISO 8778 standard reference atmosphere (20 °C, 100 kPa, 65 % RH), kg/m³."""
T_ANR_K = 293.15
R_AIR_J_KG_K = 287.05

_C_UNITS = 1e-8 * 1e3  # dm³/(s·bar) -> m³/(s·Pa), times kPa -> Pa for p_up


def flow_coefficient(conductance_dm3_s_bar: float, temperature_k: float) -> float:
    """k such that choked mass flow = k · C-fraction · p_up_kpa (kg/s); ISO 6358 q = C·p·ρ0·√(T0/T)."""
    return conductance_dm3_s_bar * _C_UNITS * RHO_ANR_KG_M3 * math.sqrt(T_ANR_K / temperature_k)


def pressure_gain(n: float, temperature_k: float) -> float:
    """g such that dp/dt [kPa/s] = g · ṁ [kg/s] / V [mm³] for the polytropic chamber (n·R·T/V·ṁ)."""
    return n * R_AIR_J_KG_K * temperature_k * 1e6  # Pa/s -> kPa/s (1e-3), mm³ -> m³ (1e9)


class Orifice:
    """ISO 6358 flow through a metering edge, with a laminar region near r = 1 (ISO 6358-1:2013).

    ``flow(k, p_a, p_b)`` gives mass flow a→b (negative when b→a) for an edge whose choked flow is
    ``k · p_up`` and its derivatives with respect to p_a and p_b (for the linearly implicit update).
    """

    __slots__ = ("b", "r_lam", "phi_lam", "slope_lam")

    def __init__(self, critical_ratio: float, laminar_ratio: float):
        self.b = critical_ratio
        self.r_lam = laminar_ratio
        x = (laminar_ratio - critical_ratio) / (1.0 - critical_ratio)
        self.phi_lam = math.sqrt(1.0 - x * x)
        self.slope_lam = self.phi_lam / (1.0 - laminar_ratio)

    def phi(self, r: float) -> tuple[float, float]:
        """Flow function φ(r) and dφ/dr for r = p_down/p_up in [0, 1]."""
        b = self.b
        if r <= b:
            return 1.0, 0.0
        if r >= self.r_lam:
            return self.slope_lam * (1.0 - r), -self.slope_lam
        x = (r - b) / (1.0 - b)
        s = math.sqrt(1.0 - x * x)
        return s, -x / ((1.0 - b) * s)

    def flow(self, k: float, p_a: float, p_b: float) -> tuple[float, float, float]:
        """(ṁ a→b kg/s, ∂ṁ/∂p_a, ∂ṁ/∂p_b) for choked-flow coefficient k (kg/(s·kPa))."""
        if k <= 0.0:
            return 0.0, 0.0, 0.0
        if p_a >= p_b:
            r = p_b / p_a
            ph, dph = self.phi(r)
            # ṁ = k·p_a·φ(p_b/p_a)
            return k * p_a * ph, k * (ph - r * dph), k * dph
        r = p_a / p_b
        ph, dph = self.phi(r)
        return -k * p_b * ph, -k * dph, -k * (ph - r * dph)


def chamber_flow(k_in: float, k_out: float, p_sup: float, p: float, p_exh: float,
                 b: float, r_lam: float, slope_lam: float) -> tuple[float, float]:
    """Net mass flow into a chamber at p through an inlet edge from p_sup and an outlet edge to
    p_exh (ISO 6358, laminar near r = 1), and its derivative with respect to p.

    The same maths as :class:`Orifice` written flat, because it runs 12 times per sub-step.
    Either edge reverses when the pressures do (a chamber compressed above supply blows back).
    """
    m = 0.0
    dm = 0.0
    if k_in > 0.0:
        if p_sup >= p:
            r = p / p_sup
            if r <= b:
                m = k_in * p_sup
            elif r >= r_lam:
                m = k_in * p_sup * slope_lam * (1.0 - r)
                dm = -k_in * slope_lam
            else:
                x = (r - b) / (1.0 - b)
                s = math.sqrt(1.0 - x * x)
                m = k_in * p_sup * s
                dm = -k_in * x / ((1.0 - b) * s)
        else:  # blow-back into the supply: chamber upstream
            r = p_sup / p
            if r <= b:
                m, dm = -k_in * p, -k_in
            elif r >= r_lam:
                ph = slope_lam * (1.0 - r)
                m = -k_in * p * ph
                dm = -k_in * (ph + r * slope_lam)
            else:
                x = (r - b) / (1.0 - b)
                s = math.sqrt(1.0 - x * x)
                m = -k_in * p * s
                dm = -k_in * (s + r * x / ((1.0 - b) * s))
    if k_out > 0.0:
        if p >= p_exh:
            r = p_exh / p
            if r <= b:
                m -= k_out * p
                dm -= k_out
            elif r >= r_lam:
                ph = slope_lam * (1.0 - r)
                m -= k_out * p * ph
                dm -= k_out * (ph + r * slope_lam)
            else:
                x = (r - b) / (1.0 - b)
                s = math.sqrt(1.0 - x * x)
                m -= k_out * p * s
                dm -= k_out * (s + r * x / ((1.0 - b) * s))
        else:  # below ambient: air is drawn in through the exhaust
            r = p / p_exh
            if r <= b:
                m += k_out * p_exh
            elif r >= r_lam:
                m += k_out * p_exh * slope_lam * (1.0 - r)
                dm -= k_out * slope_lam
            else:
                x = (r - b) / (1.0 - b)
                s = math.sqrt(1.0 - x * x)
                m += k_out * p_exh * s
                dm -= k_out * x / ((1.0 - b) * s)
    return m, dm


def friction_n(v_mm_s: float, coulomb_n: float, viscous_n_s_per_mm: float, stribeck_n: float,
               stribeck_velocity_mm_s: float, inv_reg_mm_s: float) -> float:
    """Cylinder friction force (N) opposing piston velocity v: Coulomb regularized by tanh(v/v_reg)
    (1/v_reg given), plus viscous, plus an optional Stribeck excess fs·exp(−(v/v_s)²)."""
    th = math.tanh(v_mm_s * inv_reg_mm_s)
    f = coulomb_n * th + viscous_n_s_per_mm * v_mm_s
    if stribeck_n > 0.0:
        x = v_mm_s / stribeck_velocity_mm_s
        f += stribeck_n * math.exp(-x * x) * th
    return f
