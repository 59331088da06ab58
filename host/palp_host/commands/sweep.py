"""``palp-host sweep SPEC.toml`` / ``sweep report RESULTS``: many simulated sessions over a grid or
a Monte-Carlo of scenario keys, in parallel on Dask distributed (issue #18, docs/SWEEPS.md)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click


class _SweepGroup(click.Group):
    """``sweep SPEC.toml [options]`` runs a spec; ``sweep report RESULTS`` reports on one."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


def _need_extra() -> None:
    """The sweep's engine and table writer are an extra: say how to get them."""
    import importlib.util

    missing = [m for m in ("distributed", "pyarrow", "tqdm", "tomli_w") if importlib.util.find_spec(m) is None]
    if missing:
        raise click.ClickException(f"palp-host sweep needs {', '.join(missing)}: pip install 'palp[sweep]'")


def _command_line() -> str:
    """This subcommand's invocation, rebuilt from its parsed parameters (the results record it):
    ``palp-host sweep report RESULTS --study-out PREFIX``; options left at their default are left out."""
    import shlex

    ctx = click.get_current_context()
    words = ["palp-host", *ctx.command_path.split()[1:]]
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if isinstance(param, click.Argument):
            words.append(str(value))
        elif isinstance(value, tuple):  # a repeatable option
            if value != (param.default if isinstance(param.default, tuple) else ()):
                for v in value:
                    words += [param.opts[0], str(v)]
        elif value is True:
            words.append(param.opts[0])
        elif value not in (None, False) and value != param.default:
            words += [param.opts[0], str(value)]
    return shlex.join(words)


def _default_out(spec: Path) -> Path:
    return Path("sweeps") / spec.stem


@click.group("sweep", cls=_SweepGroup, subcommand_metavar="SPEC.toml [OPTIONS] | report RESULTS [OPTIONS]")
def command() -> None:
    """Run many simulated sessions over a grid or a Monte-Carlo of scenario keys, in parallel.

    \b
    Examples:
      palp-host sweep data/sweeps/observer_filter.toml --out sweeps/observer
      palp-host sweep spec.toml --workers 2              # a local cluster of 2 worker processes
      palp-host sweep spec.toml --scheduler tcp://10.0.0.5:8786   # an existing Dask cluster
      palp-host sweep report sweeps/observer --format png --format svg

    A re-run into the same --out skips the runs already recorded (after Ctrl-C or a crash).
    """


@command.command("run")
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Results folder (results.parquet, rows/, logs/). Default: ./sweeps/<spec name>.")
@click.option("--scheduler", help="Address of a running Dask scheduler (tcp://HOST:8786); default: "
              "$DASK_SCHEDULER_ADDRESS, else a local cluster on 127.0.0.1.")
@click.option("--workers", type=click.IntRange(1, 4096), default=None,
              help="Local cluster: worker processes (default: one per core).")
@click.option("--serial", is_flag=True, help="Run in this process, one after the other (no Dask).")
@click.option("--retry-failed", is_flag=True, help="Run again the runs recorded as failed or timed out.")
@click.option("--ship-logs", is_flag=True, help="Workers send each log back to this machine (a cluster "
              "without a shared file system); by default they write into --out themselves.")
