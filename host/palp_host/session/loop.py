"""A palp-host session: handshake, arm, settle, tare, run, disarm — event-driven on telemetry.

The board is the clock master: every telemetry frame triggers one host cycle (pipeline step,
one set-point out). Against the simulated board the loop runs in lockstep (one board tick, one
plant step, then the host reacts), which is deterministic and faster than real time; against a
real board ``BusLink`` waits on the bus.

The loop thread only computes and enqueues: logging happens on the writer's own thread.
"""
from __future__ import annotations

import gc
import math
import signal
import time
from dataclasses import dataclass, field

import can
import numpy as np

from palp_host.control.pipeline import KinematicsError, PipelineError
from palp_host.log import cycle_row, topics
from palp_host.session import realtime
from palp_protocol import frames
from palp_protocol.generated import palpation as mav
from palp_protocol.transport import ProtocolError

FAULT_NAMES = {v: k.removeprefix("PALP_FAULT_").lower() for k, v in vars(mav).items()
               if k.startswith("PALP_FAULT_") and not k.startswith("PALP_FAULT_CODE") and isinstance(v, int)}
BOARD_TICKS_MASK = (1 << 30) - 1
STATUS_NAMES = {v: k.removeprefix("PALP_STATUS_").lower() for k, v in vars(mav).items()
                if k.startswith("PALP_STATUS_") and isinstance(v, int) and v and v & (v - 1) == 0}


def status_names(status: int) -> list[str]:
    return [name for bit, name in sorted(STATUS_NAMES.items()) if status & bit]
RESULT_NAMES = {v: k.removeprefix("PALP_RESULT_") for k, v in vars(mav).items()
                if k.startswith("PALP_RESULT_") and isinstance(v, int)}


class SessionError(RuntimeError):
    """The session cannot go on; the message says why (handshake, fault, lost board)."""


def tare_residual_text(info: dict | None) -> str:
    """The tare's residual for the log: how still the rig was and how much the estimate moved."""
    if not info or not info.get("auto"):
        return "residual not measured (tared on request)"
    spread = max(info["estimate_spread_n"])
    drift = max(abs(v) for v in info["estimate_drift_n"])
    return (f"residual: link speed {info['link_speed_mm_s']:.3f} mm/s, pressure rate "
            f"{info['pressure_rate_kpa_s']:.2f} kPa/s, estimate spread {spread:.4f} N (std, worst link), "
            f"last sample minus the mean (zeroed) {drift:.4f} N, attempt {info['attempts']}")


# --------------------------------------------------------------------------- links


class SimLink:
    """Lockstep link to the in-process simulated board: each pump is one board tick."""

    lockstep = True

    def __init__(self, simboard, transport, pace: bool = False, wall_clock=time.perf_counter):
        self.simboard = simboard
        self.transport = transport
        self.pace = pace
        self.clock = wall_clock
        self._wall0 = None

    def pump(self, timeout_s: float) -> list:
        self.simboard.step()
        if self.pace:
            # Interactive runs: hold the simulation to the wall clock (sleeping only when more
            # than 2 ms ahead, since sleeps are coarse).
            now = self.clock()
            if self._wall0 is None:
                self._wall0 = now - self.simboard.plant.t
            ahead = self._wall0 + self.simboard.plant.t - now
            if ahead > 0.002:
                time.sleep(ahead)
        return self.transport.poll(0.0)

    def truth(self):
        return self.simboard.plant.truth()


class BusLink:
    """Link to a real board: pumping waits on the bus for up to ``timeout_s``."""

    lockstep = False

    def __init__(self, transport):
        self.transport = transport

    def pump(self, timeout_s: float) -> list:
        try:
            return self.transport.poll(timeout_s)
        except can.CanError as exc:
            raise SessionError(f"lost the CAN bus: {exc}") from None

    def truth(self):
        return None


# --------------------------------------------------------------------------- stats


