"""The log of a faulty session: readable, every fault in it, every CAN frame in it; a damaged log is
diagnosed by info/replay and salvaged by log recover."""
import pytest
from click.testing import CliRunner
from rig import SCENARIO, build, with_faults

from palp_host import topics
from palp_host.cli import main as cli_main
from palp_host.logread import read_info
from palp_host.mcaplog import LogWriter

FAULTS = with_faults(encoder_jump_at_s=0.4, encoder_jump_link=2,
                     board_bus=dict(drop_rate=0.02, start_s=0.3), seed=5)


@pytest.fixture(scope="module")
def faulty_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "faulty.mcap"
    log = LogWriter(path, metadata={"palp": {"scenario": "reliability"}},
                    attachments=[("reliability.toml", "application/toml", SCENARIO.encode())])
    rig = build(FAULTS, log=log)
    try:
        summary = rig.session(log=log).run()
    finally:
        log.close()
        rig.close()
    return path, summary, log.stats()


def _cli(*args):
    return CliRunner().invoke(cli_main, [str(a) for a in args])


def test_the_log_of_a_faulty_session_is_readable(faulty_log):
    path, _, _ = faulty_log
    assert read_info(path).messages > 0


def test_every_fault_the_session_saw_is_in_the_log(faulty_log):
    path, summary, _ = faulty_log
    logged = [(f.get("source"), f.get("text")) for f in read_info(path).faults]
    seen = [(f["source"], f["text"]) for f in summary["faults"]]
    assert seen and all(s in logged for s in seen), (seen, logged)


def test_every_can_frame_sent_or_received_is_in_the_log(faulty_log):
    path, summary, stats = faulty_log
    ch = {c.topic: c.messages for c in read_info(path).channels}
    assert stats["drops"].get(topics.CAN_FRAMES, 0) == 0
    assert ch[topics.CAN_FRAMES] == summary["frames"]["frames_tx"] + summary["frames"]["frames_rx"]


@pytest.fixture
def truncated(faulty_log, tmp_path):
    path, _, _ = faulty_log
    data = path.read_bytes()
    bad = tmp_path / "truncated.mcap"
    bad.write_bytes(data[: int(len(data) * 0.7)])
    return bad


@pytest.fixture
def corrupted(faulty_log, tmp_path):
    path, _, _ = faulty_log
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(64)  # zeros across a chunk's records
    bad = tmp_path / "corrupted.mcap"
    bad.write_bytes(bytes(data))
    return bad


@pytest.mark.parametrize("damage", ["truncated", pytest.param("corrupted", marks=pytest.mark.xfail(
    strict=True, reason="logread.read_info reads only the summary section: zeroed bytes inside a chunk go "
    "unnoticed (no chunk CRC or record check) and `palp-host info` reports the log as healthy, exit 0; "
    "replay does detect it"))])
def test_info_on_a_damaged_log_says_what_is_wrong(damage, request):
    bad = request.getfixturevalue(damage)
    r = _cli("info", bad)
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert "recover" in r.output, r.output


@pytest.mark.parametrize("damage", ["truncated", "corrupted"])
def test_replay_on_a_damaged_log_says_what_is_wrong(damage, request, tmp_path):
    bad = request.getfixturevalue(damage)
    r = _cli("replay", bad, "-o", tmp_path / "out.mcap")
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert str(bad.name) in r.output and "recover" in r.output, r.output


@pytest.mark.parametrize("damage", ["truncated", "corrupted"])
def test_log_recover_salvages_a_damaged_log(damage, request, tmp_path):
    bad = request.getfixturevalue(damage)
    good = tmp_path / "good.mcap"
    r = _cli("log", "recover", bad, "-o", good)
    assert r.exit_code == 0, r.output
    info = read_info(good)
    assert 0 < info.messages
