# The board's CAN side: real-time set-points in, telemetry out (FD: one frame each way; classic:
# per-link frames), and the control plane (MAVLink 2 packets segmented with a tail byte):
# heartbeat, version, parameters, commands with acks, fault reports, signing.
# protocol/README.md is the wire spec; palp_fw.codec (generated) and palp_fw.mavlink do the bytes.
#
# Every decoder here refuses bad input (a count, a result code) and never raises, whatever the
# frame holds: Board.tick's guard is for bugs, not for input. The real-time path, the heartbeat
# and fault reports allocate nothing. Control-plane requests (parameter names, floats,
# signatures) allocate a little; they are rare and never in steady state.

from array import array

from palp_fw import FIRMWARE_VERSION, codec, mavlink
from palp_fw import layout as L
from palp_fw import safety as sf
from palp_fw.compat import clamp, const
from palp_fw.control import MODE_FORCE, MODE_POSITION

_SMALL = const(0x3FFFFFFF)  # counters wrap here: small ints on 32-bit ports (no heap)
_MAX_RX_PER_TICK = const(24)
_FORCE_OFFSET = const(32768)
_N_CLASSIC_SP = const(6)

BOARD_NAME = b"palp"

FAULT_TEXT = (
    b"",
    b"watchdog: no valid set-point in time",
    b"chamber pressure above p_max_kpa",
    b"link left its soft position limits",
    b"sensor implausible: ADC rail/enc jump",
    b"supply pressure lost (chamber not filling)",
    b"tick overrun",
    b"CAN error",
    b"calibration failed",
    b"internal error",
)
_NO_TEXT = b""
_TIMESTAMP_LIMIT = 1 << 48    # MAVLink 2 signature timestamps are 48-bit
_INTERNAL_PREFIX = b"internal: "
_STEP_WATCHDOG_RESET = const(8)           # board.INTERNAL_WATCHDOG_RESET >> 8
_WATCHDOG_RESET_TEXT = b"watchdog reset (tick stopped)"
_FAULT_TEXT_LEN = const(40)   # PALP_FAULT.text is char[40]


