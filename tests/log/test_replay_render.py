"""replay of a session rendered with the fast mode (scheduled ω, feed-forward) is bit-exact."""
from pipeline_log import SCENARIO, write_pipeline_log

from palp_host.analysis.replay import replay

FAST = SCENARIO + """[tissue]
background_n_per_mm = 0.05
[control]
render_mode = "fast"
render_omega_rad_s = 80.0
render_mass_kg = 0.3
inertia_comp_kg = 0.13
accel_ff_kg = 0.1
"""


def test_a_fast_mode_log_replays_bit_for_bit(tmp_path):
    log = write_pipeline_log(tmp_path, n=300, tare_at=50, scenario_text=FAST)
    result = replay(log, tmp_path / "replayed.mcap")
    assert result.cycles == 300 and result.identical


BOARD = SCENARIO + """[tissue]
background_n_per_mm = 0.05
[control]
render_mode = "board"
k_inv_time_constant_s = 0.005
"""


def test_a_board_mode_log_replays_bit_for_bit_with_its_soft_direction(tmp_path):
    from palp_host.log import topics
    from palp_host.log.reader import read_topics

    log = write_pipeline_log(tmp_path, n=300, tare_at=50, scenario_text=BOARD)
    result = replay(log, tmp_path / "replayed.mcap")
    assert result.cycles == 300 and result.identical
    sps = [r for _, r in read_topics(tmp_path / "replayed.mcap", [topics.SETPOINT])[topics.SETPOINT]]
    soft = [r for r in sps if "soft_dir" in r]
    assert 150 < len(soft) < 300  # from the tare on
    assert all(r["k_soft_n_mm"] > 0.0 and r["d_soft_n_s_mm"] > 0.0 for r in soft)
