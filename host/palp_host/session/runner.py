"""Wiring a session together: scenario → surface, pipeline, bus, transport, log → Session.

Shared by ``palp-host run`` and the experiments; no physics here.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import can

import palp_host
from palp_common.config import ConfigError
from palp_common.rig import load_rig


@dataclass
class RunOptions:
    sim: bool = True
    scenario_path: Path | None = None
    scenario_text: str | None = None
    duration: float | None = None
    rate: float | None = None
    seed: int | None = None
    log_path: Path | None = None
    live: bool = False
    pace: bool = False
    interface: str | None = None
    channel: str | None = None
    bitrate: int | None = None
    fd: bool | None = None
    data_bitrate: int | None = None
    secret_key: bytes | None = None
    clear_faults: bool = False
    wait_s: float | None = None   # with live: wait this long for a Foxglove client before starting
    live_port: int = 8765         # 0: any free port (the notice names it)
    calibration_path: Path | None = None  # run --calibration FILE (else the scenario's [calibration])
    # with sim: "lockstep", the in-process pair (session/lockstep_bus.py), or python-can's
    # "virtual" interface; the same frames in the same order either way
    sim_bus: str = "lockstep"


def host_surface(scenario, notify=None):
    """The contact surface the host intersects force lines with (platform frame)."""
    from palp_host.control import contact, meshio

    m = scenario.model
    if m.surface == "sphere":
        return contact.SphereSurface(m.sphere_radius_mm, m.sphere_centre_mm)
    mesh, info = meshio.load_mesh_with_info(scenario.mesh_path)
    if notify is not None:  # what loading repaired or ignored (an open skin is normal: not worth a line)
        for note in info.notes:
            if not note.startswith("open surface"):
                notify(f"mesh {scenario.mesh_path.name}: {note}")
    mesh.apply_translation(m.mesh_offset_mm)
    return contact.MeshSurface(mesh)


class OptionError(ConfigError):
    """A command-line option's value is out of range; ``option`` names the option as typed."""

    def __init__(self, option: str, message: str):
        super().__init__(f"{option}: {message}")
        self.option = option
        self.message = message


# RunOptions field -> (scenario [session] key, the command-line option that sets it)
_SESSION_OPTIONS = {"duration": ("duration_s", "--duration"), "rate": ("rate_hz", "--rate"),
                    "seed": ("seed", "--seed"), "fd": ("fd", "--fd/--classic"), "pace": ("pace_realtime", "--pace")}


def load_for_run(opts: RunOptions):
    from palp_host.session.scenario import load_scenario

    scenario = load_scenario(opts.scenario_path, text=opts.scenario_text)
    for field_name, (key, option) in _SESSION_OPTIONS.items():
        value = getattr(opts, field_name)
        if field_name == "pace":
            value = value or None
        if value is None:
            continue
        try:
            scenario = scenario.with_session(**{key: value})
        except ConfigError as exc:
            # "session.duration_s: must be > 0, got -1" -> "must be > 0, got -1" for --duration
            text = str(exc)
            prefix = f"session.{key}"
            text = text.split(f"{prefix}:", 1)[1].strip() if f"{prefix}:" in text else text
            raise OptionError(option, text) from None
    return scenario


def check_bus_budget(scenario, bitrate: int | None, data_bitrate: int | None) -> None:
    """Refuse a rate the bus cannot carry: the simulated bus would, a real one would not."""
    from palp_protocol.budget import bus_load

    s = scenario.session
    load = bus_load(s.rate_hz, s.fd, bitrate or 1_000_000, data_bitrate or 5_000_000)["load_pct"]
    if load > 100.0:
        kind = "CAN FD" if s.fd else "classic CAN"
        raise ConfigError(f"session.rate_hz: {s.rate_hz:g} Hz of six-link traffic needs {load:.0f} % of a "
                          f"{kind} bus (see `palp-host protocol budget`); lower the rate or use CAN FD")


def log_epoch_ns() -> int:
    """Log time of board time 0: the wall clock at the session's start, to the millisecond. Log
    times are this plus board time, so Foxglove's timeline shows when the session ran while the
    spacing stays the board's (the board time itself is in every telemetry record, ``t_us``)."""
    import time

    return time.time_ns() // 1_000_000 * 1_000_000


