"""The board's watchdog: safe state within 20 ms of the last valid set-point, latched until cleared.

"Host killed mid-session" is this case: the set-points stop and nothing else arrives.
"""
import can
from rig import ST

from palp_protocol.generated import palpation as mav

WATCHDOG_S = 0.020


def _stop_and_time_safe_state(rig):
    t_last = rig.plant.t  # the last set-point was applied on the tick that ended here
    ticks = rig.step_until(rig.in_safe_state, 200, "the watchdog's safe state")
    return rig.plant.t - t_last, ticks


def test_host_gone_puts_the_board_in_its_safe_state_within_20_ms(make_rig):
    rig = make_rig()
    rig.armed_and_streaming(50)
    elapsed_s, _ = _stop_and_time_safe_state(rig)
    assert elapsed_s <= WATCHDOG_S + 1e-9, f"safe state {elapsed_s * 1e3:.1f} ms after the last set-point"


def test_the_watchdog_fault_is_latched_and_reported_to_the_host(make_rig):
    rig = make_rig()
    rig.armed_and_streaming(50)
    _stop_and_time_safe_state(rig)
    rig.step(5)
    assert rig.board.safety.latched & ST.ST_WATCHDOG
    assert [f.code for f in rig.transport.faults] == [mav.PALP_FAULT_WATCHDOG]


def test_invalid_frames_do_not_feed_the_watchdog(make_rig):
    rig = make_rig()
    seq = rig.armed_and_streaming(50)
    t_last = rig.plant.t
    sp_id = rig.board.comms.id_sp6
    for k in range(40):
        if rig.in_safe_state():
            break
        # garbage on the set-point id, and a stale (already used) sequence number
        rig.host_raw_bus.send(can.Message(arbitration_id=sp_id, data=bytes([0xFF] * 48), is_extended_id=True,
                                          is_fd=True))
        rig.transport.send_setpoint(rig.hold_setpoint(seq - k))
        rig.step()
    assert rig.in_safe_state()
    assert rig.plant.t - t_last <= WATCHDOG_S + 1e-9


def test_set_points_after_the_trip_do_not_unlatch_it(make_rig):
    rig = make_rig()
    seq = rig.armed_and_streaming(50)
    _stop_and_time_safe_state(rig)
    for k in range(100):
        rig.transport.send_setpoint(rig.hold_setpoint(seq + 1 + k))
        rig.step()
    assert rig.in_safe_state()


def test_arm_is_refused_while_the_watchdog_fault_is_latched(make_rig):
    rig = make_rig()
    rig.armed_and_streaming(50)
    _stop_and_time_safe_state(rig)
    ack = rig.command(rig.transport.arm)
    assert ack.result == mav.PALP_RESULT_FAULT_ACTIVE
    assert ack.result_param == mav.PALP_FAULT_WATCHDOG
    assert not rig.board.armed


def test_an_explicit_clear_then_arm_re_arms(make_rig):
    rig = make_rig()
    rig.armed_and_streaming(50)
    _stop_and_time_safe_state(rig)
    assert rig.command(rig.transport.clear_fault).result == mav.PALP_RESULT_ACCEPTED
    assert not rig.board.armed  # clearing alone never re-arms
    assert rig.command(rig.transport.arm).result == mav.PALP_RESULT_ACCEPTED
    assert rig.board.armed
