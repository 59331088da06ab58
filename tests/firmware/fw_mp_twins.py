# Runs under MicroPython (tests/firmware/test_fw_unix_port.py, on the unix port where the viper
# and native emitters are real): the chosen kernels and glue (palp_fw.kern.K, board.T: viper and
# native there) against the plain ones (palp_fw.kernels, palp_fw.ticker), side by side.
#
# 1. Ticks: two boards, one on each, on identical stub plants, fed the same CAN frames, run
#    for thousands of ticks through arming, POSITION, HOLD, FORCE and IDLE set-points, clamped
#    references, soft directions (unit vectors with gains up to their extremes, and refused
#    non-unit ones), sequence gaps, supply loss, a pressure sensor at its rail, an encoder jump, a
#    watchdog trip, CLEAR_FAULT and re-arming; servo valve on CAN FD and regulator on classic
#    CAN. After every tick every word of both boards' state arrays, their staged set-points,
#    fault latches and queues, and every byte sent must be equal.
# 2. Kernels alone: random inputs across the ranges the clamps allow, same outputs.
#
# Prints "twins <K.NAME> <T.__name__> ticks N kernel_calls M mismatches 0" on success.

import random

from palp_fw import board as bmod
from palp_fw import codec, kernels, ticker
from palp_fw import layout as L
from palp_fw.board import Board
from palp_fw.control import MODE_FORCE, MODE_HOLD, MODE_IDLE, MODE_POSITION
from palp_fw.kern import K
from palp_fw.stub import StubPlant, StubPort

T = bmod.T
bad = []


class PlainStub(StubPort):
    """The stub port with the plain copies (StubPort has the chosen module's)."""

    read_encoders = kernels.StubIO.read_encoders
    read_pressures = kernels.StubIO.read_pressures
    write_valves = kernels.StubIO.write_valves
    can_recv = kernels.StubIO.can_recv
    can_send = kernels.StubIO.can_send


def note(what):
    if len(bad) < 20:
        bad.append(what)


class Rig:
    def __init__(self, valve, fd, kern, tick):
        self.plant = StubPlant(valve)
        self.port = (PlainStub if kern is kernels else StubPort)(self.plant, 1000)
        self.sent = []
        port = self.port
        rig = self
        send = port.can_send

        def can_send(can_id, data, length, fdf):
            rig.sent.append((can_id, bytes(data[:length])))
            return send(can_id, data, length, fdf)

        port.can_send = can_send
        self.board = Board(port, node=1, fd=fd, telemetry_every=1 if fd else 5, kernels=kern, ticker=tick)
        if valve == "regulator":
            self.board.set_param("valve_type", 1.0)


def same(a, b, tick):
    ba = a.board
    bb = b.board
    for name, x, y in (("ctl", ba.ctl.st, bb.ctl.st), ("safety", ba.safety.st, bb.safety.st),
                       ("sp", ba.sp, bb.sp), ("enc", ba.enc, bb.enc), ("pres", ba.pres, bb.pres),
                       ("q_code", ba.safety.q_code, bb.safety.q_code),
                       ("q_value", ba.safety.q_value, bb.safety.q_value)):
        for i in range(len(x)):
            if x[i] != y[i]:
                note("tick %d %s[%d]: %d != %d" % (tick, name, i, x[i], y[i]))
                return False
    for attr in ("mode", "state", "armed", "applied_seq", "sp_staged", "sp_seq", "sp_late", "sp_missing",
                 "sp_out_of_order", "sp_superseded", "sp_clamped", "sp_rejected", "rx_errors", "tlm_seq",
                 "status_extra", "internal_errors", "uptime_ms"):
        if getattr(ba, attr) != getattr(bb, attr):
            note("tick %d board.%s: %r != %r" % (tick, attr, getattr(ba, attr), getattr(bb, attr)))
            return False
    if ba.safety.latched != bb.safety.latched or ba.safety.faults_total != bb.safety.faults_total:
        note("tick %d safety latch %d/%d != %d/%d" % (tick, ba.safety.latched, ba.safety.faults_total,
                                                      bb.safety.latched, bb.safety.faults_total))
        return False
    if (a.port.tx_count, a.port.tx_last_id, a.port.tx_last_len) != (b.port.tx_count, b.port.tx_last_id,
                                                                     b.port.tx_last_len):
        note("tick %d stub tx counters differ" % tick)
        return False
    if a.sent != b.sent:
        note("tick %d frames sent differ: %r != %r" % (tick, a.sent[-1:], b.sent[-1:]))
        return False
    return True


