# Frame fuzzer for Board.tick, MicroPython-compatible: the same code runs under CPython (the
# tests' slice, benchmarks/bench_fuzz.py's million frames) and under the WebAssembly MicroPython
# the tests use (mp_runner.mjs, with this file written to /lib/fw_fuzz.py).
#
# A board at rest mid-stroke on a port whose CAN receive queue the fuzzer fills. Each tick gets
# 0..8 frames drawn from:
#   random      any id (ours, another node's, any 29-bit value), any length 0..64, random bytes
#   realtime    golden payloads (protocol/vectors/golden.json) and fresh set-points (SETPOINT6
#               with no soft direction, a unit one, one just off unit or any 6 int16), bit-flipped,
#               cut, extended with zeros or garbage, sent on the set-point ids (and others)
#   control     MAVLink 2 packets with a valid CRC (and a valid signature when the board has a
#               key) around hostile payloads: NaN/inf/subnormal floats, non-ASCII, empty and
#               unterminated names, unknown commands and indices, truncated payloads; golden
#               packets too. Segmented as the host would, then segments dropped, duplicated,
#               swapped, interleaved with a second transfer, corrupted or cut.
#   valid       host-shaped set-points, and CLEAR_FAULT + ARM when the board is not armed, so
#               the fuzzed frames also meet an armed board running every mode
# The board is rebuilt every `ticks_per_board` ticks in another configuration (FD or classic,
# with or without a signing key, servo valve or regulator, telemetry every 1 or 5 ticks).
#
# Counted: frames delivered, ticks, exceptions escaping Board.tick (`escaped`), exceptions the
# tick's guard caught (`caught`: a decoder that raised instead of refusing), invariant
# violations (a valve command outside 0..4095, an applied reference outside the soft limits,
# a soft direction in force that is neither zero nor a unit vector), and ticks slower than
# `hang_us` (`hangs`). A healthy firmware has all four at 0.

import struct

from palp_fw import codec, mavlink
from palp_fw import layout as L
from palp_fw.board import Board
from palp_fw.control import MODE_FORCE, MODE_IDLE, MODE_POSITION
from palp_fw.params import TABLE

try:
    from time import ticks_diff, ticks_us
except ImportError:  # CPython
    from palp_fw.compat import ticks_diff, ticks_us

KEY = bytes(range(32))  # the golden vectors' signing key: their signed packets verify
NODE = 1

# float bit patterns a decoder must survive
_F_NAN = 0x7FC00000
_FLOAT_BITS = (0x7FC00000, 0xFFC00000, 0x7F800001, 0x7F800000, 0xFF800000, 0x80000000, 0x00000001,
               0x7F7FFFFF, 0xFF7FFFFF, 0x00800000)
_FLOAT_VALUES = (0.0, 1.0, 2.0, 3.0, 4.0, -1.0, 1.5, 0.5, 255.0, 65535.0, 1e9, -1e9, 0.02, 25.0)
_NAMES = (b"x_kp_n_mm", b"wd_timeout_s", b"soft_margin_mm", b"stroke_mm", b"hb_rate_hz", b"valve_type",
          b"p_max_kpa", b"overrun_max", b"f_rate_n_s_cnt", b"x_vtau_s", b"safe_state", b"sup_time_s",
          b"\xff\xfe\x80", b"x_kp_\xc3\xa9", b"abcdefghijklmnop", b"x_kp_n_mm\x00junk", b"", b" ", b"\x01\x02",
          b"enc_mm_per_cnt", b"area1_mm2", b"reg_kpa_per_cnt", b"rail_ticks", b"stuck_ticks")
_CONFIGS = (  # fd, key, valve_type, telemetry_every
    (True, None, 0, 1),
    (False, None, 0, 5),
    (True, KEY, 1, 1),
    (False, KEY, 0, 1),
    (True, None, 1, 5),
    (False, None, 1, 1),
)


# SETPOINT6 soft directions: unit vectors in Q14 (squared norms within 0.01 % of 2**28)
_SOFT_DIRS = ((16384, 0, 0, 0, 0, 0), (0, 0, -16384, 0, 0, 0), (6689, 6689, 6689, 6689, 6689, 6689),
              (11585, -11585, 0, 0, 0, 0), (9459, 0, 9459, 0, -9459, 0), (8192, -8192, 8192, -8192, 0, 0),
              (0, 0, 0, 0, 0, -16384))
