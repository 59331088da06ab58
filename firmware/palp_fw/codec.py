"""GENERATED from protocol/palpation.xml by python -m palp_tools.gen_protocol. DO NOT EDIT.

Firmware codec for the palp dialect: MicroPython-compatible, allocation-free for integer fields.

    pack_<msg>(buf, off, *fields) -> n   MAVLink-2 payload of <msg> into the preallocated
                                         bytearray buf at off, trailing zeros truncated (n >= 1);
                                         arrays are passed as sequences; -1 if buf is too short.
                                         Values must be in range for their type (CPython raises
                                         struct.error, MicroPython silently wraps): clamp first.
    unpack_<msg>(buf, n, out, off=0) -> n used, or -1: fills the preallocated list out with
                                         every value in XML field order, arrays flattened
                                         (slot indices below and as <MSG>_<FIELD> constants).
                                         Bytes past n read as zero (truncation); bytes past the
                                         message length are ignored.
    MSG_ID_<MSG>, <MSG>_LEN, <MSG>_MIN_LEN, <MSG>_CRC_EXTRA, <MSG>_NVALUES, CRC_EXTRA, MSG_LEN,
    MSG_MIN_LEN, MAX_PAYLOAD_LEN, RT_CLASS (real-time message id -> CAN class), crc_extra(id),
    enum constants, SCHEMA_HASH, PROTOCOL_VERSION, make_id/id_class/id_type/id_node, fd_len.

Allocation: integer fields decode with byte arithmetic (no tuple from unpack_from). On a
MicroPython board ints >= 2**30 are heap objects: uint32 fields such as t_us stay below that
because the board counts them modulo 2**30. float, 64-bit and char fields allocate; only
control-plane messages have them.

SETPOINT6 (id 44000): payload 56 B (min 40), CRC_EXTRA 137
  pack_setpoint6(buf, off, seq, ref, vel, force_ff_mn, mode, flags, soft_dir_q14, k_soft_dn_m, d_soft_cn_s_m) -> nbytes
  unpack_setpoint6(buf, n, out, off=0) -> nbytes or -1; out has 29 slots:
  out[0] seq: uint16_t
  out[1..6] ref: uint16_t[6]
  out[7..12] vel: int16_t[6] mm/s
  out[13..18] force_ff_mn: int16_t[6]
  out[19] mode: uint8_t
  out[20] flags: uint8_t
  out[21..26] soft_dir_q14: int16_t[6] (extension)
  out[27] k_soft_dn_m: uint16_t (extension)
  out[28] d_soft_cn_s_m: uint16_t (extension)

TELEMETRY6 (id 44001): payload 59 B (min 47), CRC_EXTRA 84
  pack_telemetry6(buf, off, t_us, seq, setpoint_seq, status, link_um, p1, p2, mode, force_mn, torque_dnmm) -> nbytes
  unpack_telemetry6(buf, n, out, off=0) -> nbytes or -1; out has 29 slots:
  out[0] t_us: uint32_t us
  out[1] seq: uint16_t
  out[2] setpoint_seq: uint16_t
  out[3] status: uint16_t
  out[4..9] link_um: uint16_t[6]
  out[10..15] p1: uint16_t[6] kPa
  out[16..21] p2: uint16_t[6] kPa
  out[22] mode: uint8_t
  out[23..25] force_mn: int16_t[3] (extension)
  out[26..28] torque_dnmm: int16_t[3] (extension)

SETPOINT_LINK (id 44002): payload 8 B (min 8), CRC_EXTRA 19
  pack_setpoint_link(buf, off, ref, vel, force_ff_mn, seq, link_mode) -> nbytes
  unpack_setpoint_link(buf, n, out, off=0) -> nbytes or -1; out has 5 slots:
  out[0] ref: uint16_t
  out[1] vel: int16_t mm/s
  out[2] force_ff_mn: int16_t
  out[3] seq: uint8_t
  out[4] link_mode: uint8_t

TELEMETRY_LINK (id 44003): payload 8 B (min 8), CRC_EXTRA 169
  pack_telemetry_link(buf, off, link_um, p1, p2, seq, link_mode) -> nbytes
  unpack_telemetry_link(buf, n, out, off=0) -> nbytes or -1; out has 5 slots:
  out[0] link_um: uint16_t
  out[1] p1: uint16_t kPa
  out[2] p2: uint16_t kPa
  out[3] seq: uint8_t
  out[4] link_mode: uint8_t

BOARD_STATUS (id 44004): payload 8 B (min 8), CRC_EXTRA 77
  pack_board_status(buf, off, t_us, status, seq, setpoint_seq) -> nbytes
  unpack_board_status(buf, n, out, off=0) -> nbytes or -1; out has 4 slots:
  out[0] t_us: uint32_t us
  out[1] status: uint16_t
  out[2] seq: uint8_t
  out[3] setpoint_seq: uint8_t

WRENCH_FORCE (id 44005): payload 7 B (min 7), CRC_EXTRA 136
  pack_wrench_force(buf, off, force_mn, seq) -> nbytes
  unpack_wrench_force(buf, n, out, off=0) -> nbytes or -1; out has 4 slots:
  out[0..2] force_mn: int16_t[3]
  out[3] seq: uint8_t

WRENCH_TORQUE (id 44006): payload 7 B (min 7), CRC_EXTRA 91
  pack_wrench_torque(buf, off, torque_dnmm, seq) -> nbytes
  unpack_wrench_torque(buf, n, out, off=0) -> nbytes or -1; out has 4 slots:
  out[0..2] torque_dnmm: int16_t[3]
  out[3] seq: uint8_t

PALP_HEARTBEAT (id 44100): payload 14 B (min 14), CRC_EXTRA 16
  pack_palp_heartbeat(buf, off, uptime_ms, status, setpoints_late, signing_rejects, rx_errors, state, mode) -> nbytes
  unpack_palp_heartbeat(buf, n, out, off=0) -> nbytes or -1; out has 7 slots:
  out[0] uptime_ms: uint32_t ms
  out[1] status: uint16_t
  out[2] setpoints_late: uint16_t
  out[3] signing_rejects: uint16_t
  out[4] rx_errors: uint16_t
  out[5] state: uint8_t
  out[6] mode: uint8_t

PALP_VERSION (id 44101): payload 28 B (min 28), CRC_EXTRA 3
  pack_palp_version(buf, off, schema_hash, firmware_version, protocol_version, node, capabilities, board_name) -> nbytes
  unpack_palp_version(buf, n, out, off=0) -> nbytes or -1; out has 6 slots:
  out[0] schema_hash: uint32_t
  out[1] firmware_version: uint32_t
  out[2] protocol_version: uint16_t
  out[3] node: uint8_t
  out[4] capabilities: uint8_t
  out[5] board_name: char[16]

PALP_PARAM_REQUEST (id 44102): payload 18 B (min 18), CRC_EXTRA 99
  pack_palp_param_request(buf, off, param_index, param_id) -> nbytes
  unpack_palp_param_request(buf, n, out, off=0) -> nbytes or -1; out has 2 slots:
  out[0] param_index: int16_t
  out[1] param_id: char[16]

PALP_PARAM_VALUE (id 44103): payload 26 B (min 26), CRC_EXTRA 76
  pack_palp_param_value(buf, off, value, param_count, param_index, param_id, param_type, result) -> nbytes
  unpack_palp_param_value(buf, n, out, off=0) -> nbytes or -1; out has 6 slots:
  out[0] value: float
  out[1] param_count: uint16_t
  out[2] param_index: uint16_t
  out[3] param_id: char[16]
  out[4] param_type: uint8_t
  out[5] result: uint8_t

PALP_PARAM_SET (id 44104): payload 21 B (min 21), CRC_EXTRA 18
  pack_palp_param_set(buf, off, value, param_id, param_type) -> nbytes
  unpack_palp_param_set(buf, n, out, off=0) -> nbytes or -1; out has 3 slots:
  out[0] value: float
  out[1] param_id: char[16]
  out[2] param_type: uint8_t

PALP_COMMAND (id 44105): payload 25 B (min 19), CRC_EXTRA 91
  pack_palp_command(buf, off, param1, param2, param3, param4, command, request_id, protocol_version, schema_hash) -> nbytes
  unpack_palp_command(buf, n, out, off=0) -> nbytes or -1; out has 8 slots:
  out[0] param1: float
  out[1] param2: float
  out[2] param3: float
  out[3] param4: float
  out[4] command: uint16_t
  out[5] request_id: uint8_t
  out[6] protocol_version: uint16_t (extension)
  out[7] schema_hash: uint32_t (extension)

PALP_COMMAND_ACK (id 44106): payload 8 B (min 8), CRC_EXTRA 212
  pack_palp_command_ack(buf, off, result_param, command, result, request_id) -> nbytes
  unpack_palp_command_ack(buf, n, out, off=0) -> nbytes or -1; out has 4 slots:
  out[0] result_param: int32_t
  out[1] command: uint16_t
  out[2] result: uint8_t
  out[3] request_id: uint8_t

PALP_FAULT (id 44107): payload 47 B (min 47), CRC_EXTRA 48
  pack_palp_fault(buf, off, value, code, link, text) -> nbytes
  unpack_palp_fault(buf, n, out, off=0) -> nbytes or -1; out has 4 slots:
  out[0] value: float
  out[1] code: uint16_t
  out[2] link: uint8_t
  out[3] text: char[40]

PALP_SETUP_SIGNING (id 44108): payload 40 B (min 40), CRC_EXTRA 50
  pack_palp_setup_signing(buf, off, initial_timestamp, secret_key) -> nbytes
  unpack_palp_setup_signing(buf, n, out, off=0) -> nbytes or -1; out has 33 slots:
  out[0] initial_timestamp: uint64_t
  out[1..32] secret_key: uint8_t[32]

"""
import struct

