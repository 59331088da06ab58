"""Sweeps: many simulated sessions over a grid or a Monte-Carlo of scenario keys, run in parallel
on Dask distributed, one Parquet row per run (issue #18). See docs/SWEEPS.md.

A sweep spec (TOML, validated with ``palp_common.config.from_dict``)::

    name = "observer filter"
    [base]
    scenario = "scenarios/default.toml"   # or: experiment = "seed2-fig7"  (+ quick = true)
    [set]                                  # fixed overrides, every run
    "session.duration_s" = 0.5
    [grid]                                 # Cartesian product of these lists
    "observer.filter_time_constant_s" = [0.005, 0.01, 0.02]
    "session.seed" = [1, 2]
    [monte_carlo]                          # samples drawn once, crossed with every grid point
    samples = 20
    seed = 1
    [monte_carlo.params."plant.coulomb_n"]
    dist = "uniform"
    low = 0.02
    high = 0.05
    [metrics]
    collect = ["contact_fraction", "truth.contact_error_median_mm"]
    [run]
    timeout_s = 120

Keys are a scenario's dotted keys (``session.*``, ``model.*``, ``plant.*``, ``finger.*``,
``faults.*`` and the pipeline's ``sensing``, ``observer.*``, ``contact.*`` ...). Each run is keyed
by a hash of its inputs (the final scenario text, or the experiment, its mode and overrides), so
a re-run of the same spec into the same folder skips the runs already recorded.

Layout of the results folder::

    results.parquet      one row per run (rewritten atomically as rows arrive)
    rows/<key>.json      the journal: one file per finished run, written atomically (the truth)
    logs/<key>.mcap      every run's MCAP log (an experiment: logs/<key>/, its logs, figures, JSON)
    spec.toml            the spec as run
"""
from __future__ import annotations

import contextlib
import dataclasses
import gc
import hashlib
import itertools
import json
import math
import os
import socket
import tempfile
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from palp_common.config import ConfigError, from_dict, parse_toml, read_text, require_range

SPEC_VERSION = "palp-sweep-1"
STATUSES = ("ok", "failed", "timeout")
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")
# Scenario tables a dotted key may start with, besides the pipeline's own (observer, contact ...).
SCENARIO_SECTIONS = ("session", "model", "plant", "finger", "faults", "calibration")

# The numeric fields of a session summary (``Session.summary``; tests check the list against one).
# Its ``wall_s`` is left out: the row's own ``wall_s`` column is the run's wall time.
SUMMARY_METRICS = (
    "simulated_s", "run_s", "realtime_factor", "cycles", "rate_hz", "deadline_misses",
    "missed_telemetry", "out_of_order_telemetry", "duplicate_telemetry", "telemetry_resyncs",
    "contact_fraction", "mean_k_target_n_per_mm", "mean_k_realized_n_per_mm",
    "compute.median_us", "compute.p99_us", "compute.max_us", "faults",
)
# Metrics against the plant's ground truth (``/sim/truth`` in the log), computed by ``truth_metrics``.
TRUTH_METRICS = {
    "truth.contact_error_median_mm": "median |detected − true contact point| while the finger pushes ≥ 0.2 N",
    "truth.contact_error_p95_mm": "95th percentile of the same",
    "truth.force_error_rms_n": "RMS |estimated − true operator force| while the finger pushes ≥ 0.2 N",
    "truth.force_error_max_n": "max of the same",
    "truth.detection_rate": "fraction of the cycles with a true push ≥ 0.2 N where the host detects contact",
    "truth.false_contact_rate": "fraction of the cycles without a true contact where the host reports one",
    "truth.pose_error_rms_mm": "RMS |FK position − true platform position| (mm)",
}
PUSH_N = 0.2
# The results table's own columns, beside one per swept key and one per metric.
TABLE_COLUMNS = ("key", "index", "status", "reason", "wall_s", "cpu_s", "log_path", "log_paths", "worker",
                 "finished_at")
# One line per ``run_sweep`` call into a results folder: when, how long, on what, from which commit.
INVOCATIONS = "invocations.jsonl"


# --------------------------------------------------------------------------- the spec


@dataclass(frozen=True)
class BaseSpec:
    """What every run starts from: a scenario file, or one of the papers' experiments."""

    scenario: str | None = None
    """Scenario TOML: relative to the spec's folder, else to the shipped data (``scenarios/default.toml``)."""
    experiment: str | None = None
    """An experiment name (``palp-host experiment list``); the overrides apply to every scenario it runs."""
    quick: bool = False
    """Experiments only: their short variant."""

    def validate(self, where: str) -> None:
        if (self.scenario is None) == (self.experiment is None):
            raise ConfigError(f"{where}: give exactly one of scenario = \"FILE\" or experiment = \"NAME\"")
        if self.quick and self.experiment is None:
            raise ConfigError(f"{where}.quick: only an experiment has a quick variant")


@dataclass(frozen=True)
class Distribution:
    """One Monte-Carlo parameter: uniform/loguniform [low, high), normal (mean, std),
    integers [low, high] (both ends included), or a choice among ``values``."""

    dist: str
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    values: list[Any] | None = None

    def validate(self, where: str) -> None:
        if self.dist not in DISTRIBUTIONS:
            raise ConfigError(f"{where}.dist: expected one of {', '.join(DISTRIBUTIONS)}, got {self.dist!r}")
        need = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "integers": ("low", "high"),
                "normal": ("mean", "std"), "choice": ("values",)}[self.dist]
        for name in need:
            if getattr(self, name) is None:
                raise ConfigError(f"{where}.{name}: required for dist = {self.dist!r}")
        extra = [f.name for f in dataclasses.fields(self)
                 if f.name != "dist" and f.name not in need and getattr(self, f.name) is not None]
        if extra:
            raise ConfigError(f"{where}.{extra[0]}: not used by dist = {self.dist!r} (it takes {', '.join(need)})")
        if self.dist in ("uniform", "loguniform", "integers") and not self.low <= self.high:
            raise ConfigError(f"{where}: low must be ≤ high, got [{self.low:g}, {self.high:g}]")
        if self.dist == "loguniform" and self.low <= 0:
            raise ConfigError(f"{where}.low: a loguniform range must be positive, got {self.low:g}")
        if self.dist == "integers" and (self.low != int(self.low) or self.high != int(self.high)):
            raise ConfigError(f"{where}: integers needs whole low and high")
        if self.dist == "normal":
            require_range(where, "std", self.std, 0.0)
        if self.dist == "choice" and not self.values:
            raise ConfigError(f"{where}.values: expected a non-empty array")

    def draw(self, rng) -> Any:
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.dist == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        if self.dist == "normal":
            return float(rng.normal(self.mean, self.std))
        if self.dist == "integers":
            return int(rng.integers(int(self.low), int(self.high), endpoint=True))
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class MonteCarloSpec:
    samples: int = 0
    """How many draws; each draw is crossed with every grid point."""
    seed: int = 0
    """Seeds the draws: the same spec draws the same points (so a re-run resumes)."""
    params: Any = field(default_factory=dict)
    """Dotted key → distribution table (``{dist = "uniform", low = .., high = ..}``)."""

    def validate(self, where: str) -> None:
        require_range(where, "samples", self.samples, 0, 1_000_000)
        require_range(where, "seed", self.seed, 0, 2**63 - 1)
        if not isinstance(self.params, dict):
            raise ConfigError(f"{where}.params: expected a table of dotted key = distribution")
        if self.samples and not self.params:
            raise ConfigError(f"{where}.params: samples = {self.samples} but no parameter to draw")


