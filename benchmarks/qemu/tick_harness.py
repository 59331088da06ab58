# Runs ON the qemu MicroPython (sent over the raw REPL by benchmarks/bench_firmware_qemu.py and
# tests/firmware/test_fw_qemu.py); palp_fw is frozen into the firmware. Under qemu -icount
# shift=0, time.ticks_us() advances 1 us per 1000 guest instructions, so every figure below is
# in instructions.
#
# Each measured tick: one SETPOINT6 packed by the "host" and injected into the stub port's CAN
# receive queue (not timed: that is the host and the bus), then Board.tick(), which receives and
# decodes it, applies it, runs safety and the loops and packs and sends one TELEMETRY6 (timed),
# then the board's clock advances. The plant does not step: the board holds the links where they
# rest, and no plant code runs between ticks (on a board nothing but an idle loop does; the
# stub plant's float code would allocate and evict the firmware's entries from MicroPython's
# map lookup cache, which moves a tick by tens of thousands of instructions). Three runs:
#
# 1. unlocked: Board.tick() timed alone, N ticks, heap unlocked, as the stm32 port runs it from
#           micropython.schedule. A bytecode function whose frame is over 11 words then takes
#           its frame from the heap (and frees it on return): that costs instructions, so
# 2. locked: the same ticks, each under micropython.heap_lock() (frames on the C stack) with
#           gc.mem_alloc() around it (the tick, the CAN receive and the telemetry send
#           included): instructions, bytes allocated, MemoryErrors.
# 3. parts (locked): each call the tick makes, timed alone with the tick's arguments (see
#           run_parts); "glue" is the locked whole less the parts.
#
# SOFT = 1: each SETPOINT6 carries a soft direction (issue 16: the 56-byte frame, DLC 64, its
# check, and the servo's soft branch); 0: none (the frame of 40 bytes or less, DLC 48).
#
# The host prepends N_TICKS, HEAP_TICKS, SPLIT_TICKS, VALVE and SOFT. Output: "R <key> <int>" lines,
# "W <text>" for warnings, "PARTNAMES a,b,..." and a last line "DONE".

import gc
import time
from array import array

import micropython

from palp_fw import codec
from palp_fw.board import Board
from palp_fw.control import MODE_POSITION
from palp_fw.stub import StubPlant, StubPort

ticks_us = time.ticks_us
ticks_diff = time.ticks_diff

if "N_TICKS" not in globals():  # run by hand: defaults
    N_TICKS = 400
    HEAP_TICKS = 1100
    SPLIT_TICKS = 400
    VALVE = "servo"
if "SOFT" not in globals():
    SOFT = 0


def R(key, value):
    print("R", key, int(value))


def median(a, n):
    s = sorted(a[i] for i in range(n))
    return s[n // 2] if n else 0


def robust_mean(a, n, med, half, scale=1):
    """Mean (times scale) of the samples within +-half of the median: drops heartbeat ticks and
    the 1000 us step-backs of this port's ticks_us, keeps the sub-us information that the
    phase of each tick against the 1 us clock carries."""
    t = 0
    k = 0
    for i in range(n):
        x = a[i]
        if med - half <= x <= med + half:
            t += x
            k += 1
    return (t * scale // k if k else 0), k


class Rig:
    def __init__(self, valve):
        self.plant = StubPlant(valve)
        self.port = StubPort(self.plant, 1000)
        self.board = Board(self.port, node=1, tick_hz=1000)
        if valve == "regulator":
            self.board.set_param("valve_type", 1.0)
        r = self.board.arm()
        if r != 0:
            print("W arm refused", r)
        self.sp_id = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, 1)
        self.t6_id = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_TELEMETRY6, 1)
        self.frame = bytearray(64)
        self.ref = array("i", [self.board.ctl.pos_um[i] for i in range(6)])
        self.zero = array("i", [0] * 6)
        # a unit vector in Q14 (all links), 0.1 N/mm and 0.001 N*s/mm along it; the links stay
        # where they are, so that the loops downstream of the servo see what they see without it
        # and the difference is the soft direction's own cost (its arithmetic has no branch
        # that depends on the error but its clamps)
        self.soft = array("i", [6689 if SOFT else 0] * 6)
        self.k_soft = 1000 if SOFT else 0
        self.d_soft = 100 if SOFT else 0
        self.seq = 0
        self.bad_sp = 0     # ticks whose SETPOINT6 was not applied
        self.bad_tlm = 0    # ticks that did not send exactly one TELEMETRY6 (heartbeats aside)

    def inject(self):
        """The host's set-point for the next tick, as one CAN FD frame (not timed)."""
        self.seq = (self.seq + 1) & 0xFFFF
        f = self.frame
        for i in range(64):
            f[i] = 0
        n = codec.pack_setpoint6(f, 0, self.seq, self.ref, self.zero, self.zero, MODE_POSITION, 0, self.soft,
                                 self.k_soft, self.d_soft)
        self.port.inject(self.sp_id, f, codec.fd_len(n))
        self.tx0 = self.port.tx_count

    def after(self):
        """Check the tick did the work it is timed for, then step the plant (not timed)."""
        b = self.board
        p = self.port
        if b.applied_seq != self.seq:
            self.bad_sp += 1
        if p.tx_count == self.tx0 or (p.tx_count == self.tx0 + 1 and p.tx_last_id != self.t6_id):
            self.bad_tlm += 1
        p.advance()   # the board's clock moves one tick; the plant holds still (see the top)


