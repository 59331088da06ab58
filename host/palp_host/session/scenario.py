"""Scenario files: one TOML describing a session (tissue model, sensing, rates, duration) and,
for simulation, the plant and the finger script.

Layout (every table optional except where the run needs it)::

    name = "seed 2, lump"
    description = "..."
    [session]    duration, rates, bus kind, seed          -> SessionConfig
    [model]      mesh file or analytic sphere, offset      -> ModelConfig
    sensing / [observer] / [contact] / [tissue] / [stiffness] / [control]
                 the host pipeline                         -> palp_host.control.pipeline.PipelineConfig
    [calibration] mode = "auto" | "none", file  -> palp_host.session.calibrate.CalibrationConfig
    [plant] [finger] [faults]
                 simulation only, validated by palp_sim when the session is simulated
                 ([faults]: palp_sim.faults.FaultConfig, injected CAN and sensor faults)

Relative paths (the mesh) resolve against the scenario file's folder, then the shipped data.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import palp_data
from palp_common.config import ConfigError, from_dict, parse_toml, read_text, require_range
from palp_protocol import ids


@dataclass(frozen=True)
class SessionConfig:
    """How long and how fast a session runs."""

    duration_s: float = 10.0
    rate_hz: float = 1000.0
    """Host cycle rate = telemetry rate (Hz). The board's tick sets the clock; it sends telemetry
    every tick_hz / rate_hz ticks."""
    tick_hz: float = 1000.0
    """Board tick rate (Hz). A real board has its own; this is what the simulated board runs."""
    fd: bool = True
    """CAN FD (one frame per direction per cycle) or classic CAN (per-link frames)."""
    node: int = 1
    seed: int = 1
    """Seeds the plant's noise generators: same seed, same run."""
    settle_s: float = 0.5
    """With the pipeline's auto-tare off (``auto_tare_after_cycles = 0``): time at home, armed,
    before the session tares the observer. With auto-tare on (the default) the pipeline tares
    itself once a window of telemetry shows rest, from that many cycles on (``[tare]``), so that
    a replay tares at the same cycle; the finger script starts after the tare either way, once
    the rig rests at home (``home_tolerance_mm``)."""
    home_tolerance_mm: float = 0.1
    """After the tare, the script starts only once the platform rests within this distance of
    H_d (0 = start right after the tare)."""
    home_timeout_s: float = 10.0
    """How long to wait for that before the session gives up, s."""
    pace_realtime: bool = False
    """Pace the simulated run to the wall clock (interactive use); lockstep runs flat out."""

    def validate(self, where: str) -> None:
        require_range(where, "duration_s", self.duration_s, 0.0, 24 * 3600.0)
        require_range(where, "tick_hz", self.tick_hz, 100.0, 2000.0)  # the firmware's tick range
        require_range(where, "rate_hz", self.rate_hz, 10.0, self.tick_hz)
        ratio = self.tick_hz / self.rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(f"{where}.rate_hz: tick_hz / rate_hz must be a whole number, got {ratio:g}")
        require_range(where, "node", self.node, ids.NODE_MIN, ids.NODE_MAX)
        require_range(where, "seed", self.seed, 0, 2**63 - 1)
        require_range(where, "settle_s", self.settle_s, 0.0, 60.0)
        require_range(where, "home_tolerance_mm", self.home_tolerance_mm, 0.0, 50.0)
        require_range(where, "home_timeout_s", self.home_timeout_s, 0.1, 600.0)

    @property
    def telemetry_every(self) -> int:
        """Board ticks per host cycle."""
        return int(round(self.tick_hz / self.rate_hz))


