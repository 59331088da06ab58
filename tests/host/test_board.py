"""The board render mode: the soft-direction maths (control/board.py) and the cycle with it,
closed around an ideal board whose servo is a spring along û and rigid across it (no plant)."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from palp_common.config import ConfigError, from_dict
from palp_host.control import board
from palp_host.control.pipeline import PipelineConfig

from .test_pipeline import TOP, IdealRig, make, tared, uniform


def board_table(k, **control):
    t = uniform(k)
    t["control"] = {"render_mode": "board", **control}
    return t


class IdealBoard(IdealRig):
    """The board's servo, overdamped: ℓ approaches ℓ_ref + û (ûᵀ J⁻ᵀ w)/k_soft with a 0.2 s time
    constant, the static balance of a link spring k_soft along û (infinitely stiff across it)
    against the operator's wrench w (a jump in one cycle would read as a velocity spike in the
    observer)."""

    ALPHA = 0.005

    def run(self, steps, pushing=True, with_wrench=False):
        for _ in range(steps):
            c = self.pipe.step(self.telemetry(pushing, with_wrench), 1e-3)
            goal = c.ref_mm.copy()
            if c.soft_dir is not None:
                J = self.kin.jacobian(self.h)
                goal = self.balance(c, np.linalg.solve(J.T, self.wrench(pushing)))
            self.ell = self.ell + self.ALPHA * (goal - self.ell)
        return c

    def balance(self, c, F_op):
        """Where the links come to rest under the operator's link forces F_op (N)."""
        return c.ref_mm + c.soft_dir * (float(c.soft_dir @ F_op) / c.k_soft_n_mm)


def normal_k_inv(n, k_d, k_t=0.5):
    n = np.asarray(n, float) / np.linalg.norm(n)
    P = np.outer(n, n)
    return P / k_d + (np.eye(3) - P) / k_t


def test_normal_aligned_compliance_gives_the_normal_and_k_d_with_or_without_the_normal():
    n = np.array([0.3, -0.2, 0.9])
    n /= np.linalg.norm(n)
    for normal in (n, None):
        s, k = board.soft_task_direction(normal_k_inv(n, 0.05), normal)
        np.testing.assert_allclose(s, n, atol=1e-12)
        assert k == pytest.approx(0.05, rel=1e-12)


def test_without_a_normal_it_is_the_dominant_eigenvector_and_one_over_lambda_max():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    C = A @ A.T + 0.1 * np.eye(3)
    w, V = np.linalg.eigh(C)
    s, k = board.soft_task_direction(C)
    assert abs(float(s @ V[:, -1])) == pytest.approx(1.0, abs=1e-12)
    assert k == pytest.approx(1.0 / w[-1], rel=1e-12)


def test_a_stiff_normal_beyond_the_tangential_stiffness_stays_the_normal():
    n = np.array([-0.47, 0.0, 0.88])
    s, k = board.soft_task_direction(normal_k_inv(n, 1.0, k_t=0.5), n)  # λ_max is tangential here
    np.testing.assert_allclose(s, n / np.linalg.norm(n), atol=1e-12)
    assert k == pytest.approx(1.0, rel=1e-12)