PROTOCOL_VERSION = 3
SCHEMA_HASH = 0x6AE07054
MAX_PAYLOAD_LEN = 59

# PALP_CMD
PALP_CMD_ARM = 1
PALP_CMD_DISARM = 2
PALP_CMD_CLEAR_FAULT = 3
PALP_CMD_TARE = 4
PALP_CMD_CALIBRATE = 5
PALP_CMD_SET_MODE = 6
PALP_CMD_REQUEST_VERSION = 7
PALP_CMD_REBOOT = 8
PALP_CMD_SAVE_PARAMS = 9
PALP_CMD_PING = 10
PALP_CMD_SETUP_SIGNING = 11
# PALP_FAULT_CODE
PALP_FAULT_NONE = 0
PALP_FAULT_WATCHDOG = 1
PALP_FAULT_PRESSURE_LIMIT = 2
PALP_FAULT_POSITION_LIMIT = 3
PALP_FAULT_SENSOR = 4
PALP_FAULT_SUPPLY_LOSS = 5
PALP_FAULT_OVERRUN = 6
PALP_FAULT_CAN = 7
PALP_FAULT_CALIBRATION = 8
PALP_FAULT_INTERNAL = 9
# PALP_MODE
PALP_MODE_IDLE = 0
PALP_MODE_HOLD = 1
PALP_MODE_FORCE = 2
PALP_MODE_POSITION = 3
# PALP_PARAM_TYPE
PALP_PARAM_TYPE_REAL32 = 1
PALP_PARAM_TYPE_INT32 = 2
# PALP_RESULT
PALP_RESULT_ACCEPTED = 0
PALP_RESULT_REFUSED = 1
PALP_RESULT_UNSIGNED = 2
PALP_RESULT_BAD_SIGNATURE = 3
PALP_RESULT_FAULT_ACTIVE = 4
PALP_RESULT_UNKNOWN = 5
PALP_RESULT_BAD_VALUE = 6
PALP_RESULT_IN_PROGRESS = 7
PALP_RESULT_VERSION_MISMATCH = 8
# PALP_SP_FLAG
PALP_SP_FLAG_CLAMPED = 1
PALP_SP_FLAG_RESYNC = 2
# PALP_STATE
PALP_STATE_BOOT = 0
PALP_STATE_DISARMED = 1
PALP_STATE_ARMED = 2
PALP_STATE_FAULT = 3
PALP_STATE_CALIBRATING = 4
# PALP_STATUS
PALP_STATUS_ARMED = 1
PALP_STATUS_FAULT_LATCHED = 2
PALP_STATUS_WATCHDOG = 4
PALP_STATUS_PRESSURE_LIMIT = 8
PALP_STATUS_POSITION_LIMIT = 16
PALP_STATUS_SENSOR_FAULT = 32
PALP_STATUS_SUPPLY_LOSS = 64
PALP_STATUS_FT_PRESENT = 128
PALP_STATUS_SETPOINT_LATE = 256
PALP_STATUS_SETPOINT_MISSING = 512
PALP_STATUS_SETPOINT_CLAMPED = 1024
PALP_STATUS_SIGNING_ACTIVE = 2048
PALP_STATUS_SETPOINT_REJECTED = 4096
PALP_STATUS_CALIBRATING = 8192

