"""The protocol's limits, held alike by the host (palp_protocol) and the board (palp_fw):
transfer size, the id's type field, value ranges, open streams, the reassembly timeout."""
import can
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_fw import kernels
from palp_fw import mavlink as fwmav
from palp_protocol import ctrlplane as C
from palp_protocol import frames as F
from palp_protocol import ids
from palp_protocol.frames import Rejected
from palp_protocol.generated import palpation as mav
from palp_protocol.transport import Transport

CID = ids.ctrl_id(1, to_board=False)
KEY = bytes(range(32))


def _largest_packet() -> bytes:
    """A signed packet with a 255-byte payload: 280 bytes, the most a transfer may carry."""
    cp = C.ControlPlane(1, secret_key=KEY)
    pkt = bytearray(cp.pack(mav.MAVLink_palp_fault_message(1.0, 1, 2, b"x" * 40)))
    # stretch the payload to 255 bytes: the reassembler reads lengths, not CRCs
    body = bytes(pkt[10:10 + pkt[1]]) + bytes(255 - pkt[1])
    return bytes([0xFD, 255]) + bytes(pkt[2:10]) + body + bytes(2 + 13)


def _host(frames, t_ms=0):
    r = C.Reassembler()
    return r, [r.feed(CID, f, t_ms) for f in frames]


def _board(frames, fd, t_ms=0):
    r = fwmav.Reassembler(fd)
    return r, [r.feed(bytearray(f), len(f), t_ms) for f in frames]


# ----------------------------------------------------------------------------- transfer size


@pytest.mark.parametrize("fd", [True, False])
def test_a_280_byte_packet_is_taken_by_both_sides(fd):
    pkt = _largest_packet()
    assert len(pkt) == 280
    frames = C.segment(pkt, 4, fd)
    _, host = _host(frames)
    _, board = _board(frames, fd)
    assert host[-1] == pkt and board[-1] == 280


@pytest.mark.parametrize("fd", [True, False])
def test_a_300_byte_transfer_is_refused_by_both_sides(fd):
    # the largest packet and 20 zero bytes, cut as if they were one 300-byte packet
    frames = C.segment(_largest_packet() + bytes(20), 4, fd)
    host_r, host = _host(frames)
    board_r, board = _board(frames, fd)
    assert not [o for o in host if isinstance(o, bytes)], "the host took a 300-byte transfer"
    assert not [o for o in board if o > 0], "the board took a 300-byte transfer"
    assert host_r.counters["transfers"] == 0 and board_r.counters[0] == 0


def test_more_than_280_bytes_before_the_last_frame_is_an_overflow_on_both_sides():
    frames = C.segment(_largest_packet() + bytes(20), 4, fd=False)
    host_r, host = _host(frames)
    board_r, board = _board(frames, False)
    assert host_r.counters["overflow"] == 1 and board_r.counters[4] == 1
    assert fwmav.RX_OVERFLOW in board


def test_an_fd_last_frame_padded_past_the_next_valid_length_is_refused_by_both_sides():
    pkt = C.ControlPlane(1).pack(mav.MAVLink_palp_command_message(0, 0, 0, 0, 2, 1))
    (frame,) = C.segment(pkt, 1, fd=True)
    padded = frame[:-1] + bytes(64 - len(frame)) + frame[-1:]   # a valid FD length, but not the next one
    assert len(frame) < 64
    host_r, host = _host([padded])
    board_r, board = _board([padded], True)
    assert isinstance(host[0], Rejected) and host_r.counters["bad_packet"] == 1
    assert board[0] == fwmav.RX_BAD_PACKET


def test_zero_frames_after_the_packet_are_refused_by_both_sides():
    pkt = C.ControlPlane(1).pack(mav.MAVLink_palp_command_message(0, 0, 0, 0, 2, 1))
    frames = C.segment(pkt + bytes(7), 1, fd=False)    # one frame of nothing but padding
    _, host = _host(frames)
    _, board = _board(frames, False)
    assert isinstance(host[-1], Rejected) and board[-1] == fwmav.RX_BAD_PACKET