def test_a_degenerate_eq16_compliance_moves_as_the_admittance_would_under_a_normal_push():
    C = np.diag([2.0, 2.0, 1.07])  # K_x = K_y = 0.5, K_z = 0.935 N/mm: the x–y plane is dominant
    n = np.array([-0.47, 0.0, 0.88])
    n /= np.linalg.norm(n)
    s, k = board.soft_task_direction(C, n)
    v = C @ n
    np.testing.assert_allclose(s, v / np.linalg.norm(v), atol=1e-12)
    # the displacement along s under a unit push along n is the admittance's C·n
    assert (s @ n) / k == pytest.approx(np.linalg.norm(v), rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_along_its_own_direction_the_push_stiffness_is_the_soft_directions_k(a, n):
    C = np.reshape(a, (3, 3)) @ np.reshape(a, (3, 3)).T + 0.05 * np.eye(3)
    n = np.asarray(n)
    assume(np.linalg.norm(n) > 0.1)
    n = n / np.linalg.norm(n)
    sk = board.soft_task_direction(C, n)
    assume(sk is not None and float(sk[0] @ n) > 0.05)
    assert board.stiffness_along_push(C, sk[0], n) == pytest.approx(sk[1], rel=1e-9)


def test_eq16s_push_stiffness_is_stiffer_than_the_compliance_along_s_by_seed_1s_9_percent():
    C = np.diag([1.0, 1.0, 1.0 / 1.87])  # eq16 at c = 1 N/mm
    n = np.array([-40.0, 0.0, 75.5]) / np.linalg.norm([-40.0, 0.0, 75.5])  # seed 1's peak, R̂
    s, k = board.soft_task_direction(C, n)
    assert board.stiffness_along_push(C, s, n) == pytest.approx(k, rel=1e-12)
    assert board.stiffness_along(C, s) / k == pytest.approx(0.907, abs=0.002)


def test_the_push_stiffness_without_a_push_or_turned_away_from_it_is_the_compliances_own():
    C = np.diag([2.0, 1.0, 0.5])
    s = np.array([0.0, 0.0, 1.0])
    assert board.stiffness_along_push(C, s, None) == pytest.approx(2.0, rel=1e-12)
    assert board.stiffness_along_push(C, s, np.array([1.0, 0.0, -0.1])) == pytest.approx(2.0, rel=1e-12)


def test_the_push_stiffness_stays_inside_ks_eigenvalues():
    C = np.diag([2.0, 1.0, 0.5])  # K from 0.5 to 2 N/mm
    s = np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)
    # (d·s)/(sᵀK⁻¹d) = (a + b)/(2a + b/2) for d = (a, 0, b): 8 at a = −0.2, b = 1
    assert board.stiffness_along_push(C, s, np.array([-0.2, 0.0, 1.0])) == pytest.approx(2.0, rel=1e-12)
    assert board.stiffness_along_push(C, s, np.array([1.0, 0.0, 0.01])) == pytest.approx(1.01 / 2.005, rel=1e-12)


def test_zero_compliance_has_no_soft_direction():
    assert board.soft_task_direction(np.zeros((3, 3)), np.array([0.0, 0.0, 1.0])) is None
    assert board.soft_task_direction(np.zeros((3, 3))) is None


def test_link_space_stiffness_renders_k_along_s(rig):
    pipe = make(rig)
    J = pipe.kin.jacobian(np.array([1.0, -2.0, -5.0, 0.01, 0.0, 0.02]))
    s = np.array([0.2, 0.1, 0.97])
    s /= np.linalg.norm(s)
    u_hat, ks, ds = board.link_soft_direction(J, s, 0.15, 0.01)
    assert np.linalg.norm(u_hat) == pytest.approx(1.0, rel=1e-12)
    assert board.task_stiffness_along(J[:, :3] @ s, ks) == pytest.approx(0.15, rel=1e-12)
    assert ds / ks == pytest.approx(0.01 / 0.15, rel=1e-12)


def test_task_damping_is_twice_zeta_root_k_m():
    # 0.03 N/mm = 30 N/m, 0.3 kg: 2·√9 = 6 N·s/m = 0.006 N·s/mm
    assert board.task_damping_n_s_mm(0.03, 0.3, 1.0) == pytest.approx(0.006, rel=1e-12)


def test_board_mode_holds_the_rest_pose_and_sends_no_velocity(rig):
    pipe = make(rig, board_table(0.05))
    m = tared(pipe, IdealBoard(pipe, TOP, [0.0, 0.0, -0.5]))
    c = m.run(300)
    rest = pipe.kin.ik(pipe.h_d)
    np.testing.assert_allclose(c.ref_mm, rest, atol=1e-9)
    assert not c.vel_mm_s.any() and not c.hdot_cmd.any()
    np.testing.assert_array_equal(c.h_cmd, pipe.h_d)
    np.testing.assert_array_equal(c.h_r, pipe.h_d)


def test_board_mode_renders_the_target_stiffness_along_the_normal(rig):
    pipe = make(rig, board_table(0.05))
    m = tared(pipe, IdealBoard(pipe, TOP, [0.0, 0.0, -0.5]))
    c = m.run(2500)
    assert c.contact is not None
    np.testing.assert_allclose(c.soft_task_dir, [0.0, 0.0, 1.0], atol=1e-3)
    assert c.k_soft_task_n_mm == pytest.approx(0.05, rel=1e-3)
    # û from J at the current pose linearises IK over the 10 mm the platform moved: 3 % here
    assert c.realized_stiffness == pytest.approx(0.05, rel=0.04)
    assert c.h[2] == pytest.approx(-0.5 / 0.05, rel=0.04)