def log_metadata(scenario, rig, epoch_ns: int = 0) -> dict:
    from palp_protocol.schema import PROTOCOL_VERSION, SCHEMA_HASH

    return {
        "palp.time": {
            "log_time": "wall clock at the session's start + board time",
            "epoch_ns": str(epoch_ns),
        },
        "palp": {
            "host_version": palp_host.__version__,
            "schema_hash": f"0x{SCHEMA_HASH:08x}",
            "protocol_version": str(PROTOCOL_VERSION),
            "scenario": scenario.name,
            "scenario_file": str(scenario.source_path or ""),
        },
        "session": {k: str(v) for k, v in dataclasses.asdict(scenario.session).items()},
    }


def wait_for_viewer(live, timeout_s: float, notify=None) -> None:
    """Hold the session until a Foxglove client watches; LiveError when none comes (or Ctrl-C)."""
    from palp_host.session.live import LiveError

    if notify is not None:
        notify(f"waiting up to {timeout_s:g} s for a Foxglove client (Ctrl-C to give up) ...")
    try:
        if not live.wait_for_client(timeout_s):
            raise LiveError(f"no Foxglove client connected to {live.url} within {timeout_s:g} s; nothing was run")
    except KeyboardInterrupt:
        raise LiveError("stopped while waiting for a Foxglove client; nothing was run") from None
    if notify is not None:
        notify("a Foxglove client is watching: starting")


def _use_calibration(pipeline, scenario, rig, opts: RunOptions, simboard, notify) -> dict:
    """Load the session's calibration into the pipeline (sensorless estimate; the F/T path keeps
    it for its observer too); its text and metadata for the log. CalibrationError (a
    ConfigError) for a file made for another unit."""
    from palp_host.session import calibrate

    unit_id = simboard.unit_id if simboard is not None else None
    cal, text, where = calibrate.resolve(scenario, rig, sim=simboard is not None, unit_id=unit_id,
                                         override=opts.calibration_path, notify=notify)
    if cal is not None:
        pipeline.use_calibration(cal)
    meta = {"source": where, "unit_id": unit_id or "unknown (a real board does not report one)"}
    if cal is not None:
        meta |= {"calibration_unit_id": cal.unit_id, "created_utc": cal.created_utc,
                 "friction_model": cal.friction_model,
                 "fit_rms_n": ", ".join(f"{v:.4f}" for v in cal.fit_rms_n),
                 "nominal_rms_n": ", ".join(f"{v:.4f}" for v in cal.nominal_rms_n)}
    return {"text": text, "metadata": meta}


