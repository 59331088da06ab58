"""A sweep's [study]: arms of experiment metrics compared over units (the distribution figure and
the summary page of `sweep report`), and what a results folder records of its runs (CPU time, the
invocations), which that page quotes."""
from __future__ import annotations

import json
import textwrap

import pytest
from click.testing import CliRunner

from palp_common.config import ConfigError
from palp_host.analysis import sweep
from palp_host.cli import main

STUDY_SPEC = textwrap.dedent("""\
    name = "a study"
    [base]
    experiment = "seed2-fig7"
    [grid]
    "plant.unit.seed" = [1, 2, 3, 4, 5]
    [metrics]
    collect = ["cal.max_mm", "cal.points_missed", "raw.max_mm", "raw.points_missed"]
    [study]
    unit = "plant.unit.seed"
    target = 1.0
    metric_label = "p99 [mm]"
    [study.arms]
    calibrated = "cal"
    uncalibrated = "raw"
    [study.columns]
    points_missed = "points missed"
    """)
CAL = [0.5, 0.8, 1.2, 2.0]  # units 1-4; unit 5's run failed
RAW = [9.0, 10.0, 11.0, 12.0]


def _results(tmp_path, spec_text: str = STUDY_SPEC):
    """A results folder as a sweep of the spec leaves it, with made-up rows (no session runs)."""
    plan = sweep.load_spec(text=spec_text)
    store = sweep.ResultStore(tmp_path / "res", plan)
    for t, cal, raw in zip(plan.tasks, [*CAL, None], [*RAW, None], strict=True):
        ok = cal is not None
        store.add({"key": t["key"], "index": t["index"], "params": t["params"],
                   "status": "ok" if ok else "failed",
                   "reason": "" if ok else "SessionError: tare refused: the rig did not settle",
                   "metrics": {"cal.max_mm": cal, "cal.points_missed": 0.0 if ok else None,
                               "raw.max_mm": raw, "raw.points_missed": 1.0 if ok else None},
                   "log_paths": [], "worker": "w", "wall_s": 10.0, "cpu_s": 12.0, "finished_at": 0.0})
    store.write_table()
    return tmp_path / "res"


def test_a_study_metric_must_be_collected():
    with pytest.raises(ConfigError, match="study: metric 'cal.mean_mm' is not in metrics.collect"):
        sweep.load_spec(text=STUDY_SPEC.replace('points_missed = "points missed"', 'mean_mm = "mean"'))


def test_a_study_unit_must_be_a_swept_key():
    with pytest.raises(ConfigError, match="study.unit: 'plant.unit.nominal' is not a swept key"):
        sweep.load_spec(text=STUDY_SPEC.replace('unit = "plant.unit.seed"', 'unit = "plant.unit.nominal"'))


def test_the_study_summary_gives_each_arms_spread_and_the_units_meeting_the_target(tmp_path):
    cols, _meta, folder = sweep.read_results(_results(tmp_path))
    s = sweep.study_summary(cols, sweep.read_study(folder))
    cal = s["arms"]["calibrated"]
    assert cal["metric"]["n"] == 4 and cal["meet"] == 2  # 0.5 and 0.8 are ≤ 1.0; the failed run is no value
    assert cal["metric"]["median"] == pytest.approx(1.0)
    assert cal["metric"]["p10"] == pytest.approx(0.59) and cal["metric"]["p90"] == pytest.approx(1.76)
    assert (cal["metric"]["min"], cal["metric"]["max"]) == (0.5, 2.0)
    assert s["arms"]["uncalibrated"]["meet"] == 0
    assert s["arms"]["uncalibrated"]["columns"]["points_missed"]["max"] == 1.0
    assert [u["unit"] for u in s["units"]] == [1, 2, 3, 4, 5]
    assert s["units"][4]["status"] == "failed" and "tare refused" in s["units"][4]["reason"]