def test_before_the_tare_the_board_servo_is_plain_position_control(rig):
    pipe = make(rig, {**board_table(0.05), "auto_tare_after_cycles": 0})
    c = IdealBoard(pipe, TOP, [0.0, 0.0, -0.5]).run(20, pushing=False)
    assert c.soft_dir is None and math.isnan(c.k_soft_n_mm)


def test_before_any_contact_the_display_is_soft_along_the_normal_under_the_hand_origin(rig):
    pipe = make(rig, board_table(0.05))
    m = tared(pipe, IdealBoard(pipe, TOP, [0.0, 0.0, -0.5]))
    c = m.run(5, pushing=False)
    assert c.contact is None
    np.testing.assert_allclose(c.soft_task_dir, [0.0, 0.0, 1.0], atol=1e-9)
    assert c.k_soft_task_n_mm == pytest.approx(0.05, rel=1e-9)


def test_after_the_contact_ends_the_last_contacts_direction_and_stiffness_hold(rig):
    side = np.array([30.0, 0.0, math.sqrt(85.4**2 - 30.0**2)])
    pipe = make(rig, board_table(0.08))
    m = tared(pipe, IdealBoard(pipe, side, -0.5 * side / np.linalg.norm(side)))
    on = m.run(2500)
    assert on.contact is not None
    f0 = m.force.copy()
    for i in range(1000):  # a slow release: the ideal rig's quasi-static pressures fool the observer's
        m.force = f0 * (1.0 - i / 1000.0)  # inertia term when the platform jumps
        off = m.run(1)
    assert off.contact is None
    np.testing.assert_allclose(off.soft_task_dir, on.soft_task_dir, atol=0.02)  # the point moved in the release
    assert off.k_soft_task_n_mm == pytest.approx(0.08, rel=0.02)
    assert off.soft_task_dir[0] > 0.3  # the side's normal, not the top's


def test_after_an_eq16_contact_ends_its_direction_and_stiffness_hold_as_they_were(rig):
    # eq16's K_z = 1.87 K_x turns s off the normal; held as the push's direction, not as s, the
    # free display keeps the contact's s and K (held as s, s turned a further ~20° and K fell ~9 %)
    side = np.array([-40.0, 0.0, math.sqrt(85.4**2 - 40.0**2)])
    pipe = make(rig, {**board_table(0.8), "stiffness": {"mode": "eq16"}})
    m = tared(pipe, IdealBoard(pipe, side, -0.5 * side / np.linalg.norm(side)))
    on = m.run(2500)
    assert on.contact is not None
    f0 = m.force.copy()
    for i in range(1000):
        m.force = f0 * (1.0 - i / 1000.0)
        off = m.run(1)
    assert off.contact is None
    off = m.run(1500, pushing=False)
    np.testing.assert_allclose(off.soft_task_dir, on.soft_task_dir, atol=0.02)
    assert off.k_soft_task_n_mm == pytest.approx(on.k_soft_task_n_mm, rel=0.02)


def test_k_soft_is_capped(rig):
    pipe = make(rig, board_table(5.0, board_k_soft_max_n_mm=0.3))
    m = tared(pipe, IdealBoard(pipe, TOP, [0.0, 0.0, -0.5]))
    c = m.run(200)
    assert c.k_soft_n_mm == 0.3
    assert c.k_soft_task_n_mm < 5.0


def trace(rig, monkeypatch, kernel):
    monkeypatch.setenv("PALP_HOST_KERNEL", kernel)
    pipe = make(rig, board_table(0.05))
    m = tared(pipe, IdealBoard(pipe, TOP, [0.1, 0.0, -0.5]))
    out = []
    for _ in range(200):
        c = m.run(1)
        sd = np.zeros(6) if c.soft_dir is None else c.soft_dir
        out.append(np.concatenate((c.h, c.ref_mm, c.force_ff_n, sd, [c.k_soft_n_mm, c.d_soft_n_s_mm], c.k_inv.ravel())))
    return np.array(out)


def test_board_mode_numba_cycle_agrees_with_the_python_one(rig, monkeypatch):
    pytest.importorskip("numba")
    a = trace(rig, monkeypatch, "python")
    b = trace(rig, monkeypatch, "numba")
    assert np.isfinite(a).all()
    assert np.abs(b - a).max() <= 1e-9 * np.abs(a).max()  # summation order in the observer only


