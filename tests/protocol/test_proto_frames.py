"""Real-time frames: physical round trips, clamping, and rejection of bad input."""
import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palp_protocol import frames as F
from palp_protocol import ids

FAST = settings(max_examples=1_000, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def _sp(mode=F.MODE_POSITION, ref=None, vel=None, ff=None, seq=9):
    return F.Setpoint(seq, mode, np.full(6, 25.0) if ref is None else np.asarray(ref, float),
                      np.zeros(6) if vel is None else np.asarray(vel, float),
                      np.zeros(6) if ff is None else np.asarray(ff, float))


def _tm(wrench=None, status=1):
    return F.Telemetry(seq=300, setpoint_seq=299, t_us=123_456_789, status=status, mode=F.MODE_POSITION,
                       link_mm=np.array([0.0, 10.001, 25.0, 33.333, 49.999, 50.0]),
                       p1_kpa=np.array([0.0, 100.01, 200.0, 300.0, 400.0, 500.0]),
                       p2_kpa=np.array([500.0, 400.0, 300.0, 200.0, 100.0, 0.0]), wrench=wrench)


# ----------------------------------------------------------------------------- set-points


def test_fd_setpoint_is_one_48_byte_frame_on_the_setpoint_class():
    (m,) = F.encode_setpoint(_sp(), node=4)
    assert m.is_fd and m.is_extended_id and len(m.data) == 48
    assert ids.parse_id(m.arbitration_id) == (ids.CLASS_SETPOINT, ids.MSG_SETPOINT6, 4)


def test_fd_setpoint_round_trips_in_physical_units():
    sp = _sp(ref=[0, 10.001, 25, 33.3, 49.9, 50], vel=[-327.67, -1.25, 0, 0.01, 2, 327.67],
             ff=[-32.767, -1.5, 0, 0.001, 2, 32.767])
    d = F.decode_frame(F.encode_setpoint(sp)[0])
    assert isinstance(d, F.Setpoint) and d.seq == 9 and d.mode == F.MODE_POSITION and d.flags == 0
    np.testing.assert_allclose(d.ref, sp.ref, atol=0.0005)
    np.testing.assert_allclose(d.vel_mm_s, sp.vel_mm_s, atol=0.005)
    np.testing.assert_allclose(d.force_ff_n, sp.force_ff_n, atol=0.0005)


def test_force_mode_ref_carries_signed_newtons():
    sp = _sp(mode=F.MODE_FORCE, ref=[-20.0, -0.001, 0, 0.5, 10, 32.0])
    d = F.decode_frame(F.encode_setpoint(sp)[0])
    np.testing.assert_allclose(d.ref, sp.ref, atol=0.0005)


def test_out_of_stroke_reference_is_clamped_and_flagged():
    d = F.decode_frame(F.encode_setpoint(_sp(ref=[-1, 25, 25, 25, 25, 80]))[0])
    assert d.flags & F.SP_FLAG_CLAMPED
    assert d.ref[0] == 0.0 and d.ref[5] == 50.0


def test_clamping_honours_a_shorter_stroke():
    raw = F.setpoint_to_raw(_sp(ref=[40] * 6), stroke_mm=30.0)
    assert raw.ref == [30000] * 6 and raw.flags & F.SP_FLAG_CLAMPED


def test_excess_velocity_and_force_are_clamped_and_flagged():
    raw = F.setpoint_to_raw(_sp(vel=[1000, 0, 0, 0, 0, 0], ff=[0, -99, 0, 0, 0, 0]))
    assert raw.vel[0] == 32767 and raw.force_ff[1] == -32767 and raw.flags & F.SP_FLAG_CLAMPED


def test_in_range_setpoint_is_not_flagged():
    assert not F.setpoint_to_raw(_sp()).flags & F.SP_FLAG_CLAMPED


def test_nan_reference_becomes_a_flagged_hold():
    raw = F.setpoint_to_raw(_sp(ref=[25, np.nan, 25, 25, 25, 25]))
    assert raw.mode == F.MODE_HOLD and raw.flags & F.SP_FLAG_CLAMPED


def test_infinite_feed_forward_becomes_zero_and_flagged():
    raw = F.setpoint_to_raw(_sp(vel=[np.inf, 0, 0, 0, 0, 0]))
    assert raw.vel[0] == 0 and raw.mode == F.MODE_POSITION and raw.flags & F.SP_FLAG_CLAMPED


def test_unknown_mode_is_a_clear_error():
    with pytest.raises(ValueError, match="not a PALP_MODE"):
        F.encode_setpoint(_sp(mode=7))


def test_wrong_number_of_links_is_a_clear_error():
    with pytest.raises(ValueError, match="expected 6 values"):
        F.encode_setpoint(_sp(ref=[25.0] * 5))


def test_sequence_wraps_at_16_bits():
    assert F.decode_frame(F.encode_setpoint(_sp(seq=65537))[0]).seq == 1


def test_classic_setpoint_is_six_frames_of_at_most_8_bytes():
    msgs = F.encode_setpoint(_sp(), fd=False)
    assert len(msgs) == 6 and all(len(m.data) <= 8 and not m.is_fd for m in msgs)


def test_classic_setpoint_links_carry_index_mode_and_values():
    sp = _sp(ref=[1, 2, 3, 4, 5, 6], vel=[1, 2, 3, 4, 5, 6])
    ds = [F.decode_frame(m) for m in F.encode_setpoint(sp, fd=False)]
    assert [d.link for d in ds] == list(range(6))
    assert all(d.mode == F.MODE_POSITION and d.seq == 9 for d in ds)
    np.testing.assert_allclose([d.ref for d in ds], [1, 2, 3, 4, 5, 6])


# ----------------------------------------------------------------------------- telemetry


def test_fd_telemetry_without_wrench_fits_48_bytes():
    (m,) = F.encode_telemetry(_tm())
    assert len(m.data) == 48


def test_fd_telemetry_round_trips_in_physical_units():
    tm = _tm()
    d = F.decode_frame(F.encode_telemetry(tm)[0])
    assert isinstance(d, F.Telemetry) and (d.seq, d.setpoint_seq, d.t_us) == (300, 299, 123_456_789)
    np.testing.assert_allclose(d.link_mm, tm.link_mm, atol=0.0005)
    np.testing.assert_allclose(d.p1_kpa, tm.p1_kpa, atol=0.005)
    np.testing.assert_allclose(d.p2_kpa, tm.p2_kpa, atol=0.005)
    assert d.wrench is None


def test_fd_telemetry_with_wrench_uses_64_bytes_and_sets_ft_present():
    w = np.array([0.5, -1.25, -3.0, 12.3, -4.5, 0.0])
    (m,) = F.encode_telemetry(_tm(wrench=w))
    d = F.decode_frame(m)
    assert len(m.data) == 64 and d.status & F.STATUS_FT_PRESENT
    np.testing.assert_allclose(d.wrench, w, atol=0.05)


def test_board_time_wraps_at_2_pow_30():
    tm = _tm()
    tm.t_us = 2**30 + 5
    assert F.decode_frame(F.encode_telemetry(tm)[0]).t_us == 5


def test_classic_telemetry_reassembles_into_one_sample():
    asm = F.ClassicTelemetryAssembler()
    asm.last_setpoint_seq = 299
    w = np.array([0.5, -1.25, -3.0, 12.3, -4.5, 0.0])
    outs = [asm.feed(F.decode_frame(m)) for m in F.encode_telemetry(_tm(wrench=w), fd=False)]
    assert outs[:-1] == [None] * 8
    tm = outs[-1]
    assert isinstance(tm, F.Telemetry) and tm.setpoint_seq == 299 and tm.t_us == 123_456_789
    np.testing.assert_allclose(tm.link_mm, _tm().link_mm, atol=0.0005)
    np.testing.assert_allclose(tm.wrench, w, atol=0.05)


def test_classic_telemetry_with_a_missing_link_is_rejected():
    asm = F.ClassicTelemetryAssembler()
    msgs = F.encode_telemetry(_tm(), fd=False)
    del msgs[2]
    out = [asm.feed(F.decode_frame(m)) for m in msgs][-1]
    assert isinstance(out, F.Rejected) and "missing links [2]" in out.reason


# ----------------------------------------------------------------------------- rejection


def _msg(can_id, data, ext=True):
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=ext, is_fd=len(data) > 8)


