"""A free-running simulated board: the firmware and the plant on their own real-time clock, reached
over a real python-can interface that crosses processes on loopback (``python-can-remote``).

On a real rig the board's timer is the clock: it ticks whether or not the host has answered, and
a host that stalls trips the board's watchdog. ``SimBoard`` in lockstep cannot show that; this
can. The board ticks at ``tick_hz`` against ``time.perf_counter``; when the process falls behind,
the missed ticks run back to back (a hardware timer does not skip ticks either), and how late each
tick started is counted as the board's tick jitter.

What the board saw is measured at the board, from the firmware's own state: periods that ended
armed without a fresh set-point (``setpoints_late``), the longest run of ticks without a valid
set-point (the longest host stall), watchdog trips, and when the board reached its safe state.

The bus server listens on 127.0.0.1 only: nothing here ever leaves the machine.
"""
from __future__ import annotations

import gc
import threading
import time
from dataclasses import dataclass, field

from palp_host.session.loop import ComputeHistogram
from palp_host.session.simboard import SimBoard, virtual_channel

LOOPBACK = "127.0.0.1"
STALL_MS = 5.0
"""A tick that starts this late is logged as a stall of the board process (half the host's 10 ms
offline limit: a stall this long can already make the host's answer late)."""
STALL_LOG_MAX = 200
TARE_MARGIN_S = 3.0
BLAME_WINDOW_S = 0.1
"""A trip within this time after a board stall is reported with that stall beside it."""


@dataclass
class BoardStats:
    """The board's own view of a free-running session (all counted at the board)."""

    ticks: int = 0
    armed_ticks: int = 0
    setpoints_late: int = 0
    """Host periods that ended armed without a fresh set-point (the firmware's counter)."""
    longest_stall_ticks: int = 0
    """The most ticks in a row the armed board ran without a valid set-point."""
    watchdog_trips: int = 0
    catch_up_ticks: int = 0
    """Ticks that started more than a whole period late (the process itself fell behind)."""
    board_stalls: int = 0
    """Ticks that started more than STALL_MS late: the board process itself was held up, by the
    machine (another process, the hypervisor, real-time throttling) or by its own loop."""
    stall_log: list = field(default_factory=list)
    """The first STALL_LOG_MAX of those: {"t_s": board time, "late_ms": how late}."""
    events: list = field(default_factory=list)
    jitter: ComputeHistogram = field(default_factory=ComputeHistogram)
    """Tick-start lateness, µs (fixed memory, 1 % bins, as the session's compute times)."""

    def as_dict(self, tick_hz: float) -> dict:
        per_k = 1000.0 * self.setpoints_late / self.armed_ticks if self.armed_ticks else 0.0
        return {
            "ticks": self.ticks, "armed_ticks": self.armed_ticks,
            "setpoints_late": self.setpoints_late, "late_per_1000_ticks": round(per_k, 3),
            "longest_stall_ms": round(self.longest_stall_ticks * 1000.0 / tick_hz, 3),
            "watchdog_trips": self.watchdog_trips, "catch_up_ticks": self.catch_up_ticks,
            "board_stalls_over_ms": {"ms": STALL_MS, "count": self.board_stalls, "first": list(self.stall_log)},
            "tick_jitter_us": {"p50": round(self.jitter.quantile_us(0.5), 1),
                               "p99": round(self.jitter.quantile_us(0.99), 1),
                               "p99.9": round(self.jitter.quantile_us(0.999), 1),
                               "max": round(self.jitter.max_us, 1)},
            "events": list(self.events),
        }


def start_bus_server(channel: str, port: int = 0, fd: bool = True):
    """A python-can-remote server on 127.0.0.1 bridging WebSocket clients to the in-process
    ``virtual`` bus ``channel``. Returns (server, port); ``port=0`` picks a free one."""
    from can_remote.server import RemoteServer

    # The server's own settings override what a client asks for: every client lands on our
    # virtual channel, whatever interface it names.
    server = RemoteServer(host=LOOPBACK, port=port, interface="virtual", channel=channel,
                          receive_own_messages=False, fd=fd)
    thread = threading.Thread(target=server.serve_forever, name="palp-bus-server", daemon=True)
    thread.start()
    return server, server.server_address[1]