def warm(rig, n):
    for _ in range(n):
        rig.inject()
        rig.board.tick()
        rig.after()


def run_whole(n, locked):
    """N ticks timed one by one; `locked`: each under micropython.heap_lock(), with
    gc.mem_alloc() around it (bytes allocated, MemoryErrors)."""
    tag = "locked" if locked else "unlocked"
    rig = Rig(VALVE)
    warm(rig, 50)
    a = array("i", [0] * n)
    e = array("i", [0] * n)
    tick = rig.board.tick
    alloc = 0
    errors = 0
    first = -1
    gc.collect()
    for k in range(n):
        rig.inject()
        t0 = ticks_us()
        t1 = ticks_us()
        e[k] = ticks_diff(t1, t0)
        if locked:
            m0 = gc.mem_alloc()
            micropython.heap_lock()
            t0 = ticks_us()
            try:
                tick()
            except MemoryError:
                errors += 1
                if first < 0:
                    first = k
            t1 = ticks_us()
            micropython.heap_unlock()
            alloc += gc.mem_alloc() - m0
        else:
            t0 = ticks_us()
            tick()
            t1 = ticks_us()
        a[k] = ticks_diff(t1, t0)
        rig.after()
    med = median(a, n)
    mean, used = robust_mean(a, n, med, 1, 1000)
    # the empty window (two ticks_us calls) is below 1 us: its mean is the offset to remove. It is
    # filtered as the ticks are: one window that straddles a 1000 us step-back of ticks_us would
    # otherwise move the whole figure by 1000 * 1000 / n instructions (10,000 at n = 100, seen in CI)
    eo, _ = robust_mean(e, n, median(e, n), 1, 1000)
    R(tag + "_median_us", med)
    R(tag + "_instr", mean - eo)
    whole = mean - eo
    R(tag + "_used", used)
    R(tag + "_min_us", min(a))
    R(tag + "_max_us", max(a))
    R(tag + "_empty_window_instr", eo)
    R(tag + "_bad_setpoint", rig.bad_sp)
    R(tag + "_bad_telemetry", rig.bad_tlm)
    R(tag + "_latched", rig.board.safety.latched)
    if locked:
        R("heap_ticks", n)
        R("heap_alloc_bytes", alloc)
        R("heap_memory_errors", errors)
        R("heap_first_error_tick", first)
        gc.collect()
        R("heap_free_bytes", gc.mem_free())
        R("heap_used_bytes", gc.mem_alloc())
    return whole


# ---------------------------------------------------------------- split (each part alone)
# The tick's glue is native code (palp_fw/ticker_native.py), which calls the kernels and the
# port through module globals and attributes: wrapping those calls in timing closures would
# change what they cost. So each part is timed alone instead, with the arguments the tick
# passes, one call at a time under heap_lock, over n calls (the robust mean of the 1 us
# readings, less the empty window and the cost of calling an empty function, as the tick
# calls the part directly): "glue" is the locked whole tick less the sum of the parts.
PARTS = ("glue", "control", "setpoint", "comms", "safety", "hal")


def _nothing():
    pass