def test_standard_id_is_rejected():
    assert "11-bit" in F.decode_frame(_msg(0x123, b"\x01", ext=False)).reason


def test_unknown_message_type_is_rejected():
    r = F.decode_frame(_msg(ids.make_id(ids.CLASS_TELEMETRY, 999, 1), b"\x01"))
    assert isinstance(r, F.Rejected) and "unknown" in r.reason


def test_message_in_the_wrong_class_is_rejected():
    r = F.decode_frame(_msg(ids.make_id(ids.CLASS_TELEMETRY, ids.MSG_SETPOINT6, 1), b"\x01"))
    assert "travels in class" in r.reason


def test_empty_frame_is_rejected():
    assert "empty" in F.decode_frame(_msg(ids.rt_id(ids.MSG_SETPOINT6, 1), b"")).reason


def test_nonzero_bytes_past_the_payload_are_rejected():
    data = bytes(F.encode_setpoint(_sp())[0].data)[:40] + b"\x00" * 23 + b"\x01"   # byte 63, past 56
    assert "not zero padding" in F.decode_frame(_msg(ids.rt_id(ids.MSG_SETPOINT6, 1), data)).reason


def test_invalid_mode_on_the_wire_is_rejected():
    data = bytearray(F.encode_setpoint(_sp())[0].data)
    data[38] = 9  # mode byte (after seq, ref, vel, force_ff)
    assert "not a PALP_MODE" in F.decode_frame(_msg(ids.rt_id(ids.MSG_SETPOINT6, 1), bytes(data))).reason