@dataclass(frozen=True)
class MetricsSpec:
    collect: list[str] = field(default_factory=list)
    """Session-summary fields (``contact_fraction``, ``compute.p99_us`` ...), ground-truth metrics
    (``truth.*``), or for an experiment dotted keys into its result's ``metrics``."""


@dataclass(frozen=True)
class RunSpec:
    timeout_s: float = 1800.0
    """Wall time one run may take (the session is stopped there and the run recorded as timeout)."""

    def validate(self, where: str) -> None:
        require_range(where, "timeout_s", self.timeout_s, 0.1, 7 * 24 * 3600.0)


@dataclass(frozen=True)
class StudySpec:
    """``[study]``: what ``sweep report`` sums up as a paired comparison of arms over units
    (``study_report``). Each arm is a prefix of experiment metrics (``sensorless`` for
    ``sensorless.max_mm``), so one run gives every arm of its unit."""

    arms: Any = field(default_factory=dict)
    """Arm name → metric prefix, in the order drawn (``calibrated = "sensorless"``)."""
    metric: str = "max_mm"
    """Each arm's metric of the figure and of the headline table: ``<prefix>.<metric>``."""
    unit: str = ""
    """The swept key that names a unit (``plant.unit.seed``)."""
    title: str = ""
    metric_label: str = ""
    """How the figure and the table name the metric (default: the metric's key)."""
    target: float | None = None
    """The metric's target (≤): a line on the figure, and the number of units that meet it."""
    target_unit: str = ""
    """The target's unit, as the page and the figure print it (``mm``)."""
    columns: Any = field(default_factory=dict)
    """More per-arm metrics for the tables: suffix → label (``points_missed = "points missed"``)."""
    unit_label: str = ""
    """A metric that names each unit in the per-unit table (``rig_unit.unit_id``), optional."""
    notes: list[str] = field(default_factory=list)
    """Lines for the summary page: the conditions every run shares, what was reduced, ..."""

    def validate(self, where: str) -> None:
        if not isinstance(self.arms, dict) or len(self.arms) < 1:
            raise ConfigError(f"{where}.arms: expected a table of arm name = metric prefix")
        for name, prefix in self.arms.items():
            if not isinstance(prefix, str) or not prefix:
                raise ConfigError(f"{where}.arms.{name}: expected a metric prefix (a string), got {prefix!r}")
        if not isinstance(self.columns, dict) or not all(isinstance(v, str) for v in self.columns.values()):
            raise ConfigError(f"{where}.columns: expected a table of metric suffix = label")
        if not self.unit:
            raise ConfigError(f"{where}.unit: name the swept key that identifies a unit, e.g. plant.unit.seed")

    def metric_names(self) -> list[str]:
        """Every metric the study reads: each arm's figure metric and columns (and the unit label)."""
        names = [f"{prefix}.{suffix}" for prefix in self.arms.values() for suffix in (self.metric, *self.columns)]
        return names + ([self.unit_label] if self.unit_label else [])


@dataclass(frozen=True)
class SweepSpec:
    base: BaseSpec
    name: str = "sweep"
    description: str = ""
    set: Any = field(default_factory=dict)
    grid: Any = field(default_factory=dict)
    monte_carlo: MonteCarloSpec | None = None
    metrics: MetricsSpec = field(default_factory=MetricsSpec)
    run: RunSpec = field(default_factory=RunSpec)
    study: StudySpec | None = None

    def validate(self, where: str) -> None:
        for name in ("set", "grid"):
            if not isinstance(getattr(self, name), dict):
                raise ConfigError(f"{name}: expected a table of dotted key = value")
        if self.study is not None:
            collected = set(self.metrics.collect)
            for name in self.study.metric_names():
                if name not in collected:
                    raise ConfigError(f"study: metric {name!r} is not in metrics.collect")


@dataclass(frozen=True)
class Plan:
    """A loaded spec and its points, ready to run."""

    spec: SweepSpec
    spec_path: Path | None
    spec_text: str
    fixed: dict[str, Any]
    grid: dict[str, list]
    mc: dict[str, Distribution]
    varied: list[str]
    """The swept keys, in spec order (grid first, then Monte-Carlo): the Parquet's input columns."""
    tasks: list[dict]


def _flatten(table: dict, prefix: str, stop: Callable[[Any], bool]) -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}``; quoted dotted keys pass through; ``stop`` ends the descent."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and not stop(v):
            out.update(_flatten(v, key, stop))
        else:
            out[key] = v
    return out


def _pipeline_sections() -> set[str]:
    from palp_host.control.pipeline import PipelineConfig

    return {f.name for f in dataclasses.fields(PipelineConfig)}


def check_key(key: str, where: str) -> None:
    """A dotted scenario key names a scenario table (or the pipeline's ``sensing``)."""
    parts = key.split(".")
    if any(not p for p in parts):
        raise ConfigError(f"{where} {key!r}: expected a dotted scenario key, e.g. session.seed")
    known = sorted({*SCENARIO_SECTIONS, *_pipeline_sections()})
    if parts[0] not in known:
        raise ConfigError(f"{where} {key!r}: unknown scenario section {parts[0]!r}; expected one of: {', '.join(known)}")
    if len(parts) == 1 and parts[0] in (*SCENARIO_SECTIONS, "observer", "ft", "contact", "tissue",
                                        "stiffness", "control"):
        raise ConfigError(f"{where} {key!r}: name a key inside the table, e.g. {parts[0]}.KEY")


def _plain(v: Any) -> Any:
    """numpy scalars → Python (TOML and JSON take only these)."""
    if hasattr(v, "item") and not isinstance(v, (list, dict, str)):
        return v.item()
    return v


def load_spec(path: str | Path | None = None, *, text: str | None = None) -> Plan:
    """Read and validate a sweep spec and list its runs; ConfigError names the file and the key."""
    p = Path(path) if path is not None else None
    if text is None:
        text = read_text(p, "sweep spec")
    label = str(p) if p is not None else "<sweep spec>"
    data = parse_toml(text, label)
    try:
        if "base" not in data:
            raise ConfigError("[base]: missing (scenario = \"FILE\" or experiment = \"NAME\")")
        spec = from_dict(SweepSpec, data)
        fixed = _flatten(spec.set, "", lambda v: False)
        grid = _flatten(spec.grid, "", lambda v: False)
        mc_spec = spec.monte_carlo or MonteCarloSpec()
        mc_tables = _flatten(mc_spec.params, "", lambda v: "dist" in v)
        mc = {}
        for key, table in mc_tables.items():
            check_key(key, "monte_carlo.params")
            if not isinstance(table, dict):
                raise ConfigError(f"monte_carlo.params.{key}: expected a table with dist = ..., got {table!r}")
            mc[key] = from_dict(Distribution, table, f"monte_carlo.params.{key}")
        for key in fixed:
            check_key(key, "set")
        for key, values in grid.items():
            check_key(key, "grid")
            if not isinstance(values, list) or not values:
                raise ConfigError(f"grid.{key}: expected a non-empty array of values, got {values!r}")
        for key in grid:
            if key in mc:
                raise ConfigError(f"grid.{key}: also drawn in monte_carlo.params; sweep a key one way")
        if spec.study is not None and spec.study.unit not in (*grid, *mc):
            raise ConfigError(f"study.unit: {spec.study.unit!r} is not a swept key (grid or monte_carlo)")
        for name in spec.metrics.collect:
            _check_metric(name, spec.base.experiment is not None)
            if name in TABLE_COLUMNS or name in grid or name in mc:
                raise ConfigError(f"metrics.collect: {name!r} is also a column of the results table")
        if spec.base.experiment is not None:
            from palp_host.analysis.experiments import ExperimentError, get

            try:
                get(spec.base.experiment)
            except ExperimentError as exc:
                raise ConfigError(f"base.experiment: {exc}") from None
        base_text, base_path = (None, None)
        if spec.base.scenario is not None:
            base_path = _resolve_scenario(spec.base.scenario, p)
            base_text = base_path.read_text(encoding="utf-8")
        tasks = _tasks(spec, fixed, grid, mc, mc_spec, base_text, base_path)
    except ConfigError as exc:
        raise ConfigError(f"{label}: {exc}") from None
    return Plan(spec=spec, spec_path=p, spec_text=text, fixed=fixed, grid=grid, mc=mc,
                varied=[*grid, *mc], tasks=tasks)