def timed(fn, n, before=None):
    """Mean instructions of one fn() call, n calls, each alone under heap_lock; `before()`
    runs untimed before each. Returns (instructions, MemoryErrors)."""
    a = array("i", [0] * n)
    e = array("i", [0] * n)
    errors = 0
    for k in range(n):
        if before is not None:
            before()
        micropython.heap_lock()
        t0 = ticks_us()
        t1 = ticks_us()
        t2 = ticks_us()
        try:
            fn()
        except MemoryError:
            errors += 1
        t3 = ticks_us()
        micropython.heap_unlock()
        e[k] = ticks_diff(t1, t0)
        a[k] = ticks_diff(t3, t2)
    med = median(a, n)
    mean, _k = robust_mean(a, n, med, 1, 1000)
    eo, _ = robust_mean(e, n, median(e, n), 1, 1000)  # as in the whole tick's figure
    return mean - eo, errors


def run_parts(n, whole):
    """The locked tick (`whole` instructions) by part; R part_<name>_instr lines."""
    rig = Rig(VALVE)
    warm(rig, 50)
    b = rig.board
    port = rig.port
    cm = b.comms
    k = b.k
    t = b.t
    c = b.ctl.st
    s = b.safety.st
    enc = b.enc
    pres = b.pres
    ft = b.ft
    dac = b.ctl.dac
    rx = cm.rx
    tx = cm.tx
    flags = 1 | b.regulator_flag
    id_t6 = cm.id_t6
    errors = 0
    call0, er = timed(_nothing, n)
    errors += er

    def inject():
        rig.inject()

    def staged():
        b.sp_staged = True

    def fed():
        s[78] = 0   # layout.S_WD: the watchdog count, as a set-point a tick leaves it

    # (function, before, part): the calls one tick makes, in its order, through the same
    # bound methods and module functions (Board.bind_port)
    calls = (
        (lambda f=b.hal_ticks_us: f(), None, 5),
        (lambda f=b.hal_read_encoders, enc=enc: f(enc), None, 5),
        (lambda f=b.hal_read_pressures, pres=pres: f(pres), None, 5),
        (lambda f=b.hal_read_ft, ft=ft: f(ft), None, 5),
        (lambda k=k, c=c, enc=enc, pres=pres: k.measure(c, enc, pres), None, 1),
        (lambda k=k, s=s, c=c, pres=pres: k.sensors(s, c, pres), None, 4),
        (lambda t=t, cm=cm: t.poll(cm), inject, 3),              # CAN receive + decode + stage
        (lambda f=cm.hal_recv, rx=rx: f(rx), inject, -5),  # ... of which HAL: a frame
        (lambda f=cm.hal_recv, rx=rx: f(rx), None, -5),    # ... and the empty FIFO
        (lambda t=t, b=b: t.apply_setpoint(b), staged, 2),
        (lambda k=k, s=s, c=c: k.armed_checks(s, c), fed, 4),
        (lambda k=k, c=c: k.run(c, MODE_POSITION), None, 1),
        (lambda k=k, s=s, c=c, pres=pres, flags=flags: k.after_checks(s, c, pres, flags), None, 4),
        (lambda f=b.hal_write_valves, dac=dac: f(dac), None, 5),
        (lambda t=t, cm=cm: t.send_telemetry(cm), None, 3),       # status, TELEMETRY6 pack + send
        (lambda f=cm.hal_send, tx=tx, id_t6=id_t6: f(id_t6, tx, 48, True), None, -5),  # ... of which HAL
    )
    per = [0] * len(PARTS)
    gc.collect()
    for fn, before, part in calls:
        x, er = timed(fn, n, before)
        errors += er
        x -= call0
        if part < 0:        # HAL inside a comms call: move it from comms to hal
            per[3] -= x
            per[-part] += x
        else:
            per[part] += x
    # the rig's queue holds the frames injected for can_recv alone: drain them
    while port.can_recv(rx) is not None:
        pass
    per[0] = whole - sum(per[1:])
    print("PARTNAMES " + ",".join(PARTS))
    for p in range(len(PARTS)):
        R("part_" + PARTS[p] + "_instr", per[p])
    R("split_sum_instr", sum(per))
    R("split_call_instr", call0)
    R("split_ticks", n)
    R("split_memory_errors", errors)


def which():
    b = Board(StubPort(StubPlant()), node=1)
    R("kernels_viper", b.k.NAME == "viper")                  # 1: the viper kernels ran
    R("ticker_native", b.t.__name__.endswith("_native"))     # 1: the native glue ran
    R("soft", SOFT)


def main():
    R("n_ticks", N_TICKS)
    which()
    run_whole(N_TICKS, False)
    if HEAP_TICKS:
        locked = run_whole(HEAP_TICKS, True)
        if SPLIT_TICKS:
            run_parts(SPLIT_TICKS, locked)
    print("DONE")


main()