class Comms:
    def __init__(self, board, secret_key=None):
        self.board = board
        self.k = board.k
        self.t = board.t
        self.port = board.port
        self.hal_recv = self.port.can_recv      # the tick's receive and send (Board.bind_port)
        self.hal_send = self.port.can_send
        self.node = board.node
        self.fd = board.fd
        self.rx = bytearray(64)
        self.tx = bytearray(64)
        self.vals = [0] * 40                     # unpack target, large enough for any message
        self.t_link = array("i", [0] * 6)
        self.t_p1 = array("i", [0] * 6)
        self.t_p2 = array("i", [0] * 6)
        self.t_wrench = array("i", [0] * 6)
        self.wrench3 = array("i", [0] * 3)
        self.fault = array("i", [0] * 3)
        self.fault_text = bytearray(_FAULT_TEXT_LEN)  # PALP_FAULT.text of an internal fault
        # classic set-point assembly: six SETPOINT_LINK frames with one seq make one set-point
        self.c_seq = -1
        self.c_mode = 0
        self.c_have = 0                          # bitmask of links received for c_seq
        self.c_ref = array("i", [0] * 6)
        self.c_vel = array("i", [0] * 6)
        self.c_ff = array("i", [0] * 6)
        self.c_seq16 = 0
        self.c_partial = 0
        # ids
        self.id_sp6 = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, self.node)
        self.id_spl = codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT_LINK, self.node)
        self.id_t6 = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_TELEMETRY6, self.node)
        self.id_tl = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_TELEMETRY_LINK, self.node)
        self.id_bs = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_BOARD_STATUS, self.node)
        self.id_wf = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_WRENCH_FORCE, self.node)
        self.id_wt = codec.make_id(codec.CLASS_TELEMETRY, codec.MSG_ID_WRENCH_TORQUE, self.node)
        self.id_down = codec.make_id(codec.CLASS_CTRL_DOWN, codec.CTRL_MSG_TYPE, self.node)
        self.id_up = codec.make_id(codec.CLASS_CTRL_UP, codec.CTRL_MSG_TYPE, self.node)
        # control plane
        self.packer = mavlink.Packer(self.node, 1)
        self.parser = mavlink.Parser(None)
        self.reasm = mavlink.Reassembler(self.fd)
        self.seg = mavlink.Segmenter(self.fd)
        self.frame = bytearray(64)
        self.list_next = -1                      # PARAM_REQUEST(-2): next index to send, one per tick
        self.version_due = True                  # PALP_VERSION at boot
        self.ft_offset = array("i", [0] * 6)
        if secret_key is not None:
            self.parser.set_key(bytes(secret_key))

    def signing_active(self):
        return self.parser.key is not None

    def signing_rejects(self):
        return self.parser.rejects()

    # ================================================================== receive
    # The tick's path (poll, SETPOINT6, TELEMETRY6) is in palp_fw/ticker.py.
    def poll(self):
        self.t.poll(self)

    def _rx_other(self, can_id, n):
        if can_id == self.id_spl:
            self._rx_setpoint_link(n)
        elif can_id == self.id_down:
            self._rx_ctrl(n)
        elif codec.id_node(can_id) == self.node and codec.id_class(can_id) in (1, 5):
            self.board.rx_errors = (self.board.rx_errors + 1) & _SMALL        # addressed to us, but no such message

    def _poll_tail(self):
        # the rest of a parameter list, one per tick so the TX queue never overflows
        if self.list_next >= 0:
            i = self.list_next
            self._send_param(i, codec.PALP_RESULT_ACCEPTED)
            i += 1
            self.list_next = i if i < self.board.params_count() else -1
        if self.version_due:
            self.version_due = False
            self.send_version()

    def _reject_sp(self):
        b = self.board
        b.rx_errors = (b.rx_errors + 1) & _SMALL
        b.sp_rejected = (b.sp_rejected + 1) & _SMALL
        b.status_extra |= sf.ST_SETPOINT_REJECTED

    def _rt_length_ok(self, n, size):
        """A real-time frame holds 1..64 bytes: the payload, zero-truncated (MAVLink 2; the
        codec reads the missing bytes as zero), then on CAN FD zeros up to a valid length. Any
        non-zero byte past the payload refuses the frame, as palp_protocol.frames.decode_frame
        does: host and board take exactly the same lengths."""
        if n < 1 or n > 64:
            return False
        rx = self.rx
        for k in range(size, n):
            if rx[k] != 0:
                return False
        return True

    def _rx_setpoint6(self, n):
        self.t.rx_setpoint6(self, n)

    def _rx_setpoint_link(self, n):
        v = self.vals
        # the host truncates trailing zeros here too (link 0's IDLE frame is 1..7 bytes)
        if not self._rt_length_ok(n, codec.SETPOINT_LINK_LEN) or codec.unpack_setpoint_link(self.rx, n, v) < 0:
            self._reject_sp()
            return
        lm = v[codec.SETPOINT_LINK_LINK_MODE]
        link = lm & 15
        mode = lm >> 4
        if link > 5 or mode > MODE_POSITION:
            self._reject_sp()
            return
        seq8 = v[codec.SETPOINT_LINK_SEQ]
        if seq8 != self.c_seq or mode != self.c_mode:
            if self.c_have != 0:
                self.c_partial = (self.c_partial + 1) & _SMALL              # the previous set-point never completed
                self.board.sp_missing = (self.board.sp_missing + 1) & _SMALL
                self.board.status_extra |= sf.ST_SETPOINT_MISSING
            self.c_seq = seq8
            self.c_mode = mode
            self.c_have = 0
        r = v[codec.SETPOINT_LINK_REF]
        self.c_ref[link] = (r - _FORCE_OFFSET) if mode == MODE_FORCE else r
        self.c_vel[link] = v[codec.SETPOINT_LINK_VEL] * 10
        self.c_ff[link] = v[codec.SETPOINT_LINK_FORCE_FF_MN]
        self.c_have |= 1 << link
        if self.c_have == 0x3F:
            b = self.board
            sp = b.sp
            for i in range(6):
                b.sp_ref[i] = self.c_ref[i]
                b.sp_vel[i] = self.c_vel[i]
                b.sp_ff[i] = self.c_ff[i]
                sp[L.B_SDIR + i] = 0      # classic CAN carries no soft direction
            sp[L.B_KS] = 0
            sp[L.B_DS] = 0
            # widen the 8-bit seq against the last one seen
            last = b.sp_seq if b.sp_staged else b.applied_seq
            seq16 = (last & 0xFF00) | seq8
            if seq16 < last - 128:
                seq16 += 256
            elif seq16 > last + 128:
                seq16 -= 256
            self.c_have = 0
            self.c_seq = -1
            b.stage_setpoint(seq16 & 0xFFFF, mode, 0)

    # ------------------------------------------------------------------ control plane
    # One frame at a time: reassemble the transfer, check the packet, then one handler per
    # message decodes it, refuses bad values with a result code, applies the signing policy
    # and acts. Nothing here raises on any input: refusals are counted (rx_errors) or answered.
    def _rx_ctrl(self, n):
        total = self.reasm.feed(self.rx, n, self.board.uptime_ms)
        if total == 0:
            return                      # more frames to come
        if total < 0:
            if total != mavlink.RX_DUPLICATE:   # a transfer received twice is dropped, not an error
                self._rx_error()        # a broken transfer (counted by kind in reasm.counters)
            return
        msgid = self.parser.parse(self.reasm.buf, total)
        if msgid < 0:
            self._rx_error()            # not one valid MAVLink 2 packet of the dialect
            return
        if msgid == codec.MSG_ID_PALP_COMMAND:
            self._rx_command(total)
        elif msgid == codec.MSG_ID_PALP_PARAM_REQUEST:
            self._rx_param_request()
        elif msgid == codec.MSG_ID_PALP_PARAM_SET:
            self._rx_param_set(total)
        elif msgid == codec.MSG_ID_PALP_SETUP_SIGNING:
            self._rx_setup_signing(total)
        else:
            self._rx_error()            # a board->host message sent to the board, or one it does not take

    def _rx_error(self):
        self.board.rx_errors = (self.board.rx_errors + 1) & _SMALL

    def _unpack(self, unpack):
        """Decode the parsed packet's payload into self.vals; False (counted) if it does not."""
        if unpack(self.reasm.buf, self.parser.plen, self.vals, self.parser.payload_off) < 0:
            self._rx_error()
            return False
        return True

    def _rx_command(self, total):
        if not self._unpack(codec.unpack_palp_command):
            return
        v = self.vals
        cmd = v[codec.PALP_COMMAND_COMMAND]
        req = v[codec.PALP_COMMAND_REQUEST_ID]
        verdict = self.parser.accept(self.reasm.buf, total, mavlink.requires_signature(codec.MSG_ID_PALP_COMMAND, cmd))
        if verdict != codec.PALP_RESULT_ACCEPTED:
            self.send_ack(cmd, verdict, req, 0)
            return
        if cmd == codec.PALP_CMD_ARM and not self._same_dialect(v):
            # a host of another dialect would drive the links with a layout or scaling this board
            # reads differently: it may read and disarm, never arm. Our PALP_VERSION first, so
            # the host can name both sides.
            self.send_version()
            self.send_ack(cmd, codec.PALP_RESULT_VERSION_MISMATCH, req, codec.PROTOCOL_VERSION)
            return
        self._command(cmd, req, v[codec.PALP_COMMAND_PARAM1])

    def _same_dialect(self, v):
        """True when the decoded PALP_COMMAND in v names this board's protocol version and schema
        hash (extension fields: a host that leaves them out sends zeros, which never match)."""
        return (v[codec.PALP_COMMAND_PROTOCOL_VERSION] == codec.PROTOCOL_VERSION
                and v[codec.PALP_COMMAND_SCHEMA_HASH] == codec.SCHEMA_HASH)

    def _rx_param_request(self):
        if not self._unpack(codec.unpack_palp_param_request):
            return
        v = self.vals
        idx = v[codec.PALP_PARAM_REQUEST_PARAM_INDEX]
        if idx == -2:                   # the whole list, one per tick (poll)
            self.list_next = 0
        elif idx == -1:                 # by name
            name = _param_name(v[codec.PALP_PARAM_REQUEST_PARAM_ID])
            i = self.board.params.index(name) if name is not None else -1
            self._send_param(i, codec.PALP_RESULT_ACCEPTED if i >= 0 else codec.PALP_RESULT_UNKNOWN, name)
        elif 0 <= idx < self.board.params_count():
            self._send_param(idx, codec.PALP_RESULT_ACCEPTED)
        else:                           # no such index (including negatives other than -1, -2)
            self._send_param(-1, codec.PALP_RESULT_UNKNOWN)

    def _rx_param_set(self, total):
        if not self._unpack(codec.unpack_palp_param_set):
            return
        v = self.vals
        name = _param_name(v[codec.PALP_PARAM_SET_PARAM_ID])
        i = self.board.params.index(name) if name is not None else -1
        verdict = self.parser.accept(self.reasm.buf, total, True)
        if verdict != codec.PALP_RESULT_ACCEPTED:
            self._send_param(i, verdict, name)
            return
        if i < 0:
            self._send_param(-1, codec.PALP_RESULT_UNKNOWN, name)
            return
        # NaN, infinities and out-of-range values are refused by the table (BAD_VALUE)
        r = self.board.set_param(name, v[codec.PALP_PARAM_SET_VALUE])
        self._send_param(i, codec.PALP_RESULT_ACCEPTED if r == 0 else codec.PALP_RESULT_BAD_VALUE)

    def _rx_setup_signing(self, total):
        if not self._unpack(codec.unpack_palp_setup_signing):
            return
        v = self.vals
        cmd = codec.PALP_CMD_SETUP_SIGNING
        if mavlink.hashlib is None:     # a port without sha256 cannot check what it would require
            self.send_ack(cmd, codec.PALP_RESULT_REFUSED, 0, 0)
            return
        floor = v[codec.PALP_SETUP_SIGNING_INITIAL_TIMESTAMP]
        if floor >= _TIMESTAMP_LIMIT:   # signatures carry 48 bits: no later one could ever pass
            self.send_ack(cmd, codec.PALP_RESULT_BAD_VALUE, 0, 0)
            return
        key = bytes(v[1:33])
        remove = key == bytes(32)       # an all-zero key removes signing
        if self.parser.key is not None:
            verdict = self.parser.accept(self.reasm.buf, total, True)   # replacing a key: signed with the old one
            if verdict != codec.PALP_RESULT_ACCEPTED:
                self.send_ack(cmd, verdict, 0, 0)
                return
        elif remove:
            self.send_ack(cmd, codec.PALP_RESULT_ACCEPTED, 0, 0)        # no key to remove: nothing to do
            return
        if remove:
            self.parser.set_key(None)
        else:
            self.parser.set_key(key, floor)
        self.send_ack(cmd, codec.PALP_RESULT_ACCEPTED, 0, 0)

    def _command(self, cmd, req, param1):
        b = self.board
        ok = codec.PALP_RESULT_ACCEPTED
        if cmd == codec.PALP_CMD_ARM:
            blocked = b.arm()
            if blocked:
                self.send_ack(cmd, codec.PALP_RESULT_FAULT_ACTIVE, req, b.safety.first_code)
            else:
                self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_DISARM:
            b.disarm()
            self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_CLEAR_FAULT:
            b.clear_fault()
            self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_SET_MODE:
            m = _whole(param1, 0, MODE_POSITION)
            if m < 0:               # NaN, infinite, fractional or not a PALP_MODE
                self.send_ack(cmd, codec.PALP_RESULT_BAD_VALUE, req, 0)
            elif not b.armed:
                self.send_ack(cmd, codec.PALP_RESULT_REFUSED, req, b.status())
            else:
                b.set_mode(m)
                self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_REQUEST_VERSION:
            self.send_version()
            self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_PING:
            self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_TARE:
            # F/T sensor zero: the current reading becomes the offset (platform unloaded)
            if not b.ft_present:
                self.send_ack(cmd, codec.PALP_RESULT_REFUSED, req, 0)
            else:
                self.send_ack(cmd, codec.PALP_RESULT_IN_PROGRESS, req, 0)
                for i in range(6):
                    self.ft_offset[i] = b.ft[i]
                self.send_ack(cmd, ok, req, 0)
        elif cmd == codec.PALP_CMD_REBOOT or cmd == codec.PALP_CMD_SAVE_PARAMS or cmd == codec.PALP_CMD_CALIBRATE:
            # needs the port (machine.reset, flash storage) or a calibration procedure; a port
            # that has none refuses. PLACEHOLDER: CALIBRATE has no procedure yet.
            fn = None
            if cmd == codec.PALP_CMD_REBOOT:
                fn = getattr(self.port, "reboot", None)
            elif cmd == codec.PALP_CMD_SAVE_PARAMS:
                fn = getattr(self.port, "save_params", None)
            if fn is None:
                self.send_ack(cmd, codec.PALP_RESULT_REFUSED, req, 0)
            else:
                self.send_ack(cmd, ok, req, 0)
                fn(b.params)
        else:
            self.send_ack(cmd, codec.PALP_RESULT_UNKNOWN, req, 0)

    # ================================================================== transmit
    def _send_packet(self, msgid, plen):
        n = self.packer.finish(msgid, plen)
        if n < 0:
            return False
        seg = self.seg
        seg.start(self.packer.buf, n)
        f = self.frame
        while True:
            k = seg.next(f)
            if k == 0:
                return True
            if not self.port.can_send(self.id_up, f, k, self.fd):
                self.board.tx_fail = (self.board.tx_fail + 1) & _SMALL
                seg.start(self.packer.buf, 0)   # abandon: the host's reassembler times out
                return False

    def send_heartbeat(self):
        b = self.board
        off = self.packer.payload_off
        plen = codec.pack_palp_heartbeat(
            self.packer.buf, off, b.uptime_ms & 0x3FFFFFFF, b.status(), b.sp_late & 0xFFFF,
            self.signing_rejects() & 0xFFFF, b.rx_errors & 0xFFFF, b.state, b.mode,
        )
        self._send_packet(codec.MSG_ID_PALP_HEARTBEAT, plen)

    def send_version(self):
        caps = (1 if self.fd else 0) | (2 if self.board.ft_present else 0) | (4 if self.signing_active() else 0)
        name = getattr(self.port, "board_name", BOARD_NAME)
        plen = codec.pack_palp_version(
            self.packer.buf, self.packer.payload_off, codec.SCHEMA_HASH, FIRMWARE_VERSION,
            codec.PROTOCOL_VERSION, self.node, caps, name,
        )
        self._send_packet(codec.MSG_ID_PALP_VERSION, plen)

    def send_ack(self, cmd, result, req, result_param):
        plen = codec.pack_palp_command_ack(self.packer.buf, self.packer.payload_off, result_param, cmd, result, req)
        self._send_packet(codec.MSG_ID_PALP_COMMAND_ACK, plen)

    def _send_param(self, i, result, name=None):
        p = self.board.params
        count = p.count()
        if i < 0 or i >= count:
            nm = (name or "").encode() if not isinstance(name, bytes) else name
            plen = codec.pack_palp_param_value(self.packer.buf, self.packer.payload_off, 0.0, count, 65535,
                                               nm, codec.PALP_PARAM_TYPE_REAL32, result)
        else:
            plen = codec.pack_palp_param_value(self.packer.buf, self.packer.payload_off, p.values[i], count, i,
                                               p.names[i].encode(), codec.PALP_PARAM_TYPE_REAL32, result)
        self._send_packet(codec.MSG_ID_PALP_PARAM_VALUE, plen)

    def send_fault_reports(self):
        saf = self.board.safety
        f = self.fault
        while saf.pop_report(f):
            code = f[0]
            if code == sf.FAULT_INTERNAL:
                text = self._internal_text(f[2])
            else:
                text = FAULT_TEXT[code] if 0 <= code < len(FAULT_TEXT) else _NO_TEXT
            plen = codec.pack_palp_fault(self.packer.buf, self.packer.payload_off, f[2], code, f[1], text)
            self._send_packet(codec.MSG_ID_PALP_FAULT, plen)

    def _internal_text(self, value):
        """PALP_FAULT text for PALP_FAULT_INTERNAL, e.g. "internal: ValueError in receive",
        from the fault's value (step << 8 | exception kind) into a preallocated buffer: the
        report of a failed tick allocates nothing."""
        t = self.fault_text
        n = _put(t, 0, _INTERNAL_PREFIX)
        kind = value & 0xFF
        step = value >> 8
        if step == _STEP_WATCHDOG_RESET:
            n = _put(t, n, _WATCHDOG_RESET_TEXT)
        else:
            n = _put(t, n, sf.INTERNAL_EXC_NAMES[kind] if kind < len(sf.INTERNAL_EXC_NAMES) else sf.INTERNAL_EXC_NAMES[0])
            if 0 < step < len(sf.INTERNAL_STEP_NAMES):
                n = _put(t, n, b" in ")
                n = _put(t, n, sf.INTERNAL_STEP_NAMES[step])
        for k in range(n, len(t)):
            t[k] = 0
        return t

    def send_telemetry(self):
        self.t.send_telemetry(self)

    def _wrench(self):
        b = self.board
        if b.ft_present:
            for i in range(6):
                self.t_wrench[i] = clamp(b.ft[i] - self.ft_offset[i], -32768, 32767)
        else:
            for i in range(6):
                self.t_wrench[i] = 0

    def _send_classic(self):
        b = self.board
        status = b.status()
        seq = b.tlm_seq
        t_us = b.t_us & 0x3FFFFFFF
        mode = b.mode
        tx = self.tx
        port = self.port
        ctl = b.ctl
        tl = self.t_link
        t1 = self.t_p1
        t2 = self.t_p2
        pos = ctl.pos_um
        p1 = ctl.p1
        p2 = ctl.p2
        for i in range(6):
            # u16 on the wire: clamp inline (a call per value costs more than the compare)
            x = pos[i]
            tl[i] = 0 if x < 0 else (65535 if x > 65535 else x)
            x = p1[i]
            t1[i] = 0 if x < 0 else (65535 if x > 65535 else x)
            x = p2[i]
            t2[i] = 0 if x < 0 else (65535 if x > 65535 else x)
        for i in range(6):
            n = codec.pack_telemetry_link(tx, 0, tl[i], t1[i], t2[i], seq & 0xFF, i | (mode << 4))
            if not port.can_send(self.id_tl, tx, n, False):   # zero-truncated, as the host's encoder
                b.tx_fail = (b.tx_fail + 1) & _SMALL
        if b.ft_present:
            w = self.wrench3
            for part in range(2):               # WRENCH_FORCE, then WRENCH_TORQUE: one unit each
                for k in range(3):
                    w[k] = self.t_wrench[part * 3 + k]
                if part == 0:
                    n = codec.pack_wrench_force(tx, 0, w, seq & 0xFF)
                else:
                    n = codec.pack_wrench_torque(tx, 0, w, seq & 0xFF)
                if not port.can_send(self.id_wt if part else self.id_wf, tx, n, False):
                    b.tx_fail = (b.tx_fail + 1) & _SMALL
        n = codec.pack_board_status(tx, 0, t_us, status, seq & 0xFF, b.applied_seq & 0xFF)
        if not port.can_send(self.id_bs, tx, n, False):
            b.tx_fail = (b.tx_fail + 1) & _SMALL


def _put(buf, at, src):
    """Copy bytes src into buf from index at, as far as buf goes; returns the index after."""
    for k in range(len(src)):
        if at >= len(buf):
            break
        buf[at] = src[k]
        at += 1
    return at


def _param_name(raw):
    """A parameter name from the codec's char[16] (bytes up to the first NUL, so a 16-character
    name without a terminator is whole) as str, or None when it is empty or not printable
    ASCII: such a name is no parameter's, and decoding it could raise."""
    n = len(raw)
    if n == 0:
        return None
    for k in range(n):
        c = raw[k]
        if c < 0x21 or c > 0x7E:
            return None
    return raw.decode()


def _whole(x, lo, hi):
    """A float command argument that must be a whole number in lo..hi, as int; -1 otherwise
    (NaN fails both comparisons, so it never reaches int(), which would raise)."""
    if not (x >= lo and x <= hi):
        return -1
    m = int(x)
    if m != x:
        return -1
    return m