_SOFT_LO = (1 << 28) - (1 << 28) // 100   # what the board takes: zero or within 1 % of 2**28
_SOFT_HI = (1 << 28) + (1 << 28) // 100


# the message types an id of ours may carry: 0 (control plane) and the dialect's ids
_FUZZ_TYPES = (0, codec.MSG_ID_SETPOINT6, codec.MSG_ID_TELEMETRY6, codec.MSG_ID_SETPOINT_LINK,
               codec.MSG_ID_TELEMETRY_LINK, codec.MSG_ID_BOARD_STATUS, codec.MSG_ID_WRENCH_FORCE,
               codec.MSG_ID_PALP_HEARTBEAT)


class Rng:
    """xorshift32: the same stream under CPython and MicroPython for one seed."""

    def __init__(self, seed):
        self.s = (seed * 2654435761 + 1) & 0xFFFFFFFF or 1

    def u32(self):
        s = self.s
        s ^= (s << 13) & 0xFFFFFFFF
        s ^= s >> 17
        s ^= (s << 5) & 0xFFFFFFFF
        self.s = s
        return s

    def below(self, n):
        return self.u32() % n

    def pick(self, seq):
        return seq[self.u32() % len(seq)]

    def chance(self, one_in):
        return self.u32() % one_in == 0

    def fill(self, buf, a, b):
        for k in range(a, b):
            buf[k] = self.u32() & 0xFF


class FuzzPort:
    """HAL port at rest mid-stroke; CAN receive queue filled by the fuzzer; TX counted."""

    name = "fuzz"
    board_name = b"fuzz"

    def __init__(self, rng):
        self.rng = rng
        self.q_id = []
        self.q_data = []
        self.q_head = 0
        self.t = 0
        self.frames = 0
        self.sent = 0
        self.tx_full = False

    def queue(self, can_id, data):
        self.q_id.append(can_id)
        self.q_data.append(data)

    def pending(self):
        return len(self.q_id) - self.q_head

    def read_encoders(self, buf):
        for i in range(6):
            buf[i] = 2500

    def read_pressures(self, buf):
        for i in range(12):
            buf[i] = 1200 + (i & 3)

    def read_ft(self, buf):
        return False

    def write_valves(self, buf):
        pass

    def can_send(self, can_id, data, length, fd):
        if self.tx_full:
            return False
        self.sent += 1
        return True

    def can_recv(self, buf):
        if self.q_head >= len(self.q_id):
            if self.q_head:
                self.q_id = []
                self.q_data = []
                self.q_head = 0
            return None
        j = self.q_head
        self.q_head += 1
        data = self.q_data[j]
        n = len(data)
        if n > len(buf):
            n = len(buf)
        for k in range(n):
            buf[k] = data[k]
        self.frames += 1
        return [self.q_id[j], n]

    def ticks_us(self):
        return self.t

    def advance(self):
        self.t = (self.t + 1000) & 0x3FFFFFFF


