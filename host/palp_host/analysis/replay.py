"""Offline replay: re-run the host pipeline on a log's telemetry, optionally with changed parameters.

The session feeds every telemetry frame of its loop to ``Pipeline.step(tel, 1/rate_hz)`` and
logs it on ``/board/telemetry`` together with the cycle's ``/host/pose`` (same log time). Replay
mirrors the session's state changes from the log:

- telemetry frames without a ``/host/pose`` at their time were *passive* (seen while waiting for
  the handshake or the arm ack) and are not stepped; the pipeline is ``reset()`` before the
  first cycle, as the session does;
- the pipeline tares itself after ``auto_tare_after_cycles`` cycles, so replay tares at the same
  cycle by construction; with auto-tare off (0), the ``/events`` record with code ``tare`` is
  where the session called ``Pipeline.tare()``: after every cycle at or before its time.

Because the pipeline is deterministic and JSON round-trips floats exactly, replaying with the
logged scenario reproduces the logged ``/host/*`` records exactly; ``ReplayResult`` counts the
records that differ, so that claim is checked on every replay.
"""
from __future__ import annotations

import dataclasses
import json
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from types import SimpleNamespace
from typing import Callable, Iterable

import numpy as np

from palp_common.config import ConfigError, from_dict
from palp_host import __version__
from palp_host.log import topics
from palp_host.log.reader import iter_records, read_attachments, read_metadata
from palp_host.log.writer import LogWriter, encode_record

TOML_TYPES = ("application/toml", "text/toml", "application/x-toml")
CALIBRATION_MEDIA_TYPE = "application/vnd.palp.calibration+toml"  # session/calibrate.py's


def calibration_from_log(path: str | Path):
    """The observer calibration the session ran with (its attachment), or None."""
    from palp_host.control.calibration import from_toml

    for name, (mt, data) in read_attachments(path).items():
        if mt == CALIBRATION_MEDIA_TYPE:
            return from_toml(data.decode("utf-8"), f"{path}: attachment {name!r}")
    return None
_REPLAYED = (*topics.CYCLE_TOPICS, topics.SETPOINT)
_COPIED = (topics.TELEMETRY, topics.TRUTH, topics.EVENTS)
TARE_CODE = "tare"


class ReplayError(ValueError):
    """The log cannot be replayed (no telemetry, no scenario, bad --set); the message says why."""


@dataclass
class ReplayResult:
    source: str
    output: str | None
    cycles: int
    tare_after_cycle: int | None
    overrides: list[str]
    compared: dict[str, int] = field(default_factory=dict)
    differing: dict[str, int] = field(default_factory=dict)
    max_abs_diff: dict[str, float] = field(default_factory=dict)

    @property
    def identical(self) -> bool:
        """Every compared record equals the logged one exactly."""
        return bool(self.compared) and not any(self.differing.values())

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["identical"] = self.identical
        # JSON has no infinity: a record that differs in kind (null vs number) reports null
        d["max_abs_diff"] = {k: (None if v == float("inf") else v) for k, v in self.max_abs_diff.items()}
        return d


# --------------------------------------------------------------------------- scenario


