"""The board render mode needs CAN FD: refused on classic CAN at set-up, naming the key."""
import pytest

from palp_common.config import ConfigError
from palp_host.session.runner import RunOptions, load_for_run
from palp_host.session.scenario import load_scenario

BOARD = 'name = "board"\n[control]\nrender_mode = "board"\n'


def test_board_mode_on_classic_can_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match="control.render_mode.*CAN FD"):
        load_scenario(text=BOARD + "[session]\nfd = false\n")


def test_board_mode_loads_on_can_fd():
    assert load_scenario(text=BOARD).pipeline.control.render_mode == "board"


def test_the_classic_option_is_refused_in_board_mode_too():
    with pytest.raises(ConfigError, match="control.render_mode.*CAN FD"):
        load_for_run(RunOptions(sim=True, scenario_text=BOARD, fd=False))


def test_the_other_modes_still_run_on_classic_can():
    text = 'name = "fast"\n[control]\nrender_mode = "fast"\n[session]\nfd = false\n'
    assert not load_scenario(text=text).session.fd


def test_a_simulated_board_mode_session_sends_the_soft_direction_and_replays_bit_for_bit(tmp_path):
    from palp_host.analysis.replay import replay
    from palp_host.log import topics
    from palp_host.log.reader import read_topics
    from palp_host.session.runner import run_session

    text = BOARD + """sensing = "sensorless"
[session]
duration_s = 1.5
seed = 1
[model]
surface = "sphere"
sphere_radius_mm = 85.4
mesh = "meshes/hemisphere.stl"
[plant]
valve = "servo"
[tissue]
background_n_per_mm = 0.05
[calibration]
mode = "none"
[finger]
start_mm = [0.0, 0.0, 93.0]
[[finger.script]]
kind = "press"
point_mm = [0.0, 0.0]
force_n = 0.5
ramp_s = 0.3
hold_s = 0.6
release_s = 0.2
standoff_mm = 3.0
"""
    text = text.replace('name = "board"\n[control]\nrender_mode = "board"\n', 'name = "board"\n') + \
        '[control]\nrender_mode = "board"\n'
    log = tmp_path / "board.mcap"
    summary = run_session(RunOptions(sim=True, scenario_text=text, log_path=log))
    assert summary["ok"], summary.get("error")
    sps = [r for _, r in read_topics(log, [topics.SETPOINT])[topics.SETPOINT]]
    soft = [r for r in sps if "soft_dir" in r]
    assert len(soft) > 500
    assert all(abs(sum(x * x for x in r["soft_dir"]) - 1.0) < 1e-9 for r in soft)
    result = replay(log, tmp_path / "replayed.mcap")
    assert result.identical, result.as_dict()
