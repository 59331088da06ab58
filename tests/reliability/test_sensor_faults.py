"""Sensor and supply faults: the board latches a fault with its cause, and the host reports it."""
from rig import ST, fault_codes, with_faults

AT_S = 0.4


def _run(make_rig, faults, **session):
    rig = make_rig(faults, **session)
    return rig, rig.session().run()


def _host_texts(summary):
    return [f["text"] for f in summary["faults"] if f["source"] == "board"]


def test_saturated_pressure_sensor_latches_a_sensor_fault(make_rig):
    rig, _ = _run(make_rig, with_faults(pressure_saturated_at_s=AT_S, pressure_saturated_channel=3))
    assert rig.board.safety.latched & ST.ST_SENSOR_FAULT
    assert rig.in_safe_state()


def test_saturated_pressure_sensor_is_reported_to_the_host_with_its_link(make_rig):
    _, s = _run(make_rig, with_faults(pressure_saturated_at_s=AT_S, pressure_saturated_channel=3))
    assert any("sensor implausible" in t and "link 3" in t for t in _host_texts(s)), _host_texts(s)


def test_encoder_jump_latches_a_sensor_fault_reported_with_its_link(make_rig):
    rig, s = _run(make_rig, with_faults(encoder_jump_at_s=AT_S, encoder_jump_link=2))
    assert rig.board.safety.latched & ST.ST_SENSOR_FAULT
    assert any("sensor implausible" in t and "link 2" in t for t in _host_texts(s)), _host_texts(s)


def test_encoder_jump_trips_on_the_tick_it_happens(make_rig):
    rig, s = _run(make_rig, with_faults(encoder_jump_at_s=AT_S, encoder_jump_link=2))
    t_fault = min(f["t_s"] for f in s["faults"] if f["source"] == "board")
    assert t_fault - AT_S <= 0.002


def test_supply_loss_latches_a_fault_and_the_board_goes_safe(make_rig):
    rig, s = _run(make_rig, with_faults(supply_loss_at_s=0.3), duration_s=1.0)
    assert rig.board.safety.latched
    assert rig.in_safe_state()
    assert _host_texts(s)


def test_supply_loss_is_reported_as_supply_loss(make_rig):
    rig, s = _run(make_rig, with_faults(supply_loss_at_s=0.3), duration_s=1.0)
    assert rig.board.safety.first_code == 5  # FAULT_SUPPLY_LOSS
    assert any("supply" in t for t in _host_texts(s))
    assert min(f["t_s"] for f in s["faults"] if f["source"] == "board") - 0.3 <= 0.5


def test_pressure_sensor_stuck_mid_scale_latches_a_sensor_fault(make_rig):
    rig, _ = _run(make_rig, with_faults(pressure_stuck_at_s=AT_S, pressure_stuck_channel=0,
                                        pressure_stuck_counts=1500), duration_s=1.0)
    assert rig.board.safety.latched & ST.ST_SENSOR_FAULT
    assert rig.in_safe_state()


def test_the_host_names_the_fault_code(make_rig):
    _, s = _run(make_rig, with_faults(encoder_jump_at_s=AT_S, encoder_jump_link=2))
    assert "sensor" in fault_codes(s)


def test_a_latched_board_fault_ends_the_session(make_rig):
    _, s = _run(make_rig, with_faults(encoder_jump_at_s=AT_S, encoder_jump_link=2))
    assert not s["ok"] and "sensor" in (s["error"] or "")