def _toml_value(text: str):
    """A --set value as TOML (numbers, booleans, arrays, quoted strings), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sets(sets: Iterable[str]) -> list[tuple[list[str], object]]:
    out = []
    for item in sets:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise ReplayError(f"--set {item!r}: expected section.key=value, e.g. observer.cutoff_hz=20")
        out.append((key.split("."), _toml_value(value.strip())))
    return out


def _assign(table: dict, path: list[str], value, where: str) -> None:
    for part in path[:-1]:
        nxt = table.get(part)
        if not isinstance(nxt, dict):
            raise ConfigError(f"--set {where}: {part!r} is not a table")
        table = nxt
    table[path[-1]] = value


def apply_overrides(scenario, sets: Iterable[str]):
    """A copy of ``scenario`` with ``section.key=value`` overrides of the pipeline tables
    (sensing, observer, contact, tissue, stiffness, control, ft) and [model], re-validated."""
    from palp_host.control.pipeline import PipelineConfig
    from palp_host.session.scenario import ModelConfig

    parsed = parse_sets(sets)
    if not parsed:
        return scenario
    pipe = dataclasses.asdict(scenario.pipeline)
    model = dataclasses.asdict(scenario.model)
    for path, value in parsed:
        where = ".".join(path)
        if path[0] == "model":
            if len(path) != 2:
                raise ConfigError(f"--set {where}: expected model.KEY=value")
            if path[1] == "mesh" and isinstance(value, str) and Path(value).is_file():
                value = str(Path(value).resolve())  # relative to where the user typed it
            _assign(model, path[1:], value, where)
        elif path[0] in pipe:
            _assign(pipe, path, value, where)
        else:
            raise ConfigError(f"--set {where}: unknown section {path[0]!r}; replay can change: "
                              f"{', '.join(sorted([*pipe, 'model']))}")
    try:
        new = dataclasses.replace(scenario, pipeline=from_dict(PipelineConfig, pipe),
                                  model=from_dict(ModelConfig, model, "model"))
        _ = new.mesh_path  # a missing mesh fails here, naming model.mesh
    except ConfigError as exc:
        raise ConfigError(f"--set: {exc}") from None
    return new


def scenario_from_log(path: str | Path, work_dir: Path):
    """The logged scenario, rebuilt from its attachments (the TOML and the mesh file) in work_dir."""
    from palp_host.session.scenario import load_scenario

    atts = read_attachments(path)
    tomls = [(n, d) for n, (mt, d) in atts.items() if (mt in TOML_TYPES or n.endswith(".toml"))
             and mt != CALIBRATION_MEDIA_TYPE]
    if not tomls:
        raise ReplayError(f"{path}: the log has no scenario attachment; pass --scenario FILE")
    name, text = tomls[0]
    try:
        mesh_name = tomllib.loads(text.decode("utf-8")).get("model", {}).get("mesh")
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, AttributeError) as exc:
        raise ReplayError(f"{path}: the attached scenario {name!r} is not valid TOML: {exc}") from None
    if isinstance(mesh_name, str) and not Path(mesh_name).is_absolute():
        base = PurePosixPath(mesh_name).name
        if base in atts:
            target = work_dir / mesh_name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(atts[base][1])
    scenario_path = work_dir / PurePosixPath(name).name
    scenario_path.write_bytes(text)
    return load_scenario(scenario_path)


def build_pipeline(scenario, rig=None):
    from palp_common.rig import load_rig
    from palp_host.control.pipeline import Pipeline
    from palp_host.session.runner import host_surface

    rig = rig or load_rig()
    surface = host_surface(scenario)
    return Pipeline(rig, scenario.pipeline, surface), surface


# --------------------------------------------------------------------------- replay


def telemetry_from_record(rec: dict) -> SimpleNamespace:
    """A telemetry object (as the pipeline reads it) from a ``/board/telemetry`` record."""

    def arr(key):
        v = rec.get(key)
        return None if v is None else np.array([np.nan if x is None else x for x in v], dtype=float)

    return SimpleNamespace(seq=rec["seq"], setpoint_seq=rec["setpoint_seq"], t_us=rec["t_us"],
                           status=rec["status"], mode=rec.get("mode", 0), link_mm=arr("link_mm"),
                           p1_kpa=arr("p1_kpa"), p2_kpa=arr("p2_kpa"), wrench=arr("wrench"))


def _normalise(rec: dict) -> dict:
    return json.loads(encode_record(rec))


def _max_abs(a, b) -> float:
    if isinstance(a, dict) and isinstance(b, dict):
        return max([_max_abs(a.get(k), b.get(k)) for k in set(a) | set(b)] or [0.0])
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return float("inf")
        return max([_max_abs(x, y) for x, y in zip(a, b, strict=True)] or [0.0])
    if isinstance(a, bool) or isinstance(b, bool):
        return 0.0 if a == b else float("inf")
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(float(a) - float(b))
    return 0.0 if a == b else float("inf")


@dataclass
class _Logged:
    """What a replay needs of the log: its telemetry, the cycles the host ran, its estimates."""

    telemetry: list[tuple[int, dict]]
    cycle_times: set[int]
    tare_ns: int | None
    estimates: dict[str, dict[int, dict]]     # topic -> log time -> record, for every replayed topic
    truth_and_events: list[tuple[str, int, dict]]


def _read_logged(log: Path) -> _Logged:
    wanted = (topics.TELEMETRY, topics.POSE, topics.EVENTS, *topics.CYCLE_TOPICS, topics.SETPOINT, topics.TRUTH)
    records: dict[str, list[tuple[int, dict]]] = {t: [] for t in wanted}
    for topic, t_ns, rec in iter_records(log, wanted):
        records[topic].append((t_ns, rec))
    if not records[topics.TELEMETRY]:
        raise ReplayError(f"{log}: the log holds no /board/telemetry to replay")
    cycle_times = {t for t, _ in records[topics.POSE]}
    if not cycle_times:
        raise ReplayError(f"{log}: the log holds no /host/pose, so its cycles cannot be identified")
    tare_times = [t for t, e in records[topics.EVENTS] if e.get("code") == TARE_CODE]
    return _Logged(telemetry=records[topics.TELEMETRY], cycle_times=cycle_times,
                   tare_ns=tare_times[0] if tare_times else None,
                   estimates={topic: {t: r for t, r in records[topic]} for topic in _REPLAYED},
                   truth_and_events=[(topic, t, r) for topic in (topics.TRUTH, topics.EVENTS)
                                     for t, r in records[topic]])


def _open_writer(out, log: Path, scenario, sets: list[str], mesh_bytes, scene, logged: _Logged) -> LogWriter:
    """The replay's log: the source's metadata and truth, the scenario as replayed, the scene."""
    meta = read_metadata(log)
    palp_meta = dict(meta.get("palp", {}))
    palp_meta.update({"host_version": __version__, "replay_of": str(log)})
    attachments = [(scenario.source_path.name if scenario.source_path else "scenario.toml",
                    "application/toml", scenario.source_text.encode())]
    if mesh_bytes is not None:
        attachments.append((scenario.mesh_path.name, "application/octet-stream", mesh_bytes))
    writer = LogWriter(out, metadata={"palp": palp_meta, "replay": {"source": str(log), "overrides": sets},
                                      **{k: v for k, v in meta.items() if k not in ("palp", "palp.log")}},
                       attachments=attachments, lossless=True)
    writer.write_scene(scene, logged.telemetry[0][0])
    for topic, t_ns, rec in logged.truth_and_events:
        if topic == topics.EVENTS:  # as a foxglove.Log, also when the source log predates it
            rec = topics.event_record(topics.event_severity(rec), rec.get("source", ""), rec.get("code", ""),
                                      rec.get("text", ""), t_ns)
        writer.write(topic, t_ns, rec)
    return writer


class _Comparison:
    """Per topic: how many replayed records met a logged one, how many differed, and by how much."""

    def __init__(self):
        self.compared = dict.fromkeys(_REPLAYED, 0)
        self.differing = dict.fromkeys(_REPLAYED, 0)
        self.worst = dict.fromkeys(_REPLAYED, 0.0)

    def add(self, topic: str, new: dict, old: dict | None) -> None:
        if old is None:
            return
        self.compared[topic] += 1
        norm = _normalise(new)
        if norm != old:
            self.differing[topic] += 1
            self.worst[topic] = max(self.worst[topic], _max_abs(norm, old))

    def into(self, result: ReplayResult) -> None:
        result.compared = {k: v for k, v in self.compared.items() if v}
        result.differing = {k: self.differing[k] for k in result.compared}
        result.max_abs_diff = {k: self.worst[k] for k in result.compared}


def _cycle_records(cycle, old_setpoint: dict | None, sp_seq: int) -> dict:
    """The host's records of one replayed cycle, the set-point keeping the logged seq and mode."""
    new = dict(topics.cycle_records(cycle))
    old = old_setpoint
    new[topics.SETPOINT] = topics.setpoint_record(SimpleNamespace(
        seq=old["seq"] if old else sp_seq, mode=old["mode"] if old else 1,
        ref_mm=cycle.ref_mm, vel_mm_s=cycle.vel_mm_s, force_ff_n=cycle.force_ff_n,
        flags=old["flags"] if old else 0, soft_dir=getattr(cycle, "soft_dir", None),
        k_soft_n_mm=getattr(cycle, "k_soft_n_mm", None), d_soft_n_s_mm=getattr(cycle, "d_soft_n_s_mm", None)))
    return new


