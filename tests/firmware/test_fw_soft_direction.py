"""The board-side soft direction (issue 16): with a unit vector u in link space (SETPOINT6's
extension, POSITION only) the position servo is an impedance along u at the tick rate,

    F_i = F_ff_i + kp (e_i - e_s_i) + kd (ev_i - ev_s_i) + k_soft e_s_i + d_soft ev_s_i + I_i,
    I_i += ki (e_i - e_s_i),        e_s = u (u.e), ev_s = u (u.ev),

and u = 0 is the servo as it was, bit for bit. Plain kernels (palp_fw/kernels.py) on CPython;
the viper twin is held to them on the Cortex-M build (test_fw_qemu.py, fw_mp_twins.py)."""
import math
from array import array

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_fw import codec, kernels
from palp_fw import layout as L
from palp_fw.board import Board
from palp_fw.control import MODE_FORCE, MODE_HOLD, MODE_POSITION, LinkControl
from palp_fw.params import Params
from palp_fw.stub import StubPlant, StubPort
from palp_protocol import frames

Q = 16384
DIAG = np.full(6, 1 / math.sqrt(6))          # a soft direction that moves every link
AXIS = np.array([0.6, -0.8, 0, 0, 0, 0])      # one that moves two


def _q14(u):
    u = np.asarray(u, float)
    return [round(x) for x in u / np.linalg.norm(u) * Q]


def _ctl():
    c = LinkControl()
    c.configure(Params(), 1000)
    return c


def _state(c, e_um, ev_ums=(0,) * 6, u=None, k_n_mm=0.0, d_n_s_mm=0.0, xint=(0,) * 6, fff=(0,) * 6):
    """Links at 25 mm with error e (um) and velocity error ev (um/s), soft direction u."""
    st = c.st
    for i in range(6):
        st[L.C_POS + i] = 25000
        st[L.C_REF + i] = 25000 + int(e_um[i])
        st[L.C_VEL + i] = 0
        st[L.C_VFF + i] = int(ev_ums[i])
        st[L.C_FFF + i] = int(fff[i])
        st[L.C_HOLD + i] = 25000 + int(e_um[i])
        st[L.C_XINT + i] = int(xint[i])
    q = [0] * 6 if u is None else _q14(u)
    for i in range(6):
        st[L.C_SDIR + i] = q[i]
    st[L.C_SON] = 1 if any(q) else 0
    st[L.C_KS] = round(k_n_mm * 1e4)
    st[L.C_DS] = round(d_n_s_mm * 1e5)


def _fref(c, mode=MODE_POSITION):
    kernels.run(c.st, mode)
    return np.array(c.fref_mn, dtype=float)


def _servo_before_issue_16(st, ref, vff, fff):
    """The position servo as it was before the soft direction (git main, 2026-12-15)."""
    out = []
    for i in range(6):
        e = max(-20000, min(20000, st[ref + i] - st[L.C_POS + i]))
        ev = max(-200000, min(200000, (st[vff + i] if vff >= 0 else 0) - st[L.C_VEL + i]))
        xi = max(-st[L.C_ILIM], min(st[L.C_ILIM], st[L.C_XINT + i] + st[L.C_KI] * e))
        f = ((st[L.C_KP] * e) >> 10) + ((st[L.C_KD] * ev) >> 12) + (xi >> 16) + (st[fff + i] if fff >= 0 else 0)
        out.append((xi, max(-st[L.C_FMAX], min(st[L.C_FMAX], f))))
    return out


_um = st.integers(-30000, 30000)
_ums = st.integers(-400000, 400000)


@settings(max_examples=300, deadline=None, database=None)
@given(e=st.lists(_um, min_size=6, max_size=6), ev=st.lists(_ums, min_size=6, max_size=6),
       fff=st.lists(st.integers(-32767, 32767), min_size=6, max_size=6),
       xint=st.lists(st.integers(-(5000 << 16), 5000 << 16), min_size=6, max_size=6),
       k=st.integers(0, 65535), d=st.integers(0, 65535))