def run_session(opts: RunOptions, status=None, notify=None, pipeline_factory=None) -> dict:
    """Build and run one session; returns the summary dict (with the log's path and counts).

    ``status`` gets the live status dicts, ``notify`` one-off messages for the user (both optional).
    ``pipeline_factory(rig, cfg, surface)`` replaces ``Pipeline`` (experiments schedule references).
    """
    from palp_host.control.pipeline import Pipeline
    from palp_host.session.loop import BusLink, Session, SimLink
    from palp_host.session.tapbus import TapBus
    from palp_protocol.transport import Transport

    if opts.live and opts.sim and not opts.pace:
        # a simulated session someone watches runs in real time, not as fast as it can
        opts = dataclasses.replace(opts, pace=True)
    rig = load_rig()
    scenario = load_for_run(opts)
    try:
        check_bus_budget(scenario, opts.bitrate, opts.data_bitrate)
    except ConfigError as exc:
        if opts.rate is None:
            raise
        raise OptionError("--rate", str(exc).removeprefix("session.rate_hz: ")) from None
    surface = host_surface(scenario, notify)
    pipeline = (pipeline_factory or Pipeline)(rig, scenario.pipeline, surface)

    simboard = None
    log = None
    live = None
    bus = None
    try:
        if opts.sim:
            from palp_host.session.simboard import SimBoard, virtual_channel

            if opts.sim_bus not in ("lockstep", "virtual"):
                raise ValueError(f"RunOptions.sim_bus {opts.sim_bus!r}: expected lockstep or virtual")
            # paced to the wall clock, a kernel's first-call compile would be a stall: plain ones
            compiled = not scenario.session.pace_realtime
            if opts.sim_bus == "virtual":
                channel = virtual_channel()
                simboard = SimBoard(scenario, rig, channel, secret_key=opts.secret_key, compiled_kernels=compiled)
                bus = simboard.host_bus(can.Bus(interface="virtual", channel=channel, receive_own_messages=False))
            else:
                simboard = SimBoard(scenario, rig, secret_key=opts.secret_key, compiled_kernels=compiled)
                bus = simboard.host_bus(simboard.host_end)
        else:
            from palp_host.session.busconfig import open_bus

            bus = open_bus(interface=opts.interface, channel=opts.channel, bitrate=opts.bitrate,
                           fd=scenario.session.fd if opts.fd is None else opts.fd,
                           data_bitrate=opts.data_bitrate)
        calibration = _use_calibration(pipeline, scenario, rig, opts, simboard, notify)

        tap = None
        session_ref: list = []
        epoch = log_epoch_ns()
        scene_source = scenario.mesh_path or surface
        if opts.log_path is not None:
            from palp_host.log.writer import LogWriter

            attachments = [(scenario.source_path.name if scenario.source_path else "scenario.toml",
                            "application/toml", scenario.source_text.encode())]
            if scenario.mesh_path is not None:
                attachments.append((scenario.mesh_path.name, "application/octet-stream",
                                    scenario.mesh_path.read_bytes()))
            if calibration["text"]:
                from palp_host.session.calibrate import CALIBRATION_MEDIA_TYPE

                attachments.append(("observer-calibration", CALIBRATION_MEDIA_TYPE, calibration["text"].encode()))
            # In lockstep nothing waits for the loop, so when the writer thread falls behind the
            # loop waits for it (lossless): every frame sent is a frame logged. Against a board,
            # or paced to the wall clock, the loop must never wait: the log drops and counts.
            lockstep = simboard is not None and not scenario.session.pace_realtime
            metadata = log_metadata(scenario, rig, epoch)
            metadata["calibration"] = calibration["metadata"]
            log = LogWriter(opts.log_path, metadata=metadata, attachments=attachments,
                            lossless=lockstep)
            log.write_scene(scene_source, t_ns=epoch, offset_mm=scenario.model.mesh_offset_mm)

            # Frames are stamped on the board's clock like every other topic: the plant's time in
            # simulation, the session's board time (from telemetry) on a real bus.
            def tap(direction, msg, _log=log, _plant=simboard.plant if simboard else None, _epoch=epoch):
                t = _plant.t if _plant is not None else (session_ref[0].board_t_s if session_ref else 0.0)
                _log.write_can(_epoch + int(t * 1e9), direction, msg)

        if opts.live:
            from palp_host.session.live import LiveServer

            live = LiveServer(port=opts.live_port)
            live.write_scene(scene_source, t_ns=epoch, offset_mm=scenario.model.mesh_offset_mm)
            if notify is not None:
                notify(f"live view: in the Foxglove app, open a connection to {live.url}")
            if opts.wait_s is not None:
                wait_for_viewer(live, opts.wait_s, notify)
        transport = Transport(TapBus(bus, tap), node=scenario.session.node, fd=scenario.session.fd,
                              secret_key=opts.secret_key)
        if simboard is not None:
            link = SimLink(simboard, transport, pace=scenario.session.pace_realtime)
        else:
            link = BusLink(transport)
        session = Session(scenario, transport, pipeline, link, log=log, live=live, status=status,
                          clear_faults=opts.clear_faults, log_epoch_ns=epoch)
        session_ref.append(session)
        summary = session.run()
    finally:
        if log is not None:
            log.close()
        if live is not None:
            live.close()
        if bus is not None:
            from palp_host.session.busconfig import close_bus

            close_bus(bus)
        if simboard is not None:
            simboard.close()
    summary["calibration"] = calibration["metadata"]
    if log is not None:
        summary["log"] = {"path": str(opts.log_path), **log.stats()}
    if simboard is not None and simboard.faults is not None:
        summary["faults_injected"] = simboard.faults.counters()
    return summary