def replay(log: str | Path, out: str | Path | None = None, *, sets: Iterable[str] = (),
           scenario_path: str | Path | None = None, rig=None,
           progress: Callable[[int], None] | None = None) -> ReplayResult:
    """Re-run the pipeline on ``log``'s telemetry; write ``out`` (if given); compare with the log.

    ``progress`` is called with the number of telemetry frames processed since the last call.
    """
    from palp_host.session.scenario import load_scenario

    log = Path(log)
    sets = list(sets)
    with tempfile.TemporaryDirectory(prefix="palp-replay-") as tmp:
        scenario = load_scenario(scenario_path) if scenario_path else scenario_from_log(log, Path(tmp))
        logged_dt = 1.0 / scenario.session.rate_hz
        scenario = apply_overrides(scenario, sets)
        pipeline, surface = build_pipeline(scenario, rig)
        calibration = calibration_from_log(log)
        if calibration is not None:
            pipeline.use_calibration(calibration)
        mesh_bytes = scenario.mesh_path.read_bytes() if scenario.mesh_path else None
        scene = surface
        if out is not None and scenario.mesh_path is not None:
            from palp_host.control.meshio import load_mesh

            scene = load_mesh(scenario.mesh_path, offset_mm=scenario.model.mesh_offset_mm)

    logged = _read_logged(log)
    writer = _open_writer(out, log, scenario, sets, mesh_bytes, scene, logged) if out is not None else None
    result = ReplayResult(source=str(log), output=str(out) if out else None, cycles=0,
                          tare_after_cycle=None, overrides=sets)
    comparison = _Comparison()
    # The tare: where the session's pipeline tared itself, the replay's does too; otherwise it
    # follows the logged tare event.
    manual_tare = getattr(pipeline.cfg, "auto_tare_after_cycles", 0) <= 0
    tared = False
    sp_seq = 0
    try:
        for i, (t_ns, rec) in enumerate(logged.telemetry):
            if progress is not None and i and i % 500 == 0:
                progress(500)
            if writer is not None:
                writer.write(topics.TELEMETRY, t_ns, rec)
            if t_ns not in logged.cycle_times:
                continue
            if result.cycles == 0:
                pipeline.reset()
            if manual_tare and logged.tare_ns is not None and not tared and t_ns > logged.tare_ns:
                pipeline.tare()
                tared = True
                result.tare_after_cycle = result.cycles
            cycle = pipeline.step(telemetry_from_record(rec), logged_dt)
            result.cycles += 1
            if not manual_tare and not tared and getattr(cycle, "tared", False):
                tared = True
                result.tare_after_cycle = result.cycles - 1
            sp_seq = (sp_seq + 1) & 0xFFFF
            for topic, rec_new in _cycle_records(cycle, logged.estimates[topics.SETPOINT].get(t_ns), sp_seq).items():
                if writer is not None:
                    writer.write(topic, t_ns, rec_new)
                comparison.add(topic, rec_new, logged.estimates[topic].get(t_ns))
    finally:
        if writer is not None:
            writer.close()
    comparison.into(result)
    return result


def describe(r: ReplayResult) -> str:
    lines = [f"replayed {r.cycles} cycles of {r.source}"
             + (f" with {', '.join(r.overrides)}" if r.overrides else " with the logged scenario")
             + (f" -> {r.output}" if r.output else "")]
    if r.tare_after_cycle is not None:
        lines.append(f"  observer tared after {r.tare_after_cycle} cycles, as in the session")
    if not r.compared:
        lines.append("  the log holds no host estimates to compare with")
    elif r.identical:
        lines.append(f"  identical to the logged estimates ({sum(r.compared.values())} records compared)")
    else:
        for topic, n in r.compared.items():
            worst = r.max_abs_diff[topic]
            how = ""
            if r.differing[topic]:
                how = (", some differ in kind (e.g. contact found vs not)" if worst == float("inf")
                       else f", max |diff| {worst:.3g}")
            lines.append(f"  {topic}: {r.differing[topic]} of {n} records differ{how}")
    return "\n".join(lines)


__all__ = ["ReplayError", "ReplayResult", "apply_overrides", "describe", "replay", "scenario_from_log",
           "telemetry_from_record"]
