"""Kinematics of the 6-cylinder Stewart platform: closed-form IK, Newton FK, the Jacobian of Eq. 2.

Frames and units follow docs/ARCHITECTURE.md: lengths in mm, angles in rad, hand vector
h = [x, y, z, φ, θ, ψ] with R = Rz(φ)·Ry(θ)·Rx(ψ) (Paul's roll-pitch-yaw, seed 1), link vector
ℓ = leg length − retracted length (mm). The geometry comes from ``RigConfig`` only (the plant
reads the same file; nothing here imports it).

J is the Jacobian of seed 1's Eq. 2, dℓ/dt = J dh/dt, *including* the map from RPY rates to
angular velocity, so its last three columns are per radian of φ, θ, ψ. Eq. 1 is f_m = Jᵀ F: the
torque part of Jᵀ F is therefore the generalised torque conjugate to (φ, θ, ψ); use
:func:`generalised_to_cartesian_torque` for the torque vector about x, y, z.
"""
from __future__ import annotations

import math

import numpy as np

from palp_common.compiled import load_compiled
from palp_common.rig import RigConfig

# Below this link residual (2-norm, mm) one more Newton step is accurate to ≲ 3e-7 mm: on this rig
# the error after one step from residual r is ≈ 0.01·r² mm (measured over the workspace, rotations
# scaled by the 31 mm joint radius; see fk_with_jacobian).
QUADRATIC_MM = 5e-3
# Step halvings allowed in all (damped Newton, cold starts only).
MAX_HALVINGS = 30


def _load_kernels():
    """The numba kernels (``_kin_nb``), or None: numba missing, or ``PALP_HOST_KERNEL=python``."""
    def load():
        from palp_host.control import _kin_nb

        return _kin_nb

    return load_compiled("PALP_HOST_KERNEL", load)


_SOLVE_SCRATCH: list = []


def load_cycle_kernels():
    """The numba kernels of the rest of the cycle (``_cycle_nb``), or None (as ``_load_kernels``)."""
    if _load_kernels() is None:
        return None
    from palp_host.control import _cycle_nb

    return _cycle_nb


def solve_transposed(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """J⁻ᵀ b for a 6×6 J (one compiled call with numba; ``np.linalg.solve(J.T, b)`` without).
    Raises numpy.linalg.LinAlgError when J is singular, as numpy does."""
    if not _SOLVE_SCRATCH:
        _SOLVE_SCRATCH.append(_load_kernels())
        _SOLVE_SCRATCH.append((np.empty((6, 7)), np.empty((6, 6))))
    nb = _SOLVE_SCRATCH[0]
    if nb is None:
        return np.linalg.solve(J.T, b)
    work, JT = _SOLVE_SCRATCH[1]
    out = np.empty(6)
    if not nb.solve6_transposed(J, np.asarray(b, dtype=float), out, work, JT):
        raise np.linalg.LinAlgError("Singular matrix")
    return out


class KinematicsError(ValueError):
    """A pose or a link vector is outside the workspace, or forward kinematics did not converge."""


def rotation_rpy(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(φ)·Ry(θ)·Rx(ψ) (rad), the platform-to-world rotation."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cf * ct, cf * st * sp - sf * cp, cf * st * cp + sf * sp],
            [sf * ct, sf * st * sp + cf * cp, sf * st * cp - cf * sp],
            [-st, ct * sp, ct * cp],
        ]
    )


def rpy_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """E with ω = E·[φ̇, θ̇, ψ̇] (world-axis angular velocity, rad/s) for R = Rz(φ)Ry(θ)Rx(ψ).

    Columns: e_z, Rz(φ)·e_y, Rz(φ)Ry(θ)·e_x. Singular at θ = ±π/2 (gimbal lock).
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[0.0, -sf, cf * ct], [0.0, cf, sf * ct], [1.0, 0.0, -st]])


def generalised_to_cartesian_torque(tau_rpy, h) -> np.ndarray:
    """Torque vector about world x, y, z (N·mm) from the generalised torques (τ_φ, τ_θ, τ_ψ) of Jᵀ F.

    Virtual work: τ_rpy = Eᵀ τ_xyz, so τ_xyz = E⁻ᵀ τ_rpy, solved in closed form (a 3×3 solve
    through numpy costs ~8 µs; this costs ~1). Singular at θ = ±π/2, like E.
    """
    phi, theta = float(h[3]), float(h[4])
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    t_phi, t_theta, t_psi = float(tau_rpy[0]), float(tau_rpy[1]), float(tau_rpy[2])
    # Eᵀ rows: (0, 0, 1), (−sφ, cφ, 0), (cφ cθ, sφ cθ, −sθ)
    tz = t_phi
    b = (t_psi + st * tz) / ct  # = cφ τx + sφ τy
    return np.array([cf * b - sf * t_theta, sf * b + cf * t_theta, tz])


def cartesian_to_generalised_torque(tau_xyz: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(τ_φ, τ_θ, τ_ψ) = Eᵀ τ_xyz: the inverse of :func:`generalised_to_cartesian_torque`."""
    E = rpy_rate_matrix(float(h[3]), float(h[4]))
    return E.T @ tau_xyz


