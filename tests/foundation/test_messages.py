"""What a user sees when something is wrong: a clear message, the right exit code, no traceback.

Exit codes: 2 when the command line is wrong (click's convention), 1 when the work fails.
"""
from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from palp_host.cli import main
from palp_host.log import topics


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def no_traceback(r):
    return "Traceback" not in r.output and (r.exception is None or isinstance(r.exception, SystemExit))


@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("msg") / "s.mcap"
    r = cli("run", "--sim", "--duration", "0.3", "-o", path, "--quiet")
    assert r.exit_code == 0, r.output
    return path


def test_replay_into_a_missing_folder_is_a_usage_error_not_a_traceback(small_log):
    r = cli("replay", small_log, "-o", "/nonexistent/dir/y.mcap")
    assert r.exit_code == 2 and no_traceback(r), r.output
    assert "/nonexistent/dir" in r.output and "does not exist" in r.output


def test_a_board_fault_reads_in_full_with_its_unit():
    # the board's own text is cut at 40 characters: "supply pressure lost (chamber not fillin"
    text = topics.board_fault_text(5, 3, 14273.0, "supply pressure lost (chamber not fillin")
    assert text == "link 3: supply pressure lost: a fed chamber is not filling (chamber at 142.7 kPa)"


def test_a_simulated_latched_fault_does_not_advise_clear_faults():
    from palp_host.session.runner import RunOptions, run_session

    text = "[session]\nduration_s = 1.0\n[faults]\npressure_saturated_at_s = 0.7\npressure_saturated_channel = 2\n"
    summary = run_session(RunOptions(sim=True, scenario_text=text))
    assert not summary["ok"] and "latched" in summary["error"]
    assert "--clear-faults" not in summary["error"], summary["error"]
    assert "raw value 4095" in summary["error"], summary["error"]


def test_a_bus_budget_over_100_percent_fails_with_readable_columns():
    r = cli("protocol", "budget", "--rate", "1e9")
    assert r.exit_code == 1 and "cannot carry" in r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith(("SETPOINT6", "TELEMETRY6"))]
    # eight columns, each separated from the next (the frame name holds one space: "+wrench")
    assert rows and all(len(re.split(r"\s{2,}", line.strip())) == 8 for line in rows), r.stdout
    assert "38,560,000" not in r.stdout and "3.86e+07" in r.stdout


def test_recover_of_a_file_that_is_not_mcap_fails(tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("hello")
    r = cli("log", "recover", bad, "-o", tmp_path / "out.mcap")
    assert r.exit_code == 1 and "not an MCAP file" in r.output and no_traceback(r)


def test_recover_of_mcap_magic_then_garbage_fails_and_leaves_no_empty_log(tmp_path):
    bad = tmp_path / "torn.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"garbage!" * 20)
    out = tmp_path / "out.mcap"
    r = cli("log", "recover", bad, "-o", out)
    assert r.exit_code == 1 and "nothing to recover" in r.output and not out.exists()


def test_bench_with_an_unknown_benchmark_is_a_usage_error():
    r = cli("bench", "--only", "nope")
    assert r.exit_code == 2 and "'nope'" in r.output and "protocol" in r.output


def test_bench_with_a_folder_without_benchmarks_is_a_usage_error(tmp_path):
    r = cli("bench", "--dir", tmp_path)
    assert r.exit_code == 2 and "bench_*.py" in r.output


def test_flash_to_a_port_with_no_board_names_that_port(tmp_path):
    r = cli("flash", "--port", tmp_path / "ttyACM9", "--build-dir", tmp_path / "b")
    assert r.exit_code == 1 and no_traceback(r)
    # whatever stops it (no board, or no mpremote), it never asks for the --port it was given
    assert "pass --port" not in r.output, r.output


def test_flash_to_a_missing_dev_port_says_there_is_no_board_there():
    r = cli("flash", "--port", "/dev/ttyPALPNONE0")
    assert r.exit_code == 1 and "/dev/ttyPALPNONE0" in r.output and "pass --port" not in r.output


def test_a_bad_duration_names_the_option_typed():
    r = cli("run", "--sim", "--duration", "-1", "--no-log")
    assert r.exit_code == 2 and "--duration" in r.output and "session.duration_s" not in r.output


def test_a_bad_rate_names_the_option_typed():
    r = cli("run", "--sim", "--rate", "5", "--no-log")
    assert r.exit_code == 2 and "--rate" in r.output and "session.rate_hz" not in r.output


USAGE_MISTAKES = {
    "info of a missing file": ["info", "{tmp}/none.mcap"],
    "plot of a missing file": ["plot", "{tmp}/none.mcap", "--figure", "step"],
    "replay of a missing file": ["replay", "{tmp}/none.mcap"],
    "recover of a missing file": ["log", "recover", "{tmp}/none.mcap", "-o", "{tmp}/x.mcap"],
    "unknown figure": ["plot", "{log}", "--figure", "nope"],
    "plot into a missing folder": ["plot", "{log}", "--figure", "stiffness", "-o", "{tmp}/no/x.png"],
    "recover into a missing folder": ["log", "recover", "{log}", "-o", "{tmp}/no/x.mcap"],
    "run into a missing folder": ["run", "--sim", "-o", "{tmp}/no/x.mcap"],
    "unknown replay key": ["replay", "{log}", "--set", "observer.nope=1", "--compare-only"],
    "malformed --set": ["replay", "{log}", "--set", "observer", "--compare-only"],
    "unknown experiment": ["experiment", "run", "nope"],
    "unknown board": ["flash", "--board", "esp32", "--dry-run"],
    "unknown shipped scenario": ["run", "--sim", "--scenario", "nope"],
    "bad budget rate": ["protocol", "budget", "--rate", "-5"],
    "unknown option": ["info", "--nope"],
}


@pytest.mark.parametrize("argv", list(USAGE_MISTAKES.values()), ids=list(USAGE_MISTAKES))
def test_every_usage_mistake_exits_2(argv, small_log, tmp_path):
    r = cli(*[a.format(tmp=tmp_path, log=small_log) for a in argv])
    assert r.exit_code == 2 and no_traceback(r), r.output


RUNTIME_FAILURES = {
    "info of a file that is not MCAP": ["info", "{txt}"],
    "a figure whose channels the log lacks": ["plot", "{txt_mcap}", "--figure", "contact-force", "-o", "{tmp}/x.png"],
}


@pytest.mark.parametrize("argv", list(RUNTIME_FAILURES.values()), ids=list(RUNTIME_FAILURES))
def test_every_runtime_failure_exits_1(argv, tmp_path):
    from palp_host.log.writer import LogWriter

    txt = tmp_path / "notes.txt"
    txt.write_text("hello")
    events_only = tmp_path / "events.mcap"
    with LogWriter(events_only) as lg:
        lg.event(0, "info", "a", "b", "c")
    r = cli(*[a.format(tmp=tmp_path, txt=txt, txt_mcap=events_only) for a in argv])
    assert r.exit_code == 1 and no_traceback(r), r.output
