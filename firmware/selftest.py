# Firmware self-test: runs the real Board against the tiny built-in stub plant (palp_fw.stub)
# on a board (`mpremote run selftest.py`), under any MicroPython, and under CPython.
#
# For each configuration (servo valve on CAN FD, regulator on classic CAN): arm, hold, step every
# link's reference by +3 mm, check that the links settle within 0.2 mm; then a force step in
# FORCE mode settles within 2 %; then stop the set-points and check that the watchdog has put the
# board in its safe state within 20 ms.
#
# Set-points reach the board as CAN frames through the stub port's receive queue, packed as the
# host packs them (one SETPOINT6, or six zero-truncated SETPOINT_LINK), so the timed tick is the
# whole tick a board runs: frames in, decode, control, safety, encode, telemetry frames out.
# Every tick must apply the set-point sent for it and send its telemetry.
#
# Steady-state ticks run under micropython.heap_lock() and with gc.mem_alloc() around them, so
# any allocation in the tick fails the test. Under CPython (where every int allocates) the
# figure is the memory retained over the steady window, measured with tracemalloc.
#
# Last line: "selftest: PASS ticks=N us_per_tick=X alloc_bytes=Y" or "selftest: FAIL <reason>".

import sys

try:
    import micropython

    MICROPYTHON = True
except ImportError:
    micropython = None
    MICROPYTHON = False

if not MICROPYTHON:
    import os

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import gc

from palp_fw import codec
from palp_fw.board import Board
from palp_fw.compat import ticks_diff, ticks_us
from palp_fw.control import MODE_FORCE, MODE_IDLE, MODE_POSITION
from palp_fw.stub import StubPlant, StubPort

TICK_HZ = 1000
_NO_SOFT = (0, 0, 0, 0, 0, 0)   # SETPOINT6's soft direction: none


class Result:
    def __init__(self):
        self.ok = True
        self.reason = ""
        self.ticks = 0
        self.tick_us_total = 0
        self.timed_ticks = 0
        self.alloc = 0

    def fail(self, reason):
        if self.ok:
            self.ok = False
            self.reason = reason


