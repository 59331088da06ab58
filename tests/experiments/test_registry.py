"""The experiment registry, the scenarios each experiment builds, and the commands."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from palp_host.analysis.experiments import EXPERIMENTS, ExperimentError, get
from palp_host.commands.experiment import command as experiment_command
from palp_host.session.scenario import load_scenario

ISSUE_8 = {"seed1-fig8", "seed1-fig9", "seed1-fig11", "seed1-fig12",
           "seed2-fig7", "seed2-fig10", "seed2-fig11", "seed2-fig12"}
ISSUE_16 = {"lump5", "zwidth"}


def test_registry_holds_every_experiment_of_issues_8_and_16():
    assert set(EXPERIMENTS) == ISSUE_8 | ISSUE_16


def test_unknown_experiment_names_the_known_ones():
    with pytest.raises(ExperimentError, match="seed1-fig8"):
        get("seed3-fig1")


def _scenarios():
    from palp_host.analysis.experiments import (
        seed1_fig8,
        seed1_fig9,
        seed1_fig11,
        seed2_fig7,
        seed2_fig10,
        seed2_fig11,
        seed2_fig12,
    )
    from palp_host.analysis.experiments.seed1_compliance import scenario as trip_scenario

    pts, normals = seed2_fig7.chosen_points(True)
    yield "seed1-fig8", seed1_fig8.scenario(True)
    yield "seed1-fig9", seed1_fig9.scenario(False)
    yield "seed1-fig11", trip_scenario(seed1_fig11.TRIP, False)
    yield "seed2-fig7", seed2_fig7.scenario("sensorless", pts, normals)
    yield "seed2-fig10", seed2_fig10.scenario(0.01, False)
    yield "seed2-fig11", seed2_fig11.scenario(seed2_fig11.plan_times(seed2_fig11.FULL_PLAN))
    yield "seed2-fig12", seed2_fig12.scenario(seed2_fig12.CASES[2], False)


@pytest.mark.parametrize("name,text", list(_scenarios()), ids=[n for n, _ in _scenarios()])
def test_experiment_scenarios_load(name, text):
    sc = load_scenario(text=text)
    assert sc.session.duration_s > 0


@pytest.mark.parametrize("name,text", list(_scenarios()), ids=[n for n, _ in _scenarios()])
def test_experiment_scenarios_keep_noise_on(name, text):
    sc = load_scenario(text=text)
    assert sc.plant.get("noise", True) is True


def test_seed2_scenarios_use_the_regulator_and_seed1_the_servo_valve():
    valves = {n: load_scenario(text=t).plant["valve"] for n, t in _scenarios()}
    assert {n: v for n, v in valves.items()} == {n: ("servo" if n.startswith("seed1") else "regulator") for n in valves}


def test_lattice_points_sit_on_the_placed_mesh():
    import palp_data
    from palp_host.analysis.experiments import seed2_common
    from palp_host.control.meshio import load_mesh

    mesh = load_mesh(palp_data.path("meshes", "breast.stl"))
    mesh.apply_translation(seed2_common.MESH_OFFSET_MM)
    pts, _ = seed2_common.lattice()
    origins = pts + np.array([0.0, 0.0, 100.0])
    locs, idx, _ = mesh.ray.intersects_location(origins, np.tile([0.0, 0.0, -1.0], (len(pts), 1)),
                                                multiple_hits=False)
    top_z = np.full(len(pts), np.nan)
    top_z[idx] = locs[:, 2]
    assert float(np.max(np.abs(top_z - pts[:, 2]))) < 0.5


def test_quick_lattice_keeps_the_papers_named_points():
    from palp_host.analysis.experiments import seed2_common, seed2_fig7

    pts, _ = seed2_fig7.chosen_points(True)
    assert sorted(seed2_common.file_xy(p) for p in pts) == sorted(seed2_fig7.NAMED)


def test_sinusoid_plan_starts_and_ends_each_frequency_at_the_low_stiffness():
    from palp_host.analysis.experiments import seed2_fig11 as e

    plan = e.plan_times(e.FULL_PLAN)
    for _f, a, b in plan:
        assert e.k_ref(plan, a) == pytest.approx(e.K_LO)
        assert e.k_ref(plan, b - 1e-9) == pytest.approx(e.K_LO, abs=1e-6)


def test_experiment_list_names_every_experiment():
    r = CliRunner().invoke(experiment_command, ["list"])
    assert r.exit_code == 0 and all(n in r.output for n in ISSUE_8 | ISSUE_16)


def test_experiment_list_json():
    r = CliRunner().invoke(experiment_command, ["list", "--json"])
    assert {e["name"] for e in json.loads(r.output)} == ISSUE_8 | ISSUE_16


def test_experiment_run_unknown_name_is_a_usage_error():
    r = CliRunner().invoke(experiment_command, ["run", "nope"])
    assert r.exit_code == 2 and "unknown experiment" in r.output


def test_lattice_order_hops_only_to_neighbours():
    from palp_host.analysis.experiments import seed2_fig7

    pts, _ = seed2_fig7.chosen_points(False)
    hops = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
    assert hops.max() <= 30.0


def test_lump_passes_split_a_reciprocating_trace_into_crossings():
    from palp_host.analysis.experiments import seed2_fig12

    t = np.arange(0.0, 8.0, 0.001)
    x = 25.0 * np.sin(2 * np.pi * t / 8.0 - np.pi / 2)  # −25 → +25 → −25
    assert len(seed2_fig12.passes(x, -10.0, 10.0)) == 2


def test_lump_passes_survive_a_stall_and_a_jump_at_the_lump():
    from palp_host.analysis.experiments import seed2_fig12

    t = np.arange(0.0, 8.0, 0.001)
    x = 25.0 * np.sin(2 * np.pi * t / 8.0 - np.pi / 2)  # −25 → +25 → −25
    for t0 in (1.95, 2.05):  # held 0.1 s twice inside the lump (|x| < 2.5 mm), then on
        x[(t > t0) & (t < t0 + 0.1)] = x[np.searchsorted(t, t0)]
    assert len(seed2_fig12.passes(x, -2.5, 2.5)) == 2


def test_lump_passes_ignore_travel_that_misses_the_lump():
    from palp_host.analysis.experiments import seed2_fig12

    x = np.linspace(-25.0, -12.0, 4000)
    assert seed2_fig12.passes(x, -10.0, 10.0) == []


def test_shipped_experiment_scenarios_match_the_code():
    from palp_host.analysis.experiments.export import main

    assert main(["--check"]) == 0


def test_uncalibrated_variants_ask_for_no_calibration():
    from palp_host.analysis.experiments import seed1_fig9, seed1_fig12, seed2_fig7
    from palp_host.analysis.experiments.seed1_compliance import scenario as trip_scenario

    pts, normals = seed2_fig7.chosen_points(True)
    texts = [seed1_fig9.scenario(True, "none"), trip_scenario(seed1_fig12.TRIP, True, "none"),
             seed2_fig7.scenario("sensorless", pts, normals, "none")]
    assert [load_scenario(text=t).calibration.mode for t in texts] == ["none"] * 3


def test_experiment_scenarios_calibrate_by_default():
    assert {n: load_scenario(text=t).calibration.mode for n, t in _scenarios()} == {n: "auto" for n, _ in _scenarios()}


def test_scenario_appendix_runs_an_experiment_on_another_unit(monkeypatch, tmp_path):
    from palp_host.analysis.experiments import common

    seen = []
    monkeypatch.setattr("palp_host.session.runner.run_session",
                        lambda opts, **kw: seen.append(opts.scenario_text) or {"ok": True})
    with common.scenario_appendix("[plant.unit]\nnominal = true\n"):
        common.run_scenario('name = "x"\n', tmp_path / "x.mcap")
    assert load_scenario(text=seen[0]).plant["unit"] == {"nominal": True}