CRC_EXTRA = {44000: 137, 44001: 84, 44002: 19, 44003: 169, 44004: 77, 44005: 136, 44006: 91, 44100: 16, 44101: 3, 44102: 99, 44103: 76, 44104: 18, 44105: 91, 44106: 212, 44107: 48, 44108: 50}
MSG_LEN = {44000: 56, 44001: 59, 44002: 8, 44003: 8, 44004: 8, 44005: 7, 44006: 7, 44100: 14, 44101: 28, 44102: 18, 44103: 26, 44104: 21, 44105: 25, 44106: 8, 44107: 47, 44108: 40}
MSG_MIN_LEN = {44000: 40, 44001: 47, 44002: 8, 44003: 8, 44004: 8, 44005: 7, 44006: 7, 44100: 14, 44101: 28, 44102: 18, 44103: 26, 44104: 21, 44105: 19, 44106: 8, 44107: 47, 44108: 40}
RT_CLASS = {44000: 1, 44001: 2, 44002: 1, 44003: 2, 44004: 2, 44005: 2, 44006: 2}

_Z = bytearray(MAX_PAYLOAD_LEN)  # scratch for zero-padding truncated payloads

# CAN identifiers (protocol/README.md): 29-bit extended ids only.
#   bits 28..26 class (priority), bits 25..8 message type (MAVLink id; 0 for control plane),
#   bits 7..0 node (1..254).
CLASS_EMERGENCY = 0
CLASS_SETPOINT = 1
CLASS_TELEMETRY = 2
CLASS_CTRL_DOWN = 5
CLASS_CTRL_UP = 6
CTRL_MSG_TYPE = 0
ID_MASK = 0x1FFFFFFF


def make_id(cls, msg_type, node):
    return (cls << 26) | (msg_type << 8) | node


def id_class(can_id):
    return (can_id >> 26) & 7


def id_type(can_id):
    return (can_id >> 8) & 0x3FFFF


def id_node(can_id):
    return can_id & 0xFF


# CAN FD data lengths: a payload of n bytes travels in fd_len(n) bytes, padded with zeros (which
# the MAVLink-2 zero-truncation rule reads back as the same values).
def fd_len(n):
    if n <= 8:
        return n
    if n <= 24:
        return (n + 3) & ~3
    if n <= 32:
        return 32
    if n <= 48:
        return 48
    return 64


def crc_extra(msgid):
    """CRC_EXTRA of msgid, or -1 when the dialect has no such message."""
    return CRC_EXTRA.get(msgid, -1)


def _cstr(b, o, size):
    # allocates (bytes); only control-plane messages have char fields
    e = 0
    while e < size and b[o + e] != 0:
        e += 1
    return bytes(b[o:o + e])


MSG_ID_SETPOINT6 = 44000
SETPOINT6_LEN = 56
SETPOINT6_MIN_LEN = 40
SETPOINT6_CRC_EXTRA = 137
SETPOINT6_NVALUES = 29
SETPOINT6_SEQ = 0
SETPOINT6_REF = 1
SETPOINT6_VEL = 7
SETPOINT6_FORCE_FF_MN = 13
SETPOINT6_MODE = 19
SETPOINT6_FLAGS = 20
SETPOINT6_SOFT_DIR_Q14 = 21
SETPOINT6_K_SOFT_DN_M = 27
SETPOINT6_D_SOFT_CN_S_M = 28