def _check_metric(name: str, experiment: bool) -> None:
    if not isinstance(name, str) or not name or any(not part for part in name.split(".")):
        raise ConfigError(f"metrics.collect: {name!r} is not a metric name")
    if experiment:
        return  # dotted keys into the experiment's result, known only once it ran
    if name.startswith("truth."):
        if name not in TRUTH_METRICS:
            raise ConfigError(f"metrics.collect: unknown ground-truth metric {name!r}; known: {', '.join(TRUTH_METRICS)}")
    elif name not in SUMMARY_METRICS:
        raise ConfigError(f"metrics.collect: {name!r} is not a session-summary metric; known: "
                          f"{', '.join(SUMMARY_METRICS)}, and {', '.join(TRUTH_METRICS)}")


def _resolve_scenario(name: str, spec_path: Path | None) -> Path:
    import palp_data

    rel = Path(name)
    cands = [rel] if rel.is_absolute() else [*([spec_path.parent / rel] if spec_path else []), Path.cwd() / rel,
                                              palp_data.path(*rel.parts)]
    for c in cands:
        if c.is_file():
            return c.resolve()
    raise ConfigError(f"base.scenario: file {name!r} not found (looked in: {', '.join(map(str, cands))})")


def assign(table: dict, key: str, value: Any) -> None:
    """Set dotted ``key`` in a TOML table, creating the tables on the way."""
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"{key}: {'.'.join(parts[:i + 1])} is not a table in the scenario")
        table = nxt
    table[parts[-1]] = _plain(value)


def override_text(text: str, overrides: dict[str, Any], scenario_path: Path | None = None) -> str:
    """The scenario TOML ``text`` with dotted overrides applied (the text every run logs)."""
    import tomli_w

    import palp_data

    data = tomllib.loads(text)
    for key, value in overrides.items():
        assign(data, key, value)
    mesh = data.get("model", {}).get("mesh") if isinstance(data.get("model"), dict) else None
    if isinstance(mesh, str) and scenario_path is not None and not Path(mesh).is_absolute():
        local = scenario_path.parent / mesh
        if local.is_file() and not palp_data.path(*Path(mesh).parts).is_file():
            data["model"]["mesh"] = str(local.resolve())  # the run's text has no folder of its own
    return tomli_w.dumps(data)


def _digest(obj: Any) -> str:
    raw = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(f"{SPEC_VERSION}\n{raw}".encode()).hexdigest()[:20]


def _tasks(spec, fixed, grid, mc, mc_spec, base_text, base_path) -> list[dict]:
    import numpy as np

    grid_points = [dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())] or [{}]
    draws: list[dict] = [{}]
    if mc and mc_spec.samples:
        rng = np.random.default_rng(mc_spec.seed)
        draws = [{k: _plain(d.draw(rng)) for k, d in mc.items()} for _ in range(mc_spec.samples)]
    tasks = []
    for i, (g, m) in enumerate(itertools.product(grid_points, draws)):
        params = {**g, **m}
        overrides = {**fixed, **params}
        task = {"index": i, "params": params, "overrides": overrides, "metrics": list(spec.metrics.collect),
                "timeout_s": spec.run.timeout_s}
        if base_text is not None:
            text = override_text(base_text, overrides, base_path)
            task |= {"mode": "scenario", "scenario_text": text, "key": _digest({"scenario": text})}
        else:
            task |= {"mode": "experiment", "experiment": spec.base.experiment, "quick": spec.base.quick,
                     "key": _digest({"experiment": spec.base.experiment, "quick": spec.base.quick,
                                     "overrides": overrides})}
        tasks.append(task)
    keys = [t["key"] for t in tasks]
    if len(set(keys)) != len(keys):
        # Two identical points (a choice drawn twice, a repeated grid value): one run would answer both.
        seen: dict[str, int] = {}
        for t in tasks:
            n = seen.get(t["key"], 0)
            seen[t["key"]] = n + 1
            if n:
                t["key"] = _digest({"repeat": n, "of": t["key"]})
    return tasks


def check_plan(plan: Plan) -> None:
    """Validate what can be validated before a run: every point's scenario, and the first point's
    simulated board (plant, finger, faults tables), so a misspelt key fails here, not 1000 times."""
    from palp_host.session.scenario import load_scenario

    scen = [t for t in plan.tasks if t["mode"] == "scenario"]
    for t in scen:
        try:
            load_scenario(text=t["scenario_text"])
        except ConfigError as exc:
            raise ConfigError(f"run {t['index']} {t['params']}: {exc}") from None
    if scen:
        from palp_common.rig import load_rig
        from palp_host.session.simboard import SimBoard, virtual_channel

        t = scen[0]
        try:
            board = SimBoard(load_scenario(text=t["scenario_text"]), load_rig(), virtual_channel())
        except ConfigError as exc:
            raise ConfigError(f"run {t['index']} {t['params']}: {exc}") from None
        board.close()


# --------------------------------------------------------------------------- one run (on a worker)


class SweepTimeout(RuntimeError):
    """The run took longer than its timeout."""


def _lookup(d: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if isinstance(d, dict) and part in d:
            d = d[part]
        elif isinstance(d, list) and part.isdigit() and int(part) < len(d):
            d = d[int(part)]
        else:
            raise KeyError(dotted)
    return d


def _metric_value(v: Any) -> Any:
    v = _plain(v)
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)):
        return float(v) if math.isfinite(v) else None
    if v is None or isinstance(v, str):
        return v
    return json.dumps(v, default=str)  # a table or an array: kept, as JSON text