# ----------------------------------------------------------------------------- the type field


@pytest.fixture
def heartbeat_on():
    """Sends a board heartbeat on a given CTRL_UP id to a fresh Transport; returns what it polled."""
    buses = []

    def send(can_id):
        host = can.Bus(interface="virtual", channel=f"limits-{can_id}", fd=True)
        board = can.Bus(interface="virtual", channel=f"limits-{can_id}", fd=True)
        buses.extend((host, board))
        t = Transport(host)
        pkt = C.ControlPlane(1).pack(mav.MAVLink_palp_heartbeat_message(1, 0, 0, 0, 0, 1, 0))
        for f in C.segment(pkt, 0, True):
            board.send(can.Message(arbitration_id=can_id, data=f, is_extended_id=True, is_fd=True))
        return t, t.poll(timeout=0.1)

    yield send
    for b in buses:
        b.shutdown()


def test_the_host_refuses_control_frames_on_a_ctrl_up_id_with_a_non_zero_type(heartbeat_on):
    t, events = heartbeat_on(ids.make_id(ids.CLASS_CTRL_UP, 7, 1))
    assert events == [] and t.counters["unknown_id"] == 1 and t.reassembler.open_streams == 0


def test_the_host_takes_the_same_packet_on_its_ctrl_up_id(heartbeat_on):
    _, events = heartbeat_on(CID)
    assert [e.get_type() for e in events] == ["PALP_HEARTBEAT"]


# ----------------------------------------------------------------------------- value ranges


def _telemetry6(t_us=1000, mode=3):
    payload = mav.mavlink_map[ids.MSG_TELEMETRY6].unpacker.pack(t_us, 1, 1, 0, *([0] * 18), mode, *([0] * 6))
    return can.Message(arbitration_id=ids.rt_id(ids.MSG_TELEMETRY6, 1), data=payload[:47] + b"\0",
                       is_extended_id=True, is_fd=True)


def test_telemetry_below_2_pow_30_us_is_taken():
    assert isinstance(F.decode_frame(_telemetry6(t_us=(1 << 30) - 1)), F.Telemetry)


@pytest.mark.parametrize("t_us", [1 << 30, (1 << 32) - 1])
def test_telemetry_at_or_past_2_pow_30_us_is_refused(t_us):
    d = F.decode_frame(_telemetry6(t_us=t_us))
    assert isinstance(d, Rejected) and "2**30" in d.reason


def test_board_status_past_2_pow_30_us_is_refused():
    payload = mav.mavlink_map[ids.MSG_BOARD_STATUS].unpacker.pack(1 << 30, 0, 0, 0)
    msg = can.Message(arbitration_id=ids.rt_id(ids.MSG_BOARD_STATUS, 1), data=payload, is_extended_id=True)
    assert isinstance(F.decode_frame(msg), Rejected)


def test_telemetry_with_a_mode_that_is_no_palp_mode_is_refused():
    assert isinstance(F.decode_frame(_telemetry6(mode=4)), Rejected)


def _setpoint6(flags):
    raw = F.setpoint_to_raw(F.Setpoint(5, F.MODE_POSITION, np.full(6, 20.0)))
    payload = bytearray(F.encode_raw_setpoint(raw, 1)[0].data)
    payload[39] = flags
    return bytes(payload)


def _rx(data):
    """The board's 64-byte receive buffer holding a frame."""
    return bytearray(data) + bytearray(64 - len(data))


@pytest.mark.parametrize("flags", [4, 0x80, 0xFF])
def test_a_setpoint_with_an_undefined_flag_bit_is_refused_by_the_host_decoder(flags):
    msg = can.Message(arbitration_id=ids.rt_id(ids.MSG_SETPOINT6, 1), data=_setpoint6(flags),
                      is_extended_id=True, is_fd=True)
    assert isinstance(F.decode_frame(msg), Rejected)