def pack_setpoint6(buf, off, seq, ref, vel, force_ff_mn, mode, flags, soft_dir_q14, k_soft_dn_m, d_soft_cn_s_m):
    """Payload of SETPOINT6 into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 56 > len(buf):
        return -1
    struct.pack_into('<H6H6h6hBB6hHH', buf, off, seq, ref[0], ref[1], ref[2], ref[3], ref[4], ref[5], vel[0], vel[1], vel[2], vel[3], vel[4], vel[5], force_ff_mn[0], force_ff_mn[1], force_ff_mn[2], force_ff_mn[3], force_ff_mn[4], force_ff_mn[5], mode, flags, soft_dir_q14[0], soft_dir_q14[1], soft_dir_q14[2], soft_dir_q14[3], soft_dir_q14[4], soft_dir_q14[5], k_soft_dn_m, d_soft_cn_s_m)
    n = 56
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_setpoint6(buf, n, out, off=0):
    """Decode n payload bytes of SETPOINT6 from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 56:
        b = buf
        o = off
        n = 56
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 56):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    out[0] = v
    v = b[o + 2] | (b[o + 3] << 8)
    out[1] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[2] = v
    v = b[o + 6] | (b[o + 7] << 8)
    out[3] = v
    v = b[o + 8] | (b[o + 9] << 8)
    out[4] = v
    v = b[o + 10] | (b[o + 11] << 8)
    out[5] = v
    v = b[o + 12] | (b[o + 13] << 8)
    out[6] = v
    v = b[o + 14] | (b[o + 15] << 8)
    v -= (v & 0x8000) << 1
    out[7] = v
    v = b[o + 16] | (b[o + 17] << 8)
    v -= (v & 0x8000) << 1
    out[8] = v
    v = b[o + 18] | (b[o + 19] << 8)
    v -= (v & 0x8000) << 1
    out[9] = v
    v = b[o + 20] | (b[o + 21] << 8)
    v -= (v & 0x8000) << 1
    out[10] = v
    v = b[o + 22] | (b[o + 23] << 8)
    v -= (v & 0x8000) << 1
    out[11] = v
    v = b[o + 24] | (b[o + 25] << 8)
    v -= (v & 0x8000) << 1
    out[12] = v
    v = b[o + 26] | (b[o + 27] << 8)
    v -= (v & 0x8000) << 1
    out[13] = v
    v = b[o + 28] | (b[o + 29] << 8)
    v -= (v & 0x8000) << 1
    out[14] = v
    v = b[o + 30] | (b[o + 31] << 8)
    v -= (v & 0x8000) << 1
    out[15] = v
    v = b[o + 32] | (b[o + 33] << 8)
    v -= (v & 0x8000) << 1
    out[16] = v
    v = b[o + 34] | (b[o + 35] << 8)
    v -= (v & 0x8000) << 1
    out[17] = v
    v = b[o + 36] | (b[o + 37] << 8)
    v -= (v & 0x8000) << 1
    out[18] = v
    v = b[o + 38]
    out[19] = v
    v = b[o + 39]
    out[20] = v
    v = b[o + 40] | (b[o + 41] << 8)
    v -= (v & 0x8000) << 1
    out[21] = v
    v = b[o + 42] | (b[o + 43] << 8)
    v -= (v & 0x8000) << 1
    out[22] = v
    v = b[o + 44] | (b[o + 45] << 8)
    v -= (v & 0x8000) << 1
    out[23] = v
    v = b[o + 46] | (b[o + 47] << 8)
    v -= (v & 0x8000) << 1
    out[24] = v
    v = b[o + 48] | (b[o + 49] << 8)
    v -= (v & 0x8000) << 1
    out[25] = v
    v = b[o + 50] | (b[o + 51] << 8)
    v -= (v & 0x8000) << 1
    out[26] = v
    v = b[o + 52] | (b[o + 53] << 8)
    out[27] = v
    v = b[o + 54] | (b[o + 55] << 8)
    out[28] = v
    return n

MSG_ID_TELEMETRY6 = 44001
TELEMETRY6_LEN = 59
TELEMETRY6_MIN_LEN = 47
TELEMETRY6_CRC_EXTRA = 84
TELEMETRY6_NVALUES = 29
TELEMETRY6_T_US = 0
TELEMETRY6_SEQ = 1
TELEMETRY6_SETPOINT_SEQ = 2
TELEMETRY6_STATUS = 3
TELEMETRY6_LINK_UM = 4
TELEMETRY6_P1 = 10
TELEMETRY6_P2 = 16
TELEMETRY6_MODE = 22
TELEMETRY6_FORCE_MN = 23
TELEMETRY6_TORQUE_DNMM = 26