class Host:
    """The host's side of the stub CAN: packs set-points into frames (outside the timed tick)."""

    def __init__(self, port, fd, node=1):
        self.port = port
        self.fd = fd
        self.buf = bytearray(64)
        self.ref = [0] * 6
        self.vel = [0] * 6
        self.ff = [0] * 6
        self.id_sp6 = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, node)
        self.id_spl = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT_LINK, node)

    def send(self, seq, mode, ref, vel=0, ff=0):
        """One set-point for all links: ref in um (POSITION) or mN (FORCE)."""
        wire = ref + 32768 if mode == MODE_FORCE else ref   # FORCE references are offset binary
        buf = self.buf
        if self.fd:
            for i in range(6):
                self.ref[i] = wire
                self.vel[i] = vel // 10                      # 0.01 mm/s on the wire
                self.ff[i] = ff
            n = codec.pack_setpoint6(buf, 0, seq, self.ref, self.vel, self.ff, mode, 0, _NO_SOFT, 0, 0)
            self.port.inject(self.id_sp6, buf, codec.fd_len(n))
            return
        for i in range(6):
            n = codec.pack_setpoint_link(buf, 0, wire, vel // 10, ff, seq & 0xFF, i | (mode << 4))
            self.port.inject(self.id_spl, buf, n)


def _send(host, seq, mode, ref, vel, ff):
    host.send(seq, mode, ref, vel, ff)


def _tick(board, plant, port, res, measure, seq=-1):
    """One lockstep tick; `measure` wraps board.tick() in the allocation checks. With seq >= 0
    the tick must apply set-point seq (it came in as CAN frames) and send telemetry."""
    tx0 = port.tx_count
    if measure and MICROPYTHON:
        m0 = gc.mem_alloc()
        t0 = ticks_us()
        micropython.heap_lock()
        try:
            board.tick()
        except MemoryError:
            micropython.heap_unlock()
            res.fail("tick allocated (MemoryError under heap_lock) at tick %d" % res.ticks)
            raise
        micropython.heap_unlock()
        t1 = ticks_us()
        res.alloc += gc.mem_alloc() - m0
    else:
        t0 = ticks_us()
        board.tick()
        t1 = ticks_us()
    res.tick_us_total += ticks_diff(t1, t0)
    res.timed_ticks += 1
    res.ticks += 1
    if board.internal_errors:
        # the tick's guard catches everything, MemoryError under heap_lock included
        res.fail("tick %d raised: PALP_FAULT_INTERNAL value 0x%x (exception kind 1 is MemoryError: "
                 "the tick allocated)" % (res.ticks, board.internal_last))
    if port.tx_count == tx0:
        res.fail("tick %d sent no telemetry" % res.ticks)
    if seq >= 0 and (board.applied_seq & 0xFF) != (seq & 0xFF):
        res.fail("tick %d applied set-point %d, not %d (status 0x%x, rejected %d)"
                 % (res.ticks, board.applied_seq, seq, board.status(), board.sp_rejected))
    plant.step(1.0 / TICK_HZ)
    port.advance()


def run_config(valve, fd, res, step_ticks):
    plant = StubPlant(valve)
    port = StubPort(plant, TICK_HZ)
    board = Board(port, node=1, tick_hz=TICK_HZ, fd=fd)
    host = Host(port, fd)
    if valve == "regulator":
        board.set_param("valve_type", 1.0)
    seq = 0
    if board.arm() != 0:
        res.fail("%s: arm refused, status 0x%x" % (valve, board.status()))
        return
    start = board.ctl.pos_um[0]
    target = start + 3000
    # warm-up (first calls may allocate: caches, interned names), then the measured window
    for k in range(step_ticks):
        seq = (seq + 1) & 0xFFFF
        _send(host, seq, MODE_POSITION, start if k < 100 else target, 0, 0)
        _tick(board, plant, port, res, k >= 50, seq)
    if board.safety.latched:
        res.fail("%s: fault latched during the position step: 0x%x" % (valve, board.safety.latched))
        return
    for i in range(6):
        err = board.ctl.pos_um[i] - target
        if err > 200 or err < -200:
            res.fail("%s: link %d at %d um, target %d um" % (valve, i, board.ctl.pos_um[i], target))
            return
    # force step on clamped rods (a calibration fixture): +0.5 N above the holding force,
    # settles within 2 %
    plant.rods_clamped = True
    f0 = board.ctl.force_mn[0]
    fset = f0 + 500
    for _k in range(step_ticks // 2):
        seq = (seq + 1) & 0xFFFF
        _send(host, seq, MODE_FORCE, fset, 0, 0)
        _tick(board, plant, port, res, True, seq)
    if board.safety.latched:
        res.fail("%s: fault latched during the force step: 0x%x" % (valve, board.safety.latched))
        return
    ferr = board.ctl.force_mn[0] - fset
    if ferr > 10 or ferr < -10:
        res.fail("%s: force %d mN, set-point %d mN (> 2 %%)" % (valve, board.ctl.force_mn[0], fset))
        return
    # watchdog: stop sending; the safe state must come within 20 ticks (20 ms)
    k = 0
    for k in range(25):  # noqa: B007  (k is the trip time)
        _tick(board, plant, port, res, True)
        if board.mode == MODE_IDLE:
            break
    if board.mode != MODE_IDLE or not board.safety.latched:
        res.fail("%s: watchdog did not trip within 20 ms" % valve)
        return
    if k + 1 > 20:
        res.fail("%s: watchdog tripped after %d ms" % (valve, k + 1))


def run(step_ticks=400):
    res = Result()
    try:
        for valve, fd in (("servo", True), ("regulator", False)):
            run_config(valve, fd, res, step_ticks)
            if not res.ok:
                break
    except MemoryError:
        pass
    except Exception as exc:  # a selftest reports, it does not crash
        res.fail("%s: %s" % (type(exc).__name__, exc))
    if res.ok and not MICROPYTHON:
        res.alloc = _cpython_retained()
    return res


def _cpython_retained():
    """Bytes retained by steady-state ticks under CPython: tracemalloc, counting only memory
    allocated from firmware source lines, over a window that follows a warm-up and a first
    window (in which counters leave CPython's small-int cache)."""
    import os
    import tracemalloc

    plant = StubPlant("servo")
    port = StubPort(plant, TICK_HZ)
    board = Board(port)
    host = Host(port, True)
    board.arm()
    here = os.path.dirname(os.path.abspath(__file__))
    only_fw = [tracemalloc.Filter(True, os.path.join(here, "*"))]
    seq = 0
    tracemalloc.start()
    growth = 0
    for window in range(3):  # one second each: every window holds one heartbeat
        gc.collect()
        before = tracemalloc.take_snapshot().filter_traces(only_fw)
        for _k in range(TICK_HZ):
            seq = (seq + 1) & 0xFFFF
            _send(host, seq, MODE_POSITION, 25000, 0, 0)
            board.tick()
        gc.collect()
        after = tracemalloc.take_snapshot().filter_traces(only_fw)
        if window == 2:
            growth = sum(st.size_diff for st in after.compare_to(before, "lineno"))
    tracemalloc.stop()
    return max(0, growth)


def main():
    res = run()
    if res.ok and res.alloc != 0:
        res.fail("steady state allocated %d bytes" % res.alloc)
    if res.ok:
        us = res.tick_us_total / res.timed_ticks if res.timed_ticks else 0.0
        print("selftest: PASS ticks=%d us_per_tick=%.1f alloc_bytes=%d" % (res.ticks, us, res.alloc))
    else:
        print("selftest: FAIL %s" % res.reason)
    return res.ok


if __name__ == "__main__":
    main()