def truth_metrics(log_path: Path) -> dict[str, float | None]:
    """The ``truth.*`` metrics of one session log (its ``/sim/truth`` against the host's estimates)."""
    import numpy as np

    from palp_host.analysis.experiments.common import read_series
    from palp_host.analysis.experiments.metrics import error_stats

    s = read_series(log_path)
    nan = math.nan
    fmag = np.linalg.norm(np.nan_to_num(s.true_force_n), axis=1)
    pushing = fmag >= PUSH_N
    both = pushing & np.all(np.isfinite(s.point_mm), axis=1) & np.all(np.isfinite(s.true_point_mm), axis=1)
    err = np.linalg.norm(s.point_mm[both] - s.true_point_mm[both], axis=1)
    free = ~np.any(np.isfinite(s.true_point_mm), axis=1)
    fe = error_stats(s.force_world_n[pushing], s.true_force_n[pushing]) if pushing.any() else {"rms": nan, "max": nan}
    pe = error_stats(s.h[:, :3], s.true_h[:, :3])
    out = {
        "truth.contact_error_median_mm": float(np.median(err)) if len(err) else nan,
        "truth.contact_error_p95_mm": float(np.percentile(err, 95)) if len(err) else nan,
        "truth.force_error_rms_n": fe["rms"],
        "truth.force_error_max_n": fe["max"],
        "truth.detection_rate": float(s.in_contact[pushing].mean()) if pushing.any() else nan,
        "truth.false_contact_rate": float(s.in_contact[free].mean()) if free.any() else nan,
        "truth.pose_error_rms_mm": pe["rms"],
    }
    return {k: (None if v is None or not math.isfinite(v) else float(v)) for k, v in out.items()}


def _deadline_status(deadline: float, timeout_s: float, inner=None):
    def status(s):
        if time.perf_counter() > deadline:
            raise SweepTimeout(f"timeout: the run took longer than {timeout_s:g} s (stopped at board time "
                               f"{s.get('t_s', 0.0):.2f} s)")
        if inner is not None:
            inner(s)
    return status


_HOOK_LOCK = threading.Lock()


@contextlib.contextmanager
def _experiment_hooks(overrides: dict, deadline: float, timeout_s: float):
    """Every session an experiment runs gets the sweep's overrides and the run's timeout.

    The experiments build their scenarios in code and run them through ``runner.run_session``
    (``experiments.common.run_scenario`` looks it up at call time), so the sweep wraps that one
    function for the run. The lock keeps two runs in one process (a worker with threads) apart.
    """
    from palp_host.session import runner

    with _HOOK_LOCK:
        original = runner.run_session

        def run_session(opts, status=None, notify=None, pipeline_factory=None):
            text, path = opts.scenario_text, None
            if text is None:
                from palp_host.session.scenario import load_scenario

                base = load_scenario(opts.scenario_path)
                text, path = base.source_text, base.source_path
            opts = dataclasses.replace(opts, scenario_text=override_text(text, overrides, path), scenario_path=None)
            summary = original(opts, status=_deadline_status(deadline, timeout_s, status), notify=notify,
                               pipeline_factory=pipeline_factory)
            _reraise_interrupt(summary)
            return summary

        runner.run_session = run_session
        try:
            yield
        finally:
            runner.run_session = original


def cpu_seconds() -> float:
    """User + system CPU time of this process and of its children waited for (a session's log
    writer process among them), s. Where ``resource`` is missing (Windows): this process only."""
    try:
        import resource
    except ImportError:
        return time.process_time()
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_point(task: dict, out_dir: str, ship_logs: bool = False) -> dict:
    """Run one point of a sweep and return its row. Never raises for the run's own failure: a
    failed session, a bad value or a timeout is a row with its status and reason."""
    t0 = time.perf_counter()
    c0 = cpu_seconds()
    deadline = t0 + task["timeout_s"]
    out = Path(out_dir)
    key = task["key"]
    scratch = Path(tempfile.mkdtemp(prefix=f"palp-sweep-{key}-")) if ship_logs else None
    logs_root = (scratch if scratch is not None else out) / "logs"
    row: dict[str, Any] = {"key": key, "index": task["index"], "params": task["params"], "status": "ok",
                           "reason": "", "metrics": {}, "log_paths": [],
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        if task["mode"] == "scenario":
            log = logs_root / f"{key}.mcap"
            row["log_paths"] = [f"logs/{key}.mcap"]
            summary = _run_scenario_point(task, log, deadline)
            if not summary.get("ok"):
                row["status"], row["reason"] = "failed", f"session failed: {summary.get('error')}"
            row["metrics"], missing = _scenario_metrics(task["metrics"], summary, log)
        else:
            folder = logs_root / key
            res = _run_experiment_point(task, folder, deadline)
            row["log_paths"] = [f"logs/{key}/{Path(p).name}" for p in res.get("logs", [])]
            row["metrics"], missing = {}, []
            for name in task["metrics"]:
                try:
                    row["metrics"][name] = _metric_value(_lookup(res.get("metrics", {}), name))
                except KeyError:
                    row["metrics"][name] = None
                    missing.append(name)
        if missing and row["status"] == "ok":
            row["reason"] = f"metrics not in the result: {', '.join(missing)}"
    except SweepTimeout as exc:
        row["status"], row["reason"] = "timeout", str(exc)
    except Exception as exc:  # one run's failure is its row, never the sweep's
        row["status"], row["reason"] = "failed", f"{type(exc).__name__}: {exc}"
    finally:
        # Session.run freezes the heap it found (gc.freeze): let a long-lived worker collect it.
        gc.unfreeze()
        gc.collect()
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    row["cpu_s"] = round(cpu_seconds() - c0, 3)
    row["finished_at"] = time.time()
    if scratch is not None:
        row["files"] = {str(p.relative_to(scratch)): p.read_bytes() for p in sorted(scratch.rglob("*")) if p.is_file()}
        for p in sorted(scratch.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()
        scratch.rmdir()
    return row


def _run_scenario_point(task: dict, log: Path, deadline: float) -> dict:
    from palp_host.session.runner import RunOptions, run_session

    log.parent.mkdir(parents=True, exist_ok=True)
    if log.exists():
        log.unlink()  # a retry after a lost worker, or a resumed run: start the log afresh
    summary = run_session(RunOptions(sim=True, scenario_text=task["scenario_text"], log_path=log),
                          status=_deadline_status(deadline, task["timeout_s"]))
    _reraise_interrupt(summary)
    return summary


def _reraise_interrupt(summary: dict) -> None:
    """In the main thread (``--serial``) the session turns Ctrl-C into a clean early stop; the
    sweep must not record that cut-short run as done, so the interrupt goes on up."""
    if summary.get("ok") and str(summary.get("stop_reason", "")).startswith("interrupted"):
        raise KeyboardInterrupt


def _scenario_metrics(names: list[str], summary: dict, log: Path) -> tuple[dict, list[str]]:
    flat = dict(summary)
    flat["faults"] = len(summary.get("faults") or [])
    out, missing = {}, []
    truth = None
    for name in names:
        if name.startswith("truth."):
            if truth is None:
                truth = truth_metrics(log) if log.exists() else {}
            out[name] = truth.get(name)
        else:
            try:
                out[name] = _metric_value(_lookup(flat, name))
            except KeyError:
                out[name] = None
                missing.append(name)
    return out, missing


def _run_experiment_point(task: dict, folder: Path, deadline: float) -> dict:
    import shutil

    from palp_host.analysis.experiments import run_experiment

    if folder.exists():
        shutil.rmtree(folder)
    with _experiment_hooks(task["overrides"], deadline, task["timeout_s"]):
        return run_experiment(task["experiment"], folder, quick=task["quick"])


# --------------------------------------------------------------------------- results


def _atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


class ResultStore:
    """The results folder: a journal of one JSON file per finished run, and the Parquet table."""

    def __init__(self, out: Path, plan: Plan):
        self.out = Path(out)
        self.plan = plan
        self.rows: dict[str, dict] = {}
        self._last_table = 0.0
        (self.out / "rows").mkdir(parents=True, exist_ok=True)
        keys = {t["key"] for t in plan.tasks}
        for p in sorted((self.out / "rows").glob("*.json")):
            try:
                row = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue  # not ours, or damaged: the run is simply done again
            if row.get("key") in keys:
                self.rows[row["key"]] = row
        _atomic_write(self.out / "spec.toml", plan.spec_text.encode())

    def done(self, key: str, retry_failed: bool) -> bool:
        row = self.rows.get(key)
        return row is not None and (row["status"] == "ok" or not retry_failed)

    def add(self, row: dict) -> None:
        files = row.pop("files", None) or {}
        for rel, data in files.items():
            _atomic_write(self.out / rel, data)
        self.rows[row["key"]] = row
        _atomic_write(self.out / "rows" / f"{row['key']}.json", json.dumps(row, default=str).encode())
        if time.monotonic() - self._last_table > 2.0:
            self.write_table()

    def write_table(self) -> Path:
        path = self.out / "results.parquet"
        _atomic_write(path, table_bytes(self.plan, self.rows))
        self._last_table = time.monotonic()
        return path


def _column(values: list):
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError):
        return pa.array([None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in values],
                        type=pa.string())


def table_bytes(plan: Plan, rows: dict[str, dict]) -> bytes:
    """The Parquet file of the plan's finished runs, in point order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    order = [t for t in plan.tasks if t["key"] in rows]
    cols: dict[str, list] = {"key": [], "index": []}
    params = plan.varied
    metrics = list(plan.spec.metrics.collect)
    for name in [*params, *metrics]:
        cols[name] = []
    for name in TABLE_COLUMNS[2:]:
        cols[name] = []
    for t in order:
        r = rows[t["key"]]
        cols["key"].append(r["key"])
        cols["index"].append(t["index"])
        for name in params:
            cols[name].append(t["params"].get(name))
        for name in metrics:
            cols[name].append(r.get("metrics", {}).get(name))
        cols["status"].append(r["status"])
        cols["reason"].append(r.get("reason", ""))
        cols["wall_s"].append(float(r.get("wall_s", math.nan)))
        cols["cpu_s"].append(float(r.get("cpu_s", math.nan)))
        cols["log_path"].append(r["log_paths"][0] if r.get("log_paths") else None)
        cols["log_paths"].append(list(r.get("log_paths", [])))
        cols["worker"].append(r.get("worker"))
        cols["finished_at"].append(r.get("finished_at"))
    arrays = {k: (_column(v) if k not in ("log_paths",) else pa.array(v, type=pa.list_(pa.string())))
              for k, v in cols.items()}
    for name in metrics:  # a metric column is numeric whenever its values are
        if pa.types.is_integer(arrays[name].type) or pa.types.is_null(arrays[name].type):
            arrays[name] = arrays[name].cast(pa.float64())
    meta = {"palp_sweep": json.dumps({"name": plan.spec.name, "params": params, "fixed": plan.fixed,
                                      "metrics": metrics, "runs_planned": len(plan.tasks),
                                      "base": dataclasses.asdict(plan.spec.base)}, default=str)}
    table = pa.table(arrays).replace_schema_metadata(meta)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


# --------------------------------------------------------------------------- the engine


LOOPBACK = "127.0.0.1"


def scheduler_address(explicit: str | None) -> str | None:
    """``--scheduler``, else Dask's own ``DASK_SCHEDULER_ADDRESS`` (config ``scheduler-address``)."""
    if explicit:
        return explicit
    if os.environ.get("DASK_SCHEDULER_ADDRESS"):  # read now: dask reads its environment once, at import
        return os.environ["DASK_SCHEDULER_ADDRESS"]
    import dask
    import distributed  # noqa: F401  (loads distributed's config defaults)

    return dask.config.get("scheduler-address", None) or None


def local_cluster(workers: int | None = None, dashboard: bool = False):
    """A Dask ``LocalCluster`` on this machine: one single-threaded worker process per core,
    everything (scheduler, workers, nannies, dashboard) bound to 127.0.0.1."""
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOOPBACK,
                        dashboard_address=f"{LOOPBACK}:8787" if dashboard else None,
                        worker_dashboard_address=None, silence_logs=40)


