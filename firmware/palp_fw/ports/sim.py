"""The `sim` port (CPython only): the firmware HAL on top of palp_sim's plant and a python-can bus.

The plant is read and written in raw counts, exactly as a board's ADCs, encoders and DACs, and the
board speaks CAN through python-can (the `virtual` interface in tests), so the host cannot tell
the simulated board from a real one.

Lockstep (tests, ``run --sim``): one thread runs ``board.tick(); plant.step(1 / tick_hz)``;
``ticks_us()`` is the plant's simulated time, so a run is deterministic and may go faster than
real time. ``start_timer`` is therefore not used in lockstep. For interactive use,
:func:`run_paced` drives the same lockstep paced to the wall clock (or set the plant's
``pace_realtime``).

    port = SimPort(plant, bus, fd=True)
    board = Board(port, node=1, tick_hz=1000)
    run_lockstep(board, plant, seconds=1.0)      # or: board.tick(); plant.step(0.001) yourself
"""
from __future__ import annotations

import time

import can

from palp_fw.hal import PlantPort

_TICKS_MASK = (1 << 30) - 1


class SimPort(PlantPort):
    """HAL over ``palp_sim.Plant`` (raw counts) and a python-can ``bus``."""

    name = "sim"
    board_name = b"palp-sim"

    def __init__(self, plant, bus: can.BusABC, fd: bool = True):
        self.plant = plant
        self.bus = bus
        self.fd = fd
        self._ret = [0, 0]
        self.rx_frames = 0
        self.rx_ignored = 0      # 11-bit ids, remote frames, error frames: never acted on
        self.tx_frames = 0
        self.tx_errors = 0
        self.rx_errors = 0

    # sensors and valves go straight to the plant in raw counts (hal.PlantPort); CAN:
    def can_send(self, can_id, data, length, fd):
        msg = can.Message(arbitration_id=can_id, is_extended_id=True, data=bytes(data[:length]),
                          is_fd=bool(fd), bitrate_switch=bool(fd))
        try:
            self.bus.send(msg)
        except can.CanError:
            self.tx_errors += 1
            return False
        self.tx_frames += 1
        return True

    def can_recv(self, buf):
        while True:
            try:
                msg = self.bus.recv(timeout=0)
            except can.CanError:  # bus closed or in error: to the board, no frame
                self.rx_errors += 1
                return None
            if msg is None:
                return None
            if not msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame or msg.dlc > len(buf):
                self.rx_ignored += 1
                continue
            n = len(msg.data)
            buf[:n] = msg.data
            self.rx_frames += 1
            r = self._ret
            r[0] = msg.arbitration_id
            r[1] = n
            return r

    def ticks_us(self):
        return int(round(self.plant.t * 1e6)) & _TICKS_MASK

    def start_timer(self, hz, callback):
        raise NotImplementedError(
            "the sim port runs in lockstep: call board.tick(); plant.step(1 / tick_hz) "
            "(palp_fw.ports.sim.run_lockstep / run_paced)"
        )


def run_lockstep(board, plant, seconds: float, on_tick=None) -> int:
    """Run board and plant in lockstep for `seconds` of simulated time; returns the ticks run.

    ``on_tick(k)`` runs after each tick (the host's poll in a single-threaded session)."""
    dt = 1.0 / board.tick_hz
    n = int(round(seconds * board.tick_hz))
    for k in range(n):
        board.tick()
        plant.step(dt)
        if on_tick is not None:
            on_tick(k)
    return n


def run_paced(board, plant, seconds: float, on_tick=None, sleep=time.sleep, clock=time.perf_counter) -> float:
    """Lockstep paced to the wall clock (interactive use); returns the worst lag behind it in s.

    Simulated time never runs ahead of the wall clock; when the machine is too slow the run
    falls behind and the lag is reported instead of skipping ticks."""
    dt = 1.0 / board.tick_hz
    n = int(round(seconds * board.tick_hz))
    t0 = clock()
    worst = 0.0
    for k in range(n):
        board.tick()
        plant.step(dt)
        if on_tick is not None:
            on_tick(k)
        ahead = (k + 1) * dt - (clock() - t0)
        if ahead > 0.0:
            sleep(ahead)
        elif -ahead > worst:
            worst = -ahead
    return worst