# soft directions, Q14 unit vectors (squared norms within 0.01 % of 2**28), and one that is not
DIRS = ((16384, 0, 0, 0, 0, 0), (6689, 6689, 6689, 6689, 6689, 6689), (11585, -11585, 0, 0, 0, 0),
        (-9459, 0, 9459, 0, -9459, 0), (8192, 8192, -8192, -8192, 0, 0), (0, 0, 0, 0, 0, -16384),
        (1638, -3277, 4915, -6554, 8192, -9830))
NOT_UNIT = (20000, 0, 0, 0, 0, 0)
NO_SOFT = (0, 0, 0, 0, 0, 0)


def soft_for(t):
    """The soft direction and gains of the set-point sent at tick t (none for a while in each
    cycle, the gains' extremes now and then, a refused direction now and then)."""
    if t % 2000 < 150:
        return NO_SOFT, 0, 0
    if t % 173 == 11:
        return NOT_UNIT, 5000, 100
    k = 65535 if t % 250 < 20 else (t * 37) % 20000
    d = 65535 if t % 310 < 20 else (t * 11) % 3000
    return DIRS[(t // 53) % len(DIRS)], k, d


def frames(fd, seq, mode, refs, vel, ff, soft=NO_SOFT, ks=0, ds=0):
    """The host's set-point as CAN frames (id, bytes, length)."""
    out = []
    buf = bytearray(64)
    if fd:
        n = codec.pack_setpoint6(buf, 0, seq, refs, vel, ff, mode, 0, soft, ks, ds)
        out.append((codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, 1), bytes(buf), codec.fd_len(n)))
        return out
    for i in range(6):
        for k in range(64):
            buf[k] = 0
        n = codec.pack_setpoint_link(buf, 0, refs[i], vel[i], ff[i], seq & 0xFF, i | (mode << 4))
        out.append((codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT_LINK, 1), bytes(buf), n))
    return out


def scenario(valve, fd, n_ticks):
    a = Rig(valve, fd, kernels, ticker)   # the plain modules
    b = Rig(valve, fd, K, T)              # what the port chose
    rigs = (a, b)
    seq = 0
    refs = [25000] * 6
    vel = [0] * 6
    ff = [0] * 6
    period = 1 if fd else 5
    for t in range(n_ticks):
        phase = t % 2000
        if t == 20 or t == 1300:
            for r in rigs:
                r.board.arm()
        if t == 1200:
            for r in rigs:
                r.board.clear_fault()
        mode = MODE_POSITION
        if 700 <= phase < 800:
            mode = MODE_HOLD
        elif 800 <= phase < 1000:
            mode = MODE_FORCE
        elif 1000 <= phase < 1030:
            mode = MODE_IDLE
        send = t % period == 0 and not (1100 <= phase < 1150)   # a stall: the watchdog trips
        if t % 97 == 13:
            send = False                                          # one lost set-point
        if send:
            seq = (seq + (2 if t % 151 == 7 else 1)) & 0xFFFF    # and a sequence gap now and then
            for i in range(6):
                w = ((t * (i + 3)) % 400) - 200
                if mode == MODE_FORCE:
                    refs[i] = 32768 - 1500 + 3 * w                 # mN + offset
                else:
                    refs[i] = 25000 + 15 * w + (30000 if t % 211 == 5 and i == 2 else 0)  # now and then clamped
                vel[i] = w
                ff[i] = -300 + w
            soft, ks, ds = soft_for(t) if fd else (NO_SOFT, 0, 0)
            for f in frames(fd, seq, mode, refs, vel, ff, soft, ks, ds):
                for r in rigs:
                    r.port.inject(f[0], f[1], f[2])
        if t == 400:
            for r in rigs:
                r.plant.supply_ok = False
        if t == 650:
            for r in rigs:
                r.plant.supply_ok = True
        for r in rigs:
            if 1500 <= t < 1540:
                r.plant.pres_counts[3] = 4095                      # a pressure sensor at its rail
            if t == 1600:
                r.plant.enc_counts[4] += 900                       # an encoder jump
            r.board.tick()
            r.plant.step(0.001)
            r.port.advance()
        if not same(a, b, t):
            return t
        a.sent.clear()
        b.sent.clear()
    return n_ticks


# ---------------------------------------------------------------- kernels alone
def rnd(lo, hi):
    return random.randint(lo, hi)