@dataclass(frozen=True)
class ModelConfig:
    """The tissue model's surface, in the platform frame."""

    surface: str = "sphere"
    """"sphere" (seed 1's hemispherical shell, analytic Eq. 10-11) or "mesh"."""
    mesh: str | None = None
    """Mesh file (STL/OBJ/PLY/GLB/DXF) for surface = "mesh", or shown in the 3D view otherwise."""
    mesh_offset_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Added to the mesh file's coordinates to place it in the platform frame."""
    sphere_radius_mm: float = 85.4
    sphere_centre_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def validate(self, where: str) -> None:
        if self.surface not in ("sphere", "mesh"):
            raise ConfigError(f"{where}.surface: expected \"sphere\" or \"mesh\", got {self.surface!r}")
        if self.surface == "mesh" and not self.mesh:
            raise ConfigError(f"{where}.mesh: required when surface = \"mesh\"")
        for name in ("mesh_offset_mm", "sphere_centre_mm"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f"{where}.{name}: expected [x, y, z] in mm")
        require_range(where, "sphere_radius_mm", self.sphere_radius_mm, 1.0, 1000.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    session: SessionConfig
    model: ModelConfig
    pipeline: object
    """palp_host.control.pipeline.PipelineConfig"""
    plant: dict
    finger: dict
    source_path: Path | None
    source_text: str
    faults: dict = field(default_factory=dict)
    calibration: object = None
    """palp_host.session.calibrate.CalibrationConfig (``[calibration]``: mode, file)"""

    @property
    def mesh_path(self) -> Path | None:
        """The mesh file, resolved (scenario folder first, then shipped data)."""
        if not self.model.mesh:
            return None
        return resolve_data_path(self.model.mesh, self.source_path)

    def with_session(self, **changes) -> Scenario:
        """A copy with some [session] values replaced (command-line overrides), re-validated."""
        table = dataclasses.asdict(self.session) | changes
        out = dataclasses.replace(self, session=from_dict(SessionConfig, table, "session"))
        check_render_transport(out.pipeline, out.session)
        return out


def check_render_transport(pipeline, session) -> None:
    """The board render mode's soft direction rides only in the CAN FD SETPOINT6: refuse it on
    classic CAN (ConfigError naming the key)."""
    if getattr(pipeline.control, "render_mode", None) == "board" and not session.fd:
        raise ConfigError('control.render_mode: "board" needs CAN FD (session.fd = true): classic CAN\'s '
                          "per-link set-points cannot carry the soft direction; use another render mode or --fd")


_OWN_KEYS = {"name", "description", "session", "model", "plant", "finger", "faults", "calibration"}


def resolve_data_path(name: str, scenario_path: Path | None) -> Path:
    p = Path(name)
    candidates = [p] if p.is_absolute() else []
    if not p.is_absolute():
        if scenario_path is not None:
            candidates.append(scenario_path.parent / p)
        candidates.append(palp_data.path(*p.parts))
    for c in candidates:
        if c.is_file():
            return c
    tried = ", ".join(str(c) for c in candidates)
    raise ConfigError(f"model.mesh: file {name!r} not found (looked in: {tried})")


def default_scenario_path() -> Path:
    return palp_data.path("scenarios", "default.toml")


def load_scenario(source: str | Path | None = None, *, text: str | None = None) -> Scenario:
    """Load and validate a scenario from a file (``None`` = the shipped default) or from text.

    Raises ConfigError naming the file and the bad key.
    """
    from palp_host.control.pipeline import PipelineConfig

    path = None
    if text is None:
        path = Path(source) if source is not None else default_scenario_path()
        text = read_text(path, "scenario file")
    label = str(path) if path is not None else "<scenario>"
    data = parse_toml(text, label)

    pipeline_keys = {f.name for f in dataclasses.fields(PipelineConfig)}
    unknown = sorted(set(data) - _OWN_KEYS - pipeline_keys)
    if unknown:
        raise ConfigError(
            f"{label}: unknown key {unknown[0]!r}; expected one of: "
            f"{', '.join(sorted(_OWN_KEYS | pipeline_keys))}"
        )
    try:
        for key in ("name", "description"):
            if key in data and not isinstance(data[key], str):
                raise ConfigError(f"{key}: expected a string, got {data[key]!r}")
        for key in ("plant", "finger", "faults"):
            if key in data and not isinstance(data[key], dict):
                raise ConfigError(f"{key}: expected a table, got {data[key]!r}")
        session = from_dict(SessionConfig, data.get("session", {}), "session")
        model = from_dict(ModelConfig, data.get("model", {}), "model")
        pipeline = from_dict(PipelineConfig, {k: v for k, v in data.items() if k in pipeline_keys})
        from palp_host.session.calibrate import CalibrationConfig

        calibration = from_dict(CalibrationConfig, data.get("calibration", {}), "calibration")
        scenario = Scenario(
            name=data.get("name", path.stem if path else "scenario"),
            description=data.get("description", ""),
            session=session,
            model=model,
            pipeline=pipeline,
            plant=data.get("plant", {}),
            finger=data.get("finger", {}),
            faults=data.get("faults", {}),
            calibration=calibration,
            source_path=path,
            source_text=text,
        )
        _ = scenario.mesh_path  # a missing mesh is an error now, not mid-session
        check_render_transport(pipeline, session)
    except ConfigError as exc:
        raise ConfigError(f"{label}: {exc}") from None
    return scenario
