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