class ComputeHistogram:
    """Durations in µs in fixed memory (cycle compute times; the free-running board's tick
    lateness): log-spaced bins from 1 us to 10 s (1 % wide), so a day-long session costs the same
    as a second (a list of every sample grew the soak's RSS)."""

    BINS = 1600

    def __init__(self):
        self.counts = np.zeros(self.BINS, dtype=np.int64)
        self.n = 0
        self.max_us = 0.0
        self.last_us = 0.0
        self._scale = self.BINS / math.log(1e7)

    def add(self, us: float) -> None:
        self.last_us = us
        if us > self.max_us:
            self.max_us = us
        i = int(math.log(max(us, 1.0)) * self._scale)
        self.counts[min(i, self.BINS - 1)] += 1
        self.n += 1

    def quantile_us(self, q: float) -> float:
        """Upper edge of the bin holding quantile q (within 1 % of the true value)."""
        i = int(np.searchsorted(np.cumsum(self.counts), q * self.n, side="left"))
        return min(math.exp((i + 1) / self._scale), self.max_us)


@dataclass
class LoopStats:
    """Per-cycle deadline accounting."""

    period_s: float
    cycles: int = 0
    compute: ComputeHistogram = field(default_factory=ComputeHistogram)
    deadline_misses: int = 0
    missed_telemetry: int = 0
    duplicate_telemetry: int = 0
    out_of_order: int = 0
    contact_cycles: int = 0
    k_target_sum: float = 0.0
    k_realized_sum: float = 0.0
    k_samples: int = 0
    last_seq: int | None = None
    last_gap: int = 0  # telemetry frames missed just before the newest one
    stale_run: int = 0
    resyncs: int = 0

    STALE_RESYNC = 3

    def telemetry_seq(self, seq: int) -> bool:
        """Account for a telemetry sequence number; False for a duplicate or a stale frame,
        which the host must not run a cycle on (it would act twice, or on the past).

        Several stale frames in a row are not reordering but a board that restarted its count
        (a reset): the sequence resyncs, so the session sees the frames (and their status)."""
        self.last_gap = 0
        if self.last_seq is not None:
            gap = (seq - self.last_seq) & 0xFFFF
            if gap == 0:
                self.duplicate_telemetry += 1
                return False
            if gap > 0x8000:
                self.stale_run += 1
                if self.stale_run < self.STALE_RESYNC:
                    self.out_of_order += 1
                    return False
                self.resyncs += 1
            elif gap > 1:
                self.last_gap = gap - 1
                self.missed_telemetry += gap - 1
        self.stale_run = 0
        self.last_seq = seq
        return True

    def cycle(self, compute_s: float) -> bool:
        self.cycles += 1
        self.compute.add(compute_s * 1e6)
        late = compute_s > self.period_s
        if late:
            self.deadline_misses += 1
        return late

    def percentiles(self) -> dict:
        if not self.compute.n:
            return {"median_us": None, "p99_us": None, "max_us": None}
        return {"median_us": self.compute.quantile_us(0.5), "p99_us": self.compute.quantile_us(0.99),
                "max_us": self.compute.max_us}


# --------------------------------------------------------------------------- session