def pack_telemetry6(buf, off, t_us, seq, setpoint_seq, status, link_um, p1, p2, mode, force_mn, torque_dnmm):
    """Payload of TELEMETRY6 into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 59 > len(buf):
        return -1
    struct.pack_into('<IHHH6H6H6HB3h3h', buf, off, t_us, seq, setpoint_seq, status, link_um[0], link_um[1], link_um[2], link_um[3], link_um[4], link_um[5], p1[0], p1[1], p1[2], p1[3], p1[4], p1[5], p2[0], p2[1], p2[2], p2[3], p2[4], p2[5], mode, force_mn[0], force_mn[1], force_mn[2], torque_dnmm[0], torque_dnmm[1], torque_dnmm[2])
    n = 59
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_telemetry6(buf, n, out, off=0):
    """Decode n payload bytes of TELEMETRY6 from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 59:
        b = buf
        o = off
        n = 59
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 59):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (b[o + 3] << 24)
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6] | (b[o + 7] << 8)
    out[2] = v
    v = b[o + 8] | (b[o + 9] << 8)
    out[3] = v
    v = b[o + 10] | (b[o + 11] << 8)
    out[4] = v
    v = b[o + 12] | (b[o + 13] << 8)
    out[5] = v
    v = b[o + 14] | (b[o + 15] << 8)
    out[6] = v
    v = b[o + 16] | (b[o + 17] << 8)
    out[7] = v
    v = b[o + 18] | (b[o + 19] << 8)
    out[8] = v
    v = b[o + 20] | (b[o + 21] << 8)
    out[9] = v
    v = b[o + 22] | (b[o + 23] << 8)
    out[10] = v
    v = b[o + 24] | (b[o + 25] << 8)
    out[11] = v
    v = b[o + 26] | (b[o + 27] << 8)
    out[12] = v
    v = b[o + 28] | (b[o + 29] << 8)
    out[13] = v
    v = b[o + 30] | (b[o + 31] << 8)
    out[14] = v
    v = b[o + 32] | (b[o + 33] << 8)
    out[15] = v
    v = b[o + 34] | (b[o + 35] << 8)
    out[16] = v
    v = b[o + 36] | (b[o + 37] << 8)
    out[17] = v
    v = b[o + 38] | (b[o + 39] << 8)
    out[18] = v
    v = b[o + 40] | (b[o + 41] << 8)
    out[19] = v
    v = b[o + 42] | (b[o + 43] << 8)
    out[20] = v
    v = b[o + 44] | (b[o + 45] << 8)
    out[21] = v
    v = b[o + 46]
    out[22] = v
    v = b[o + 47] | (b[o + 48] << 8)
    v -= (v & 0x8000) << 1
    out[23] = v
    v = b[o + 49] | (b[o + 50] << 8)
    v -= (v & 0x8000) << 1
    out[24] = v
    v = b[o + 51] | (b[o + 52] << 8)
    v -= (v & 0x8000) << 1
    out[25] = v
    v = b[o + 53] | (b[o + 54] << 8)
    v -= (v & 0x8000) << 1
    out[26] = v
    v = b[o + 55] | (b[o + 56] << 8)
    v -= (v & 0x8000) << 1
    out[27] = v
    v = b[o + 57] | (b[o + 58] << 8)
    v -= (v & 0x8000) << 1
    out[28] = v
    return n

MSG_ID_SETPOINT_LINK = 44002
SETPOINT_LINK_LEN = 8
SETPOINT_LINK_MIN_LEN = 8
SETPOINT_LINK_CRC_EXTRA = 19
SETPOINT_LINK_NVALUES = 5
SETPOINT_LINK_REF = 0
SETPOINT_LINK_VEL = 1
SETPOINT_LINK_FORCE_FF_MN = 2
SETPOINT_LINK_SEQ = 3
SETPOINT_LINK_LINK_MODE = 4


def pack_setpoint_link(buf, off, ref, vel, force_ff_mn, seq, link_mode):
    """Payload of SETPOINT_LINK into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 8 > len(buf):
        return -1
    struct.pack_into('<HhhBB', buf, off, ref, vel, force_ff_mn, seq, link_mode)
    n = 8
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_setpoint_link(buf, n, out, off=0):
    """Decode n payload bytes of SETPOINT_LINK from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 8:
        b = buf
        o = off
        n = 8
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 8):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    out[0] = v
    v = b[o + 2] | (b[o + 3] << 8)
    v -= (v & 0x8000) << 1
    out[1] = v
    v = b[o + 4] | (b[o + 5] << 8)
    v -= (v & 0x8000) << 1
    out[2] = v
    v = b[o + 6]
    out[3] = v
    v = b[o + 7]
    out[4] = v
    return n

MSG_ID_TELEMETRY_LINK = 44003
TELEMETRY_LINK_LEN = 8
TELEMETRY_LINK_MIN_LEN = 8
TELEMETRY_LINK_CRC_EXTRA = 169
TELEMETRY_LINK_NVALUES = 5
TELEMETRY_LINK_LINK_UM = 0
TELEMETRY_LINK_P1 = 1
TELEMETRY_LINK_P2 = 2
TELEMETRY_LINK_SEQ = 3
TELEMETRY_LINK_LINK_MODE = 4


def pack_telemetry_link(buf, off, link_um, p1, p2, seq, link_mode):
    """Payload of TELEMETRY_LINK into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 8 > len(buf):
        return -1
    struct.pack_into('<HHHBB', buf, off, link_um, p1, p2, seq, link_mode)
    n = 8
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_telemetry_link(buf, n, out, off=0):
    """Decode n payload bytes of TELEMETRY_LINK from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 8:
        b = buf
        o = off
        n = 8
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 8):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    out[0] = v
    v = b[o + 2] | (b[o + 3] << 8)
    out[1] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[2] = v
    v = b[o + 6]
    out[3] = v
    v = b[o + 7]
    out[4] = v
    return n

MSG_ID_BOARD_STATUS = 44004
BOARD_STATUS_LEN = 8
BOARD_STATUS_MIN_LEN = 8
BOARD_STATUS_CRC_EXTRA = 77
BOARD_STATUS_NVALUES = 4
BOARD_STATUS_T_US = 0
BOARD_STATUS_STATUS = 1
BOARD_STATUS_SEQ = 2
BOARD_STATUS_SETPOINT_SEQ = 3


def pack_board_status(buf, off, t_us, status, seq, setpoint_seq):
    """Payload of BOARD_STATUS into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 8 > len(buf):
        return -1
    struct.pack_into('<IHBB', buf, off, t_us, status, seq, setpoint_seq)
    n = 8
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_board_status(buf, n, out, off=0):
    """Decode n payload bytes of BOARD_STATUS from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 8:
        b = buf
        o = off
        n = 8
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 8):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (b[o + 3] << 24)
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6]
    out[2] = v
    v = b[o + 7]
    out[3] = v
    return n

