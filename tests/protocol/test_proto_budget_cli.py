"""Bus budget targets and the palp-host protocol commands."""
import json

import pytest
from click.testing import CliRunner

from palp_host.commands.protocol import command
from palp_protocol.budget import bus_load, frame_bits


def test_classic_8_byte_extended_frame_is_160_bits_worst_case():
    assert frame_bits(8, fd=False) == (160, 0)


def test_fd_64_byte_frame_counts_dynamic_and_fixed_stuff_bits():
    nominal, data = frame_bits(64, fd=True)
    assert nominal == 57 and data == 5 + 512 + 130 + 4 + 21 + 7


def test_fd_1khz_six_links_both_ways_is_within_40_percent():
    # worst case: every set-point carries the soft direction (56 B, DLC 64) and every telemetry
    # frame the wrench (59 B, DLC 64): 38.6 %
    r = bus_load(1000, fd=True, bitrate=1e6, data_bitrate=5e6, wrench=True)
    assert r["frames"][0]["frame"] == "SETPOINT6" and r["frames"][0]["frame_bytes"] == 64
    assert r["load"] <= 0.40


def test_classic_200hz_six_links_both_ways_is_within_50_percent():
    assert bus_load(200, fd=False, bitrate=1e6, wrench=True)["load"] <= 0.50


def test_load_scales_with_rate():
    assert bus_load(400, fd=False, heartbeat_hz=0)["load"] == pytest.approx(2 * bus_load(200, fd=False, heartbeat_hz=0)["load"])


def test_bad_rate_is_a_clear_error():
    with pytest.raises(ValueError, match="rate must be positive"):
        bus_load(0, fd=True)


def test_budget_json_reports_the_load():
    r = CliRunner().invoke(command, ["budget", "--classic", "--rate", "200", "--json"])
    assert r.exit_code == 0 and json.loads(r.output)["load_pct"] <= 50


def test_budget_rejects_a_negative_rate_without_a_traceback():
    r = CliRunner().invoke(command, ["budget", "--rate", "-5"])
    assert r.exit_code == 2 and "rate must be positive" in r.output


def test_dump_lists_every_message_with_its_layout():
    r = CliRunner().invoke(command, ["dump", "--json"])
    msgs = json.loads(r.output)["messages"]
    assert r.exit_code == 0 and {m["name"] for m in msgs} >= {"SETPOINT6", "TELEMETRY6", "PALP_VERSION"}
    sp = next(m for m in msgs if m["name"] == "SETPOINT6")
    assert sp["payload_bytes"] == 56 and sp["min_bytes"] == 40 and [f["name"] for f in sp["fields"]][0] == "seq"
    assert [f["name"] for f in sp["fields"] if f["extension"]] == ["soft_dir_q14", "k_soft_dn_m", "d_soft_cn_s_m"]


@pytest.mark.parametrize("sub", ["budget", "dump"])
def test_every_subcommand_has_help(sub):
    r = CliRunner().invoke(command, [sub, "--help"])
    assert r.exit_code == 0 and "Usage" in r.output