def test_board_mode_cycles_are_bit_identical_run_to_run(rig, monkeypatch):
    assert trace(rig, monkeypatch, "auto").tobytes() == trace(rig, monkeypatch, "auto").tobytes()


@pytest.mark.parametrize("key, value", [("board_zeta", -1.0), ("board_mass_kg", 20.0),
                                        ("board_k_soft_max_n_mm", 0.0), ("board_d_soft_max_n_s_mm", 2.0),
                                        ("board_cross_time_constant_s", -0.1), ("board_cross_limit_n", 20.0),
                                        ("board_sensorless_direction_time_constant_s", -1.0)])
def test_bad_board_keys_are_named(key, value):
    with pytest.raises(ConfigError, match=f"pipeline.control.*{key}"):
        from_dict(PipelineConfig, {"control": {"render_mode": "board", key: value}}, "pipeline")


def test_the_secant_is_the_link_displacement_of_the_whole_way_along_s(rig):
    pipe = make(rig, board_table(0.05))
    kin = pipe.kin
    rest = kin.ik(np.zeros(6))
    s = np.array([0.0, 0.3, 0.95])
    s /= np.linalg.norm(s)
    u = board.secant_link_direction(kin.ik, np.zeros(6), rest, s, -16.0 * s, 1.0)
    h = np.zeros(6)
    h[:3] = -16.0 * s
    np.testing.assert_allclose(u * -16.0, kin.ik(h) - rest, atol=1e-12)
    # the tangent at the displaced pose leaves a part across it (second order in the displacement)
    t = kin.jacobian(h)[:, :3] @ s
    t_hat = t / np.linalg.norm(t)
    e = kin.ik(h) - rest
    assert np.linalg.norm(e - t_hat * (t_hat @ e)) > 0.1
    # near rest the secant is the tangent
    u0 = board.secant_link_direction(kin.ik, np.zeros(6), rest, s, np.zeros(3), 1e-3)
    np.testing.assert_allclose(u0, kin.jacobian(np.zeros(6))[:, :3] @ s, rtol=1e-3)


def test_the_load_hold_starts_at_the_proportional_share_and_integrates_only_while_free():
    u = np.full(6, 1 / math.sqrt(6))
    e = np.full(6, 0.2)
    first = board.hold_load_n(None, u, e, 0.6, 0.01, True)
    np.testing.assert_allclose(first, 0.6 * u * (u @ e))
    np.testing.assert_array_equal(board.hold_load_n(first, u, e, 0.6, 0.01, False), first)
    np.testing.assert_allclose(board.hold_load_n(first, u, e, 0.6, 0.01, True), first + 0.01 * u * (u @ e))


def test_friction_compensation_is_the_calibrated_friction_along_the_soft_direction():
    from palp_host.control.calibration import ObserverCalibration

    cal = ObserverCalibration(unit_id="x", coulomb_n=[0.03] * 6, friction_velocity_mm_s=2.0)
    u = np.array([1.0, 0, 0, 0, 0, 0])
    f = board.friction_comp_n(u, np.array([100.0, -100.0, 0, 0, 0, 0]), cal, 0.5)
    np.testing.assert_allclose(f, [0.015, 0, 0, 0, 0, 0], atol=1e-9)


def test_a_push_direction_beyond_the_gate_is_not_followed(rig):
    pipe = make(rig, board_table(0.05, board_direction="push"))
    pipe._board_dir = np.array([0.0, 0.0, 1.0])
    d = pipe._board_direction(np.array([1.0, 0.0, 0.0]), 1e-3)  # 90° away: a rebound's inertia
    np.testing.assert_array_equal(d, [0.0, 0.0, 1.0])
    d = pipe._board_direction(np.array([0.0, 0.5, 0.866]), 1e-3)  # 30°: followed through the filter
    assert 0.0 < d[1] < 0.5


def test_an_unknown_board_direction_is_named():
    with pytest.raises(ConfigError, match="pipeline.control.board_direction: 'sideways'"):
        from_dict(PipelineConfig, {"control": {"render_mode": "board", "board_direction": "sideways"}}, "pipeline")


