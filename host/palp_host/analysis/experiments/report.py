"""docs/RESULTS.md from the experiments' JSON files (and the benchmark report), in one command:

    python -m palp_host.analysis.experiments.report [--quick] [--out docs/results] [--md docs/RESULTS.md]
                                          [--no-run] [--no-bench] [--keep-logs]
    python -m palp_host.analysis.experiments.report --check [--md docs/RESULTS.md]

Runs every experiment into ``--out`` (PNG + JSON; the MCAP logs are deleted unless
``--keep-logs``: they are tens of MB and ``palp-host experiment run`` regenerates them), runs
``palp-host bench``, and writes the page. ``--no-run`` only rebuilds the page from the JSON
files already in ``--out``.

The page names the git commit it was generated from (and whether the experiments' inputs had
uncommitted changes then). ``--check`` compares that commit with the working tree: exit 0 when
the experiments' code and scenarios (``INPUTS``) are unchanged since, 1 when they changed (the
files are listed), 2 when it cannot tell (no git, no commit on the page). Changes to the rest of
the code that feeds the results (host pipeline, firmware, plant) are listed too, without failing.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import sys
import time
from pathlib import Path

from palp_host.analysis.experiments.base import fmt

INPUTS = ("host/palp_host/analysis/experiments", "data/scenarios", "data/rig", "tools/palp_sim")
"""The experiments' code and scenarios (with the rig and the plant they run on), repository paths:
a change here makes docs/RESULTS.md stale."""
ALSO_FEEDS = ("host/palp_host", "firmware", "protocol", "common", "data")
"""Everything else a result depends on (listed by --check, not failing it)."""
_COMMIT_RE = re.compile(r"Generated from commit `([0-9a-f]{7,40})`")

PAPER_FIGURES = {
    "seed1-fig8": "Seed 1 Fig. 8 plots the measured x and rotational step responses with the Eq. 5 model as "
                  "small circles; the text reports 'a little overshoot' and responses 'almost the same' as the model.",
    "seed1-fig9": "Seed 1 Fig. 9 plots estimated vs sensor-measured contact force (b) and contact point (c) "
                  "over three pushes at (−21.4, 37.0, 74.0) mm; no error figures are given.",
    "seed1-fig11": "Seed 1 Fig. 11 shows the locus of the contact point (b) and the realized stiffness against "
                   "Eq. 17 (c); 'a response lag can be confirmed' but the display is 'almost satisfactory'.",
    "seed1-fig12": "Seed 1 Fig. 12: as Fig. 11 with K_max − K_min = 0.1 N/mm at (0, −40, 75.5) mm; 'even "
                   "small variation of stiffness of 0.1 N/mm can be displayed'.",
    "seed2-fig7": "Seed 2 Fig. 7 shows detected points at (40, 60), (20, 60) and (60, 20) mm; error up to "
                  "2 mm far from the sensor at (40, 50) mm (F/T only).",
    "seed2-fig10": "Seed 2 Fig. 10: realized stiffness for 0.01, 0.02, 0.03 N/mm and 0.03 vs 0.15 N/mm; "
                   "minimum realizable 0.01 N/mm, regulated every 0.01 N/mm.",
    "seed2-fig11": "Seed 2 Fig. 11: reference stiffness varied 0.03 ↔ 0.15 N/mm at several frequencies; "
                   "'until 0.5 Hz almost the reference stiffness can be realized'.",
    "seed2-fig12": "Seed 2 Fig. 12: realized stiffness (i) and finger trajectory (ii) while tracing a 20 mm "
                   "lump at 10 and 20 mm/s; 10 mm lumps at 20 mm/s are degraded.",
}


def machine() -> dict:
    return {"uname": " ".join(platform.uname()), "cpus": os.cpu_count(), "python": sys.version.split()[0]}


def load_results(out: Path) -> list[dict]:
    from palp_host.analysis.experiments import EXPERIMENTS

    res = []
    for name in EXPERIMENTS:
        p = out / f"{name}.json"
        if p.is_file():
            res.append(json.loads(p.read_text(encoding="utf-8")))
    return res


def _cell(s) -> str:
    return str(s).replace("|", "\\|")


def experiment_section(res: dict, md_dir: Path) -> str:
    lines = [f"### {res['paper']}: {res['title']}" + (" (quick run)" if res.get("quick") else ""), ""]
    lines += ["| metric | paper | palp | target | met |", "|---|---|---|---|---|"]
    for r in res["rows"]:
        palp = fmt(r["palp"]) + (f" {r['unit']}" if r["unit"] and r["palp"] is not None else "")
        met = "" if r["met"] is None else ("yes" if r["met"] else "**no**")
        lines.append(f"| {_cell(r['metric'])} | {_cell(r['paper'])} | {_cell(palp)} | {_cell(r['target'])} | {met} |")
    for r in res["rows"]:
        if r["met"] is False and r.get("why"):
            lines += ["", f"**Missed: {_cell(r['metric'])}.** {r['why']}"]
    lines.append("")
    lines.append(f"The paper: {PAPER_FIGURES.get(res['name'], '')}")
    lines.append("")
    for f in res["figures"]:
        rel = os.path.relpath(Path(f).resolve(), md_dir.resolve())
        lines.append(f"![{res['name']}]({rel})")
    lines.append("")
    for n in res.get("notes", []):
        lines.append(f"- {n}")
    sess = res.get("sessions", [])
    if sess:
        sim = sum(s.get("simulated_s") or 0 for s in sess)
        lines.append(f"- {len(sess)} session(s), {sim:.1f} s simulated, experiment wall time {res.get('wall_s', '?')} s, "
                     f"faults: {sum(s.get('faults') or 0 for s in sess)}.")
    lines.append("")
    return "\n".join(lines)


def _first_sentence(text: str) -> str:
    if not text:
        return ""
    # a sentence ends at ". " before a capital, but not after "Eq." or "Fig." (equation and figure numbers)
    head = re.split(r"(?<!Eq)(?<!Fig)\.\s+(?=[A-Z])", text)[0].rstrip(".")
    return head + (". (more below)" if len(head) < len(text.rstrip(".")) else ".")


def summary_table(results: list[dict]) -> str:
    lines = ["| experiment | target | palp | met | why, when missed |", "|---|---|---|---|---|"]
    for res in results:
        for r in res["rows"]:
            if r["met"] is None:
                continue
            palp = fmt(r["palp"]) + (f" {r['unit']}" if r["unit"] and r["palp"] is not None else "")
            lines.append(f"| {res['paper']}: {_cell(r['metric'])} | {_cell(r['target'])} | {_cell(palp)} | "
                         f"{'yes' if r['met'] else '**no**'} | {_cell(_first_sentence(r.get('why', '')))} |")
    return "\n".join(lines)


def repo_root() -> Path | None:
    """The git work tree this package runs from, or None (an installed copy, no git)."""
    here = Path(__file__).resolve().parent
    out = _git(here, "rev-parse", "--show-toplevel")
    return Path(out.strip()) if out is not None else None


def _git(cwd: Path, *args: str) -> str | None:
    import subprocess

    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout if r.returncode == 0 else None


def source_commit() -> dict | None:
    """``{"commit", "dirty"}``: HEAD, and the experiments' inputs changed against it but not
    committed (then the page is from HEAD plus those changes); None without git."""
    root = repo_root()
    if root is None:
        return None
    head = _git(root, "rev-parse", "HEAD")
    if head is None:
        return None
    changed = changed_since(root, head.strip(), INPUTS)
    return {"commit": head.strip(), "dirty": sorted(changed) if changed else []}


def changed_since(root: Path, commit: str, paths: tuple[str, ...]) -> list[str] | None:
    """Files under ``paths`` that differ between ``commit`` and the work tree (untracked new files
    included); None when git cannot answer (an unknown commit)."""
    diff = _git(root, "diff", "--name-only", commit, "--", *paths)
    if diff is None:
        return None
    new = _git(root, "ls-files", "--others", "--exclude-standard", "--", *paths) or ""
    return sorted({f for f in (diff + new).splitlines() if f.strip()})


def commit_line(src: dict | None) -> str:
    if src is None:
        return "Generated outside a git work tree: the commit is unknown."
    line = f"Generated from commit `{src['commit']}`"
    if src["dirty"]:
        line += (f" plus uncommitted changes to {len(src['dirty'])} of the experiments' files "
                 f"({', '.join(src['dirty'][:5])}{', ...' if len(src['dirty']) > 5 else ''})")
    return line + ("; `python -m palp_host.analysis.experiments.report --check` says whether the experiments' "
                   "code or scenarios have changed since.")


def check(md_path: Path, out=None, root: Path | None = None) -> int:
    """``--check``: 0 when the experiments' inputs are unchanged since the page's commit, 1 when
    they changed, 2 when it cannot tell. ``root``: the work tree (default: this package's)."""
    out = sys.stdout if out is None else out
    try:
        text = md_path.read_text(encoding="utf-8")
    except OSError as exc:
        print(f"cannot read {md_path}: {exc}", file=out)
        return 2
    m = _COMMIT_RE.search(text)
    if m is None:
        print(f"{md_path} names no commit it was generated from: regenerate it", file=out)
        return 2
    commit = m.group(1)
    root = repo_root() if root is None else root
    if root is None:
        print("not in a git work tree: cannot compare with the page's commit", file=out)
        return 2
    changed = changed_since(root, commit, INPUTS)
    if changed is None:
        print(f"git does not know commit {commit} (a shallow clone?): cannot compare", file=out)
        return 2
    others = [f for f in (changed_since(root, commit, ALSO_FEEDS) or []) if f not in changed
              and not f.startswith("docs/")]
    if changed:
        print(f"{md_path} is stale: {len(changed)} of the experiments' files changed since {commit[:12]}:", file=out)
        for f in changed:
            print(f"  {f}", file=out)
    else:
        print(f"{md_path} is current: the experiments' code and scenarios are as at {commit[:12]}", file=out)
    if others:
        print(f"also changed since (code the results depend on, not checked): {len(others)} files, e.g. "
              + ", ".join(others[:5]), file=out)
    return 1 if changed else 0


def include_extra(text: str) -> str:
    """A page of docs/results/ as a section of RESULTS.md: a title becomes a section (``#`` →
    ``##``), and a figure named beside the page is linked from docs/ (``](x.png)`` →
    ``](results/x.png)``), so the page reads the same on its own and included."""
    lines = text.rstrip().split("\n")
    if lines and lines[0].startswith("# "):
        lines[0] = "#" + lines[0]
    return re.sub(r"\]\(([^/():]+\.(?:png|svg))\)", r"](results/\1)", "\n".join(lines))


def render(results: list[dict], bench_text: str | None, md_path: Path, command: str,
           source: dict | None = None) -> str:
    m = machine()
    parts = [
        "# palp results: the papers' experiments on the simulated rig",
        "",
        commit_line(source),
        "",
        f"Generated by `{command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        "Every experiment runs the real firmware on its sim port, the plant (noise and quantization on), "
        "the CAN transport over python-can's virtual bus and the host pipeline, logs to MCAP and computes "
        "its metrics from the log. Targets are docs/TARGETS.md's table; a missed target is listed as **no** "
        "with the measured number; the plant was not tuned to pass.",
        "",
        f"Machine: `{m['uname']}`, {m['cpus']} CPUs, Python {m['python']} (shared with other jobs: "
        "timings are noisy).",
        "",
        "## Targets at a glance",
        "",
        summary_table(results),
        "",
        "## Experiments",
        "",
    ]
    parts += [experiment_section(r, md_path.parent) for r in results]
    # Measurements that are not experiments (the firmware tick on a Cortex-M, a free-running
    # session under load) are written by hand beside the figures and kept on every regeneration.
    for extra in sorted((md_path.parent / "results").glob("*.md")):
        parts += [include_extra(extra.read_text(encoding="utf-8")), ""]
    if bench_text:
        parts += ["## Benchmarks (`palp-host bench`)", "", "```", bench_text, "```", ""]
    return "\n".join(parts)


def write_results_md(out: Path, md_path: Path, run_bench: bool = True, quick: bool = False,
                     command: str = "python -m palp_host.analysis.experiments.report") -> Path:
    """Write the results page from ``out``'s JSON files (plus a fresh bench report)."""
    results = load_results(Path(out))
    bench_text = None
    if run_bench:
        from palp_host.analysis.bench import default_dir, format_report, gather

        folder = default_dir()
        if folder is not None:
            bench_text = format_report(gather(folder, quick))
    md_path.parent.mkdir(parents=True, exist_ok=True)
    md_path.write_text(render(results, bench_text, md_path, command, source_commit()), encoding="utf-8")
    return md_path


def main(argv: list[str] | None = None) -> int:
    from palp_host.analysis.experiments import EXPERIMENTS, ExperimentError, run_experiment

    ap = argparse.ArgumentParser(description="Run the experiments and write docs/RESULTS.md.")
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--md", type=Path, default=Path("docs/RESULTS.md"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-run", action="store_true", help="only rebuild the page from existing JSON")
    ap.add_argument("--no-bench", action="store_true")
    ap.add_argument("--keep-logs", action="store_true")
    ap.add_argument("--only", nargs="*", default=None, help="experiment names to (re)run")
    ap.add_argument("--check", action="store_true",
                    help="only say whether the experiments' code or scenarios changed since the page's commit")
    a = ap.parse_args(argv)
    if a.check:
        return check(a.md)
    failed = []
    if not a.no_run:
        for name in a.only or list(EXPERIMENTS):
            print(f"running {name} ...", file=sys.stderr, flush=True)
            try:
                run_experiment(name, a.out, quick=a.quick)
            except ExperimentError as exc:
                failed.append(name)
                print(f"error: {name}: {exc}", file=sys.stderr)
        if not a.keep_logs:
            for p in a.out.glob("*.mcap"):
                p.unlink()
    cmd = "python -m palp_host.analysis.experiments.report" + (" --quick" if a.quick else "")
    write_results_md(a.out, a.md, run_bench=not a.no_bench, quick=a.quick, command=cmd)
    print(f"wrote {a.md}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