def test_link_index_out_of_range_is_rejected():
    data = bytearray(F.encode_setpoint(_sp(), fd=False)[0].data)
    data[7] = 0x36  # link 6, POSITION
    assert "link index 6" in F.decode_frame(_msg(ids.rt_id(ids.MSG_SETPOINT_LINK, 1), bytes(data))).reason


def test_truncated_payload_reads_missing_bytes_as_zero():
    d = F.decode_frame(_msg(ids.rt_id(ids.MSG_TELEMETRY6, 1), b"\x05"))
    assert isinstance(d, F.Telemetry) and d.t_us == 5 and not d.link_mm.any()


def test_a_non_message_is_rejected_not_raised():
    assert isinstance(F.decode_frame(object()), F.Rejected)


_RT_TYPES = list(ids.RT_CLASS)


_raw_frame = st.tuples(st.integers(0, 7), st.one_of(st.sampled_from(_RT_TYPES), st.integers(0, ids.TYPE_MASK)),
                       st.integers(0, 255), st.binary(max_size=64), st.booleans(), st.booleans(), st.booleans())


# Each example is a batch of 10 frames: 1,000 examples throw 10,000 random frames at the decoder.
@FAST
@given(batch=st.lists(_raw_frame, min_size=10, max_size=10))
def test_decode_frame_never_raises_on_random_frames(batch):
    for cls, mt, node, data, ext, rtr, err in batch:
        can_id = (cls << 26) | (mt << 8) | node
        m = can.Message(arbitration_id=can_id if ext else can_id & 0x7FF, data=data, is_extended_id=ext,
                        is_fd=len(data) > 8, is_remote_frame=rtr and len(data) <= 8 and not err,
                        is_error_frame=err)
        d = F.decode_frame(m)
        assert isinstance(d, (F.Setpoint, F.Telemetry, F.SetpointLink, F.TelemetryLink, F.BoardStatus,
                              F.WrenchHalf, F.Rejected))


@settings(max_examples=300, deadline=None, database=None)
@given(seq=st.integers(0, 65535), mode=st.sampled_from([F.MODE_HOLD, F.MODE_POSITION]),
       ref=st.lists(st.floats(0, 50), min_size=6, max_size=6),
       vel=st.lists(st.floats(-327, 327), min_size=6, max_size=6))
def test_in_range_setpoints_round_trip_within_one_count(seq, mode, ref, vel):
    d = F.decode_frame(F.encode_setpoint(_sp(mode=mode, ref=ref, vel=vel, seq=seq))[0])
    assert d.seq == seq and d.mode == mode and not d.flags
    np.testing.assert_allclose(d.ref, ref, atol=0.0005 + 1e-9)
    np.testing.assert_allclose(d.vel_mm_s, vel, atol=0.005 + 1e-9)