MSG_ID_WRENCH_FORCE = 44005
WRENCH_FORCE_LEN = 7
WRENCH_FORCE_MIN_LEN = 7
WRENCH_FORCE_CRC_EXTRA = 136
WRENCH_FORCE_NVALUES = 4
WRENCH_FORCE_FORCE_MN = 0
WRENCH_FORCE_SEQ = 3


def pack_wrench_force(buf, off, force_mn, seq):
    """Payload of WRENCH_FORCE into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 7 > len(buf):
        return -1
    struct.pack_into('<3hB', buf, off, force_mn[0], force_mn[1], force_mn[2], seq)
    n = 7
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_wrench_force(buf, n, out, off=0):
    """Decode n payload bytes of WRENCH_FORCE from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 7:
        b = buf
        o = off
        n = 7
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 7):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    v -= (v & 0x8000) << 1
    out[0] = v
    v = b[o + 2] | (b[o + 3] << 8)
    v -= (v & 0x8000) << 1
    out[1] = v
    v = b[o + 4] | (b[o + 5] << 8)
    v -= (v & 0x8000) << 1
    out[2] = v
    v = b[o + 6]
    out[3] = v
    return n

MSG_ID_WRENCH_TORQUE = 44006
WRENCH_TORQUE_LEN = 7
WRENCH_TORQUE_MIN_LEN = 7
WRENCH_TORQUE_CRC_EXTRA = 91
WRENCH_TORQUE_NVALUES = 4
WRENCH_TORQUE_TORQUE_DNMM = 0
WRENCH_TORQUE_SEQ = 3


def pack_wrench_torque(buf, off, torque_dnmm, seq):
    """Payload of WRENCH_TORQUE into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 7 > len(buf):
        return -1
    struct.pack_into('<3hB', buf, off, torque_dnmm[0], torque_dnmm[1], torque_dnmm[2], seq)
    n = 7
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_wrench_torque(buf, n, out, off=0):
    """Decode n payload bytes of WRENCH_TORQUE from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 7:
        b = buf
        o = off
        n = 7
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 7):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    v -= (v & 0x8000) << 1
    out[0] = v
    v = b[o + 2] | (b[o + 3] << 8)
    v -= (v & 0x8000) << 1
    out[1] = v
    v = b[o + 4] | (b[o + 5] << 8)
    v -= (v & 0x8000) << 1
    out[2] = v
    v = b[o + 6]
    out[3] = v
    return n

MSG_ID_PALP_HEARTBEAT = 44100
PALP_HEARTBEAT_LEN = 14
PALP_HEARTBEAT_MIN_LEN = 14
PALP_HEARTBEAT_CRC_EXTRA = 16
PALP_HEARTBEAT_NVALUES = 7
PALP_HEARTBEAT_UPTIME_MS = 0
PALP_HEARTBEAT_STATUS = 1
PALP_HEARTBEAT_SETPOINTS_LATE = 2
PALP_HEARTBEAT_SIGNING_REJECTS = 3
PALP_HEARTBEAT_RX_ERRORS = 4
PALP_HEARTBEAT_STATE = 5
PALP_HEARTBEAT_MODE = 6


def pack_palp_heartbeat(buf, off, uptime_ms, status, setpoints_late, signing_rejects, rx_errors, state, mode):
    """Payload of PALP_HEARTBEAT into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 14 > len(buf):
        return -1
    struct.pack_into('<IHHHHBB', buf, off, uptime_ms, status, setpoints_late, signing_rejects, rx_errors, state, mode)
    n = 14
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_heartbeat(buf, n, out, off=0):
    """Decode n payload bytes of PALP_HEARTBEAT from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 14:
        b = buf
        o = off
        n = 14
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 14):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (b[o + 3] << 24)
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6] | (b[o + 7] << 8)
    out[2] = v
    v = b[o + 8] | (b[o + 9] << 8)
    out[3] = v
    v = b[o + 10] | (b[o + 11] << 8)
    out[4] = v
    v = b[o + 12]
    out[5] = v
    v = b[o + 13]
    out[6] = v
    return n

MSG_ID_PALP_VERSION = 44101
PALP_VERSION_LEN = 28
PALP_VERSION_MIN_LEN = 28
PALP_VERSION_CRC_EXTRA = 3
PALP_VERSION_NVALUES = 6
PALP_VERSION_SCHEMA_HASH = 0
PALP_VERSION_FIRMWARE_VERSION = 1
PALP_VERSION_PROTOCOL_VERSION = 2
PALP_VERSION_NODE = 3
PALP_VERSION_CAPABILITIES = 4
PALP_VERSION_BOARD_NAME = 5


def pack_palp_version(buf, off, schema_hash, firmware_version, protocol_version, node, capabilities, board_name):
    """Payload of PALP_VERSION into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 28 > len(buf):
        return -1
    struct.pack_into('<IIHBB16s', buf, off, schema_hash, firmware_version, protocol_version, node, capabilities, board_name)
    n = 28
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_version(buf, n, out, off=0):
    """Decode n payload bytes of PALP_VERSION from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 28:
        b = buf
        o = off
        n = 28
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 28):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (b[o + 3] << 24)
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8) | (b[o + 6] << 16) | (b[o + 7] << 24)
    out[1] = v
    v = b[o + 8] | (b[o + 9] << 8)
    out[2] = v
    v = b[o + 10]
    out[3] = v
    v = b[o + 11]
    out[4] = v
    out[5] = _cstr(b, o + 12, 16)
    return n