def test_sweep_report_writes_the_study_figure_and_page(tmp_path):
    folder = _results(tmp_path)
    prefix = tmp_path / "docs" / "unit-study"
    res = CliRunner().invoke(main, ["sweep", "report", str(folder), "--study-out", str(prefix)])
    assert res.exit_code == 0, res.output
    png, md = prefix.with_suffix(".png"), prefix.with_suffix(".md")
    assert png.stat().st_size > 10_000
    page = md.read_text()
    assert "| calibrated | 4 | 1.00 | 0.59–1.76 | 0.50–2.00 | 2 of 4 |" in page
    assert "| 5 | — | — | — | — | failed: SessionError: tare refused: the rig did not settle |" in page
    assert "](unit-study.png)" in page and "palp-host sweep report" in page


def test_every_run_records_its_cpu_time(make_spec, tmp_path):
    out = tmp_path / "out"
    sweep.run_sweep(sweep.load_spec(make_spec('"session.seed" = [1]')), out, serial=True, progress=False)
    cols, _meta, _folder = sweep.read_results(out)
    assert cols["cpu_s"][0] > 0.2  # 0.5 s of board time and the settle cost CPU, the log writer's included


def test_each_sweep_call_appends_its_invocation(make_spec, tmp_path):
    out = tmp_path / "out"
    spec = make_spec('"plant.coulomb_n" = [-1.0]', metrics='["cycles"]')  # fails at once: no session runs
    for _ in range(2):
        sweep.run_sweep(sweep.load_spec(spec), out, serial=True, progress=False, command="palp-host sweep x")
    lines = [json.loads(line) for line in (out / "invocations.jsonl").read_text().splitlines()]
    assert [(r["ran"], r["skipped"]) for r in lines] == [(1, 0), (0, 1)]
    assert lines[0]["command"] == "palp-host sweep x" and lines[0]["counts"]["failed"] == 1
    assert lines[0]["wall_s"] >= 0 and lines[0]["cpu_s"] >= 0 and "started_utc" in lines[0]
    assert lines[0]["commit"] is None or len(lines[0]["commit"].split("+")[0]) == 40


def test_the_calibration_mode_is_a_sweepable_key(make_spec):
    plan = sweep.load_spec(make_spec('"calibration.mode" = ["auto", "none"]'))
    import tomllib

    modes = [tomllib.loads(t["scenario_text"]).get("calibration", {}).get("mode") for t in plan.tasks]
    assert modes == ["auto", "none"]


def test_the_study_page_carries_the_specs_notes(tmp_path):
    spec = STUDY_SPEC.replace('target = 1.0', 'target = 1.0\nnotes = ["every run on noise seed 2"]')
    folder = _results(tmp_path, spec)
    cols, meta, _ = sweep.read_results(folder)
    sweep.study_report(folder, cols, meta, tmp_path / "s")
    assert "- every run on noise seed 2" in (tmp_path / "s.md").read_text()


def test_sweep_report_draws_no_figure_for_a_metric_of_text(tmp_path):
    spec = STUDY_SPEC.replace('collect = [', 'collect = ["unit_id", ')
    plan = sweep.load_spec(text=spec)
    store = sweep.ResultStore(tmp_path / "res", plan)
    for t in plan.tasks:
        store.add({"key": t["key"], "index": t["index"], "params": t["params"], "status": "ok", "reason": "",
                   "metrics": {"unit_id": f"u{t['index']}", "cal.max_mm": 1.0, "cal.points_missed": 0.0,
                               "raw.max_mm": 9.0, "raw.points_missed": 0.0},
                   "log_paths": [], "worker": "w", "wall_s": 1.0, "cpu_s": 1.0, "finished_at": 0.0})
    store.write_table()
    cols, meta, folder = sweep.read_results(tmp_path / "res")
    drawn = [p.split("/")[-1] for p in sweep.draw_figures(cols, meta, tmp_path / "fig")]
    assert "unit_id.png" not in drawn and "cal.max_mm.png" in drawn
