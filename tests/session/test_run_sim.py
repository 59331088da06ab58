"""palp-host run --sim: a whole simulated session through the CLI, and its errors."""
import json

import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from palp_host.cli import main


@pytest.fixture(scope="module")
def short_session(tmp_path_factory):
    log = tmp_path_factory.mktemp("run") / "s.mcap"
    result = CliRunner().invoke(main, ["run", "--sim", "--duration", "0.3", "--log", str(log), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.output), log


def test_session_ends_by_itself_with_an_ok_summary(short_session):
    summary, _ = short_session
    assert summary["ok"] and summary["stop_reason"] == "duration reached"


def test_host_cycles_at_the_scenario_rate_in_board_time(short_session):
    summary, _ = short_session
    assert summary["rate_hz"] == pytest.approx(1000.0, rel=0.01)
    assert summary["missed_telemetry"] == 0


def test_every_frame_the_transport_saw_is_in_the_log(short_session):
    summary, log = short_session
    with open(log, "rb") as f:
        stats = make_reader(f).get_summary().statistics
    reader_counts = {}
    with open(log, "rb") as f:
        summ = make_reader(f).get_summary()
        for cid, ch in summ.channels.items():
            reader_counts[ch.topic] = stats.channel_message_counts.get(cid, 0)
    fr = summary["frames"]
    assert reader_counts["/can/frames"] == fr["frames_tx"] + fr["frames_rx"]


def test_board_was_armed_and_disarmed(short_session):
    _, log = short_session
    with open(log, "rb") as f:
        codes = [json.loads(m.data)["code"] for _, _, m in make_reader(f).iter_messages(topics=["/events"])]
    assert "armed" in codes and "disarmed" in codes and codes.index("armed") < codes.index("disarmed")


def test_misspelt_scenario_key_is_a_clear_error_not_a_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[session]\nduraton_s = 1.0\n")
    result = CliRunner().invoke(main, ["run", "--sim", "--scenario", str(bad), "--no-log"])
    assert result.exit_code != 0
    assert "unknown key 'duraton_s'" in result.output and "Traceback" not in result.output


def test_missing_mesh_is_a_clear_error(tmp_path):
    bad = tmp_path / "mesh.toml"
    bad.write_text('[model]\nsurface = "mesh"\nmesh = "missing.stl"\n')
    result = CliRunner().invoke(main, ["run", "--sim", "--scenario", str(bad), "--no-log"])
    assert result.exit_code != 0 and "missing.stl" in result.output and "not found" in result.output


def test_real_bus_without_configuration_says_how_to_configure(monkeypatch, tmp_path):
    for var in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    result = CliRunner().invoke(main, ["run", "--no-log"])
    assert result.exit_code != 0 and "no CAN interface configured" in result.output