MSG_ID_PALP_PARAM_REQUEST = 44102
PALP_PARAM_REQUEST_LEN = 18
PALP_PARAM_REQUEST_MIN_LEN = 18
PALP_PARAM_REQUEST_CRC_EXTRA = 99
PALP_PARAM_REQUEST_NVALUES = 2
PALP_PARAM_REQUEST_PARAM_INDEX = 0
PALP_PARAM_REQUEST_PARAM_ID = 1


def pack_palp_param_request(buf, off, param_index, param_id):
    """Payload of PALP_PARAM_REQUEST into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 18 > len(buf):
        return -1
    struct.pack_into('<h16s', buf, off, param_index, param_id)
    n = 18
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_param_request(buf, n, out, off=0):
    """Decode n payload bytes of PALP_PARAM_REQUEST from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 18:
        b = buf
        o = off
        n = 18
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 18):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8)
    v -= (v & 0x8000) << 1
    out[0] = v
    out[1] = _cstr(b, o + 2, 16)
    return n

MSG_ID_PALP_PARAM_VALUE = 44103
PALP_PARAM_VALUE_LEN = 26
PALP_PARAM_VALUE_MIN_LEN = 26
PALP_PARAM_VALUE_CRC_EXTRA = 76
PALP_PARAM_VALUE_NVALUES = 6
PALP_PARAM_VALUE_VALUE = 0
PALP_PARAM_VALUE_PARAM_COUNT = 1
PALP_PARAM_VALUE_PARAM_INDEX = 2
PALP_PARAM_VALUE_PARAM_ID = 3
PALP_PARAM_VALUE_PARAM_TYPE = 4
PALP_PARAM_VALUE_RESULT = 5


def pack_palp_param_value(buf, off, value, param_count, param_index, param_id, param_type, result):
    """Payload of PALP_PARAM_VALUE into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 26 > len(buf):
        return -1
    struct.pack_into('<fHH16sBB', buf, off, value, param_count, param_index, param_id, param_type, result)
    n = 26
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_param_value(buf, n, out, off=0):
    """Decode n payload bytes of PALP_PARAM_VALUE from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 26:
        b = buf
        o = off
        n = 26
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 26):
            b[i] = 0
    v = struct.unpack_from('<f', b, o)[0]
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6] | (b[o + 7] << 8)
    out[2] = v
    out[3] = _cstr(b, o + 8, 16)
    v = b[o + 24]
    out[4] = v
    v = b[o + 25]
    out[5] = v
    return n

MSG_ID_PALP_PARAM_SET = 44104
PALP_PARAM_SET_LEN = 21
PALP_PARAM_SET_MIN_LEN = 21
PALP_PARAM_SET_CRC_EXTRA = 18
PALP_PARAM_SET_NVALUES = 3
PALP_PARAM_SET_VALUE = 0
PALP_PARAM_SET_PARAM_ID = 1
PALP_PARAM_SET_PARAM_TYPE = 2


def pack_palp_param_set(buf, off, value, param_id, param_type):
    """Payload of PALP_PARAM_SET into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 21 > len(buf):
        return -1
    struct.pack_into('<f16sB', buf, off, value, param_id, param_type)
    n = 21
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_param_set(buf, n, out, off=0):
    """Decode n payload bytes of PALP_PARAM_SET from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 21:
        b = buf
        o = off
        n = 21
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 21):
            b[i] = 0
    v = struct.unpack_from('<f', b, o)[0]
    out[0] = v
    out[1] = _cstr(b, o + 4, 16)
    v = b[o + 20]
    out[2] = v
    return n

MSG_ID_PALP_COMMAND = 44105
PALP_COMMAND_LEN = 25
PALP_COMMAND_MIN_LEN = 19
PALP_COMMAND_CRC_EXTRA = 91
PALP_COMMAND_NVALUES = 8
PALP_COMMAND_PARAM1 = 0
PALP_COMMAND_PARAM2 = 1
PALP_COMMAND_PARAM3 = 2
PALP_COMMAND_PARAM4 = 3
PALP_COMMAND_COMMAND = 4
PALP_COMMAND_REQUEST_ID = 5
PALP_COMMAND_PROTOCOL_VERSION = 6
PALP_COMMAND_SCHEMA_HASH = 7


def pack_palp_command(buf, off, param1, param2, param3, param4, command, request_id, protocol_version, schema_hash):
    """Payload of PALP_COMMAND into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 25 > len(buf):
        return -1
    struct.pack_into('<ffffHBHI', buf, off, param1, param2, param3, param4, command, request_id, protocol_version, schema_hash)
    n = 25
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_command(buf, n, out, off=0):
    """Decode n payload bytes of PALP_COMMAND from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 25:
        b = buf
        o = off
        n = 25
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 25):
            b[i] = 0
    v = struct.unpack_from('<f', b, o)[0]
    out[0] = v
    v = struct.unpack_from('<f', b, o + 4)[0]
    out[1] = v
    v = struct.unpack_from('<f', b, o + 8)[0]
    out[2] = v
    v = struct.unpack_from('<f', b, o + 12)[0]
    out[3] = v
    v = b[o + 16] | (b[o + 17] << 8)
    out[4] = v
    v = b[o + 18]
    out[5] = v
    v = b[o + 19] | (b[o + 20] << 8)
    out[6] = v
    v = b[o + 21] | (b[o + 22] << 8) | (b[o + 23] << 16) | (b[o + 24] << 24)
    out[7] = v
    return n

MSG_ID_PALP_COMMAND_ACK = 44106
PALP_COMMAND_ACK_LEN = 8
PALP_COMMAND_ACK_MIN_LEN = 8
PALP_COMMAND_ACK_CRC_EXTRA = 212
PALP_COMMAND_ACK_NVALUES = 4
PALP_COMMAND_ACK_RESULT_PARAM = 0
PALP_COMMAND_ACK_COMMAND = 1
PALP_COMMAND_ACK_RESULT = 2
PALP_COMMAND_ACK_REQUEST_ID = 3