def test_no_soft_direction_is_the_servo_as_it_was_bit_for_bit(e, ev, fff, xint, k, d):
    # u = 0 with any k_soft and d_soft: the same integrator and force reference as before
    c = _ctl()
    _state(c, e, ev, None, xint=xint, fff=fff)
    c.st[L.C_KS] = k
    c.st[L.C_DS] = d
    want = _servo_before_issue_16(array("i", c.st), L.C_REF, L.C_VFF, L.C_FFF)
    _fref(c)
    assert [(c.xint[i], c.fref_mn[i]) for i in range(6)] == want


@pytest.mark.parametrize("u", [DIAG, AXIS, np.array([0.1, 0.2, -0.3, 0.4, -0.5, 0.6])])
@pytest.mark.parametrize("d_um, k_n_mm", [(4000, 0.5), (10000, 0.01), (1000, 6.5535), (16000, 1.0)])
def test_a_displacement_along_u_meets_k_soft_along_u_and_nothing_across(u, d_um, k_n_mm):
    c = _ctl()
    un = u / np.linalg.norm(u)
    _state(c, np.round(d_um * un), u=u, k_n_mm=k_n_mm)
    f = _fref(c)
    along = f @ un
    across = f - along * un
    want = min(k_n_mm * d_um, c.fmax)           # mN: N/mm = mN/um
    assert along == pytest.approx(want, rel=0.01, abs=4)
    assert np.abs(across).max() <= 4             # a few mN of rounding: kp is 0.6 mN per um


def test_a_low_link_stiffness_is_rendered_within_one_percent():
    # 0.01 N/mm (100 in 1e-4 N/mm): the force along u over 1..16 mm along u has that slope.
    # The servo's own gains are zero here: with them, the error left across u by Q14's
    # rounding of u (under 1 um at 16 mm) costs a few whole mN of their floors (the test above)
    p = Params()
    assert p.set("x_kp_n_mm", 0.0) == 0 and p.set("x_ki_n_mm_s", 0.0) == 0
    c = LinkControl()
    c.configure(p, 1000)
    d = np.arange(1000, 16001, 250)
    f = []
    for x in d:
        _state(c, np.round(x * DIAG), u=DIAG, k_n_mm=0.01)
        f.append(_fref(c) @ DIAG)
    slope = np.polyfit(d, f, 1)[0]
    assert slope == pytest.approx(0.01, rel=0.01)
    assert np.abs(np.array(f) - 0.01 * d).max() <= 0.5 * math.sqrt(6) + 0.5   # whole mN a link


def test_a_velocity_along_u_meets_d_soft_along_u_and_nothing_across():
    c = _ctl()
    _state(c, (0,) * 6, np.round(50000 * DIAG), u=DIAG, d_n_s_mm=0.02)   # 50 mm/s along u
    f = _fref(c)
    assert f @ DIAG == pytest.approx(0.02 * 50000, rel=0.01)            # 1 N
    assert np.abs(f - (f @ DIAG) * DIAG).max() <= 4


@pytest.mark.parametrize("u", [DIAG, AXIS])
def test_a_displacement_across_u_meets_the_servos_own_stiffness(u):
    c = _ctl()
    w = np.array([1.0, 0.75, 0, 0, 0, 0]) if u is AXIS else np.array([1, -1, 1, -1, 1, -1]) / math.sqrt(6)
    assert abs(w @ u) < 1e-9
    e = np.round(3000 * w)
    _state(c, e, u=u, k_n_mm=0.01)
    kp = c.kp_q10 / 1024                          # mN/um
    f = _fref(c)
    np.testing.assert_allclose(f, kp * e + (c.ki_q16 * e) / 65536, atol=4)   # P plus one tick of I


