"""The results page and the bench report, from canned results (no sessions run)."""
from __future__ import annotations

import json

from palp_host.analysis.bench import format_report, gather
from palp_host.analysis.experiments.base import row
from palp_host.analysis.experiments.report import render

RES = {"name": "seed1-fig8", "paper": "seed 1, Fig. 8", "title": "steps", "quick": False,
       "rows": [row("x step RMS", 7.5, "%", target="≤ 5 %", met=False)], "metrics": {},
       "figures": [], "logs": [], "sessions": [], "notes": ["a note"]}


def test_results_page_marks_a_missed_target(tmp_path):
    md = render([RES], None, tmp_path / "RESULTS.md", "cmd")
    assert "| seed 1, Fig. 8: x step RMS | ≤ 5 % | 7.5 % | **no** |" in md


def test_results_page_names_the_machine(tmp_path):
    assert "CPUs, Python" in render([RES], None, tmp_path / "RESULTS.md", "cmd")


def test_bench_gathers_run_dicts_and_reports_failures(tmp_path):
    (tmp_path / "bench_good.py").write_text("def run(quick):\n    return {'x_us': 1.5}\n")
    (tmp_path / "bench_bad.py").write_text("def run(quick):\n    raise RuntimeError('boom')\n")
    rep = gather(tmp_path, quick=True)
    assert rep["benchmarks"]["good"]["figures"] == {"x_us": 1.5} and not rep["benchmarks"]["bad"]["ok"]


def test_bench_report_text_shows_each_figure(tmp_path):
    (tmp_path / "bench_good.py").write_text("def run(quick):\n    return {'a': {'b_us': 2.0}}\n")
    assert "a.b_us: 2" in format_report(gather(tmp_path, quick=True))


def test_bench_report_is_json_serialisable(tmp_path):
    (tmp_path / "bench_good.py").write_text("def run(quick):\n    return {'x': [1, 2]}\n")
    json.dumps(gather(tmp_path, quick=True))


def test_summary_reason_is_the_first_sentence_not_cut_at_an_equation_number():
    from palp_host.analysis.experiments.report import _first_sentence

    assert _first_sentence("the line of Eq. 9 moves. With F/T it does not.") == "the line of Eq. 9 moves. (more below)"


def test_results_page_names_the_commit_it_was_generated_from(tmp_path):
    md = render([RES], None, tmp_path / "RESULTS.md", "cmd", {"commit": "ab" * 20, "dirty": []})
    assert f"Generated from commit `{'ab' * 20}`" in md


def test_results_page_says_when_the_experiments_had_uncommitted_changes(tmp_path):
    src = {"commit": "ab" * 20, "dirty": ["data/scenarios/seed1_fig9.toml"]}
    assert "uncommitted changes to 1 of the experiments' files" in render([RES], None, tmp_path / "R.md", "cmd", src)


def _git(root, *args):
    import subprocess

    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root, check=True,
                          capture_output=True, text=True).stdout.strip()


def _repo_with_page(tmp_path):
    from palp_host.analysis.experiments.report import commit_line

    root = tmp_path / "repo"
    (root / "data" / "scenarios").mkdir(parents=True)
    (root / "data" / "scenarios" / "a.toml").write_text("name = 'a'\n")
    _git(root, "init", "-q")
    _git(root, "add", "-A")
    _git(root, "commit", "-qm", "one")
    md = root / "RESULTS.md"
    md.write_text(commit_line({"commit": _git(root, "rev-parse", "HEAD"), "dirty": []}) + "\n")
    return root, md


def test_check_passes_while_the_experiments_inputs_are_unchanged(tmp_path):
    import io

    from palp_host.analysis.experiments.report import check

    root, md = _repo_with_page(tmp_path)
    assert check(md, io.StringIO(), root) == 0


def test_check_fails_naming_a_changed_scenario(tmp_path):
    import io

    from palp_host.analysis.experiments.report import check

    root, md = _repo_with_page(tmp_path)
    (root / "data" / "scenarios" / "a.toml").write_text("name = 'b'\n")
    out = io.StringIO()
    assert check(md, out, root) == 1 and "data/scenarios/a.toml" in out.getvalue()


def test_check_cannot_tell_without_a_commit_on_the_page(tmp_path):
    import io

    from palp_host.analysis.experiments.report import check

    md = tmp_path / "RESULTS.md"
    md.write_text("# results\n")
    assert check(md, io.StringIO(), tmp_path) == 2


def test_a_results_page_with_a_figure_is_included_as_a_section_that_links_it_from_docs(tmp_path):
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "study.md").write_text("# A study\n\n![f](study.png)\n", encoding="utf-8")
    page = render([], None, tmp_path / "RESULTS.md", "cmd")
    assert "## A study" in page and "](results/study.png)" in page
