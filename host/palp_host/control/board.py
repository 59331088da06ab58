"""The board render mode's maths: one soft direction for the board's link servo.

In ``render_mode = "board"`` the host does not move the platform to Δ = K⁻¹f (the admittance of
the paper and fast modes). It holds the link reference at the rest pose IK(H_d) and tells the
board, with every SETPOINT6, one unit vector û in link space and a stiffness and damping along
it; the board's servo holds its own stiff gain kp across û and renders k_soft, d_soft along û
at its tick rate (no integral along û). The finger then meets the stiffness the moment it is
over the lump, without the platform having to move first (docs/RENDERING.md, "Board mode").

Pure functions on arrays; units in the names (mm, N, s; link space: mm of piston, N).

The soft task direction s (a translation, world axes) and its stiffness K come from the cycle's
applied compliance K⁻¹ (3×3, mm/N, the allocator's output through the K⁻¹ filter):

- with the contact normal n (outward, world axes) given: s = K⁻¹n / |K⁻¹n| and
  K = nᵀK⁻¹n / |K⁻¹n|², the direction the admittance would move the platform under a push along
  the normal and the stiffness that gives the same displacement. Where n is an eigenvector of
  K⁻¹ (the normal-aligned allocation, K⁻¹ = nnᵀ/K_d + (I − nnᵀ)/K_t, and eq16 with K_x = K_y =
  K_z) this is s = n, K = K_d exactly; it is the dominant eigenvector with K = 1/λ_max whenever
  K_d < K_t. Unlike the dominant eigenvector it stays the normal when K_d > K_t (seed 1's
  0.5–1.0 N/mm against K_t = 0.5) and it is defined when λ_max is degenerate (eq16's
  K_x = K_y < K_z makes the whole x–y plane dominant, perpendicular to a push along z);
- without a normal: the dominant eigenvector and K = 1/λ_max.

s is oriented outward (s·n ≥ 0; without n, s_z ≥ 0, then the first non-zero component > 0) so
that the same K⁻¹ always gives the same û, bit for bit.

Link space, with J = dℓ/dh at the current pose (as the pipeline uses it): a task displacement
δ·s is the link displacement δ·u, u = J·[s, 0, 0, 0]. A link-space stiffness k along û = u/|u|
gives the link force k (ûᵀ δu) û = k δ |u| û, whose task force along s is sᵀJᵀ(k δ |u| û) =
k |u|² δ. So k_soft = K / |u|² renders K along s, and likewise d_soft = b / |u|² renders the task
damping b. Across û the board's kp keeps the platform (and its orientation) where it is.

The load along û. The board's servo keeps what its integral holds when û is set, but the share of
the static load (the platform's weight) its proportional term carried along û, kp·ûᵀe with
e = ℓ_ref − ℓ, is gone: at 0.03 N/mm a 0.4 mm settling error (0.7 N) would drop the platform
by 23 mm. ``hold_load_n`` sends that share as force feed-forward along û from the first soft
cycle on, and integrates the error along û into it while no contact is reported (a host-side
integral along û, gated off while the finger presses), so the untouched platform rests at H_d.
"""
from __future__ import annotations

import math

import numpy as np

TINY_MM_N = 1e-12  # a compliance below this (mm/N) is none: no soft direction


def soft_task_direction(k_inv_mm_n: np.ndarray, normal_world: np.ndarray | None = None
                        ) -> tuple[np.ndarray, float] | None:
    """(s (3,) unit, K N/mm) of the applied compliance ``k_inv_mm_n`` (3×3, symmetric, mm/N), see
    the module doc; None when the compliance is zero (no soft direction to render)."""
    C = np.asarray(k_inv_mm_n, dtype=float)
    if normal_world is not None:
        n = np.asarray(normal_world, dtype=float)
        nn = math.sqrt(float(n @ n))
        if nn > 0.0:
            n = n / nn
            v = C @ n
            vv = float(v @ v)
            if vv > TINY_MM_N * TINY_MM_N:
                along = float(n @ v)
                if along > 0.0:
                    norm = math.sqrt(vv)
                    return v / norm, along / vv
    w, V = np.linalg.eigh(0.5 * (C + C.T))
    lam = float(w[-1])
    if not lam > TINY_MM_N:
        return None
    s = V[:, -1].copy()
    ref = None if normal_world is None else float(s @ np.asarray(normal_world, dtype=float))
    if ref is None or ref == 0.0:
        nz = np.flatnonzero(s)
        ref = float(s[2]) if s[2] != 0.0 else float(s[nz[0]])
    if ref < 0.0:
        s = -s
    return s, 1.0 / lam