def pack_palp_command_ack(buf, off, result_param, command, result, request_id):
    """Payload of PALP_COMMAND_ACK into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 8 > len(buf):
        return -1
    struct.pack_into('<iHBB', buf, off, result_param, command, result, request_id)
    n = 8
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_command_ack(buf, n, out, off=0):
    """Decode n payload bytes of PALP_COMMAND_ACK from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 8:
        b = buf
        o = off
        n = 8
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 8):
            b[i] = 0
    v = b[o] | (b[o + 1] << 8) | (b[o + 2] << 16) | (b[o + 3] << 24)
    v -= (v & 0x80000000) << 1
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6]
    out[2] = v
    v = b[o + 7]
    out[3] = v
    return n

MSG_ID_PALP_FAULT = 44107
PALP_FAULT_LEN = 47
PALP_FAULT_MIN_LEN = 47
PALP_FAULT_CRC_EXTRA = 48
PALP_FAULT_NVALUES = 4
PALP_FAULT_VALUE = 0
PALP_FAULT_CODE = 1
PALP_FAULT_LINK = 2
PALP_FAULT_TEXT = 3


def pack_palp_fault(buf, off, value, code, link, text):
    """Payload of PALP_FAULT into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 47 > len(buf):
        return -1
    struct.pack_into('<fHB40s', buf, off, value, code, link, text)
    n = 47
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_fault(buf, n, out, off=0):
    """Decode n payload bytes of PALP_FAULT from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 47:
        b = buf
        o = off
        n = 47
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 47):
            b[i] = 0
    v = struct.unpack_from('<f', b, o)[0]
    out[0] = v
    v = b[o + 4] | (b[o + 5] << 8)
    out[1] = v
    v = b[o + 6]
    out[2] = v
    out[3] = _cstr(b, o + 7, 40)
    return n

MSG_ID_PALP_SETUP_SIGNING = 44108
PALP_SETUP_SIGNING_LEN = 40
PALP_SETUP_SIGNING_MIN_LEN = 40
PALP_SETUP_SIGNING_CRC_EXTRA = 50
PALP_SETUP_SIGNING_NVALUES = 33
PALP_SETUP_SIGNING_INITIAL_TIMESTAMP = 0
PALP_SETUP_SIGNING_SECRET_KEY = 1


def pack_palp_setup_signing(buf, off, initial_timestamp, secret_key):
    """Payload of PALP_SETUP_SIGNING into buf[off:], zero-truncated; returns its length, -1 if buf is short."""
    if off + 40 > len(buf):
        return -1
    struct.pack_into('<Q32B', buf, off, initial_timestamp, secret_key[0], secret_key[1], secret_key[2], secret_key[3], secret_key[4], secret_key[5], secret_key[6], secret_key[7], secret_key[8], secret_key[9], secret_key[10], secret_key[11], secret_key[12], secret_key[13], secret_key[14], secret_key[15], secret_key[16], secret_key[17], secret_key[18], secret_key[19], secret_key[20], secret_key[21], secret_key[22], secret_key[23], secret_key[24], secret_key[25], secret_key[26], secret_key[27], secret_key[28], secret_key[29], secret_key[30], secret_key[31])
    n = 40
    while n > 1 and buf[off + n - 1] == 0:
        n -= 1
    return n


def unpack_palp_setup_signing(buf, n, out, off=0):
    """Decode n payload bytes of PALP_SETUP_SIGNING from buf[off:] into out (truncated bytes read as zero).

    Returns the payload bytes used, or -1 when n is 0 or runs past the end of buf.
    """
    if n < 1 or off + n > len(buf):
        return -1
    if n >= 40:
        b = buf
        o = off
        n = 40
    else:
        b = _Z
        o = 0
        for i in range(n):
            b[i] = buf[off + i]
        for i in range(n, 40):
            b[i] = 0
    v = struct.unpack_from('<Q', b, o)[0]
    out[0] = v
    v = b[o + 8]
    out[1] = v
    v = b[o + 9]
    out[2] = v
    v = b[o + 10]
    out[3] = v
    v = b[o + 11]
    out[4] = v
    v = b[o + 12]
    out[5] = v
    v = b[o + 13]
    out[6] = v
    v = b[o + 14]
    out[7] = v
    v = b[o + 15]
    out[8] = v
    v = b[o + 16]
    out[9] = v
    v = b[o + 17]
    out[10] = v
    v = b[o + 18]
    out[11] = v
    v = b[o + 19]
    out[12] = v
    v = b[o + 20]
    out[13] = v
    v = b[o + 21]
    out[14] = v
    v = b[o + 22]
    out[15] = v
    v = b[o + 23]
    out[16] = v
    v = b[o + 24]
    out[17] = v
    v = b[o + 25]
    out[18] = v
    v = b[o + 26]
    out[19] = v
    v = b[o + 27]
    out[20] = v
    v = b[o + 28]
    out[21] = v
    v = b[o + 29]
    out[22] = v
    v = b[o + 30]
    out[23] = v
    v = b[o + 31]
    out[24] = v
    v = b[o + 32]
    out[25] = v
    v = b[o + 33]
    out[26] = v
    v = b[o + 34]
    out[27] = v
    v = b[o + 35]
    out[28] = v
    v = b[o + 36]
    out[29] = v
    v = b[o + 37]
    out[30] = v
    v = b[o + 38]
    out[31] = v
    v = b[o + 39]
    out[32] = v
    return n