class Kinematics:
    """IK, FK and J for one rig. No state between calls apart from precomputed geometry and one
    scratch buffer, so share an instance within a thread, not across threads.

    ``max_tilt_rad`` bounds |θ| (and the workspace check) well away from the RPY singularity;
    ``max_condition`` is the largest condition number of J accepted as non-singular.
    """

    def __init__(self, rig: RigConfig, *, max_tilt_rad: float = 0.6, max_condition: float = 1e3):
        g = rig.geometry
        self.base_mm = rig.base_mm.copy()  # (6, 3) world frame
        self.platform_mm = rig.platform_mm.copy()  # (6, 3) platform frame
        self.retracted_mm = float(g.retracted_length_mm)
        self.stroke_mm = float(g.stroke_mm)
        self.soft_margin_mm = float(g.soft_margin_mm)
        self.max_tilt_rad = float(max_tilt_rad)
        self.max_condition = float(max_condition)
        self._cross = np.empty((6, 3))  # scratch for _eval's cross product
        self._nb = _load_kernels()
        if self._nb is not None:
            self._work = np.empty((6, 7))
            self._scratch66 = np.empty((6, 6))
            self._pc = np.ascontiguousarray(self.platform_mm, dtype=float)
            self._bc = np.ascontiguousarray(self.base_mm, dtype=float)
            # compile or load now, not in the first cycle
            J = np.empty((6, 6))
            self._nb.eval_legs(np.zeros(6), self._pc, self._bc, np.empty(6), J, True)
            self._nb.fk(np.full(6, 150.0), np.zeros(6), self._pc, self._bc, 1e-7, 30, MAX_HALVINGS, QUADRATIC_MM,
                        J, self._work)
            self._nb.solve6_transposed(J, np.ones(6), np.empty(6), self._work, self._scratch66)

    @property
    def compiled(self) -> bool:
        """True when the numba kernels serve FK, IK and J."""
        return self._nb is not None

    def solve_transposed(self, J: np.ndarray, b: np.ndarray) -> np.ndarray:
        """J⁻ᵀ b (6,), J (6,6): the map from a wrench to link loads."""
        return solve_transposed(J, b)

    # ------------------------------------------------------------------ core evaluation
    def _eval(self, h: np.ndarray, J_out: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Leg lengths (6,) mm at h and, when ``J_out`` is given, J of Eq. 2 written into it.

        One pass, written for speed: at 1 kHz numpy's per-call overhead dominates a 6×6 problem
        (np.cross alone costs ~25 µs on (6, 3)), so the cross product is spelled out; with numba
        the whole pass is one compiled call.
        """
        if self._nb is not None:
            lengths = np.empty(6)
            if J_out is None:
                self._nb.eval_legs(h, self._pc, self._bc, lengths, self._scratch66, False)
                return lengths, None
            self._nb.eval_legs(h, self._pc, self._bc, lengths, J_out, True)
            return lengths, J_out
        x, y, z, phi, theta, psi = h.tolist()
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        # Rᵀ of R = Rz(φ)Ry(θ)Rx(ψ), so that rows of platform_mm @ Rᵀ are R·a_i
        RT = np.array(
            [
                [cf * ct, sf * ct, -st],
                [cf * st * sp - sf * cp, sf * st * sp + cf * cp, ct * sp],
                [cf * st * cp + sf * sp, sf * st * cp - cf * sp, ct * cp],
            ]
        )
        ra = self.platform_mm @ RT
        L = ra + (h[:3] - self.base_mm)
        lengths = np.sqrt((L * L).sum(axis=1))
        if J_out is None:
            return lengths, None
        u = np.divide(L, lengths[:, None], out=J_out[:, :3])  # unit leg directions
        # dℓ_i = u_i · (ω × R a_i) = ((R a_i) × u_i) · ω, with ω = E · (φ̇, θ̇, ψ̇)
        ax, ay, az = ra.T
        ux, uy, uz = u.T
        c = self._cross
        np.subtract(ay * uz, az * uy, out=c[:, 0])
        np.subtract(az * ux, ax * uz, out=c[:, 1])
        np.subtract(ax * uy, ay * ux, out=c[:, 2])
        E = np.array([[0.0, -sf, cf * ct], [0.0, cf, sf * ct], [1.0, 0.0, -st]])
        np.matmul(c, E, out=J_out[:, 3:])
        return lengths, J_out

    @staticmethod
    def _as_pose(h) -> np.ndarray:
        h = np.asarray(h, dtype=float)
        if h.shape != (6,):
            raise KinematicsError(f"hand vector must have 6 elements [x, y, z, φ, θ, ψ], got shape {h.shape}")
        return h

    # ------------------------------------------------------------------ inverse kinematics
    def ik(self, h) -> np.ndarray:
        """Link vector ℓ (6,) mm for hand vector h (closed form). Does not check the stroke."""
        lengths, _ = self._eval(self._as_pose(h), None)
        return lengths - self.retracted_mm

    def ik_with_jacobian(self, h) -> tuple[np.ndarray, np.ndarray]:
        """(ℓ (6,) mm, J (6,6)) at h in one pass: what the set-point needs (IK and J·ḣ)."""
        lengths, J = self._eval(self._as_pose(h), np.empty((6, 6)))
        return lengths - self.retracted_mm, J

    def home_ell(self) -> np.ndarray:
        """ℓ at h = 0 (mm)."""
        return self.ik(np.zeros(6))

    # ------------------------------------------------------------------ Jacobian (Eq. 2)
    def jacobian(self, h) -> np.ndarray:
        """J (6,6) of Eq. 2 at h: dℓ/dt = J dh/dt, columns per mm of x, y, z and per rad of φ, θ, ψ."""
        _lengths, J = self._eval(self._as_pose(h), np.empty((6, 6)))
        return J

    # ------------------------------------------------------------------ forward kinematics
    def fk(
        self,
        ell_mm,
        h_guess=None,
        *,
        tol_mm: float = 1e-7,
        max_iter: int = 30,
    ) -> tuple[np.ndarray, int]:
        """Hand vector h from link vector ℓ (mm) by Newton's method, warm-started at ``h_guess``.

        Returns (h, iterations), iterations = Newton updates taken (0 when the guess already
        fits). Raises KinematicsError when ℓ is outside the stroke, is not finite, or Newton
        does not converge. See :meth:`fk_with_jacobian` for the stopping rule.
        """
        h, it, _J = self.fk_with_jacobian(ell_mm, h_guess, tol_mm=tol_mm, max_iter=max_iter)
        return h, it

    def fk_with_jacobian(
        self,
        ell_mm,
        h_guess=None,
        *,
        tol_mm: float = 1e-7,
        max_iter: int = 30,
    ) -> tuple[np.ndarray, int, np.ndarray]:
        """As :meth:`fk`, also returning J (evaluated at the last Newton iterate, ≲ 5e-3 mm away).

        Stopping rule: done when the link residual (2-norm) is below ``tol_mm``; or, when it is
        already below ``QUADRATIC_MM`` (5e-3 mm), take that last Newton step and stop without
        re-evaluating: Newton's error after it is ≈ 0.01·|r|² mm ≲ 3e-7 mm here, inside the 1e-6 mm
        (1e-9 m) target (the tests check against the true pose). This saves one leg evaluation
        per cycle when the platform moves slowly (≲ 5 mm/s at 1 kHz). Cold starts far from the
        pose use damped Newton (step halving when the residual grows).
        """
        ell = np.asarray(ell_mm, dtype=float)
        if ell.shape != (6,):
            raise KinematicsError(f"forward kinematics: expected 6 link lengths, got shape {ell.shape}")
        lo, hi = -self.soft_margin_mm, self.stroke_mm + self.soft_margin_mm
        # written so that NaN fails too (comparisons with NaN are False)
        if not (lo <= ell.min() and ell.max() <= hi):
            if not np.all(np.isfinite(ell)):
                raise KinematicsError(f"forward kinematics: link vector is not finite: {ell.tolist()}")
            bad = int(np.argmax(np.maximum(lo - ell, ell - hi)))
            raise KinematicsError(
                f"forward kinematics: link {bad} = {ell[bad]:.3f} mm is outside the stroke "
                f"[0, {self.stroke_mm:g}] mm"
            )
        h = np.zeros(6) if h_guess is None else np.array(h_guess, dtype=float)
        if h.shape != (6,) or not math.isfinite(h.sum()):
            h = np.zeros(6)
        target = ell + self.retracted_mm
        J = np.empty((6, 6))
        if self._nb is not None:
            status, updates, worst = self._nb.fk(target, h, self._pc, self._bc, float(tol_mm), int(max_iter),
                                                 MAX_HALVINGS, QUADRATIC_MM, J, self._work)
            if status == self._nb.OK:
                return self._checked(h), updates, J
            if status == self._nb.SINGULAR:
                raise KinematicsError(f"forward kinematics: singular Jacobian at h = {np.round(h, 4).tolist()}")
            raise KinematicsError(
                f"forward kinematics did not converge in {max_iter} iterations "
                f"(link residual {worst:.3g} mm) for ℓ = {np.round(ell, 4).tolist()} mm: no pose fits "
                "these link lengths near the guess (inconsistent readings, or a guess far from the pose)"
            )
        worst = math.inf
        prev_worst = math.inf
        h_prev = h
        dh = np.zeros(6)
        updates = 0
        for _ in range(max_iter + MAX_HALVINGS + 1):
            lengths, _ = self._eval(h, J)
            r = target - lengths
            # the 2-norm bounds the max-norm and costs one numpy call instead of two
            worst = math.sqrt(float(r @ r))
            if not worst < prev_worst and prev_worst < math.inf and worst >= tol_mm:
                # damped Newton for cold starts far from the pose: the full step made things
                # worse, so go back and take half of it (never happens from a 1 kHz warm start)
                dh *= 0.5
                if float(np.abs(dh).max()) < 1e-12:
                    break
                h = h_prev + dh
                continue
            if worst < tol_mm:
                return self._checked(h), updates, J
            if updates == max_iter:
                break
            try:
                dh = np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                raise KinematicsError(
                    f"forward kinematics: singular Jacobian at h = {np.round(h, 4).tolist()}"
                ) from None
            h_prev, prev_worst = h, worst
            h = h + dh
            updates += 1
            if not math.isfinite(h.sum()):
                break
            if worst < QUADRATIC_MM:
                return self._checked(h), updates, J
        raise KinematicsError(
            f"forward kinematics did not converge in {max_iter} iterations "
            f"(link residual {worst:.3g} mm) for ℓ = {np.round(ell, 4).tolist()} mm: no pose fits "
            "these link lengths near the guess (inconsistent readings, or a guess far from the pose)"
        )

    def _checked(self, h: np.ndarray) -> np.ndarray:
        # Newton can land on a mirror solution far from the rig's assembly mode
        if abs(h[4]) > self.max_tilt_rad + 0.3 or abs(h[5]) > self.max_tilt_rad + 0.3 or abs(h[2]) > 200.0:
            raise KinematicsError(
                f"forward kinematics converged to an unreachable pose h = {np.round(h, 3).tolist()}; "
                "give a guess closer to the platform's real pose"
            )
        return h

    # ------------------------------------------------------------------ workspace
    def condition(self, h: np.ndarray) -> float:
        """Condition number of J at h, with the rotation columns scaled by the platform radius so
        mm and rad are comparable (a pure-unit artefact would otherwise dominate)."""
        J = self.jacobian(h).copy()
        radius = float(np.linalg.norm(self.platform_mm, axis=1).mean())
        J[:, 3:] /= radius
        return float(np.linalg.cond(J))

    def workspace_violation(self, h: np.ndarray) -> str | None:
        """Why h is outside the workspace (stroke, tilt or near-singular J), or None when it is inside."""
        h = np.asarray(h, dtype=float)
        if h.shape != (6,) or not np.all(np.isfinite(h)):
            return f"hand vector must be 6 finite numbers, got {h.tolist()}"
        if abs(h[3]) > math.pi or abs(h[4]) > self.max_tilt_rad or abs(h[5]) > self.max_tilt_rad:
            return (
                f"orientation (φ, θ, ψ) = ({h[3]:.3f}, {h[4]:.3f}, {h[5]:.3f}) rad exceeds the tilt "
                f"limit {self.max_tilt_rad:g} rad"
            )
        ell = self.ik(h)
        if ell.min() < 0.0 or ell.max() > self.stroke_mm:
            bad = int(np.argmax(np.maximum(-ell, ell - self.stroke_mm)))
            return f"link {bad} would be {ell[bad]:.2f} mm, outside the stroke [0, {self.stroke_mm:g}] mm"
        cond = self.condition(h)
        if cond > self.max_condition:
            return f"near-singular pose: condition number of J is {cond:.3g} (limit {self.max_condition:g})"
        return None

    def workspace_check(self, h: np.ndarray) -> None:
        """Raise KinematicsError naming the reason when h is outside the workspace."""
        why = self.workspace_violation(h)
        if why is not None:
            raise KinematicsError(why)

    def in_workspace(self, h: np.ndarray) -> bool:
        return self.workspace_violation(h) is None
