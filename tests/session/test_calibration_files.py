"""A session's calibration: the scenario keys, and the refusal of another unit's file."""
import pytest

from palp_common.config import ConfigError
from palp_common.rig import load_rig
from palp_host.control import calibration as cm
from palp_host.session import calibrate
from palp_host.session.scenario import load_scenario


def test_an_unknown_calibration_mode_names_the_key():
    with pytest.raises(ConfigError, match="calibration.mode"):
        load_scenario(text='[calibration]\nmode = "sometimes"\n')


def test_mode_none_runs_the_nominal_observer():
    rig = load_rig()
    scenario = load_scenario(text='[calibration]\nmode = "none"\n')
    assert calibrate.resolve(scenario, rig, sim=True, unit_id="u1")[0] is None


def test_a_calibration_made_for_another_unit_is_refused_naming_both(tmp_path):
    rig = load_rig()
    path = tmp_path / "c.toml"
    path.write_text(cm.to_toml(cm.ObserverCalibration(unit_id="u_other")))
    scenario = load_scenario(text=f'[calibration]\nfile = "{path}"\n')
    with pytest.raises(calibrate.CalibrationError, match="'u_other'.*'u_this'"):
        calibrate.resolve(scenario, rig, sim=True, unit_id="u_this")


def test_the_cache_key_changes_with_the_plant():
    a = load_scenario(text='[plant]\nvalve = "servo"\n')
    b = load_scenario(text='[plant]\nvalve = "regulator"\n')
    assert calibrate.cache_key(a, "u1") != calibrate.cache_key(b, "u1")


def test_calibrate_has_help_naming_the_safe_stop():
    from click.testing import CliRunner

    from palp_host.cli import main

    result = CliRunner().invoke(main, ["calibrate", "--help"])
    assert result.exit_code == 0 and "Ctrl-C stops safely" in result.output


def test_an_unwritable_output_is_a_clear_error_and_the_file_is_printed(monkeypatch, tmp_path):
    from click.testing import CliRunner

    from palp_host.cli import main

    cal = cm.ObserverCalibration(unit_id="u1")
    monkeypatch.setattr(calibrate, "identify", lambda *a, **k: (cal, {
        "unit_id": "u1", "samples": 1, "friction_model": "tanh", "friction_velocity_mm_s": 0.5,
        "cv_rms_n": [0.0] * 6, "nominal_rms_n": [0.0] * 6, "candidates": []}))
    blocked = tmp_path / "file"
    blocked.write_text("")
    result = CliRunner().invoke(main, ["calibrate", "--sim", "-o", str(blocked / "c.toml")])
    assert result.exit_code == 1 and "cannot write the calibration" in result.output
    assert "schema_hash" in result.output


def test_a_simulated_calibration_needs_an_output_file_not_the_rigs_own():
    from click.testing import CliRunner

    from palp_host.cli import main

    result = CliRunner().invoke(main, ["calibrate", "--sim"])
    assert result.exit_code == 2 and "--sim needs -o FILE" in result.output


def test_a_cached_identification_is_named_as_cached_not_as_identifying(monkeypatch, tmp_path):
    rig = load_rig()
    scenario = load_scenario(text="")
    monkeypatch.setattr(calibrate, "cache_dir", lambda: tmp_path)
    monkeypatch.setattr(calibrate, "default_calibration_path", lambda: tmp_path / "absent.toml")
    (tmp_path / f"{calibrate.cache_key(scenario, 'u1')}.toml").write_text(
        cm.to_toml(cm.ObserverCalibration(unit_id="u1")))
    said = []
    calibrate.resolve(scenario, rig, sim=True, unit_id="u1", notify=said.append)
    assert said == ["calibration: simulated unit u1's identification, from the cache"]


def test_identification_sweeps_under_the_position_servo_whatever_the_render_mode():
    scenario = load_scenario(text='[control]\nrender_mode = "board"\nhome_mm_rad = [0, 0, 1, 0, 0, 0]\n')
    control = calibrate._identification_scenario(scenario, calibrate.SweepPlan()).pipeline.control
    assert (control.render_mode, control.home_mm_rad) == ("paper", [0, 0, 1, 0, 0, 0])


def test_the_cache_key_ignores_the_render_mode():
    a = load_scenario(text='[control]\nrender_mode = "paper"\n')
    b = load_scenario(text='[control]\nrender_mode = "board"\n')
    assert calibrate.cache_key(a, "u1") == calibrate.cache_key(b, "u1")


def test_the_cache_key_changes_with_the_home_pose():
    a = load_scenario(text='[control]\nhome_mm_rad = [0, 0, 0, 0, 0, 0]\n')
    b = load_scenario(text='[control]\nhome_mm_rad = [0, 0, 2, 0, 0, 0]\n')
    assert calibrate.cache_key(a, "u1") != calibrate.cache_key(b, "u1")


def test_a_fit_no_better_than_the_nominal_model_is_refused():
    with pytest.raises(calibrate.CalibrationError, match="worse than the nominal model.*nothing was written"):
        calibrate.check_fit([0.12] * 6, [0.04] * 6)


def test_a_cached_fit_no_better_than_the_nominal_model_is_identified_afresh(monkeypatch, tmp_path):
    rig = load_rig()
    scenario = load_scenario(text="")
    monkeypatch.setattr(calibrate, "cache_dir", lambda: tmp_path)
    path = tmp_path / f"{calibrate.cache_key(scenario, 'u1')}.toml"
    path.write_text(cm.to_toml(cm.ObserverCalibration(unit_id="u1", fit_rms_n=[0.12] * 6, nominal_rms_n=[0.04] * 6)))
    fresh = cm.ObserverCalibration(unit_id="u1", fit_rms_n=[0.01] * 6, nominal_rms_n=[0.04] * 6)
    monkeypatch.setattr(calibrate, "identify", lambda *a, **k: (fresh, {
        "unit_id": "u1", "samples": 1, "friction_model": "tanh", "friction_velocity_mm_s": 0.5,
        "cv_rms_n": [0.01] * 6, "nominal_rms_n": [0.04] * 6, "candidates": []}))
    cal, _, _ = calibrate.cached_identification(scenario, rig, "u1")
    assert cal.fit_rms_n == [0.01] * 6


def test_identification_has_no_finger_where_the_sweeps_reach():
    scenario = load_scenario(text='[finger]\nstart_mm = [0.0, 0.0, 49.2]\n')
    assert calibrate._identification_scenario(scenario, calibrate.SweepPlan()).finger == {}
