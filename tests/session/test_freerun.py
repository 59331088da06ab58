"""A free-running simulated board in its own process, driven over python-can's `remote` interface
on loopback, as a host drives a board: it ticks on its own clock and its watchdog guards it."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from palp_host.log.recover import recover
from palp_host.session.freerun import BoardStats

PALP_HOST = str(Path(sys.executable).with_name("palp-host"))
WATCHDOG_TICKS = 21   # the firmware's 20 ms watchdog at 1 kHz trips on the 21st tick without a set-point


def _start_board(tmp_path, duration_s: float) -> tuple[subprocess.Popen, str]:
    err = open(tmp_path / "board.err", "w+")  # the board's events, as it prints them
    board = subprocess.Popen([PALP_HOST, "sim-board", "--port", "0", "--duration", str(duration_s), "--json",
                              "--quiet"], stdout=subprocess.PIPE, stderr=err, text=True)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        err.seek(0)
        m = re.search(r"bus on (ws://127\.0\.0\.1:\d+/)", err.read())
        if m:
            return board, m.group(1)
        if board.poll() is not None:
            break
        time.sleep(0.05)
    board.kill()
    err.seek(0)
    pytest.fail(f"sim-board did not start: {err.read()}")


def _wait_for_the_finger(tmp_path, host: subprocess.Popen, timeout_s: float = 30) -> None:
    """Until the board says the finger has started (armed, settled, tared): the host is mid-session."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and host.poll() is None:
        events = (tmp_path / "board.err").read_text()
        if "watchdog tripped" in events:
            raise _TrippedEarly(events)
        if "finger script started" in events:
            time.sleep(0.5)
            return
        time.sleep(0.02)
    said = (tmp_path / "host.out").read_text() if (tmp_path / "host.out").exists() else ""
    if "board offline" in said:
        # the same stall seen from the other side: the board fell silent for the host's 10 ms
        raise _TrippedEarly(said)
    pytest.fail("the host never got into its session: " + (tmp_path / "board.err").read_text() + said)


class _TrippedEarly(Exception):
    """The watchdog tripped before the host was killed, or the host found the board offline: the
    machine held a process up for over 10-20 ms (docs/results/free-running.md measures this machine
    doing so), not what is tested here."""


ATTEMPTS = 3


@pytest.fixture(scope="module")
def killed_host_run(tmp_path_factory):
    """A host run against a free-running board, killed with SIGKILL mid-session. A run whose
    watchdog trips before the kill is a stall of the machine, and is tried again, up to ATTEMPTS."""
    for attempt in range(1, ATTEMPTS + 1):
        try:
            return _killed_host_run(tmp_path_factory.mktemp("freerun"))
        except _TrippedEarly as exc:
            if attempt == ATTEMPTS:
                pytest.fail(f"in each of {ATTEMPTS} runs the board's watchdog tripped before the host was "
                            f"killed: the live host missed its 20 ms deadline (is the machine overloaded?)\n{exc}")


def _killed_host_run(tmp_path):
    board, url = _start_board(tmp_path, duration_s=12)
    log = tmp_path / "host.mcap"
    said = open(tmp_path / "host.out", "w")  # noqa: SIM115 (closed below, once the host is gone)
    host = subprocess.Popen([PALP_HOST, "run", "--interface", "remote", "--channel", url, "--duration", "30",
                             "--log", str(log), "--quiet"], stdout=said, stderr=subprocess.STDOUT)
    try:
        _wait_for_the_finger(tmp_path, host)
        os.kill(host.pid, signal.SIGKILL)
        host.wait(10)
        out, _ = board.communicate(timeout=60)
    finally:
        for p in (host, board):
            if p.poll() is None:
                p.kill()
        said.close()
    return json.loads(out), log, tmp_path


def test_a_killed_host_trips_the_board_watchdog_into_the_safe_state(killed_host_run):
    summary, _, _ = killed_host_run
    trips = [e["event"] for e in summary["events"] if e["event"].startswith("watchdog tripped")]
    assert trips, summary["events"]
    ticks = int(re.search(r"after (\d+) ticks", trips[-1]).group(1))
    assert ticks <= WATCHDOG_TICKS
    assert "valves in the safe state" in trips[-1]


def test_the_board_kept_ticking_on_its_own_clock(killed_host_run):
    summary, _, _ = killed_host_run
    # 12 s of wall time at 1 kHz; a tick that falls behind runs late, none is skipped
    assert summary["ticks"] == pytest.approx(12_000, abs=5)
    assert summary["armed_ticks"] > 0


def test_the_killed_hosts_log_is_recoverable(killed_host_run):
    # The writer process finishes the file when its producer dies; a thread writer leaves it
    # without a summary. Either way every record up to the kill comes back.
    _, log, tmp_path = killed_host_run
    result = recover(log, tmp_path / "saved.mcap")
    assert result.messages > 1000


def test_lateness_quantiles_come_from_the_counted_ticks():
    stats = BoardStats()
    for late_us in [5.0] * 98 + [450.0, 9000.0]:
        stats.jitter.add(late_us)
    j = stats.as_dict(1000.0)["tick_jitter_us"]
    assert j["p50"] == pytest.approx(5.0, rel=0.02)      # within the histogram's 1 % bins
    assert j["p99"] == pytest.approx(450.0, rel=0.02)
    assert j["max"] == 9000.0


def test_sim_board_serves_only_loopback(tmp_path):
    board, url = _start_board(tmp_path, duration_s=1)
    board.communicate(timeout=30)
    assert url.startswith("ws://127.0.0.1:")


def test_a_host_whose_board_process_dies_ends_with_the_reason_not_a_traceback(tmp_path):
    board, url = _start_board(tmp_path, duration_s=30)
    host = subprocess.Popen([PALP_HOST, "run", "--interface", "remote", "--channel", url, "--duration", "30",
                             "--no-log", "--json", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        _wait_for_the_finger(tmp_path, host)
        board.kill()
        out, err = host.communicate(timeout=30)
    finally:
        for p in (host, board):
            if p.poll() is None:
                p.kill()
    assert host.returncode == 1
    assert "Traceback" not in err
    summary = json.loads(out)
    assert "offline" in summary["error"] or "lost the CAN bus" in summary["error"]


def test_a_stall_of_the_board_process_is_logged_once_not_once_per_catch_up_tick():
    from palp_common.rig import load_rig
    from palp_host.session.freerun import FreeRunningBoard
    from palp_host.session.scenario import load_scenario

    board = FreeRunningBoard(load_scenario(None), load_rig())
    step = board.simboard.step
    calls = [0]

    def step_with_one_stall():
        calls[0] += 1
        if calls[0] == 100:
            time.sleep(0.030)   # the process held up for 30 ms, once: 30 ticks then run late
        step()

    board.simboard.step = step_with_one_stall
    try:
        s = board.run(duration_s=0.4)
    finally:
        board.close()
    long_ones = [e for e in s["board_stalls_over_ms"]["first"] if e["late_ms"] >= 20.0]
    assert len(long_ones) == 1 and s["catch_up_ticks"] >= 20, s