def task_damping_n_s_mm(k_n_mm: float, mass_kg: float, zeta: float) -> float:
    """b = 2ζ√(K m) (N·s/mm) for a task stiffness K (N/mm) and a mass m (kg): ζ of the
    mass-spring the finger meets along s (K in N/m is 1e3 K; b in N·s/m is 1e3 times N·s/mm)."""
    return 2.0 * zeta * math.sqrt(1e3 * k_n_mm * mass_kg) * 1e-3


def link_soft_direction(J: np.ndarray, s: np.ndarray, k_task_n_mm: float, b_task_n_s_mm: float,
                        u: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
    """(û (6,), k_soft N/mm, d_soft N·s/mm) in link space for the task direction s (3,), stiffness
    K and damping b along it, with J (6×6, dℓ/dh) at the current pose: u = J·[s, 0, 0, 0],
    û = u/|u|, k_soft = K/|u|², d_soft = b/|u|². ``u``: the link direction to use instead of
    J·s (``secant_link_direction``)."""
    if u is None:
        u = np.asarray(J, dtype=float)[:, :3] @ np.asarray(s, dtype=float)
    uu = float(u @ u)
    if not uu > 0.0:
        raise ValueError("soft direction: J·s is zero (a singular pose)")
    return u / math.sqrt(uu), k_task_n_mm / uu, b_task_n_s_mm / uu


def task_stiffness_along(u: np.ndarray, k_soft_n_mm: float) -> float:
    """The task stiffness (N/mm) along s that a link-space stiffness k_soft along û renders, with u
    the link direction of s (J·s, or the secant): k_soft·|u|², the inverse of link_soft_direction
    (with the secant exactly the spring's energy ½Kδ² along the line from the rest pose)."""
    u = np.asarray(u, dtype=float)
    return k_soft_n_mm * float(u @ u)


def hold_load_n(load_n: np.ndarray | None, u_hat: np.ndarray, e_mm: np.ndarray, kp_n_mm: float,
                ki_dt_n_mm: float, free: bool) -> np.ndarray:
    """The force feed-forward (6,) N along the soft direction that holds the static load: on the
    first soft cycle (``load_n`` None) kp·û(ûᵀe), the share the stiff servo's proportional term
    carried; then, while ``free`` (no contact), + ki·dt·û(ûᵀe). e = ℓ_ref − ℓ (mm). Only the
    component along the current û is updated; across it the board's own integral acts."""
    u = np.asarray(u_hat, dtype=float)
    p = float(u @ np.asarray(e_mm, dtype=float))
    if load_n is None:
        return u * (kp_n_mm * p)
    if not free:
        return load_n
    return load_n + u * (ki_dt_n_mm * p)


def cross_hold_n(hold_n: np.ndarray | None, u_hat: np.ndarray, e_mm: np.ndarray, gain_n_mm: float,
                 limit_n: float) -> np.ndarray:
    """The host's integral across the soft direction (6,) N, force feed-forward: hold + gain·(I − ûûᵀ)e
    with e = ℓ_ref − ℓ (mm) and gain = kp·dt/τ (N/mm), its part along the current û removed (along û
    the finger must meet the spring alone) and each link clamped to ±``limit_n``. Across û the
    board's own servo is kp = 0.6 N/mm a link with a 1.2 s integral: under a 1 N push at seed 1's
    point it yields 0.7 mm across the push and 8 % more along it, 15 % off the rendered stiffness;
    this integral takes that yield back within τ."""
    u = np.asarray(u_hat, dtype=float)
    e = np.asarray(e_mm, dtype=float)
    h = np.zeros(6) if hold_n is None else np.asarray(hold_n, dtype=float)
    h = h + gain_n_mm * (e - u * float(u @ e))
    h = h - u * float(u @ h)
    return np.clip(h, -limit_n, limit_n)


def secant_link_direction(ik, h_d: np.ndarray, ell_rest_mm: np.ndarray, s: np.ndarray, delta_mm: np.ndarray,
                          min_mm: float) -> np.ndarray:
    """u = (IK(H_d + δ s) − IK(H_d)) / δ (6,) with δ = sᵀΔ (the platform's displacement along s,
    at least ``min_mm`` in magnitude, inward when zero): the link direction of the whole way from
    the rest pose along s, where J(h)·s is its tangent at the current pose. The board's error
    ℓ_ref − ℓ is then along û for a platform on the line, where the tangent leaves a second-order
    part across û (~δ²/300 mm a link, 0.9 mm at 16 mm) that the stiff servo pushes against and
    its integral winds up on."""
    s = np.asarray(s, dtype=float)
    d = float(s @ np.asarray(delta_mm, dtype=float)[:3])
    if abs(d) < min_mm:
        d = -min_mm
    h = np.asarray(h_d, dtype=float).copy()
    h[:3] += d * s
    return (ik(h) - ell_rest_mm) / d


def stiffness_along(k_inv_mm_n: np.ndarray, s: np.ndarray) -> float:
    """1/(sᵀK⁻¹s) (N/mm): the stiffness of the compliance K⁻¹ along the unit direction s (K_d for
    the normal-aligned allocation along its normal, K for an isotropic K⁻¹ = I/K); inf at zero
    compliance."""
    s = np.asarray(s, dtype=float)
    c = float(s @ (np.asarray(k_inv_mm_n, dtype=float) @ s))
    return 1.0 / c if c > TINY_MM_N else math.inf


def stiffness_along_push(k_inv_mm_n: np.ndarray, s: np.ndarray, push_world: np.ndarray | None) -> float:
    """The stiffness (N/mm) to render along the unit direction s so that a push along the unit
    direction d (``push_world``, world axes) moves the platform along s as far as the compliance
    K⁻¹ would: (d·s) / (sᵀK⁻¹d), clamped to K's eigenvalue range.

    At s = K⁻¹d/|K⁻¹d| this is soft_task_direction's K = dᵀK⁻¹d/|K⁻¹d|², the stiffness that gives
    the admittance's displacement |K⁻¹d| per newton of push, which Eq. 12 measures along R̂. The
    compliance's own stiffness along s, 1/(sᵀK⁻¹s), is softer whenever d is not an eigenvector of
    K⁻¹: at seed 1's peak, eq16's K_z = 1.87 K_x turns s 21° off the push and 1/(sᵀK⁻¹s) is 0.91 of
    it, which showed as a display 9 % soft at every stiffness (seed 1 Fig. 11, 0.44 at 0.5 N/mm).
    Without d, or where s has turned so far that a product is not positive: stiffness_along."""
    if push_world is None:
        return stiffness_along(k_inv_mm_n, s)
    C = np.asarray(k_inv_mm_n, dtype=float)
    s = np.asarray(s, dtype=float)
    d = np.asarray(push_world, dtype=float)
    nd = math.sqrt(float(d @ d))
    along = float(s @ d)
    c = float(s @ (C @ d))
    if not (nd > 0.0 and along > 0.0 and c > TINY_MM_N * nd):
        return stiffness_along(C, s)
    lam = np.linalg.eigvalsh(0.5 * (C + C.T))
    k_lo = 1.0 / float(lam[-1]) if lam[-1] > TINY_MM_N else math.inf
    k_hi = 1.0 / float(lam[0]) if lam[0] > TINY_MM_N else math.inf
    return min(max(along / c, k_lo), k_hi)


def friction_comp_n(u_hat: np.ndarray, v_mm_s: np.ndarray, cal, fraction: float) -> np.ndarray:
    """Force feed-forward (6,) N along û that cancels ``fraction`` of the calibrated cylinders'
    friction at link speed v: ûûᵀ·fraction·(c·tanh(v/v_s) + s·tanh(v/v_s)·exp(−(v/v_st)²)), the
    observer's friction model (control/calibration.py) in the direction of motion."""
    from palp_host.control.calibration import friction_shapes

    th, st = friction_shapes(np.asarray(v_mm_s, dtype=float), cal.friction_velocity_mm_s, cal.stribeck_velocity_mm_s)
    f = fraction * (np.asarray(cal.coulomb_n, dtype=float) * th + np.asarray(cal.stribeck_n, dtype=float) * st)
    u = np.asarray(u_hat, dtype=float)
    return u * float(u @ f)


LINK_ERROR_LIMIT_MM = 18.0  # under the board's 20 mm clamp on a link's position error
ALONG_ERROR_LIMIT_MM = 30.0  # under its 32.8 mm clamp on the error along û (palp_fw/kernels.py)


def travel_limited_stiffness(k_task_n_mm: float, u: np.ndarray, delta_along_mm: float, travel_mm: float,
                             wall_n_mm: float) -> float:
    """The task stiffness to send for a push δ = −sᵀΔ along s: K up to the travel limit δ_lim =
    min(travel, 18 mm / max|u_i|, 30 mm / |u|), beyond it the secant of K δ + k_wall (δ − δ_lim),
    so that the force along s keeps rising where the board's spring input would clamp (the board's
    spring is linear from the rest pose; the host updates its stiffness every cycle)."""
    u = np.asarray(u, dtype=float)
    d = -delta_along_mm  # inward push, mm
    lim = min(travel_mm, LINK_ERROR_LIMIT_MM / float(np.abs(u).max()), ALONG_ERROR_LIMIT_MM / math.sqrt(float(u @ u)))
    if d <= lim:
        return k_task_n_mm
    return k_task_n_mm + wall_n_mm * (d - lim) / d