@dataclass
class SweepReport:
    out: Path
    table: Path
    planned: int
    skipped: int
    ran: int
    counts: dict[str, int]
    wall_s: float
    engine: str
    startup_s: float = 0.0
    interrupted: bool = False

    def as_dict(self) -> dict:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(self).items()}


def _warm_worker() -> None:
    import palp_host.analysis.experiments.common  # noqa: F401
    import palp_host.control.pipeline  # noqa: F401
    import palp_host.log.writer  # noqa: F401
    import palp_host.session.runner  # noqa: F401
    import palp_host.session.simboard  # noqa: F401


def _failure_row(task: dict, reason: str) -> dict:
    return {"key": task["key"], "index": task["index"], "params": task["params"], "status": "failed",
            "reason": reason, "metrics": {m: None for m in task["metrics"]}, "log_paths": [],
            "worker": None, "wall_s": math.nan, "cpu_s": math.nan, "finished_at": time.time()}


def run_sweep(plan: Plan, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              serial: bool = False, retry_failed: bool = False, ship_logs: bool = False, progress: bool = True,
              dashboard: bool = False, client=None, on_row: Callable[[dict], None] | None = None,
              notify: Callable[[str], None] | None = None, command: str | None = None) -> SweepReport:
    """Run the plan's runs not yet recorded in ``out``; each finished row is journalled at once.

    ``serial`` runs them one after the other in this process (no Dask); ``client`` is an
    already-connected ``distributed.Client``; else ``scheduler`` (or ``DASK_SCHEDULER_ADDRESS``)
    is an existing cluster, else a local cluster of ``workers`` processes is started.

    Each call appends a line to ``out/invocations.jsonl`` (``record_invocation``): ``command``
    (the command line, when the caller gives it), the commit, the wall and CPU time, the outcome.
    """
    out = Path(out).resolve()
    started = time.time()
    c0 = cpu_seconds()
    commit = source_commit()  # now: the code may change while a long sweep runs
    store = ResultStore(out, plan)
    todo = [t for t in plan.tasks if not store.done(t["key"], retry_failed)]
    skipped = len(plan.tasks) - len(todo)
    t0 = time.perf_counter()
    startup = 0.0
    engine = "serial"
    interrupted = False
    bar = _progress(progress, len(plan.tasks), skipped)

    def record(row):
        store.add(row)
        bar.update(1)
        if row["status"] != "ok":
            bar.write(f"run {row['index']} {row['params']}: {row['status']}: {row['reason']}")
        if on_row is not None:
            on_row(row)

    cluster = own_client = None
    try:
        if todo and serial:
            for t in todo:
                record(run_point(t, str(out), ship_logs))
        elif todo:
            from distributed import Client, as_completed

            if client is None:
                address = scheduler_address(scheduler)
                if address:
                    own_client = client = Client(address)
                    engine = f"dask scheduler {address}"
                else:
                    cluster = local_cluster(workers, dashboard)
                    own_client = client = Client(cluster)
                    engine = f"dask LocalCluster, {len(cluster.workers)} workers on {LOOPBACK}"
                    if dashboard and notify:
                        notify(f"dashboard: {client.dashboard_link}")
            else:
                engine = f"dask client {client.scheduler.address}"
            client.run(_warm_worker)  # the imports, once per worker, before the clock of the first run
            startup = time.perf_counter() - t0
            if notify:
                notify(f"{len(todo)} runs on {engine} (startup {startup:.1f} s)")
            by_future = {}
            for t in todo:
                fut = client.submit(run_point, t, str(out), ship_logs, pure=False,
                                    key=f"palp-run-{t['key']}-{os.urandom(3).hex()}")
                by_future[fut] = t
            try:
                for fut in as_completed(by_future):
                    t = by_future[fut]
                    try:
                        row = fut.result()
                    except Exception as exc:  # KilledWorker (it took its worker down too often) and the like
                        row = _failure_row(t, f"{type(exc).__name__}: {exc}")
                    record(row)
                    fut.release()
            except BaseException:
                client.cancel(list(by_future))
                raise
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        table = store.write_table()
        if own_client is not None:
            own_client.close()
        if cluster is not None:
            cluster.close()
    counts = {s: sum(1 for t in plan.tasks if store.rows.get(t["key"], {}).get("status") == s) for s in STATUSES}
    rep = SweepReport(out=out, table=table, planned=len(plan.tasks), skipped=skipped,
                      ran=sum(counts.values()) - skipped, counts=counts,
                      wall_s=round(time.perf_counter() - t0, 3), engine=engine, startup_s=round(startup, 3),
                      interrupted=interrupted)
    record_invocation(out, rep, started=started, cpu_s=cpu_seconds() - c0, command=command, commit=commit)
    return rep


