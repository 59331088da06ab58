"""SETPOINT6's soft direction (issue 16): MAVLink-2 extension fields soft_dir_q14 (a unit
vector in link space, Q14), k_soft_dn_m (0.1 N/m) and d_soft_cn_s_m (0.01 N*s/m), in physical
units on palp_protocol.frames.Setpoint (soft_dir, k_soft_n_mm, d_soft_n_s_mm)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_fw import codec
from palp_protocol import frames as F
from palp_protocol import ids
from palp_protocol.transport import Transport

FAST = settings(max_examples=500, deadline=None, database=None)


def _sp(soft=None, k=0.0, d=0.0, mode=F.MODE_POSITION, flags=0):
    return F.Setpoint(9, mode, np.full(6, 25.0), np.arange(6.0), -np.arange(6.0) / 10, flags=flags,
                      soft_dir=None if soft is None else np.asarray(soft, float), k_soft_n_mm=k, d_soft_n_s_mm=d)


def _direction():
    comp = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
    return st.lists(comp, min_size=6, max_size=6).filter(lambda u: math.hypot(*u) > 1e-6)


@FAST
@given(u=_direction(), k=st.floats(0, F.SOFT_K_MAX_N_MM), d=st.floats(0, F.SOFT_D_MAX_N_S_MM))
def test_a_soft_direction_and_its_gains_round_trip_in_physical_units(u, k, d):
    d_ = F.decode_frame(F.encode_setpoint(_sp(u, k, d))[0])
    unit = np.asarray(u) / math.hypot(*u)
    assert isinstance(d_, F.Setpoint) and not d_.flags & F.SP_FLAG_CLAMPED
    np.testing.assert_allclose(d_.soft_dir, unit, atol=0.5 / F.SOFT_Q + 1e-12)
    assert abs(d_.k_soft_n_mm - k) <= 0.5e-4 + 1e-12 and abs(d_.d_soft_n_s_mm - d) <= 0.5e-5 + 1e-12


@FAST
@given(u=_direction())
def test_the_host_sends_only_soft_directions_the_board_takes(u):
    raw = F.setpoint_to_raw(_sp(u))
    assert F.soft_dir_ok(raw.soft_dir) and any(raw.soft_dir)
    n2 = sum(q * q for q in raw.soft_dir)
    assert abs(n2 - 2**28) < 2**28 * 1e-3


def test_a_set_point_with_a_soft_direction_is_56_bytes_in_a_64_byte_frame():
    (m,) = F.encode_setpoint(_sp([1, 0, 0, 0, 0, 0], 0.1, 0.001))
    assert len(m.data) == 64 and m.is_fd
    assert F.mav.MAVLink_setpoint6_message.unpacker.size == 56


def test_no_soft_direction_is_the_frame_of_protocol_version_2_byte_for_byte():
    sp = _sp(None, k=1.0, d=0.1)        # gains without a direction are not sent
    (m,) = F.encode_setpoint(sp)
    r = F.setpoint_to_raw(sp)
    v2 = F.mav.MAVLink_setpoint6_message.unpacker.pack(r.seq, *r.ref, *r.vel, *r.force_ff, r.mode, r.flags,
                                                        *[0] * 8)[:40]
    assert len(m.data) == 48 and bytes(m.data) == v2.rstrip(b"\0") + bytes(48 - len(v2.rstrip(b"\0")))
    d = F.decode_frame(m)
    assert d.soft_dir is None and d.k_soft_n_mm == 0 and d.d_soft_n_s_mm == 0


@pytest.mark.parametrize("soft", [[0] * 6, [np.nan, 1, 0, 0, 0, 0], [np.inf, 0, 0, 0, 0, 0], [-0.0] * 6])
def test_a_zero_or_non_finite_soft_direction_becomes_none_and_is_flagged(soft):
    r = F.setpoint_to_raw(_sp(soft, k=1.0))
    assert r.soft_dir == [0] * 6 and r.k_soft == 0 and r.flags & F.SP_FLAG_CLAMPED


def test_a_huge_soft_direction_is_normalised_not_overflowed():
    r = F.setpoint_to_raw(_sp([1e300, 1e300, 0, 0, 0, 0]))
    assert r.soft_dir == [11585, 11585, 0, 0, 0, 0] and not r.flags & F.SP_FLAG_CLAMPED


@pytest.mark.parametrize("k, d, want", [(-1.0, 0.0, (0, 0)), (7.0, 0.0, (65535, 0)), (0.0, 0.7, (0, 65535)),
                                        (np.nan, 0.0, (0, 0)), (0.0, -np.inf, (0, 0))])
def test_soft_gains_outside_the_wire_range_are_clamped_and_flagged(k, d, want):
    r = F.setpoint_to_raw(_sp([0, 1, 0, 0, 0, 0], k, d))
    assert (r.k_soft, r.d_soft) == want and r.flags & F.SP_FLAG_CLAMPED and r.soft_dir[1] == 16384


def test_a_soft_direction_of_the_wrong_shape_is_a_clear_error():
    with pytest.raises(ValueError, match="6 values"):
        F.encode_setpoint(_sp([1, 0, 0]))


def test_classic_can_refuses_a_soft_direction_naming_can_fd():
    with pytest.raises(ValueError, match="CAN FD"):
        F.encode_setpoint(_sp([1, 0, 0, 0, 0, 0], 0.5), fd=False)
    assert len(F.encode_setpoint(_sp(None), fd=False)) == 6


def test_a_transport_on_classic_can_refuses_a_soft_direction(list_bus):
    bus = list_bus([])
    bus.send = lambda msg, timeout=None: pytest.fail("a frame went out")
    t = Transport(bus, node=1, fd=False)
    with pytest.raises(ValueError, match="CAN FD"):
        t.send_setpoint(_sp([1, 0, 0, 0, 0, 0]))


def _wire(q, n=56):
    r = F.setpoint_to_raw(_sp([1, 0, 0, 0, 0, 0], 0.5, 0.01))
    r.soft_dir = list(q)
    payload = F.mav.MAVLink_setpoint6_message.unpacker.pack(r.seq, *r.ref, *r.vel, *r.force_ff, r.mode, r.flags,
                                                             *r.soft_dir, r.k_soft, r.d_soft)
    import can

    return can.Message(arbitration_id=ids.rt_id(ids.MSG_SETPOINT6, 1), is_extended_id=True, is_fd=True,
                       data=payload[:n] + bytes(64 - n))


@pytest.mark.parametrize("q", [[16384 * 1.02] + [0] * 5, [16000, 0, 0, 0, 0, 0], [-32768] * 6, [1, 0, 0, 0, 0, 0]])
def test_the_host_decoder_refuses_a_soft_direction_that_is_not_a_unit_vector(q):
    d = F.decode_frame(_wire([int(x) for x in q]))
    assert isinstance(d, F.Rejected) and "unit vector" in d.reason


def test_the_host_decoder_and_the_board_take_the_same_soft_directions():
    from palp_fw import kernels

    for q in ([16384, 0, 0, 0, 0, 0], [16466, 0, 0, 0, 0, 0], [16465, 0, 0, 0, 0, 0], [16302, 0, 0, 0, 0, 0],
              [16301, 0, 0, 0, 0, 0], [11585, -11585, 0, 0, 0, 0], [0] * 6, [2, 3, 0, 0, 0, -4]):
        m = _wire(q)
        rx = bytearray(m.data)
        board = kernels.rx_setpoint6(rx, len(m.data), [0] * 40) >= 0
        assert board == (not isinstance(F.decode_frame(m), F.Rejected)) == F.soft_dir_ok(q), q


def test_the_firmware_codec_reads_the_extension_the_host_wrote():
    (m,) = F.encode_setpoint(_sp([0, 0, 3, 4, 0, 0], 1.2345, 0.0321))
    out = [0] * codec.SETPOINT6_NVALUES
    codec.unpack_setpoint6(m.data, len(m.data), out)
    assert out[codec.SETPOINT6_SOFT_DIR_Q14:codec.SETPOINT6_SOFT_DIR_Q14 + 6] == [0, 0, 9830, 13107, 0, 0]
    assert (out[codec.SETPOINT6_K_SOFT_DN_M], out[codec.SETPOINT6_D_SOFT_CN_S_M]) == (12345, 3210)