def test_there_is_no_integral_action_along_u_and_the_integrator_keeps_what_it_holds():
    c = _ctl()
    weight = np.array([-800, -750, -820, -790, -805, -760]) * 65536      # mN << 16: the platform's weight
    _state(c, np.round(3000 * DIAG), u=DIAG, k_n_mm=0.1, xint=weight)
    for _ in range(500):
        _fref(c)
    assert np.abs(np.array(c.xint) - weight).max() <= 500 * c.ki_q16 * 2   # 2 um of rounding a tick at most
    _state(c, np.round(3000 * DIAG), u=None, xint=weight)                 # the stiff servo integrates it
    for _ in range(500):
        _fref(c)
    assert (np.array(c.xint) - weight).min() > 500 * c.ki_q16 * 1000


def test_hold_ignores_the_soft_direction():
    c = _ctl()
    _state(c, np.round(2000 * DIAG), u=DIAG, k_n_mm=0.0)
    soft_hold = _fref(c, MODE_HOLD)
    _state(c, np.round(2000 * DIAG), u=None)
    assert np.array_equal(soft_hold, _fref(c, MODE_HOLD)) and np.abs(soft_hold).min() > 400   # 0.6 mN/um


def test_force_mode_ignores_the_soft_direction():
    c = _ctl()
    _state(c, (0,) * 6, u=DIAG, k_n_mm=6.0, fff=(1500,) * 6)
    assert list(_fref(c, MODE_FORCE)) == [1500] * 6


@pytest.mark.parametrize("sign", [1, -1])
def test_the_extremes_stay_inside_the_clamps(sign):
    # the largest errors, velocities, gains and feed-forwards: every product is bounded (the
    # kernel's comments) and the force reference stays within x_fmax_n
    c = _ctl()
    _state(c, (sign * 40000,) * 6, (sign * 800000,) * 6, u=[sign, 1e-3, 0, 0, 0, 0], k_n_mm=6.5535,
           d_n_s_mm=0.65535, fff=(sign * 32767,) * 6, xint=(sign * c.ilim_q16,) * 6)
    f = _fref(c)
    assert np.abs(f).max() <= c.fmax and all(abs(v) < 2**30 for v in c.st)


# ----------------------------------------------------------------------------- the frame


def _frame(sp):
    """A host-encoded set-point in the board's 64-byte receive buffer, and its length."""
    (m,) = frames.encode_setpoint(sp)
    return bytearray(bytes(m.data) + bytes(64 - len(m.data))), len(m.data)


def _sp(soft=None, k=0.0, d=0.0, mode=MODE_POSITION, seq=1):
    return frames.Setpoint(seq, mode, np.full(6, 25.0), soft_dir=soft, k_soft_n_mm=k, d_soft_n_s_mm=d)


def test_the_host_frame_brings_its_soft_direction_and_gains_to_the_board():
    rx, n = _frame(_sp(AXIS, k=0.25, d=0.004))
    sp = array("i", [0] * L.B_N)
    assert n == 64 and kernels.rx_setpoint6(rx, n, sp) >= 0
    assert list(sp[L.B_SDIR:L.B_SDIR + 6]) == _q14(AXIS) and (sp[L.B_KS], sp[L.B_DS]) == (2500, 400)


def test_a_frame_of_todays_length_has_no_soft_direction():
    # a sender that knows no extension sends the 40-byte payload (DLC 48): no soft direction,
    # even over a buffer that held one
    old = bytearray(64)
    n = codec.pack_setpoint6(old, 0, 2, [25000] * 6, [0] * 6, [0] * 6, MODE_POSITION, 0, [0] * 6, 0, 0)
    assert n <= 40 and codec.fd_len(n) == 48
    rx, _ = _frame(_sp(DIAG, k=1.0))
    rx[:48] = old[:48]
    sp = array("i", [7] * L.B_N)
    assert kernels.rx_setpoint6(rx, 48, sp) >= 0 and list(sp[L.B_SDIR:L.B_N]) == [0] * 8
    c = _ctl()
    c.st[L.C_SON] = 1
    kernels.apply_sp(c.st, sp, 0)
    assert c.st[L.C_SON] == 0 and list(c.soft_dir) == [0] * 6