class Session:
    """One run of a scenario against a board (real or simulated).

    ``log`` and ``live`` take ``write(topic, t_ns, record)`` and ``event(...)``; either may be None.
    ``status`` is called about twice a second (wall clock) with a dict for the live status line.
    """

    def __init__(self, scenario, transport, pipeline, link, *, log=None, live=None, status=None,
                 wall_clock=time.perf_counter, clear_faults=False, log_epoch_ns: int = 0):
        self.scenario = scenario
        self.log_epoch_ns = int(log_epoch_ns)  # log time = this + board time (runner: the wall clock at start)
        self.transport = transport
        self.pipeline = pipeline
        self.link = link
        self.log = log
        self.live = live
        self.status = status
        self.clock = wall_clock
        self.clear_faults = clear_faults
        cfg = scenario.session
        self.period_s = 1.0 / cfg.rate_hz
        self.stats = LoopStats(self.period_s)
        self.version = None
        self.faults: list[dict] = []
        self.events: list[dict] = []
        self.board_t0_us = None
        self.board_t_s = 0.0
        self.setpoint_seq = 0
        self.stop_requested = False
        self.stop_reason = "duration reached"
        self.armed = False
        self._board_down = None  # (status, board time) when an armed board stopped being armed
        self.telemetry_frames = 0
        self._rejected = 0
        self._last_status = 0.0
        self._last_tel = None
        self._last_cycle = None

    # ----------------------------------------------------------------- plumbing helpers

    def _t_ns(self) -> int:
        return self.log_epoch_ns + int(self.board_t_s * 1e9)

    def _event(self, level: str, source: str, code: str, text: str) -> None:
        ev = {"t_s": self.board_t_s, "level": level, "source": source, "code": code, "text": text}
        self.events.append(ev)
        if level in ("error", "fault"):
            self.faults.append(ev)
        if self.log is not None:
            self.log.event(self._t_ns(), level, source, code, text)

    def _write(self, topic: str, record: dict) -> None:
        t = self._t_ns()
        if self.log is not None:
            self.log.write(topic, t, record)
        if self.live is not None:
            self.live.write(topic, t, record)

    def request_stop(self, reason: str) -> None:
        self.stop_requested = True
        self.stop_reason = reason

    # ----------------------------------------------------------------- event handling

    def _handle(self, events: list, on_telemetry) -> None:
        for ev in events:
            if isinstance(ev, frames.Telemetry):
                on_telemetry(ev)
            elif isinstance(ev, frames.Rejected):
                # Named in the log, but not without bound: a babbling node must not grow it.
                self._rejected += 1
                if self._rejected <= self.REJECTED_EVENTS_MAX:
                    suffix = " (further rejections only counted)" if self._rejected == self.REJECTED_EVENTS_MAX else ""
                    self._event("warning", "protocol", "rejected_frame", ev.reason + suffix)
            else:
                self._control_message(ev)

    REJECTED_EVENTS_MAX = 20

    def _control_message(self, msg) -> None:
        if msg.get_msgId() == mav.MAVLINK_MSG_ID_PALP_FAULT:
            text = msg.text.decode("ascii", "replace") if isinstance(msg.text, bytes) else str(msg.text)
            self._event("fault", "board", FAULT_NAMES.get(msg.code, str(msg.code)),
                        topics.board_fault_text(msg.code, msg.link, msg.value, text))

    def _wait_for(self, predicate, timeout_s: float, what: str, on_telemetry=None, abortable=True) -> None:
        """Pump the link until ``predicate()``; board time in lockstep, wall time otherwise.

        A stop request (Ctrl-C) aborts the wait unless ``abortable`` is False (the disarm)."""
        deadline_wall = self.clock() + max(timeout_s, 0.05) * (20.0 if self.link.lockstep else 1.0)
        ticks = 0
        max_ticks = int(timeout_s * self.scenario.session.tick_hz) + 1
        while not predicate():
            if self.stop_requested and abortable:
                raise SessionError(f"stopped while waiting for {what}")
            self._handle(self.link.pump(0.01), on_telemetry or self._passive_telemetry)
            ticks += 1
            if (self.link.lockstep and ticks > max_ticks) or self.clock() > deadline_wall:
                raise SessionError(f"timed out after {timeout_s:g} s waiting for {what}")

    def _passive_telemetry(self, tel) -> None:
        if self.stats.telemetry_seq(tel.seq):
            self._note_time(tel)
            self._last_tel = tel

    def _note_time(self, tel) -> None:
        # Board time counts modulo 2^30 us (MicroPython's ticks period): unwrap by accumulating
        # forward deltas, so runs longer than 18 minutes keep a monotonic clock.
        if self.board_t0_us is None:
            self.board_t0_us = tel.t_us
            self._board_elapsed_us = 0
        else:
            step = (tel.t_us - self._board_last_us) & BOARD_TICKS_MASK
            # Only accepted (in-sequence) frames get here, so a clock that went backwards has
            # restarted (a board reset): board time holds and goes on from the new count.
            if step <= BOARD_TICKS_MASK // 2:
                self._board_elapsed_us += step
        self._board_last_us = tel.t_us
        self.board_t_s = self._board_elapsed_us * 1e-6

    # ----------------------------------------------------------------- phases

    def handshake(self, timeout_s: float = 1.0) -> None:
        """Version + schema check: refuse a board that speaks another dialect, naming both."""
        for attempt in range(self.COMMAND_ATTEMPTS):  # a lost request must not fail the session
            self.transport.request_version()
            try:
                self._wait_for(lambda: self.transport.board_version is not None,
                               timeout_s / self.COMMAND_ATTEMPTS, "the board's PALP_VERSION reply")
                break
            except SessionError:
                if attempt == self.COMMAND_ATTEMPTS - 1 or self.stop_requested:
                    raise
        try:
            self.transport.check_version()
        except ProtocolError as exc:
            raise SessionError(f"{exc}; flash matching firmware with `palp-host flash`") from None
        self.version = self.transport.board_version
        self._event("info", "host", "handshake", f"board firmware {self.firmware_version()} "
                    f"schema 0x{self.version.schema_hash:08x}")

    def firmware_version(self) -> str:
        v = self.version
        if v is None:
            return "unknown"
        fw = v.firmware_version
        return f"{fw >> 16}.{(fw >> 8) & 0xFF}.{fw & 0xFF}"

    COMMAND_ATTEMPTS = 3

    def _command(self, send, name: str, timeout_s: float = 0.5, on_telemetry=None, abortable=True) -> None:
        """Send a command (``send()`` returns its request id) and wait for an ACCEPTED ack.

        A lost frame must not fail the session: the command is re-sent (ARM, DISARM and
        CLEAR_FAULT are idempotent on the board) up to COMMAND_ATTEMPTS times, each waiting
        timeout_s / attempts."""
        acks = self.transport.acks
        sent = []
        for attempt in range(self.COMMAND_ATTEMPTS):
            try:
                sent.append(send())
            except ProtocolError as exc:
                raise SessionError(str(exc)) from None
            try:
                self._wait_for(lambda: any(r in acks for r in sent), timeout_s / self.COMMAND_ATTEMPTS,
                               f"the board's ack to {name}", on_telemetry, abortable)
                break
            except SessionError:
                if attempt == self.COMMAND_ATTEMPTS - 1 or (self.stop_requested and abortable):
                    raise
                self._event("warning", "host", "command_retry", f"no ack to {name}: sending it again")
        ack = acks.pop(next(r for r in sent if r in acks))
        for r in sent:
            acks.pop(r, None)
        if ack.result != mav.PALP_RESULT_ACCEPTED:
            reason = RESULT_NAMES.get(ack.result, str(ack.result))
            raise SessionError(f"board refused {name}: {reason} (detail {ack.result_param})")

    FAULT_GRACE_S = 0.05

    def _check_armed(self, tel) -> None:
        """Once armed, every telemetry frame must say so. A board that latched a fault, or reset,
        stops the session (it re-arms only on an explicit request) after FAULT_GRACE_S of board
        time, so the board's fault reports (their causes) reach the summary and the log."""
        if not self.armed or self._board_down is not None or tel.status & mav.PALP_STATUS_ARMED:
            return
        self.armed = False  # nothing to disarm: the board already is
        self._board_down = (tel.status, self.board_t_s)
        self._event("fault", "host", "board_not_armed",
                    f"board reports {', '.join(status_names(tel.status)) or 'no status bits'}")

    def _board_down_error(self) -> SessionError:
        status, _ = self._board_down
        names = ", ".join(status_names(status)) or "no status bits"
        if status & mav.PALP_STATUS_FAULT_LATCHED:
            causes = "; ".join(f["text"] for f in self.faults if f["source"] == "board") or names
            if isinstance(self.link, SimLink):  # a fresh simulated board every run: nothing to clear
                return SessionError(f"board latched a fault ({names}): {causes} (the simulated board starts "
                                    "without faults on every run: see the scenario's [faults] and motion)")
            return SessionError(f"board latched a fault ({names}): {causes}; once the cause is fixed, "
                                "clear it with `palp-host run --clear-faults`")
        return SessionError(f"board is no longer armed ({names}): it reset or disarmed itself")

    def _cycle(self, tel) -> None:
        """One host cycle, triggered by one telemetry frame."""
        if not self.stats.telemetry_seq(tel.seq):
            return  # a duplicate or a stale frame: acting on it would act twice, or on the past
        self._check_armed(tel)
        self._note_time(tel)
        self.telemetry_frames += 1
        if self._board_down is not None:
            self._last_tel = tel  # the board is not listening: no set-points, only its reports
            return
        t0 = self.clock()
        cycle = self.pipeline.step(tel, self.period_s)
        self.setpoint_seq = (self.setpoint_seq + 1) & 0xFFFF
        if cycle.soft_dir is None:
            sp = frames.Setpoint(seq=self.setpoint_seq, mode=frames.MODE_POSITION, ref=cycle.ref_mm,
                                 vel_mm_s=cycle.vel_mm_s, force_ff_n=cycle.force_ff_n, flags=0)
        else:  # board render mode: the servo's soft direction (CAN FD only, checked at set-up)
            sp = frames.Setpoint(seq=self.setpoint_seq, mode=frames.MODE_POSITION, ref=cycle.ref_mm,
                                 vel_mm_s=cycle.vel_mm_s, force_ff_n=cycle.force_ff_n, flags=0,
                                 soft_dir=cycle.soft_dir, k_soft_n_mm=cycle.k_soft_n_mm,
                                 d_soft_n_s_mm=cycle.d_soft_n_s_mm)
        self.transport.send_setpoint(sp)
        late = self.stats.cycle(self.clock() - t0)
        self._last_tel, self._last_cycle = tel, cycle
        if cycle.contact is not None:
            self.stats.contact_cycles += 1
            if np.isfinite(cycle.realized_stiffness) and np.isfinite(cycle.k_target):
                self.stats.k_target_sum += float(cycle.k_target)
                self.stats.k_realized_sum += float(cycle.realized_stiffness)
                self.stats.k_samples += 1
        if self.log is not None or self.live is not None:
            self._log_cycle(tel, sp, cycle, late)

    def _log_cycle(self, tel, sp, cycle, late: bool) -> None:
        s = self.stats
        acct = (tel.seq, s.compute.last_us, late, s.last_gap, s.deadline_misses, s.missed_telemetry)
        truth = self.link.truth()
        if self.live is None and getattr(self.log, "takes_cycle_rows", False):
            # a lockstep log: the writer process builds the records from one row of numbers
            # (log/cycle_row.py), the same bytes at a fraction of the loop's cost
            try:
                self.log.write_cycle(self._t_ns(), cycle_row.pack(tel, sp, cycle, truth, acct))
                return
            except (TypeError, ValueError):  # a field the row has no room for: record by record
                pass
        for topic, record in cycle_row.records(tel, sp, cycle, truth, acct):
            self._write(topic, record)

    def _status_line(self, force: bool = False) -> None:
        if self.status is None:
            return
        now = self.clock()
        if not force and now - self._last_status < 0.5:
            return
        self._last_status = now
        c = self._last_cycle
        self.status({
            "t_s": self.board_t_s,
            "duration_s": self.scenario.session.duration_s,
            "cycles": self.stats.cycles,
            "deadline_misses": self.stats.deadline_misses,
            "missed_telemetry": self.stats.missed_telemetry,
            "contact_mm": None if c is None or c.contact is None else list(map(float, c.contact.point_mm)),
            "k_target": None if c is None or c.contact is None else float(c.k_target),
            "k_realized": None if c is None or c.contact is None else float(c.realized_stiffness),
        })

    OFFLINE_PERIODS = 3
    OFFLINE_WALL_MIN_S = 0.010
    """On a real bus the wall clock judges silence, and a frame can sit a few ms in a socket or a
    loaded host: a board is offline after 3 periods and at least 10 ms of silence, still half the
    board's own 20 ms watchdog, so the host notices before the board gives up on it."""

    @property
    def offline_wall_s(self) -> float:
        return max(self.OFFLINE_PERIODS * self.period_s, self.OFFLINE_WALL_MIN_S)

    def _run_loop(self, run_end_s: float, until=None) -> None:
        """React to telemetry until the run ends (or ``until()``); a board silent for 3 host
        periods is offline, a board that stopped being armed ends the session.

        Lockstep counts silence in board ticks (each pump is one tick), a real bus in wall time.
        """
        cfg = self.scenario.session
        silent_ticks = 0
        last_tel_wall = self.clock()
        while self.board_t_s < run_end_s and not self.stop_requested and not (until is not None and until()):
            before = self.telemetry_frames
            self._handle(self.link.pump(self.period_s), self._cycle)
            if self._board_down is not None and self.board_t_s - self._board_down[1] >= self.FAULT_GRACE_S:
                raise self._board_down_error()
            if self.telemetry_frames != before:
                silent_ticks = 0
                last_tel_wall = self.clock()
            else:
                silent_ticks += 1
                silent = (silent_ticks >= self.OFFLINE_PERIODS * cfg.telemetry_every if self.link.lockstep
                          else self.clock() - last_tel_wall > self.offline_wall_s)
                if silent:
                    quiet_ms = (self.OFFLINE_PERIODS * self.period_s if self.link.lockstep
                                else self.offline_wall_s) * 1e3
                    self._event("fault", "host", "board_offline",
                                f"no telemetry for {quiet_ms:.0f} ms: disarming")
                    raise SessionError(f"board offline: no telemetry for {quiet_ms:.0f} ms")
            self._status_line()

    def _settle_and_tare(self) -> None:
        """Wait for the tare. With auto-tare on, the pipeline tares itself once a window of
        telemetry shows rest (so that a replay tares at the same cycle), trying window after
        window; each failed attempt is logged, and a pipeline that gives up stops the session.
        With auto-tare off the session tares after ``settle_s``."""
        cfg = self.scenario.session
        pipe = self.pipeline
        settle_end = self.board_t_s + cfg.settle_s
        auto = pipe.cfg.auto_tare_after_cycles > 0
        seen = [len(pipe.tare_attempts)]

        def done() -> bool:
            while seen[0] < len(pipe.tare_attempts):
                seen[0] += 1
                self._event("warning", "host", "tare_retry",
                            f"tare attempt {seen[0]}: not at rest ({pipe.tare_attempts[seen[0] - 1]})")
            if not auto:
                return self.board_t_s >= settle_end or self.stop_requested
            return pipe.tared or pipe.tare_refused is not None or self.stop_requested

        rest = pipe.cfg.tare
        budget = (pipe.cfg.auto_tare_after_cycles * self.period_s + rest.window_s * (rest.attempts + 1)
                  if auto else cfg.settle_s)
        # The run loop's watch (offline, faults) holds while the rig settles, too.
        self._run_loop(self.board_t_s + budget + 5.0, until=done)
        if self.stop_requested:
            return
        if not done():
            raise SessionError(f"timed out after {budget + 5.0:g} s waiting for settling and tare")
        if auto and not pipe.tared:
            raise SessionError(f"tare refused: {pipe.tare_refused}")
        if not auto:
            pipe.tare()
        self._event("info", "host", "tare", f"observer tared at rest (telemetry seq {self.stats.last_seq}); "
                    + tare_residual_text(pipe.tare_info))

    def _settle_at_home(self) -> None:
        """The script (the operator's first touch) starts only once the rig rests at home: a
        platform still rising to H_d when the finger lands would be read as part of the press."""
        cfg = self.scenario.session
        pipe = self.pipeline
        if cfg.home_tolerance_mm <= 0.0 or self.stop_requested:
            return
        t0 = self.board_t_s

        def settled() -> bool:
            c = self._last_cycle
            if c is None or self.stop_requested:
                return self.stop_requested
            off = float(np.linalg.norm(c.h[:3] - pipe.h_d[:3]))
            verdict = pipe.rest_now()
            self._home_error_mm = off
            return off <= cfg.home_tolerance_mm and verdict is not None and verdict.at_rest

        self._run_loop(self.board_t_s + cfg.home_timeout_s, until=settled)
        if self.stop_requested:
            return
        if not settled():
            raise SessionError(f"the rig did not settle at home within {cfg.home_timeout_s:g} s: "
                               f"{getattr(self, '_home_error_mm', float('nan')):.2f} mm from H_d "
                               f"(tolerance {cfg.home_tolerance_mm:g} mm), or still moving")
        pipe.watch_rest = False
        self._event("info", "host", "at_home", f"at rest at home after {self.board_t_s - t0:.3f} s more "
                    f"({self._home_error_mm:.3f} mm from H_d): the script starts")

    def run(self) -> dict:
        """Handshake, arm, settle, tare, run for the scenario's duration, disarm. Returns the summary."""
        cfg = self.scenario.session
        wall0 = self.clock()
        old_handler = None
        try:
            old_handler = signal.signal(signal.SIGINT, lambda *_: self.request_stop("interrupted (Ctrl-C)"))
        except ValueError:  # not the main thread: Ctrl-C is the caller's business
            pass
        error = None
        # Everything allocated so far lives for the whole session: move it out of the collector's
        # reach, so a full collection (~100 ms in this process) cannot stall a 1 kHz cycle.
        gc.collect()
        gc.freeze()
        # Against a real board the loop races the wall clock: ask for priority. In lockstep with
        # the simulated board there is no deadline to meet, and a raised priority would only take
        # CPU from the machine's other work.
        self.scheduling = "gc frozen" if self.link.lockstep else realtime.session_setup()
        try:
            self.handshake()
            # Stream hold set-points at the current pose before arming: the watchdog is fed only
            # by valid set-points, so the board must see them the moment it arms.
            self._wait_for(lambda: self._last_tel is not None, 0.5, "first telemetry")
            self.pipeline.reset()  # the reference model starts at rest at the measured pose
            if self.clear_faults:
                self._command(self.transport.clear_fault, "CLEAR_FAULT", on_telemetry=self._passive_telemetry)
                self._event("info", "host", "clear_fault", "latched faults cleared on request")
            self._command(self.transport.arm, "ARM", on_telemetry=self._cycle)
            self.armed = True
            self._event("info", "host", "armed", "board armed")
            self._settle_and_tare()
            self._settle_at_home()
            if hasattr(self.link, "simboard"):
                self.link.simboard.start_script()
            run_end = self.board_t_s + cfg.duration_s
            self.run_t0_s = self.board_t_s
            self._run_loop(run_end)
        except (SessionError, PipelineError, KinematicsError) as exc:
            # Whatever stops the loop, the board is disarmed below and the log closed by the caller.
            error = str(exc)
            self._event("error", "host", type(exc).__name__, error)
        finally:
            if self.armed:
                try:
                    self._command(self.transport.disarm, "DISARM", timeout_s=0.2,
                                  on_telemetry=self._passive_telemetry, abortable=False)
                    self._event("info", "host", "disarmed", "board disarmed")
                except SessionError as exc:
                    self._event("error", "host", "disarm", str(exc))
            if old_handler is not None:
                signal.signal(signal.SIGINT, old_handler)
            # What the session froze is the caller's again (a sweep worker runs many sessions).
            gc.unfreeze()
        self._status_line(force=True)
        wall = self.clock() - wall0
        return self.summary(wall, error)

    def summary(self, wall_s: float, error: str | None) -> dict:
        s = self.stats
        ran = self.board_t_s - getattr(self, "run_t0_s", self.board_t_s)
        counters = dict(getattr(self.transport, "counters", {}))
        out = {
            "scenario": self.scenario.name,
            "ok": error is None,
            "error": error,
            "stop_reason": self.stop_reason if error is None else error,
            "board_firmware": self.firmware_version(),
            "simulated_s": round(self.board_t_s, 4),
            "run_s": round(ran, 4),
            "wall_s": round(wall_s, 3),
            "realtime_factor": round(self.board_t_s / wall_s, 3) if wall_s > 0 else None,
            "cycles": s.cycles,
            "rate_hz": round(s.cycles / self.board_t_s, 1) if self.board_t_s > 0 else 0.0,
            "target_rate_hz": self.scenario.session.rate_hz,
            "compute": s.percentiles(),
            "deadline_misses": s.deadline_misses,
            "missed_telemetry": s.missed_telemetry,
            "out_of_order_telemetry": s.out_of_order,
            "duplicate_telemetry": s.duplicate_telemetry,
            "telemetry_resyncs": s.resyncs,
            "contact_fraction": round(s.contact_cycles / s.cycles, 3) if s.cycles else 0.0,
            "mean_k_target_n_per_mm": (s.k_target_sum / s.k_samples) if s.k_samples else None,
            "mean_k_realized_n_per_mm": (s.k_realized_sum / s.k_samples) if s.k_samples else None,
            "frames": counters,
            "faults": self.faults,
        }
        return out