@pytest.mark.parametrize("flags", [4, 0x80, 0xFF])
def test_a_setpoint_with_an_undefined_flag_bit_is_refused_by_the_board(flags):
    sp = [0] * 64
    assert kernels.rx_setpoint6(_rx(_setpoint6(flags)), 48, sp) == -1 and sp == [0] * 64


@pytest.mark.parametrize("flags", [0, 1, 2, 3])
def test_every_defined_flag_combination_is_taken_by_the_board(flags):
    assert kernels.rx_setpoint6(_rx(_setpoint6(flags)), 48, [0] * 64) >> 18 == flags


def test_the_host_encoder_refuses_an_undefined_flag_bit():
    with pytest.raises(ValueError, match="PALP_SP_FLAG"):
        F.setpoint_to_raw(F.Setpoint(1, F.MODE_POSITION, np.full(6, 20.0), flags=4))


# ----------------------------------------------------------------------------- open streams


def test_start_frames_on_50000_ids_hold_at_most_max_streams_transfers():
    r = C.Reassembler()
    start = C.segment(bytes([0xFD, 100]) + bytes(110), 0, fd=False)[0]
    for node in range(50_000):
        r.feed(ids.make_id(ids.CLASS_CTRL_UP, node % (1 << 18), 1), start, 0)
    assert r.open_streams == C.MAX_STREAMS and r.counters["streams"] == 50_000 - C.MAX_STREAMS


def test_a_full_table_takes_a_new_transfer_once_the_old_ones_time_out():
    r = C.Reassembler()
    start = C.segment(bytes([0xFD, 100]) + bytes(110), 0, fd=False)[0]
    for k in range(C.MAX_STREAMS):
        r.feed(1000 + k, start, 0)
    pkt = C.ControlPlane(1).pack(mav.MAVLink_palp_command_message(0, 0, 0, 0, 2, 1))
    outs = [r.feed(CID, f, C.TIMEOUT_MS + 1) for f in C.segment(pkt, 3, fd=False)]
    assert outs[-1] == pkt and r.counters["timeout"] == C.MAX_STREAMS


# ----------------------------------------------------------------------------- the timeout


def _two_frames():
    return C.segment(C.ControlPlane(1).pack(mav.MAVLink_palp_command_message(0, 0, 0, 0, 2, 1)), 2, fd=False)[:2]


def test_a_frame_exactly_100_ms_after_the_start_is_in_time_on_both_sides():
    a, b = _two_frames()
    r, h = C.Reassembler(), fwmav.Reassembler(False)
    r.feed(CID, a, 5_000)
    h.feed(bytearray(a), len(a), 5_000)
    assert r.feed(CID, b, 5_100) is None and h.feed(bytearray(b), len(b), 5_100) == 0


def test_a_frame_101_ms_after_the_start_is_late_on_both_sides():
    a, b = _two_frames()
    r, h = C.Reassembler(), fwmav.Reassembler(False)
    r.feed(CID, a, 5_000)
    h.feed(bytearray(a), len(a), 5_000)
    assert isinstance(r.feed(CID, b, 5_101), Rejected) and h.feed(bytearray(b), len(b), 5_101) == fwmav.RX_TIMEOUT


def test_the_host_reassembly_timeout_is_whole_milliseconds():
    with pytest.raises(ValueError, match="whole number of ms"):
        C.Reassembler(timeout_ms=0.1)


@settings(max_examples=300, deadline=None, database=None)
@given(t0=st.integers(0, (1 << 29) - 1), dt=st.integers(0, 300))
def test_host_and_board_give_the_same_timeout_verdict_at_every_delay(t0, dt):
    a, b = _two_frames()
    r, h = C.Reassembler(), fwmav.Reassembler(False)
    r.feed(CID, a, t0)
    h.feed(bytearray(a), len(a), t0)
    host_late = isinstance(r.feed(CID, b, t0 + dt), Rejected)
    board_late = h.feed(bytearray(b), len(b), t0 + dt) == fwmav.RX_TIMEOUT
    assert host_late == board_late == (dt > 100)