def source_commit() -> str | None:
    """The git commit palp runs from (``+dirty`` when its tracked files differ), or None outside a checkout."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None


def record_invocation(out: Path, rep: SweepReport, *, started: float, cpu_s: float, command: str | None,
                      commit: str | None) -> dict:
    """Append one line to ``out/invocations.jsonl``: the sweep's own wall time (start-up included),
    the CPU time of this process and of the local cluster's processes once they exited (a remote
    cluster's workers are not counted: the rows' ``cpu_s`` are), the commit it started from, the outcome."""
    import datetime as dt

    def utc(t: float) -> str:
        return dt.datetime.fromtimestamp(t, dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")

    rec = {"command": command, "commit": commit, "started_utc": utc(started), "finished_utc": utc(time.time()),
           "wall_s": rep.wall_s, "cpu_s": round(cpu_s, 3), "startup_s": rep.startup_s, "engine": rep.engine,
           "planned": rep.planned, "skipped": rep.skipped, "ran": rep.ran, "counts": rep.counts,
           "interrupted": rep.interrupted, "nice": os.nice(0) if hasattr(os, "nice") else None,
           "env": {k: os.environ[k] for k in ("PALP_CACHE_DIR", "PALP_LOG_WRITER") if k in os.environ}}
    with open(Path(out) / INVOCATIONS, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")
    return rec


def read_invocations(folder: Path) -> list[dict]:
    """The lines of a results folder's ``invocations.jsonl`` (none when it has no such file)."""
    p = Path(folder) / INVOCATIONS
    if not p.is_file():
        return []
    out = []
    for line in p.read_text(encoding="utf-8").splitlines():
        with contextlib.suppress(ValueError):
            out.append(json.loads(line))
    return out


class _NoBar:
    def update(self, n):
        pass

    def write(self, text):
        pass

    def close(self):
        pass


def _progress(enabled: bool, total: int, done: int):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="run", desc="sweep", dynamic_ncols=True)


# --------------------------------------------------------------------------- report


def read_results(path: str | Path) -> tuple[dict[str, list], dict, Path]:
    """The table's columns as lists, its sweep metadata, and the folder (``path`` = the folder or the file)."""
    import pyarrow.parquet as pq

    p = Path(path)
    if p.is_dir():
        p = p / "results.parquet"
    if not p.is_file():
        raise ConfigError(f"{path}: no results table (expected a sweep folder with results.parquet)")
    table = pq.read_table(p)
    meta = json.loads((table.schema.metadata or {}).get(b"palp_sweep", b"{}"))
    return table.to_pydict(), meta, p.parent


def _num(v) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    return None


def summary_text(cols: dict, meta: dict) -> str:
    import numpy as np

    from palp_host.analysis.experiments.base import fmt

    n = len(cols.get("key", []))
    status = cols.get("status", [])
    wall = [w for w in cols.get("wall_s", []) if _num(w) is not None]
    lines = [f"sweep {meta.get('name', '?')}: {n} of {meta.get('runs_planned', n)} runs recorded; "
             + ", ".join(f"{s} {status.count(s)}" for s in STATUSES)
             + (f"; run wall time total {sum(wall):.1f} s, mean {np.mean(wall):.2f} s" if wall else "")]
    ok = [i for i, s in enumerate(status) if s == "ok"]
    metrics = meta.get("metrics", [])
    head = ("metric", "n", "mean", "std", "min", "median", "max")
    rows = []
    for m in metrics:
        v = np.array([x for x in (_num(cols[m][i]) for i in ok) if x is not None], float)
        rows.append((m, str(len(v)), *(fmt(float(f(v))) if len(v) else "—"
                                       for f in (np.mean, np.std, np.min, np.median, np.max))))
    lines += _table(head, rows)
    for p in meta.get("params", []):
        values = sorted({_key(cols[p][i]) for i in ok}, key=_sort_key)
        if not metrics or not values:
            continue
        if len(values) <= 12:
            head2 = (p, "n", *metrics)
            rows2 = []
            for val in values:
                idx = [i for i in ok if _key(cols[p][i]) == val]
                means = []
                for m in metrics:
                    v = [x for x in (_num(cols[m][i]) for i in idx) if x is not None]
                    means.append(fmt(float(np.mean(v))) if v else "—")
                rows2.append((fmt(val) if not isinstance(val, str) else val, str(len(idx)), *means))
            lines += ["", f"mean by {p}:"] + _table(head2, rows2)
        else:
            corr = []
            for m in metrics:
                pairs = [(_num(cols[p][i]), _num(cols[m][i])) for i in ok]
                pairs = [(a, b) for a, b in pairs if a is not None and b is not None]
                if len(pairs) > 2 and np.std([a for a, _ in pairs]) > 0 and np.std([b for _, b in pairs]) > 0:
                    corr.append(f"{m} r={np.corrcoef(np.array(pairs).T)[0, 1]:+.2f}")
            if corr:
                lines += ["", f"correlation with {p} ({len(values)} values): " + ", ".join(corr)]
    failed = [i for i, s in enumerate(status) if s != "ok"]
    if failed:
        lines += ["", "not ok:"] + [f"  run {cols['index'][i]} ({cols['status'][i]}): {cols['reason'][i]}"
                                    for i in failed[:20]]
    return "\n".join(lines)