def test_the_board_defaults_are_the_experiments_preset():
    from palp_host.analysis.experiments import rendering

    cc = from_dict(PipelineConfig, {"control": {"render_mode": "board"}}, "pipeline").control
    assert (cc.board_zeta, cc.board_mass_kg, cc.board_k_soft_max_n_mm, cc.board_friction_comp,
            cc.board_direction_time_constant_s, cc.board_sensorless_direction_time_constant_s,
            cc.board_cross_time_constant_s) == (
        rendering.BOARD_ZETA, rendering.BOARD_MASS_KG, rendering.BOARD_K_SOFT_MAX_N_MM, rendering.BOARD_FRICTION_COMP,
        rendering.BOARD_DIRECTION_TIME_CONSTANT_S, rendering.BOARD_SENSORLESS_DIRECTION_TIME_CONSTANT_S,
        rendering.BOARD_CROSS_TIME_CONSTANT_S)


@pytest.mark.parametrize("sensing, tau_key", [("ft", "board_direction_time_constant_s"),
                                              ("sensorless", "board_sensorless_direction_time_constant_s")])
def test_the_soft_directions_filter_is_the_sensings_own(rig, sensing, tau_key):
    pipe = make(rig, {**board_table(0.05), "sensing": sensing})
    pipe._board_dir = np.array([0.0, 0.0, 1.0])
    d = pipe._board_direction(np.array([0.0, 0.5, math.sqrt(0.75)]), 1e-3)
    tau = getattr(pipe.cfg.control, tau_key)
    frac = 1.0 - math.exp(-1e-3 / tau)
    assert d[1] == pytest.approx(0.5 * frac / math.hypot(0.5 * frac, 1.0 - frac + frac * math.sqrt(0.75)), rel=1e-9)


def test_beyond_the_travel_limit_a_wall_adds_to_k():
    u = np.full(6, 0.7)  # |u| = 1.71, max |u_i| = 0.7: the link limit, 18/0.7 = 25.7 mm, and 30/1.71 = 17.5 mm
    assert board.travel_limited_stiffness(0.03, u, -10.0, 25.0, 0.3) == 0.03
    lim = 30.0 / np.linalg.norm(u)
    k = board.travel_limited_stiffness(0.03, u, -20.0, 25.0, 0.3)
    assert k * 20.0 == pytest.approx(0.03 * 20.0 + 0.3 * (20.0 - lim))


def test_the_cross_hold_integrates_the_link_error_across_the_soft_direction_only():
    u = np.array([1.0, 2.0, 0.0, -1.0, 0.5, 0.0])
    u /= np.linalg.norm(u)
    e = np.array([0.3, -0.2, 0.1, 0.0, 0.4, -0.1])
    h = board.cross_hold_n(None, u, e, 0.01, 5.0)
    np.testing.assert_allclose(h, 0.01 * (e - u * (u @ e)), atol=1e-15)
    turned = np.roll(u, 1)
    h2 = board.cross_hold_n(h, turned, np.zeros(6), 0.01, 5.0)
    assert abs(turned @ h2) < 1e-15  # what was held across the old û loses its part along the new one
    assert np.abs(board.cross_hold_n(None, u, 100.0 * e, 1.0, 5.0)).max() == 5.0


class YieldingBoard(IdealBoard):
    """As IdealBoard along û, and across û the board's proportional gain KP (N/mm a link) against
    the operator's link forces less the host's force feed-forward across û: the servo yields
    across the soft direction as the real one does before its integral catches up."""

    KP = 0.6

    def balance(self, c, F_op):
        u = c.soft_dir
        across = F_op + c.force_ff_n
        return super().balance(c, F_op) + (across - u * (u @ across)) / self.KP


def _cross_error_mm(rig, tau_s):
    pipe = make(rig, board_table(0.05, board_cross_time_constant_s=tau_s))
    m = tared(pipe, YieldingBoard(pipe, TOP, [0.1, 0.0, -0.5]))
    c = m.run(2500)
    e = c.ref_mm - m.ell
    return float(np.linalg.norm(e - c.soft_dir * (c.soft_dir @ e)))


def test_the_cross_hold_takes_back_the_servos_yield_across_the_soft_direction(rig):
    off, on = _cross_error_mm(rig, 0.0), _cross_error_mm(rig, 0.05)
    assert off > 0.05  # mm: the yield is there without it
    assert on < 0.1 * off