@pytest.mark.parametrize("scale", [0.5, 0.985, 1.015, 1.2])
def test_a_soft_direction_that_is_not_a_unit_vector_is_refused(scale):
    rx, n = _frame(_sp(DIAG))
    q = [round(scale * x) for x in _q14(DIAG)]
    for i in range(6):
        rx[40 + 2 * i:42 + 2 * i] = (q[i] & 0xFFFF).to_bytes(2, "little")
    sp = array("i", [0] * L.B_N)
    assert kernels.rx_setpoint6(rx, n, sp) == -1 and list(sp) == [0] * L.B_N


@pytest.mark.parametrize("scale", [0.996, 1.004])
def test_a_soft_direction_within_one_percent_of_unit_is_taken(scale):
    rx, n = _frame(_sp(DIAG))
    q = [round(scale * x) for x in _q14(DIAG)]
    for i in range(6):
        rx[40 + 2 * i:42 + 2 * i] = (q[i] & 0xFFFF).to_bytes(2, "little")
    assert kernels.rx_setpoint6(rx, n, array("i", [0] * L.B_N)) >= 0


def _armed_board():
    port = StubPort(StubPlant())
    b = Board(port, node=1)
    for _ in range(5):
        b.tick()
        port.advance()
    assert b.arm() == 0
    return b, port


def _send(b, port, sp, q=None):
    rx, n = _frame(sp)
    if q is not None:
        for i in range(6):
            rx[40 + 2 * i:42 + 2 * i] = (q[i] & 0xFFFF).to_bytes(2, "little")
    port.inject(codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, 1), bytes(rx[:n]), n)
    sent = port.tx_count
    b.tick()
    port.advance()
    return port.tx_count > sent


def test_a_refused_soft_direction_is_counted_and_the_tick_goes_on():
    b, port = _armed_board()
    assert _send(b, port, _sp(DIAG, k=0.5, seq=1)) and b.ctl.st[L.C_SON] == 1
    rejected = b.sp_rejected
    assert _send(b, port, _sp(AXIS, seq=2), q=[20000, 0, 0, 0, 0, 0])          # |u| = 1.22
    assert b.sp_rejected == rejected + 1 and b.applied_seq == 1
    assert list(b.ctl.soft_dir) == _q14(DIAG) and b.armed and not b.safety.latched
    assert _send(b, port, _sp(None, seq=3)) and b.applied_seq == 3 and b.ctl.st[L.C_SON] == 0


def test_a_refused_soft_direction_sets_the_rejected_status_bit():
    b, port = _armed_board()
    _send(b, port, _sp(DIAG, seq=1), q=[100, 0, 0, 0, 0, 0])
    tm = frames.decode_frame(_telemetry(port))
    assert tm.status & frames.mav.PALP_STATUS_SETPOINT_REJECTED


def _telemetry(port):
    import can

    return can.Message(arbitration_id=port.tx_last_id, is_extended_id=True, is_fd=True,
                       data=bytes(port.tx_last[:port.tx_last_len]))


def test_arming_starts_stiff_whatever_the_last_session_left():
    b, port = _armed_board()
    _send(b, port, _sp(DIAG, k=0.5, seq=1))
    b.disarm()
    assert b.arm() == 0 and b.ctl.st[L.C_SON] == 0 and list(b.ctl.soft_dir) == [0] * 6


def test_a_classic_set_point_carries_no_soft_direction():
    b, _ = _armed_board()
    sp = b.sp
    for i in range(6):
        sp[L.B_SDIR + i] = _q14(DIAG)[i]
    buf = bytearray(64)
    for i in range(6):
        n = codec.pack_setpoint_link(buf, 0, 25000, 0, 0, 1, i | (MODE_POSITION << 4))
        for k in range(n):
            b.comms.rx[k] = buf[k]
        b.comms._rx_setpoint_link(n)
    assert b.sp_staged and list(sp[L.B_SDIR:L.B_N]) == [0] * 8
