"""The simulated board, in-process: the real firmware (palp_fw) on its sim port, driving the plant
(palp_sim), talking CAN on a bus that only this process sees: a lockstep pair
(``session.lockstep_bus``, the default) or a python-can ``virtual`` channel.

This is plumbing: host algorithms never import it (nor palp_sim).
"""
from __future__ import annotations

import itertools
import os

import can

from palp_common.config import ConfigError, from_dict
from palp_common.rig import RigConfig
from palp_host.session.loop import SessionError

_channels = itertools.count()

# palp_fw.params "valve_type": 0 = 5/3 servo valve on both chambers, 1 = head-side regulator
VALVE_TYPES = {"servo": 0.0, "regulator": 1.0}


def virtual_channel() -> str:
    """A virtual-bus channel name private to this process and this session."""
    return f"palp-sim-{os.getpid()}-{next(_channels)}"


class SimBoard:
    """Plant + firmware, stepped in lockstep: ``step()`` is one board tick then one plant step."""

    def __init__(self, scenario, rig: RigConfig, channel: str | None = None, secret_key: bytes | None = None,
                 faults=None, compiled_kernels: bool = True):
        """``channel``: a python-can ``virtual`` channel the board joins (the host opens its own bus
        on it), or None for a lockstep pair, whose other end is ``host_end``.
        ``compiled_kernels``: the firmware's kernels compiled by numba (palp_host/session/firmware_jit.py;
        bit-identical, compiled at their first call) where it is installed, else as they are.
        ``faults`` (a ``palp_sim.faults.FaultConfig``) overrides the scenario's ``[faults]``."""
        import palp_sim
        from palp_fw.ports.sim import SimPort
        from palp_sim import faults as fi

        cfg = self._session = scenario.session
        try:
            fault_cfg = faults if faults is not None else from_dict(fi.FaultConfig, scenario.faults, "faults")
            scenario = fi.apply_to_scenario(scenario, fault_cfg)
            plant_cfg = from_dict(palp_sim.PlantConfig, scenario.plant, "plant")
            finger_cfg = from_dict(palp_sim.FingerConfig, scenario.finger, "finger")
        except ConfigError as exc:
            label = scenario.source_path or scenario.name
            raise ConfigError(f"{label}: {exc}") from None
        ft_host = list(scenario.pipeline.ft.sensor_origin_mm)
        if plant_cfg.ft_fitted and list(plant_cfg.ft_mount_mm) != ft_host:
            raise ConfigError(f"{scenario.source_path or scenario.name}: [plant] ft_mount_mm "
                              f"{list(plant_cfg.ft_mount_mm)} and [ft] sensor_origin_mm {ft_host} must "
                              "name the same sensor mount")
        if scenario.pipeline.sensing == "ft" and not plant_cfg.ft_fitted:
            raise ConfigError(f"{scenario.source_path or scenario.name}: sensing = \"ft\" needs "
                              "[plant] ft_fitted = true in simulation")
        self._plant_error = palp_sim.PlantError
        self.dt_s = 1.0 / cfg.tick_hz
        self.surface = make_plant_surface(scenario)
        # Injected faults come in through two hooks, the plant and the board's end of the bus,
        # as they are built (none without [faults]).
        self.faults = fi.Injector(fault_cfg) if (faults is not None or scenario.faults) else None
        self.plant = palp_sim.Plant(plant_cfg, rig, seed=cfg.seed, surface=self.surface, finger=finger_cfg)
        if channel is None:
            from palp_host.session.lockstep_bus import lockstep_pair

            self.bus, self.host_end = lockstep_pair(virtual_channel())
        else:
            self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
            self.host_end = None
        board_bus = self.bus
        if self.faults is not None:
            self.plant = self.faults.wrap_plant(self.plant)
            board_bus = self.faults.wrap_board_bus(self.bus, clock=lambda: self.plant.t, tick_s=self.dt_s)
        self._secret_key = secret_key
        self._fd = cfg.fd
        self._compiled_kernels = compiled_kernels
        self.port = SimPort(self.plant, board_bus, fd=cfg.fd)
        try:
            self.board = self._boot()
        except ValueError as exc:  # the firmware's own limits on what [session] asks of it
            self.bus.shutdown()
            raise ConfigError(f"[session]: the firmware refuses this setup: {exc}") from None
        # The board's valve configuration is part of its setup, like its wiring: match the plant's.
        self._valve_type = VALVE_TYPES[plant_cfg.valve]
        if self.board.set_param("valve_type", self._valve_type) != 0:
            raise ConfigError(f"plant.valve: the firmware has no valve type {plant_cfg.valve!r}")

    def _boot(self):
        """A fresh firmware instance on the port, as after power-on."""
        from palp_fw.board import Board
        from palp_host.session import firmware_jit

        cfg = self._session
        kernels = firmware_jit.get() if self._compiled_kernels else None
        return Board(self.port, node=cfg.node, tick_hz=int(cfg.tick_hz), telemetry_every=cfg.telemetry_every,
                     fd=cfg.fd, secret_key=self._secret_key, kernels=kernels)

    def reboot(self) -> None:
        """Reboot the simulated board: everything the firmware held in RAM is gone (armed state,
        latched faults, sequence numbers, a key provisioned after boot); the wiring stays."""
        self.board = self._boot()
        self.board.set_param("valve_type", self._valve_type)

    def step(self) -> None:
        if self.faults is not None and self.faults.reboot_due(self.plant.t):
            self.reboot()
        self.board.tick()
        try:
            self.plant.step(self.dt_s)
        except self._plant_error as exc:
            # The simulated rig left physical reality (a leg past its joint limit): end the
            # session like a lost board, with the reason, instead of a traceback.
            raise SessionError(f"simulated rig: {exc}") from None

    @property
    def unit_id(self) -> str:
        """The simulated rig unit's id (a calibration is made for one unit)."""
        return str(getattr(self.plant, "unit_id", "nominal"))

    def watchdog_latched(self) -> bool:
        """The firmware's watchdog fault is latched (no valid set-point in time)."""
        from palp_fw import safety as sf

        return bool(self.board.safety.latched & sf.ST_WATCHDOG)

    def valves_safe(self) -> bool:
        """Every valve output is at the firmware's safe (vented) value."""
        safe = self.board.ctl.safe_dac()
        return all(d == safe for d in self.board.ctl.dac)

    def start_script(self) -> None:
        """Start the finger script now (after the host has settled and tared)."""
        self.plant.finger.start(self.plant.truth().t_s)

    def host_bus(self, bus: can.BusABC):
        """The host's end of the bus, with the scenario's host-side faults if any."""
        if self.faults is None:
            return bus
        return self.faults.wrap_host_bus(bus, clock=lambda: self.plant.t, tick_s=self.dt_s)

    def close(self) -> None:
        self.bus.shutdown()
        if self.host_end is not None:
            self.host_end.shutdown()


def make_plant_surface(scenario):
    import palp_sim.surfaces as surfaces

    m = scenario.model
    if m.surface == "sphere":
        return surfaces.Sphere(m.sphere_radius_mm, m.sphere_centre_mm)
    return surfaces.from_mesh_file(scenario.mesh_path, m.mesh_offset_mm)