@click.option("--dashboard", is_flag=True, help="Local cluster: serve Dask's dashboard on 127.0.0.1:8787.")
@click.option("--dry-run", is_flag=True, help="Check the spec and list its runs; run nothing.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--json", "as_json", is_flag=True, help="Print the outcome as JSON.")
def run_cmd(spec: Path, out_dir: Path | None, scheduler: str | None, workers: int | None, serial: bool,
            retry_failed: bool, ship_logs: bool, dashboard: bool, dry_run: bool, no_progress: bool,
            as_json: bool) -> None:
    """Run the sweep SPEC (TOML): every point not yet recorded in --out."""
    _need_extra()
    from palp_common.config import ConfigError
    from palp_host.analysis import sweep

    try:
        plan = sweep.load_spec(spec)
        sweep.check_plan(plan)
    except ConfigError as exc:
        raise click.ClickException(str(exc)) from None
    out = out_dir or _default_out(spec)
    if dry_run:
        click.echo(f"{plan.spec.name}: {len(plan.tasks)} runs over {', '.join(plan.varied) or 'no swept key'}")
        for t in plan.tasks[:50]:
            click.echo(f"  {t['index']:4d} {t['key']} {json.dumps(t['params'])}")
        if len(plan.tasks) > 50:
            click.echo(f"  ... {len(plan.tasks) - 50} more")
        return
    try:
        rep = sweep.run_sweep(plan, out, scheduler=scheduler, workers=workers, serial=serial,
                              retry_failed=retry_failed, ship_logs=ship_logs,
                              progress=not no_progress and not as_json, dashboard=dashboard,
                              notify=None if as_json else (lambda text: click.echo(text, err=True)),
                              command=_command_line())
    except OSError as exc:  # the scheduler cannot be reached, the folder cannot be written
        raise click.ClickException(f"sweep: {exc}") from None
    if as_json:
        click.echo(json.dumps(rep.as_dict(), indent=1))
    else:
        c = rep.counts
        click.echo(f"sweep {plan.spec.name}: {rep.planned} runs ({rep.skipped} already recorded, {rep.ran} run now) "
                   f"in {rep.wall_s:.1f} s on {rep.engine}: ok {c['ok']}, failed {c['failed']}, "
                   f"timeout {c['timeout']}")
        click.echo(f"results: {rep.table}")
    if rep.interrupted:
        click.echo("interrupted: run the same command again to finish the sweep", err=True)
        sys.exit(130)
    if c_bad := rep.counts["failed"] + rep.counts["timeout"]:
        click.echo(f"{c_bad} runs not ok (see `palp-host sweep report {rep.out}`)", err=True)
        sys.exit(1)


@command.command("report")
@click.argument("results", type=click.Path(exists=True, path_type=Path))
@click.option("--out", "fig_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for the figures (default: RESULTS/figures).")
@click.option("--format", "formats", type=click.Choice(["png", "svg"]), multiple=True, default=("png",),
              show_default=True, help="Figure format (repeat for both).")
@click.option("--metric", "metrics", multiple=True, help="Only this metric (repeatable).")
@click.option("--param", "params", multiple=True, help="Only against this parameter (repeatable).")
@click.option("--no-figures", is_flag=True, help="Only the summary table (no figures, no study).")
@click.option("--study-out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="When the spec has a [study]: write its figure and summary as PREFIX.png and PREFIX.md "
              "(default: RESULTS/study).")
def report_cmd(results: Path, fig_dir: Path | None, formats: tuple[str, ...], metrics: tuple[str, ...],
               params: tuple[str, ...], no_figures: bool, study_out: Path | None) -> None:
    """Summary table and metric-against-parameter figures of a sweep's RESULTS (folder or .parquet),
    and, when the spec it ran has a [study], the study's distribution figure and summary page."""
    _need_extra()
    from palp_common.config import ConfigError
    from palp_host.analysis import sweep

    try:
        cols, meta, folder = sweep.read_results(results)
    except ConfigError as exc:
        raise click.ClickException(str(exc)) from None
    for name, known in (("--metric", meta.get("metrics", [])), ("--param", meta.get("params", []))):
        for v in metrics if name == "--metric" else params:
            if v not in known:
                raise click.UsageError(f"{name} {v!r}: not in this sweep; it has: {', '.join(known) or 'none'}")
    click.echo(sweep.summary_text(cols, meta))
    if not no_figures:
        for f in sweep.draw_figures(cols, meta, fig_dir or folder / "figures", formats, metrics or None,
                                    params or None):
            click.echo(f"figure: {f}")
    if no_figures:
        return
    try:
        study = sweep.study_report(folder, cols, meta, study_out or folder / "study", formats,
                                   report_command=_command_line())
    except ConfigError as exc:
        raise click.ClickException(str(exc)) from None
    for f in study:
        click.echo(f"study: {f}")