def kernel_calls(n):
    from array import array

    bd = Board(StubPort(StubPlant()), node=1, kernels=kernels, ticker=ticker)
    base_c = bd.ctl.st
    base_s = bd.safety.st
    calls = 0
    for it in range(n):
        c1 = array("i", base_c)
        s1 = array("i", base_s)
        for i in range(6):
            c1[L.C_POS + i] = rnd(-1000, 60000)
            c1[L.C_PREV + i] = rnd(-1000, 60000)
            c1[L.C_VEL + i] = rnd(-400000, 400000)
            c1[L.C_P1 + i] = rnd(-2000, 60000)
            c1[L.C_P2 + i] = rnd(-2000, 60000)
            c1[L.C_FM + i] = rnd(-40000, 40000)
            c1[L.C_REF + i] = rnd(-1000, 60000)
            c1[L.C_VFF + i] = rnd(-400000, 400000)
            c1[L.C_FFF + i] = rnd(-40000, 40000)
            c1[L.C_HOLD + i] = rnd(0, 50000)
            c1[L.C_XINT + i] = rnd(-c1[L.C_ILIM], c1[L.C_ILIM])
            c1[L.C_FINT + i] = rnd(-(c1[L.C_UMAX] << 16), c1[L.C_UMAX] << 16)
            c1[L.C_DAC + i] = rnd(0, 4095)
        u = DIRS[rnd(0, len(DIRS) - 1)] if rnd(0, 2) else NO_SOFT
        sgn = 1 if rnd(0, 1) else -1
        for i in range(6):
            c1[L.C_SDIR + i] = sgn * u[i]
        c1[L.C_SON] = 0 if u is NO_SOFT else 1
        c1[L.C_KS] = 65535 if rnd(0, 5) == 0 else rnd(0, 65535)
        c1[L.C_DS] = 65535 if rnd(0, 5) == 0 else rnd(0, 65535)
        c1[L.C_PRIMED] = it & 1
        c1[L.C_VALVE] = (it >> 1) & 1
        if c1[L.C_VALVE]:
            for i in range(6):
                c1[L.C_FINT + i] = rnd(-c1[L.C_RLIM], c1[L.C_RLIM])
        for i in range(78):
            s1[i] = rnd(0, 3) if i < 12 or 60 <= i < 66 else rnd(-1, 4095)
        s1[L.S_WD] = rnd(0, 40)
        enc = array("i", [rnd(0, 5000) for _ in range(6)])
        pres = array("i", [rnd(0, 4095) if rnd(0, 3) else 4095 for _ in range(12)])
        sp = array("i", [rnd(-40000, 70000) for _ in range(L.B_N)])
        rx = bytearray(rnd(0, 255) if k < 40 else (0 if rnd(0, 7) else 1) for k in range(64))
        kind = rnd(0, 3)                    # the soft direction: none, unit, random, near unit
        if kind:
            u = DIRS[rnd(0, len(DIRS) - 1)]
            for i in range(6):
                v = rnd(-32768, 32767) if kind == 2 else u[i] + (rnd(-200, 200) if kind == 3 and i == 0 else 0)
                rx[40 + 2 * i] = v & 0xFF
                rx[41 + 2 * i] = (v >> 8) & 0xFF
        h = (rnd(0, 0x3FFFFFFF), rnd(0, 0xFFFF), rnd(0, 0xFFFF), rnd(0, 0x1FFF), rnd(0, 3))
        w = array("i", [rnd(-32768, 32767) for _ in range(6)])
        mode = rnd(0, 3)
        flags = rnd(0, 3)
        n_rx = rnd(0, 66)
        out = []
        for mod in (kernels, K):
            c = array("i", c1)
            s = array("i", s1)
            spx = array("i", sp)
            rxx = bytearray(rx)
            tx = bytearray(64)
            r = [mod.measure(c, enc, pres), mod.sensors(s, c, pres), mod.armed_checks(s, c),
                 mod.run(c, mode), mod.after_checks(s, c, pres, flags), mod.apply_sp(c, spx, flags & 1),
                 mod.rx_setpoint6(rxx, n_rx, spx), mod.tlm6(tx, c, w, h[0], h[1], h[2], h[3], h[4])]
            out.append((r, list(c), list(s), list(spx), bytes(rxx), bytes(tx)))
            calls += 8
        if out[0] != out[1]:
            note("kernels differ at iteration %d (mode %d flags %d valve %d)" % (it, mode, flags, c1[L.C_VALVE]))
            for j, what in enumerate(("results", "ctl", "safety", "sp", "rx", "tx")):
                if out[0][j] != out[1][j]:
                    note("  first difference in " + what)
                    break
            return calls
    return calls


random.seed(13)
N = 2600
ticks = scenario("servo", True, N) + scenario("regulator", False, N)
calls = kernel_calls(1500)
print("twins", K.NAME, T.__name__, "ticks", ticks, "kernel_calls", calls, "mismatches", len(bad))
for x in bad:
    print("BAD", x)
