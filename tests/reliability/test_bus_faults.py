"""CAN faults between host and board: the session survives what it can, and counts what it lost."""
from rig import ST, with_faults

START = 0.35  # after arm and tare: the faults hit the running loop


def _run(make_rig, faults, **session):
    rig = make_rig(faults, **session)
    return rig, rig.session().run()


def test_dropped_frames_are_counted_on_both_sides_and_the_loop_runs_on(make_rig):
    rig, s = _run(make_rig, with_faults(seed=4, board_bus=dict(drop_rate=0.05, start_s=START),
                                        host_bus=dict(drop_rate=0.05, start_s=START)))
    assert s["ok"], s["error"]
    assert s["missed_telemetry"] > 0
    assert rig.board.sp_missing > 0
    assert not rig.board.safety.latched  # 5 % loss never starves the 20 ms watchdog


def test_duplicated_set_points_are_applied_once(make_rig):
    rig, s = _run(make_rig, with_faults(seed=4, host_bus=dict(duplicate_rate=0.2, directions="tx", start_s=START)))
    assert s["ok"], s["error"]
    dups = rig.host_bus.counters["duplicated"]
    # every duplicate is refused as not newer (the last one may still be on the bus at the end)
    assert dups > 0 and rig.board.sp_out_of_order >= dups - 1


def test_delayed_frames_keep_the_loop_running(make_rig):
    rig, s = _run(make_rig, with_faults(board_bus=dict(delay_ticks=2), host_bus=dict(delay_ticks=2)))
    assert s["ok"], s["error"]
    assert not rig.board.safety.latched


def test_board_bus_off_shorter_than_3_periods_is_ridden_through(make_rig):
    rig, s = _run(make_rig, with_faults(board_bus=dict(bus_off_at_s=0.4, bus_off_for_s=0.002)))
    assert s["ok"], s["error"]
    assert rig.installed.board_bus.counters["bus_off_tx"] > 0
    assert not rig.board.safety.latched


def test_board_bus_off_of_10_ms_ends_the_session_and_leaves_the_board_safe(make_rig):
    rig, s = _run(make_rig, with_faults(board_bus=dict(bus_off_at_s=0.4, bus_off_for_s=0.010)))
    assert not s["ok"] and "offline" in s["error"]
    # the host stops streaming once the board is offline, and its DISARM is sent while the board
    # is still off the bus: the watchdog is what makes the board safe here
    assert rig.in_safe_state()


def test_board_bus_off_longer_than_the_watchdog_trips_it(make_rig):
    rig, s = _run(make_rig, with_faults(board_bus=dict(bus_off_at_s=0.4, bus_off_for_s=0.050)))
    assert rig.board.safety.latched & ST.ST_WATCHDOG
    assert rig.in_safe_state()
    assert not s["ok"] and "offline" in s["error"]


def test_lost_set_points_trip_the_watchdog_and_the_host_hears_why(make_rig):
    rig, s = _run(make_rig, with_faults(host_bus=dict(drop_rate=1.0, directions="tx", start_s=0.4, stop_s=0.45)))
    assert rig.board.safety.latched & ST.ST_WATCHDOG
    assert any("watchdog" in f["text"] for f in s["faults"] if f["source"] == "board"), s["faults"]


def test_reordered_telemetry_does_not_cut_the_session_short(make_rig):
    rig, s = _run(make_rig, with_faults(seed=4, board_bus=dict(reorder_rate=0.1, directions="tx", start_s=START)))
    cfg = rig.scenario.session
    assert s["run_s"] < cfg.duration_s + 0.1, f"board clock jumped to {s['run_s']} s"
    assert s["cycles"] >= 0.9 * cfg.duration_s * cfg.rate_hz


def test_duplicated_telemetry_runs_one_host_cycle(make_rig):
    rig, s = _run(make_rig, with_faults(seed=4, board_bus=dict(duplicate_rate=0.2, directions="tx", start_s=START)))
    assert s["cycles"] <= s["frames"]["telemetry"] - rig.installed.board_bus.counters["duplicated"]


def test_a_lossy_bus_does_not_fail_the_handshake(make_rig):
    _, s = _run(make_rig, with_faults(seed=2, board_bus=dict(drop_rate=0.05), host_bus=dict(drop_rate=0.05)))
    assert s["ok"], s["error"]
