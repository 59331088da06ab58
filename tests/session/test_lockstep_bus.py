"""The lockstep bus: two python-can ends in one process. A session over it logs what a session over
python-can's virtual bus logs, and a lockstep log whose writer builds the records from cycle rows
holds what the loop would have built."""
import json

import can
import pytest
from mcap.reader import make_reader

from palp_host.session.lockstep_bus import lockstep_pair
from palp_host.session.runner import RunOptions, run_session


@pytest.fixture
def pair():
    ends = []

    def make():
        a, b = lockstep_pair()
        ends.extend((a, b))
        return a, b

    yield make
    for end in ends:
        end.shutdown()


def _msg(i=1, data=b"\x01\x02"):
    return can.Message(arbitration_id=0x100 + i, data=data, is_extended_id=True, is_fd=True, bitrate_switch=True)


def test_a_frame_sent_on_one_end_arrives_on_the_other_in_order(pair):
    a, b = pair()
    for i in range(3):
        a.send(_msg(i))
    assert [b.recv(0).arbitration_id for _ in range(3)] == [0x100, 0x101, 0x102]
    assert b.recv(0) is None


def test_a_sender_never_receives_its_own_frame(pair):
    a, b = pair()
    a.send(_msg())
    assert a.recv(0) is None


def test_the_receiver_gets_its_own_copy_of_the_data(pair):
    a, b = pair()
    sent = _msg(data=bytearray(b"\x05\x06"))
    a.send(sent)
    sent.data[0] = 0xFF
    got = b.recv(0)
    assert bytes(got.data) == b"\x05\x06" and got.is_fd and got.bitrate_switch and got.is_extended_id


def test_filters_apply_as_on_any_python_can_bus(pair):
    a, b = pair()
    b.set_filters([{"can_id": 0x101, "can_mask": 0x1FFFFFFF, "extended": True}])
    a.send(_msg(0))
    a.send(_msg(1))
    assert b.recv(0).arbitration_id == 0x101


def test_recv_with_a_timeout_on_an_empty_bus_returns_none_after_it(pair):
    _, b = pair()
    assert b.recv(0.01) is None


def test_a_shut_down_end_refuses_to_send_and_its_peer_cannot_reach_it(pair):
    a, b = pair()
    b.shutdown()
    with pytest.raises(can.CanOperationError):
        a.send(_msg())
    with pytest.raises(can.CanOperationError):
        b.recv(0)


def _records(path):
    """(topic, log time from the first message, record) of every message, without what carries the
    wall clock (the scene, the transforms, the events, the cycle's compute time and a raw frame's
    receive time)."""
    with open(path, "rb") as f:
        msgs = [(ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in make_reader(f).iter_messages()]
    t0 = min(t for _, t, _ in msgs)
    out = []
    for topic, t, rec in msgs:
        if topic in ("/events", "/scene", "/tf", "/host/cycle"):
            continue
        if topic == "/can/frames":
            rec.pop("t_s")
        out.append((topic, t - t0, rec))
    return out


def test_a_session_over_the_lockstep_bus_logs_what_one_over_the_virtual_bus_logs(tmp_path):
    logs = {}
    for bus in ("lockstep", "virtual"):
        logs[bus] = tmp_path / f"{bus}.mcap"
        s = run_session(RunOptions(sim=True, duration=0.3, log_path=logs[bus], sim_bus=bus))
        assert s["ok"], s.get("error")
    a, b = _records(logs["lockstep"]), _records(logs["virtual"])
    assert len(a) > 1000 and a == b


def test_a_session_whose_writer_builds_the_records_logs_what_the_loop_would_have(tmp_path, monkeypatch):
    from palp_host.log.writer import LogWriter

    rows = tmp_path / "rows.mcap"
    assert run_session(RunOptions(sim=True, duration=0.3, log_path=rows))["ok"]
    monkeypatch.setattr(LogWriter, "takes_cycle_rows", property(lambda self: False))
    loop = tmp_path / "loop.mcap"
    assert run_session(RunOptions(sim=True, duration=0.3, log_path=loop))["ok"]
    a, b = _records(rows), _records(loop)
    assert len(a) > 1000 and a == b