def _key(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def _sort_key(v):
    return (0, v, "") if _num(v) is not None else (1, 0.0, str(v))


def _table(head, rows) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    return ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)),
            "  ".join("-" * w for w in widths),
            *("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows)]


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def draw_figures(cols: dict, meta: dict, out: Path, formats=("png",), metrics=None, params=None) -> list[str]:
    """One figure per metric: the metric against each swept parameter (ok runs), the mean at
    each value of a grid parameter joined by a line, coloured by a second parameter when there
    is one with few values."""
    import numpy as np

    from palp_host.analysis.experiments.common import figure

    plt = figure()
    metrics = list(metrics or meta.get("metrics", []))
    params = list(params or meta.get("params", []))
    ok = [i for i, s in enumerate(cols.get("status", [])) if s == "ok"]
    numeric_params = [p for p in params if all(_num(cols[p][i]) is not None for i in ok) and ok]
    written = []
    out.mkdir(parents=True, exist_ok=True)
    for m in metrics:
        if not params or not any(_num(cols[m][i]) is not None for i in ok):
            continue  # nothing to draw: no ok run, or a metric of text (a unit id, a model's name)
        fig, axes = plt.subplots(1, len(params), figsize=(4.4 * len(params), 3.6), squeeze=False)
        for ax, p in zip(axes[0], params, strict=True):
            others = [q for q in params if q != p and 1 < len({_key(cols[q][i]) for i in ok}) <= 8]
            hue = others[0] if others else None
            groups = sorted({_key(cols[hue][i]) for i in ok}, key=_sort_key) if hue else [None]
            for gi, g in enumerate(groups):
                idx = [i for i in ok if hue is None or _key(cols[hue][i]) == g]
                xs = [cols[p][i] for i in idx]
                ys = [_num(cols[m][i]) for i in idx]
                pts = [(x, y) for x, y in zip(xs, ys, strict=True) if y is not None]
                if not pts:
                    continue
                label = None if hue is None else f"{hue} = {g}"
                if p in numeric_params:
                    x = np.array([float(a) for a, _ in pts])
                    y = np.array([b for _, b in pts])
                    ax.plot(x, y, "o", ms=4, alpha=0.6, color=f"C{gi}", label=label)
                    ux = np.unique(x)
                    if len(ux) < len(x) or len(ux) <= 12:
                        ax.plot(ux, [y[x == u].mean() for u in ux], "-", color=f"C{gi}", lw=1.2)
                else:
                    cats = sorted({_key(a) for a, _ in pts}, key=_sort_key)
                    x = np.array([cats.index(_key(a)) for a, _ in pts], float) + 0.08 * (gi - len(groups) / 2)
                    ax.plot(x, [b for _, b in pts], "o", ms=4, alpha=0.6, color=f"C{gi}", label=label)
                    ax.set_xticks(range(len(cats)), [str(c) for c in cats])
            if p in numeric_params and all(isinstance(cols[p][i], int) for i in ok):
                from matplotlib.ticker import MaxNLocator

                ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_xlabel(p)
            ax.set_ylabel(m)
            ax.grid(alpha=0.3)
            if hue is not None and ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        fig.suptitle(f"{meta.get('name', 'sweep')}: {m} ({len(ok)} ok runs)", fontsize=10)
        fig.tight_layout()
        for fmt_ in formats:
            path = out / f"{_safe(m)}.{fmt_}"
            fig.savefig(path, dpi=110, bbox_inches="tight")
            written.append(str(path))
        plt.close(fig)
    return written


# --------------------------------------------------------------------------- study (paired arms over units)


def read_study(folder: Path) -> StudySpec | None:
    """The ``[study]`` of the spec a results folder was run with (its ``spec.toml``), or None."""
    p = Path(folder) / "spec.toml"
    if not p.is_file():
        return None
    data = parse_toml(p.read_text(encoding="utf-8"), str(p))
    if "study" not in data:
        return None
    try:
        return from_dict(StudySpec, data["study"], "study")
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def spread(values) -> dict:
    """n, median, the 10th and 90th percentiles (numpy's linear interpolation), min and max."""
    import numpy as np

    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    if not len(v):
        return {"n": 0, "median": None, "p10": None, "p90": None, "min": None, "max": None}
    p10, med, p90 = np.percentile(v, [10, 50, 90])
    return {"n": int(len(v)), "median": float(med), "p10": float(p10), "p90": float(p90),
            "min": float(v.min()), "max": float(v.max())}


def study_summary(cols: dict, study: StudySpec) -> dict:
    """Per arm: the spread of its metric over the ok runs and how many meet the target, the
    spread of each column; per unit: every arm's values, or the run's status and reason."""
    n = len(cols.get("key", []))
    ok = [i for i in range(n) if cols["status"][i] == "ok"]

    def values(name, idx):
        return [_num(cols[name][i]) if name in cols else None for i in idx]

    arms = {}
    for arm, prefix in study.arms.items():
        main = values(f"{prefix}.{study.metric}", ok)
        got = [v for v in main if v is not None]
        arms[arm] = {"prefix": prefix, "metric": spread(main),
                     "meet": None if study.target is None else sum(v <= study.target for v in got),
                     "columns": {c: spread(values(f"{prefix}.{c}", ok)) for c in study.columns}}
    units = []
    for i in sorted(range(n), key=lambda i: _sort_key(cols[study.unit][i])):
        units.append({"unit": cols[study.unit][i],
                      "label": cols[study.unit_label][i] if study.unit_label in cols else None,
                      "status": cols["status"][i], "reason": cols["reason"][i] or "",
                      "arms": {arm: {c: _num(cols[f"{prefix}.{c}"][i]) if f"{prefix}.{c}" in cols else None
                                     for c in (study.metric, *study.columns)}
                               for arm, prefix in study.arms.items()}})
    return {"runs": n, "ok": len(ok), "arms": arms, "units": units}


def draw_study(summary: dict, study: StudySpec, path: Path, name: str = "") -> str:
    """The study's distribution figure: left, each arm's per-unit values as a strip over a box
    (the box: quartiles, whiskers to the extremes), a unit's arms joined by a line; right, the
    values unit by unit. The target as a dashed line; a unit whose run failed as a cross on the axis."""
    import numpy as np

    from palp_host.analysis.experiments.common import figure

    plt = figure()
    arms = list(study.arms)
    label = study.metric_label or study.metric
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11.0, 4.4), gridspec_kw={"width_ratios": [1, 1.7]})
    per_arm = [[u["arms"][a][study.metric] for u in summary["units"]] for a in arms]
    finite = [v for vs in per_arm for v in vs if v is not None]
    log = bool(finite) and min(finite) > 0 and max(finite) / min(finite) > 8
    rng = np.random.default_rng(0)
    jitter = rng.uniform(-0.08, 0.08, len(summary["units"]))
    for j, u in enumerate(summary["units"]):
        ys = [u["arms"][a][study.metric] for a in arms]
        xs = [k + jitter[j] for k, y in enumerate(ys) if y is not None]
        ax.plot(xs, [y for y in ys if y is not None], "-", color="0.7", lw=0.7, zorder=1)
    for k, vs in enumerate(per_arm):
        got = [v for v in vs if v is not None]
        if got:
            ax.boxplot([got], positions=[k], widths=0.45, whis=(0, 100), showfliers=False,
                       medianprops={"color": f"C{k}", "lw": 2}, zorder=2)
        ax.plot([k + jitter[j] for j, v in enumerate(vs) if v is not None], got, "o", ms=4.5, color=f"C{k}",
                alpha=0.8, zorder=3)
    ax.set_xticks(range(len(arms)), [f"{a}\n(n = {summary['arms'][a]['metric']['n']})" for a in arms])
    units = [u["unit"] for u in summary["units"]]
    pos = np.arange(len(units))
    for k, a in enumerate(arms):
        ys = np.array([np.nan if u["arms"][a][study.metric] is None else u["arms"][a][study.metric]
                       for u in summary["units"]])
        ax2.plot(pos + 0.12 * (k - (len(arms) - 1) / 2), ys, "o", ms=5, color=f"C{k}", label=a)
    bad = [j for j, u in enumerate(summary["units"]) if u["status"] != "ok"]
    tgt = _target_text(study)
    for axis in (ax, ax2):
        if log:
            from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

            axis.set_yscale("log")
            lo, hi = min(finite + ([study.target] if study.target else [])), max(finite)
            ticks = [m * 10.0 ** e for e in range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
                     for m in (1, 2, 5) if lo / 2.5 <= m * 10.0 ** e <= hi * 2.5]
            axis.yaxis.set_major_locator(FixedLocator(ticks))
            axis.yaxis.set_major_formatter(FormatStrFormatter("%g"))
            axis.yaxis.set_minor_formatter(NullFormatter())
        if study.target is not None:
            axis.axhline(study.target, color="C3", ls="--", lw=1.2, label=f"target {tgt}" if axis is ax2 else None)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3, which="both" if log else "major")
    if bad:
        lo = ax2.get_ylim()[0]
        ax2.plot(pos[bad], [lo] * len(bad), "x", color="k", ms=8, clip_on=False, label="run failed")
    ax2.set_xticks(pos, [str(u) for u in units], fontsize=7)
    ax2.set_xlabel(study.unit)
    ax2.legend(fontsize=7)
    meets = ", ".join(f"{a} {summary['arms'][a]['meet']}/{summary['arms'][a]['metric']['n']}" for a in arms
                      if summary["arms"][a]["meet"] is not None)
    fig.suptitle((study.title or name or "study") + (f"\nunits meeting {tgt}: {meets}" if meets else ""),
                 fontsize=9)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return str(path)