def _hex(s):
    out = bytearray(len(s) // 2)
    for k in range(len(out)):
        out[k] = int(s[2 * k:2 * k + 2], 16)
    return bytes(out)


class Fuzzer:
    def __init__(self, seed=1, golden=None, ticks_per_board=3000, hang_us=200000):
        self.rng = Rng(seed)
        self.ticks_per_board = ticks_per_board
        self.hang_us = hang_us
        self.cmds = sorted(getattr(codec, n) for n in dir(codec) if n.startswith("PALP_CMD_"))
        self.msgids = sorted(codec.CRC_EXTRA)
        self.rt_payloads = []    # (msgid, payload bytes)
        self.packets = []        # full MAVLink packets (golden, signed and unsigned)
        if golden is not None:
            for v in golden["vectors"]:
                mid = int(v["id"])
                if mid in codec.RT_CLASS:
                    self.rt_payloads.append((mid, _hex(v["payload_hex"])))
                self.packets.append(_hex(v["packet_hex"]))
                self.packets.append(_hex(v["signed_packet_hex"]))
        self.payload = bytearray(255)
        self.frame = bytearray(64)
        self.counts = {"frames": 0, "ticks": 0, "boards": 0, "escaped": 0, "caught": 0, "violations": 0,
                       "hangs": 0, "max_tick_us": 0, "applied": 0, "armed_ticks": 0, "soft_ticks": 0, "faults": 0,
                       "rx_errors": 0, "sp_rejected": 0, "ctrl_packets": 0}
        self.first_problem = None
        self.cfg = 0
        self._new_board()

    # ------------------------------------------------------------------ boards
    def _new_board(self):
        if self.counts["boards"]:
            self._tally()
        fd, key, valve, every = _CONFIGS[self.cfg % len(_CONFIGS)]
        self.cfg += 1
        self.counts["boards"] += 1
        self.port = FuzzPort(self.rng)
        self.board = Board(self.port, node=NODE, tick_hz=1000, telemetry_every=every, fd=fd, secret_key=key)
        self.valve = valve
        self._base_params()
        self.fd = fd
        self.key = key
        self.packer = mavlink.Packer(255, 190)
        if key is not None and mavlink.hashlib is not None:
            self.packer.set_key(key, 0, 1000)
        self.seg = mavlink.Segmenter(fd)
        self.seg2 = mavlink.Segmenter(fd)
        self.seg2.tid = 17
        self.id_sp6 = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, NODE)
        self.id_spl = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT_LINK, NODE)
        self.id_down = codec.make_id(codec.CLASS_CTRL_DOWN, codec.CTRL_MSG_TYPE, NODE)
        self.sp_seq = 0
        self.board_ticks = 0
        self.seen_internal = 0

    def _base_params(self):
        """The configuration's parameters. Fuzzed PARAM_SETs change them (a p_max_kpa below the
        port's 146 kPa trips every ARM), so they are restored before each re-arm, as a host
        would load its parameter file."""
        b = self.board
        for i in range(b.params.count()):
            b.params.values[i] = float(TABLE[i][1])
        b.apply_params()
        if self.valve:
            b.set_param("valve_type", 1.0)
        b.set_param("sup_time_s", 10.0)   # the port's chambers never answer the valves
        b.set_param("stuck_ticks", 10000.0)

    def _tally(self):
        b = self.board
        c = self.counts
        c["faults"] += b.safety.faults_total
        c["rx_errors"] += b.rx_errors
        c["sp_rejected"] += b.sp_rejected

    # ------------------------------------------------------------------ frame makers
    def _ids(self):
        r = self.rng
        k = r.below(8)
        if k < 3:
            return (self.id_sp6, self.id_spl, self.id_down)[k]
        if k == 3:  # a real-time or control id of ours with another message type
            return codec.make_id(r.below(8), r.below(1 << 18), NODE)
        if k == 4:
            return codec.make_id(r.pick((1, 2, 5, 6)), r.pick(_FUZZ_TYPES), NODE)
        if k == 5:
            return codec.make_id(1, r.pick((codec.MSG_ID_SETPOINT6, codec.MSG_ID_SETPOINT_LINK)), r.below(256))
        return r.u32() & (0x1FFFFFFF if r.below(4) else 0xFFFFFFFF)

    def random_frame(self):
        r = self.rng
        n = r.below(65)
        d = bytearray(n)
        r.fill(d, 0, n)
        self.port.queue(self._ids(), bytes(d))

    def _mutate(self, data, limit=64):
        r = self.rng
        b = bytearray(data)
        for _ in range(r.below(4)):
            if b:
                b[r.below(len(b))] ^= 1 + r.below(255)
        k = r.below(6)
        if k == 0 and b:
            b = b[:r.below(len(b) + 1)]
        elif k == 1:
            b = b + bytes(r.below(24))                    # zero padding: legal
        elif k == 2:
            extra = bytearray(1 + r.below(8))
            r.fill(extra, 0, len(extra))
            b = b + extra                                 # garbage padding: refused
        return bytes(b[:limit])

    def realtime_frame(self):
        r = self.rng
        if self.rt_payloads and r.below(2):
            mid, payload = r.pick(self.rt_payloads)
        else:
            mid = r.pick((codec.MSG_ID_SETPOINT6, codec.MSG_ID_SETPOINT_LINK))
            payload = self._setpoint_payload(mid, r.below(4), r.below(6))
        cid = codec.make_id(codec.CLASS_SETPOINT, mid, NODE) if r.below(4) else self._ids()
        self.port.queue(cid, self._mutate(payload) if r.below(4) else payload)

    def _soft(self, hostile):
        """A SETPOINT6 soft direction and its gains: none, a unit vector; `hostile`: also one
        component off by up to 1,000 (about 6 %) or any 6 int16."""
        r = self.rng
        k = r.below(5 if hostile else 3)
        if k == 0:
            return [0] * 6, 0, 0
        u = list(r.pick(_SOFT_DIRS))
        if k == 3:
            u[r.below(6)] += r.below(2001) - 1000
        elif k == 4:
            u = [r.below(65536) - 32768 for _ in range(6)]
        return u, r.below(65536) if r.chance(4) else r.below(2000), r.below(65536) if r.chance(4) else r.below(200)

    def _setpoint_payload(self, mid, mode, link):
        r = self.rng
        b = bytearray(56)
        self.sp_seq = (self.sp_seq + 1) & 0xFFFF
        if mid == codec.MSG_ID_SETPOINT6:
            ref = [r.below(65536) if r.chance(8) else 20000 + r.below(10000) for _ in range(6)]
            vel = [r.below(65536) - 32768 if r.chance(8) else r.below(2001) - 1000 for _ in range(6)]
            ff = [r.below(65536) - 32768 if r.chance(8) else r.below(2001) - 1000 for _ in range(6)]
            u, ks, ds = self._soft(True)
            n = codec.pack_setpoint6(b, 0, self.sp_seq, ref, vel, ff, mode, r.below(4) if r.chance(4) else 0,
                                     u, ks, ds)
        else:
            ref = r.below(65536) if r.chance(8) else 20000 + r.below(10000)
            n = codec.pack_setpoint_link(b, 0, ref, r.below(2001) - 1000, r.below(2001) - 1000,
                                         self.sp_seq & 0xFF, link | (mode << 4))
        return bytes(b[:n])

    def valid_setpoint(self):
        """A host-shaped set-point (every mode), as palp_protocol.frames would send it."""
        r = self.rng
        mode = r.below(4)
        self.sp_seq = (self.sp_seq + 1) & 0xFFFF
        ref = [20000 + r.below(10000) for _ in range(6)] if mode != MODE_FORCE else [32768 + r.below(2001) - 1000 for _ in range(6)]
        if mode == MODE_IDLE and r.below(2):
            ref = [0] * 6
        b = bytearray(56)
        if self.fd:
            u, ks, ds = self._soft(False)
            n = codec.pack_setpoint6(b, 0, self.sp_seq, ref, [0] * 6, [0] * 6, mode, 0, u, ks, ds)
            self.port.queue(self.id_sp6, bytes(b[:n]) + bytes(codec.fd_len(n) - n))
            return
        for i in range(6):
            n = codec.pack_setpoint_link(b, 0, ref[i], 0, 0, self.sp_seq & 0xFF, i | (mode << 4))
            self.port.queue(self.id_spl, bytes(b[:n]))

    # ------------------------------------------------------------------ control plane
    def _f32(self, at):
        r = self.rng
        k = r.below(3)
        if k == 0:
            struct.pack_into("<I", self.payload, at, r.pick(_FLOAT_BITS))
        elif k == 1:
            struct.pack_into("<f", self.payload, at, r.pick(_FLOAT_VALUES))
        else:
            struct.pack_into("<I", self.payload, at, r.u32())

    def _name(self, at):
        r = self.rng
        p = self.payload
        for k in range(16):
            p[at + k] = 0
        if r.chance(6):
            r.fill(p, at, at + 16)
            return
        nm = r.pick(_NAMES)
        for k in range(min(16, len(nm))):
            p[at + k] = nm[k]

    def _hostile_payload(self):
        """A down-link message with hostile field values; returns (msgid, plen)."""
        r = self.rng
        p = self.payload
        mid = r.pick((codec.MSG_ID_PALP_COMMAND, codec.MSG_ID_PALP_COMMAND, codec.MSG_ID_PALP_PARAM_REQUEST,
                      codec.MSG_ID_PALP_PARAM_SET, codec.MSG_ID_PALP_PARAM_SET, codec.MSG_ID_PALP_SETUP_SIGNING))
        if r.chance(5):
            mid = r.pick(self.msgids)       # any message of the dialect, random payload
        n = codec.MSG_LEN[mid]
        r.fill(p, 0, n)
        if mid == codec.MSG_ID_PALP_COMMAND:
            for k in range(4):
                self._f32(4 * k)
            cmd = r.pick(self.cmds) if r.below(4) else r.below(65536)
            p[16] = cmd & 0xFF
            p[17] = cmd >> 8
        elif mid == codec.MSG_ID_PALP_PARAM_REQUEST:
            idx = r.pick((-2, -1, -1, -3, 0, 5, 38, 39, 40, 32767, -32768)) if r.below(4) else r.below(65536) - 32768
            struct.pack_into("<h", p, 0, idx)
            self._name(2)
        elif mid == codec.MSG_ID_PALP_PARAM_SET:
            self._f32(0)
            self._name(4)
        elif mid == codec.MSG_ID_PALP_SETUP_SIGNING and r.below(2):
            for k in range(8, 40):
                p[k] = 0 if r.below(2) else p[k]
        if r.chance(3):                      # MAVLink 2 zero truncation, or a shorter payload
            while n > 1 and p[n - 1] == 0:
                n -= 1
            if r.chance(3):
                n = 1 + r.below(n)
        return mid, n

    def _packet(self):
        """bytes of one packet: golden (maybe mutated) or a hostile payload with a valid CRC."""
        r = self.rng
        if self.packets and r.chance(4):
            pkt = r.pick(self.packets)
            return self._mutate(pkt, 300) if r.below(2) else pkt
        mid, n = self._hostile_payload()
        pk = self.packer
        buf = pk.buf
        for k in range(n):
            buf[mavlink.HEADER_LEN + k] = self.payload[k]
        if self.key is not None and r.chance(5):
            pk.key = None                   # an unsigned one to a keyed board
            total = pk.finish(mid, n)
            pk.key = self.key
        else:
            total = pk.finish(mid, n)
        if total < 0:
            return b"\xfd"
        pkt = bytes(buf[:total])
        if r.chance(16):
            pkt = self._mutate(pkt, 300)    # CRC now (almost surely) wrong
        return pkt

    def _segments(self, seg, pkt):
        seg.start(pkt, len(pkt))
        out = []
        f = self.frame
        while True:
            k = seg.next(f)
            if k == 0:
                return out
            out.append(bytes(f[:k]))

    def control_transfer(self):
        r = self.rng
        self.counts["ctrl_packets"] += 1
        segs = self._segments(self.seg, self._packet())
        op = r.below(10)
        if op == 0 and segs:
            segs.pop(r.below(len(segs)))                      # dropped
        elif op == 1 and segs:
            j = r.below(len(segs))
            segs.insert(j, segs[j])                            # duplicated
        elif op == 2 and len(segs) > 1:
            j = r.below(len(segs) - 1)
            segs[j], segs[j + 1] = segs[j + 1], segs[j]       # reordered
        elif op == 3:
            other = self._segments(self.seg2, self._packet())  # interleaved with a second transfer
            mixed = []
            while segs or other:
                src = segs if (segs and (not other or r.below(2))) else other
                mixed.append(src.pop(0))
            segs = mixed
        elif op == 4 and segs:
            j = r.below(len(segs))
            segs[j] = self._mutate(segs[j])                    # corrupted or cut
        for s in segs:
            self.port.queue(self.id_down if r.below(16) else self._ids(), s)

    def _sync_key(self):
        """Follow the board's key: fuzzed PALP_SETUP_SIGNING frames provision, replace and
        remove it (as the protocol allows), and the fuzzer must still be able to arm it."""
        parser = self.board.comms.parser
        self.key = parser.key
        pk = self.packer
        pk.key = None
        if self.key is not None and mavlink.hashlib is not None:
            pk.set_key(self.key, 0, parser.newest_timestamp() + 1)

    def _command(self, cmd):
        """A valid PALP_COMMAND (signed when the board has a key)."""
        self._sync_key()
        pk = self.packer
        n = codec.pack_palp_command(pk.buf, pk.payload_off, 0.0, 0.0, 0.0, 0.0, cmd, self.rng.below(256),
                                    codec.PROTOCOL_VERSION, codec.SCHEMA_HASH)
        total = pk.finish(codec.MSG_ID_PALP_COMMAND, n)
        for s in self._segments(self.seg, bytes(pk.buf[:total])):
            self.port.queue(self.id_down, s)

    # ------------------------------------------------------------------ the run
    def tick_once(self):
        r = self.rng
        b = self.board
        port = self.port
        if not b.armed and self.board_ticks % 25 == 20:
            port.q_id = []                  # the host starts over: the frames still queued are lost
            port.q_data = []
            port.q_head = 0
            self._base_params()
            self._command(codec.PALP_CMD_CLEAR_FAULT)
            self._command(codec.PALP_CMD_ARM)
        elif port.pending() < 24:
            for _ in range(r.below(9)):
                k = r.below(16)
                if k < 5:
                    self.valid_setpoint()
                elif k < 8:
                    self.random_frame()
                elif k < 12:
                    self.realtime_frame()
                else:
                    self.control_transfer()
        port.tx_full = r.chance(64)
        seq0 = b.applied_seq
        f0 = port.frames
        t0 = ticks_us()
        try:
            b.tick()
        except Exception as exc:  # noqa: BLE001  (the count this fuzzer exists for)
            self.counts["escaped"] += 1
            self._problem("escaped: %r" % (exc,))
        dt = ticks_diff(ticks_us(), t0)
        port.advance()
        c = self.counts
        c["frames"] += port.frames - f0
        c["ticks"] += 1
        if dt > c["max_tick_us"]:
            c["max_tick_us"] = dt
        if dt > self.hang_us:
            c["hangs"] += 1
            self._problem("tick took %d us" % dt)
        if b.internal_errors != self.seen_internal:
            c["caught"] += (b.internal_errors - self.seen_internal) & 0x3FFFFFFF
            self.seen_internal = b.internal_errors
            self._problem("caught in the tick: code 0x%x" % b.internal_last)
        if b.armed:
            c["armed_ticks"] += 1
            if b.mode == MODE_POSITION and b.ctl.st[L.C_SON]:
                c["soft_ticks"] += 1         # the loops ran soft along a direction
        for d in b.ctl.dac:
            if d < 0 or d > 4095:
                c["violations"] += 1
                self._problem("valve command %d" % d)
                break
        st = b.ctl.st
        n2 = 0
        for i in range(6):
            n2 += st[L.C_SDIR + i] * st[L.C_SDIR + i]
        if (n2 != 0) != (st[L.C_SON] != 0) or (n2 and not _SOFT_LO <= n2 <= _SOFT_HI):
            c["violations"] += 1
            self._problem("soft direction %r in force (on %d)" % (list(b.ctl.soft_dir), st[L.C_SON]))
        if b.applied_seq != seq0 and b.req_mode != MODE_FORCE:
            c["applied"] += 1
            lo = b.ctl.soft_lo_um
            hi = b.ctl.soft_hi_um
            for x in b.ctl.ref_um:
                if x < lo or x > hi:
                    c["violations"] += 1
                    self._problem("reference %d um outside %d..%d" % (x, lo, hi))
                    break
        self.board_ticks += 1
        if self.board_ticks >= self.ticks_per_board:
            self._new_board()

    def _problem(self, text):
        if self.first_problem is None:
            self.first_problem = "tick %d board %d: %s" % (self.counts["ticks"], self.counts["boards"], text)

    def run(self, frames):
        while self.counts["frames"] < frames:
            self.tick_once()
        self._tally()
        return self.counts


def report(counts, first_problem):
    """One line of counts (what bench_fuzz and the tests parse)."""
    keys = ("frames", "ticks", "boards", "escaped", "caught", "violations", "hangs", "max_tick_us", "applied",
            "armed_ticks", "soft_ticks", "ctrl_packets", "faults", "rx_errors", "sp_rejected")
    line = "fuzz: " + " ".join("%s=%d" % (k, counts[k]) for k in keys)
    if first_problem:
        line += "\nfuzz-first-problem: " + first_problem
    return line