class FreeRunningBoard:
    """``SimBoard`` ticking on the wall clock, its bus served to other processes on loopback."""

    def __init__(self, scenario, rig, port: int = 0, finger_delay_s: float | None = None, on_event=None):
        self.scenario = scenario
        channel = virtual_channel()
        # The plain kernels: numba compiles a kernel at its first call, and one first called
        # mid-session (the finger's first touch) would stall this wall-clock tick for 0.1-1 s.
        self.simboard = SimBoard(scenario, rig, channel, compiled_kernels=False)
        self.server, self.port = start_bus_server(channel, port, fd=scenario.session.fd)
        cfg = scenario.session
        # The finger starts once the host has armed, settled and tared, as `run --sim` starts it
        # after the tare; here the board cannot see the tare, so it waits as long as a tare
        # usually takes: the host tares only once a window of telemetry shows rest, and starts
        # its script once the platform rests at home (about 2.2 s after arming on the default
        # rig), so TARE_MARGIN_S on top of the scheduled settle.
        auto = scenario.pipeline.auto_tare_after_cycles
        settle_s = auto / cfg.rate_hz if auto > 0 else cfg.settle_s
        self.finger_delay_s = finger_delay_s if finger_delay_s is not None else settle_s + TARE_MARGIN_S
        self.stats = BoardStats()
        self._stop = threading.Event()
        self._armed_at_s: float | None = None
        self._last_stall: tuple[float, float] | None = None  # (board time s, late ms)
        self._finger_started = False
        self._on_event = on_event

    @property
    def channel_url(self) -> str:
        return f"ws://{LOOPBACK}:{self.port}/"

    def stop(self) -> None:
        self._stop.set()

    def _note(self, what: str) -> None:
        ev = {"t_s": round(self.simboard.plant.t, 4), "event": what}
        self.stats.events.append(ev)
        if self._on_event is not None:
            self._on_event(ev)

    def _observe(self) -> None:
        """After a tick: what the firmware says about the host (no allocation unless an event)."""
        board = self.simboard.board
        st = self.stats
        st.ticks += 1
        saf = board.safety
        if board.armed:
            st.armed_ticks += 1
            if self._armed_at_s is None:
                self._armed_at_s = self.simboard.plant.t
                self._note("armed")
            if saf.wd_ticks > st.longest_stall_ticks:
                st.longest_stall_ticks = saf.wd_ticks
        elif self._armed_at_s is not None and not board.armed:
            self._armed_at_s = None
            if self.simboard.watchdog_latched():
                st.watchdog_trips += 1
                vented = self.simboard.valves_safe()
                self._note(f"watchdog tripped after {saf.wd_ticks} ticks without a set-point; "
                           f"valves {'in the safe state' if vented else 'NOT in the safe state'}"
                           f"{self._blame()}")
            elif saf.latched:
                self._note(f"fault latched (status bits 0x{saf.latched:x})")
            else:
                self._note("disarmed")
        st.setpoints_late = board.sp_late
        if (not self._finger_started and self._armed_at_s is not None
                and self.simboard.plant.t - self._armed_at_s >= self.finger_delay_s):
            self.simboard.start_script()
            self._finger_started = True
            self._note("finger script started")

    def _blame(self) -> str:
        """Whether the board's own stall came just before (a trip then says little of the host)."""
        if self._last_stall is None:
            return ""
        t_s, late_ms = self._last_stall
        ago_s = self.simboard.plant.t - t_s
        if ago_s > BLAME_WINDOW_S:
            return ""
        return (f"; {ago_s * 1000:.0f} ms after the board process itself stalled {late_ms:.1f} ms "
                "(its missed ticks then ran back to back, faster than any host can answer)")

    def _stalled(self, late_ms: float) -> None:
        st = self.stats
        st.board_stalls += 1
        t_s = round(self.simboard.plant.t, 4)
        self._last_stall = (t_s, late_ms)
        if len(st.stall_log) < STALL_LOG_MAX:
            st.stall_log.append({"t_s": t_s, "late_ms": round(late_ms, 2)})

    def run(self, duration_s: float | None = None, progress=None) -> dict:
        """Tick until ``duration_s`` of wall time has passed or :meth:`stop` is called."""
        dt = self.simboard.dt_s
        # Everything built so far lives as long as the board: out of the collector's reach, so a
        # full collection (tens of ms with the plant's mesh loaded) cannot stall a tick.
        gc.collect()
        gc.freeze()
        sleep = time.sleep
        clock = time.perf_counter
        t0 = clock()
        end = None if duration_s is None else t0 + duration_s
        k = 0
        next_report = t0 + 1.0
        in_stall = False
        while not self._stop.is_set():
            due = t0 + k * dt
            now = clock()
            if end is not None and now >= end:
                break
            if now < due:
                # Sleep, never spin: the bus server's threads need the interpreter meanwhile.
                sleep(due - now)
                now = clock()
            late_us = (now - due) * 1e6
            self.stats.jitter.add(late_us)
            if late_us > dt * 1e6:
                self.stats.catch_up_ticks += 1
                # a stall is counted once, at its first late tick, not again for each catch-up
                if late_us > STALL_MS * 1000.0 and not in_stall:
                    self._stalled(late_us / 1000.0)
                    in_stall = True
            else:
                in_stall = False
            self.simboard.step()
            self._observe()
            k += 1
            if progress is not None and now >= next_report:
                next_report = now + 1.0
                progress(self.simboard.plant.t, self.stats)
        return self.summary(clock() - t0)

    def summary(self, wall_s: float) -> dict:
        cfg = self.scenario.session
        return {"wall_s": round(wall_s, 3), "simulated_s": round(self.simboard.plant.t, 3),
                "tick_hz": cfg.tick_hz, "channel": self.channel_url,
                **self.stats.as_dict(cfg.tick_hz)}

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.simboard.close()