def _target_text(study: StudySpec) -> str:
    """``≤ 1 mm``: the target as the page and the figure print it."""
    return "" if study.target is None else f"≤ {study.target:g}" + (f" {study.target_unit}" if study.target_unit else "")


def _f(v, nd: int = 2) -> str:
    return "—" if v is None else f"{v:.{nd}f}"


def _decimals(values) -> int:
    """0 for a column of whole numbers (a count), else 2."""
    got = [v for v in values if v is not None]
    return 0 if got and all(float(v).is_integer() for v in got) else 2


def _range(s: dict, lo: str, hi: str, nd: int = 2) -> str:
    return "—" if s[lo] is None else f"{s[lo]:.{nd}f}–{s[hi]:.{nd}f}"


def study_markdown(summary: dict, study: StudySpec, meta: dict, invocations: list[dict], figure_name: str,
                   report_command: str | None = None) -> str:
    """The study's summary page: the headline table per arm, the columns' spread, every unit
    (a failed run a row with its reason), and how it was produced (commands, commit, wall and CPU time)."""
    label = study.metric_label or study.metric
    arms = list(study.arms)
    lines = [f"# {study.title or meta.get('name', 'study')}", ""]
    lines += [f"{summary['ok']} of {summary['runs']} runs ok (of {meta.get('runs_planned', summary['runs'])} planned); "
              f"arms: " + "; ".join(f"**{a}** = `{p}.*`" for a, p in study.arms.items()) + ".", ""]
    lines += [f"![{figure_name}]({figure_name})", ""]
    if study.notes:
        lines += [f"- {n}" for n in study.notes] + [""]
    tgt = f"units {_target_text(study)}" if study.target is not None else None
    head = ["arm", "n", "median", "10th–90th percentile", "min–max", *([tgt] if tgt else [])]
    lines += [f"**{label}** over the units:", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in arms:
        s, meet = summary["arms"][a]["metric"], summary["arms"][a]["meet"]
        cells = [a, str(s["n"]), _f(s["median"]), _range(s, "p10", "p90"), _range(s, "min", "max")]
        if tgt:
            cells.append("—" if meet is None else f"{meet} of {s['n']}")
        lines.append("| " + " | ".join(cells) + " |")
    if study.columns:
        head = ["arm", "metric", "n", "median", "10th–90th percentile", "min–max"]
        lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for a in arms:
            for c, clabel in study.columns.items():
                s = summary["arms"][a]["columns"][c]
                nd = _decimals(u["arms"][a][c] for u in summary["units"])
                lines.append("| " + " | ".join([a, clabel or c, str(s["n"]), _f(s["median"], nd),
                                                 _range(s, "p10", "p90", nd), _range(s, "min", "max", nd)]) + " |")
    per = [(a, c) for a in arms for c in (study.metric, *study.columns)]
    names = {study.metric: label, **{c: (lbl or c) for c, lbl in study.columns.items()}}
    head = [study.unit, *([study.unit_label] if study.unit_label else []), *(f"{a}: {c}" for a, c in per), "status"]
    lines += ["", "Every unit (" + "; ".join(f"`{c}` = {names[c]}" for c in (study.metric, *study.columns)) + "):",
              "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    nds = {(a, c): _decimals(u["arms"][a][c] for u in summary["units"]) for a, c in per}
    for u in summary["units"]:
        cells = [str(u["unit"]), *([str(u["label"] or "—")] if study.unit_label else [])]
        cells += [_f(u["arms"][a][c], nds[a, c]) for a, c in per]
        cells.append(u["status"] if u["status"] == "ok" and not u["reason"]
                     else f"{u['status']}: {u['reason']}".replace("|", "\\|"))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "## How it was produced", ""]
    if invocations:
        wall = sum(float(r.get("wall_s") or 0.0) for r in invocations)
        cpu = sum(float(r.get("cpu_s") or 0.0) for r in invocations)
        commits = sorted({str(r.get("commit")) for r in invocations})
        lines += ["```"]
        for r in invocations:
            env = " ".join(f"{k}={v}" for k, v in (r.get("env") or {}).items())
            nice = r.get("nice")
            pre = (f"{env} " if env else "") + (f"nice -n {nice} " if nice else "")
            lines.append(pre + str(r.get("command") or "(run_sweep called from Python)"))
        if report_command:
            lines.append(report_command)
        lines += ["```", ""]
        lines += [f"- commit: {', '.join(f'`{c}`' for c in commits)}"]
        for r in invocations:
            lines.append(f"- {r.get('started_utc')} → {r.get('finished_utc')}: {r.get('ran')} runs on {r.get('engine')}, "
                         f"{r.get('skipped')} already recorded; wall {r.get('wall_s', 0):.0f} s, CPU {r.get('cpu_s', 0):.0f} s "
                         f"(this process and the local cluster's); commit `{r.get('commit')}`"
                         + (f". {r['note']}" if r.get("note") else ""))
        lines.append(f"- total: wall {wall:.0f} s ({wall / 60:.1f} min), CPU {cpu:.0f} s ({cpu / 60:.1f} min)")
    elif report_command:
        lines += ["```", report_command, "```", ""]
    lines.append("")
    return "\n".join(lines)


def study_report(folder: Path, cols: dict, meta: dict, out_prefix: Path, formats=("png",),
                 report_command: str | None = None) -> list[str]:
    """Write the study of a results folder: ``<out_prefix>.<format>`` (the figure) and
    ``<out_prefix>.md`` (the summary). Nothing when the spec it ran with has no ``[study]``."""
    study = read_study(folder)
    if study is None:
        return []
    summary = study_summary(cols, study)
    out_prefix = Path(out_prefix)
    written = [draw_study(summary, study, out_prefix.with_name(f"{out_prefix.name}.{f}"), meta.get("name", ""))
               for f in formats]
    md = out_prefix.with_name(f"{out_prefix.name}.md")
    md.write_text(study_markdown(summary, study, meta, read_invocations(folder), Path(written[0]).name,
                                 report_command), encoding="utf-8")
    return [*written, str(md)]
