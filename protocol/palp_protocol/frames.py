"""Real-time CAN frames: physical-unit dataclasses <-> header-less MAVLink-2 payloads.

API (units: mm, mm/s, N, N*mm, kPa gauge, us):
    Setpoint(seq, mode, ref[6], vel_mm_s[6], force_ff_n[6], flags=0, node=1,
             soft_dir=None, k_soft_n_mm=0.0, d_soft_n_s_mm=0.0)
        ref is the link displacement l_ref in mm (POSITION, HOLD) or the link force in N (FORCE).
        soft_dir (6,) is a direction in link space along which the board's position servo has
        stiffness k_soft_n_mm (N/mm) and damping d_soft_n_s_mm (N*s/mm) instead of its own
        gains, and no integral action (POSITION only; protocol/README.md, "Soft direction").
        It is normalised before it goes on the wire; None = no soft direction. CAN FD only.
    Telemetry(seq, setpoint_seq, t_us, status, mode, link_mm[6], p1_kpa[6], p2_kpa[6],
              wrench=None or (6,) [Fx, Fy, Fz N, Tx, Ty, Tz N*mm], node=1)
    encode_setpoint(sp, node=None, fd=True, stroke_mm=50.0) -> list[can.Message]
        1 frame on CAN FD (SETPOINT6), 6 on classic CAN (SETPOINT_LINK). Values outside the
        physical range are clamped and PALP_SP_FLAG_CLAMPED is set; a non-finite ref turns the
        frame into HOLD (the board keeps its current lengths) and is flagged too. A zero or
        non-finite soft_dir becomes no soft direction, flagged. A soft direction on classic
        CAN is a ValueError (SETPOINT_LINK cannot carry it).
    setpoint_to_raw(sp, stroke_mm=50.0) -> RawSetpoint   the integers that go on the wire
    encode_telemetry(tm, node=None, fd=True) -> list[can.Message]
        1 frame on CAN FD (TELEMETRY6); on classic: 6 TELEMETRY_LINK, WRENCH_FORCE and
        WRENCH_TORQUE when a wrench is given, then BOARD_STATUS last (it closes the sample).
    decode_frame(msg) -> Setpoint | Telemetry | SetpointLink | TelemetryLink | BoardStatus
                         | WrenchHalf | Rejected            NEVER raises, on any input
    ClassicTelemetryAssembler().feed(decoded) -> Telemetry | Rejected | None
        joins one classic sample (links + wrench halves + BOARD_STATUS) into a Telemetry.

The payload bytes are exactly what the mavgen-generated codec packs for the message (golden
vectors in protocol/vectors/ prove it); the struct layouts come from that generated module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import can
import numpy as np

from palp_protocol import ids
from palp_protocol.generated import palpation as mav

N_LINKS = 6
STROKE_MM = 50.0  # docs/ARCHITECTURE.md: l in 0..50 mm
UM_PER_MM = 1000.0
FORCE_OFFSET = 32768  # FORCE-mode ref is offset binary mN
FORCE_MAX_N = 32.767
VEL_MAX_MM_S = 327.67
KPA_PER_COUNT = 0.01  # p1, p2 on the wire: 0.01 kPa
LINK_MAX_MM = 65.535  # u16 um: what telemetry can carry
PRESSURE_MAX_KPA = 655.35

MODE_IDLE = mav.PALP_MODE_IDLE
MODE_HOLD = mav.PALP_MODE_HOLD
MODE_FORCE = mav.PALP_MODE_FORCE
MODE_POSITION = mav.PALP_MODE_POSITION
MODES = (MODE_IDLE, MODE_HOLD, MODE_FORCE, MODE_POSITION)
MODE_NAMES = {MODE_IDLE: "IDLE", MODE_HOLD: "HOLD", MODE_FORCE: "FORCE", MODE_POSITION: "POSITION"}

SP_FLAG_CLAMPED = mav.PALP_SP_FLAG_CLAMPED
SP_FLAG_RESYNC = mav.PALP_SP_FLAG_RESYNC
SP_FLAGS = SP_FLAG_CLAMPED | SP_FLAG_RESYNC  # every PALP_SP_FLAG bit; the others are refused
# the soft direction (SETPOINT6 extension): a unit vector in Q14, stiffness in 0.1 N/m (1e-4 N/mm),
# damping in 0.01 N*s/m (1e-5 N*s/mm); a receiver refuses a direction whose squared norm
# (Q28) is off 2**28 by more than SOFT_NORM_TOL (1 %), as the board does (palp_fw/kernels.py)
SOFT_Q = 16384
SOFT_K_PER_N_MM = 1e4
SOFT_D_PER_N_S_MM = 1e5
SOFT_K_MAX_N_MM = 65535 / SOFT_K_PER_N_MM
SOFT_D_MAX_N_S_MM = 65535 / SOFT_D_PER_N_S_MM
SOFT_NORM2_LO = (1 << 28) - (1 << 28) // 100
SOFT_NORM2_HI = (1 << 28) + (1 << 28) // 100
BOARD_TICKS = 1 << 30  # t_us counts modulo 2**30 (MicroPython's ticks_us period)
STATUS_FT_PRESENT = mav.PALP_STATUS_FT_PRESENT

_CLS = {m: mav.mavlink_map[m] for m in ids.RT_CLASS}
_STRUCT = {m: c.unpacker for m, c in _CLS.items()}
_LEN = {m: s.size for m, s in _STRUCT.items()}
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def fd_len(n: int) -> int:
    """Smallest CAN FD data length that holds n bytes."""
    for size in FD_LENGTHS:
        if size >= n:
            return size
    raise ValueError(f"{n} bytes do not fit one CAN FD frame (64 bytes)")


def _zeros6() -> np.ndarray:
    return np.zeros(N_LINKS)


@dataclass
class Setpoint:
    """Host -> board set-point for all six links, in physical units."""

    seq: int
    mode: int
    ref: np.ndarray  # (6,) mm (POSITION, HOLD) or N (FORCE)
    vel_mm_s: np.ndarray = field(default_factory=_zeros6)  # (6,) mm/s feed-forward
    force_ff_n: np.ndarray = field(default_factory=_zeros6)  # (6,) N feed-forward
    flags: int = 0
    node: int = 1
    soft_dir: np.ndarray | None = None  # (6,) unit vector in link space, None = no soft direction
    k_soft_n_mm: float = 0.0  # link-space stiffness along soft_dir, N/mm (= mN/um)
    d_soft_n_s_mm: float = 0.0  # link-space damping along soft_dir, N*s/mm


@dataclass
class Telemetry:
    """Board -> host sample of all six links, in physical units."""

    seq: int
    setpoint_seq: int
    t_us: int  # board time modulo 2**30
    status: int
    mode: int
    link_mm: np.ndarray  # (6,)
    p1_kpa: np.ndarray  # (6,) gauge
    p2_kpa: np.ndarray  # (6,) gauge
    wrench: np.ndarray | None = None  # (6,) Fx, Fy, Fz N; Tx, Ty, Tz N*mm
    node: int = 1


@dataclass
class SetpointLink:
    """One link's classic-CAN set-point (seq is the low 8 bits)."""

    node: int
    seq: int
    link: int
    mode: int
    ref: float  # mm or N, as Setpoint.ref
    vel_mm_s: float
    force_ff_n: float


@dataclass
class TelemetryLink:
    """One link's classic-CAN telemetry (seq is the low 8 bits)."""

    node: int
    seq: int
    link: int
    mode: int
    link_mm: float
    p1_kpa: float
    p2_kpa: float


@dataclass
class BoardStatus:
    """Classic-CAN frame closing one telemetry sample (seq, setpoint_seq: low 8 bits)."""

    node: int
    t_us: int
    status: int
    seq: int
    setpoint_seq: int


@dataclass
class WrenchHalf:
    """Classic-CAN half wrench: part 0 force (N, WRENCH_FORCE), part 1 torque (N*mm, WRENCH_TORQUE)."""

    node: int
    seq: int
    part: int
    values: np.ndarray  # (3,)


@dataclass
class Rejected:
    """A frame that was not accepted, and why. Decoders return this instead of raising."""

    reason: str
    can_id: int | None
    data: bytes


Decoded = Setpoint | Telemetry | SetpointLink | TelemetryLink | BoardStatus | WrenchHalf | Rejected


# ----------------------------------------------------------------------------- encoding


@dataclass
class RawSetpoint:
    """The wire integers of a set-point after clamping."""

    seq: int
    mode: int
    flags: int
    ref: list[int]
    vel: list[int]
    force_ff: list[int]
    soft_dir: list[int] = field(default_factory=lambda: [0] * N_LINKS)  # Q14; all zero: none
    k_soft: int = 0  # 0.1 N/m
    d_soft: int = 0  # 0.01 N*s/m


def _clamp_round(values, scale: float, lo: int, hi: int, n: int = N_LINKS) -> tuple[list[int], bool, bool]:
    """Scale, round and clamp n values. Returns (ints, clamped, non_finite); NaN becomes 0."""
    # plain Python: for six numbers it is several times faster than numpy
    if type(values) is np.ndarray and values.dtype == np.float64 and values.shape == (n,):
        # fast path, the 1 kHz case: all finite and in range (the same round() as below)
        vals = values.tolist()
        if math.isfinite(sum(vals)):
            out = [round(x * scale) for x in vals]
            if lo <= min(out) and max(out) <= hi:
                return out, False, False
    vals = values.tolist() if isinstance(values, np.ndarray) else list(values)
    if len(vals) != n:
        raise ValueError(f"expected {n} values, got shape {np.shape(values)}")
    out = []
    clamped = bad = False
    for x in vals:
        try:
            x = float(x)
        except (TypeError, ValueError):
            raise ValueError(f"expected {n} numbers, got {values!r}") from None
        if not math.isfinite(x):
            bad = True
            out.append(0)
            continue
        r = round(x * scale)
        if r < lo:
            r, clamped = lo, True
        elif r > hi:
            r, clamped = hi, True
        out.append(r)
    return out, clamped, bad


def setpoint_to_raw(sp: Setpoint, stroke_mm: float = STROKE_MM) -> RawSetpoint:
    """Clamp a set-point to the physical range and convert it to wire integers.

    ValueError for a mode that is not a PALP_MODE or arrays of the wrong shape (programming
    errors); out-of-range values are clamped and flagged, never raised.
    """
    mode = int(sp.mode)
    if mode not in MODES:
        raise ValueError(f"set-point mode {sp.mode!r} is not a PALP_MODE (0 IDLE, 1 HOLD, 2 FORCE, 3 POSITION)")
    flags = int(sp.flags)
    if flags & ~SP_FLAGS:
        raise ValueError(f"set-point flags 0x{flags:x} hold bits that are not PALP_SP_FLAG (1 CLAMPED, 2 RESYNC)")
    flags &= ~SP_FLAG_CLAMPED
    if mode == MODE_FORCE:
        ref, c1, bad_ref = _clamp_round(sp.ref, UM_PER_MM, -32767, 32767)
        ref = [v + FORCE_OFFSET for v in ref]
    else:
        hi = int(round(min(stroke_mm, LINK_MAX_MM) * UM_PER_MM))
        ref, c1, bad_ref = _clamp_round(sp.ref, UM_PER_MM, 0, hi)
    vel, c2, bad_vel = _clamp_round(sp.vel_mm_s, 100.0, -32767, 32767)
    ff, c3, bad_ff = _clamp_round(sp.force_ff_n, UM_PER_MM, -32767, 32767)
    if bad_ref and mode != MODE_IDLE:
        # a NaN reference cannot be obeyed: HOLD keeps the lengths the board has now
        mode = MODE_HOLD
        ref = [0] * N_LINKS
    soft, ks, ds, c4 = _soft_raw(sp)
    if c1 or c2 or c3 or c4 or bad_ref or bad_vel or bad_ff:
        flags |= SP_FLAG_CLAMPED
    return RawSetpoint(int(sp.seq) & 0xFFFF, mode, flags, ref, vel, ff, soft, ks, ds)


_NO_SOFT = (0,) * N_LINKS


def _gain_raw(x, scale: float, what: str) -> tuple[int, bool]:
    """A soft gain in wire units, clamped to 0..65535 (flagged); non-finite -> 0, flagged."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {x!r}") from None
    if not math.isfinite(x):
        return 0, True
    r = round(x * scale)
    if r < 0:
        return 0, True
    if r > 65535:
        return 65535, True
    return r, False


def _soft_raw(sp: Setpoint) -> tuple[list[int], int, int, bool]:
    """(soft_dir Q14, k_soft, d_soft, clamped) of a set-point. No soft direction: zeros (and the
    gains, meaningless without one, are not sent); a zero or non-finite direction: zeros, flagged."""
    if sp.soft_dir is None:
        return list(_NO_SOFT), 0, 0, False
    try:
        u = [float(x) for x in np.asarray(sp.soft_dir, dtype=float).reshape(-1)]
    except (TypeError, ValueError):
        raise ValueError(f"soft_dir must be {N_LINKS} numbers or None, got {sp.soft_dir!r}") from None
    if len(u) != N_LINKS:
        raise ValueError(f"soft_dir must have {N_LINKS} values (one per link), got shape {np.shape(sp.soft_dir)}")
    norm = math.hypot(*u) if all(math.isfinite(x) for x in u) else 0.0
    if not (norm > 0.0 and math.isfinite(norm)):
        return list(_NO_SOFT), 0, 0, True
    q = [round(x / norm * SOFT_Q) for x in u]
    ks, ck = _gain_raw(sp.k_soft_n_mm, SOFT_K_PER_N_MM, "k_soft_n_mm")
    ds, cd = _gain_raw(sp.d_soft_n_s_mm, SOFT_D_PER_N_S_MM, "d_soft_n_s_mm")
    return q, ks, ds, ck or cd


def soft_dir_ok(q) -> bool:
    """A Q14 soft direction a receiver takes: all zero, or squared norm within 1 % of 2**28."""
    n2 = sum(int(v) * int(v) for v in q)
    return n2 == 0 or SOFT_NORM2_LO <= n2 <= SOFT_NORM2_HI


def _truncate(payload: bytes) -> bytes:
    n = len(payload)
    while n > 1 and payload[n - 1] == 0:
        n -= 1
    return payload[:n]


def _frame(msg_id: int, node: int, payload: bytes, fd: bool) -> can.Message:
    data = _truncate(payload)
    if fd:
        data = data + bytes(fd_len(len(data)) - len(data))
    return can.Message(arbitration_id=ids.rt_id(msg_id, node), is_extended_id=True, data=data,
                       is_fd=fd, bitrate_switch=fd)


def encode_setpoint(sp: Setpoint, node: int | None = None, fd: bool = True,
                    stroke_mm: float = STROKE_MM) -> list[can.Message]:
    """Frames for one set-point: 1 SETPOINT6 (FD) or 6 SETPOINT_LINK (classic)."""
    return encode_raw_setpoint(setpoint_to_raw(sp, stroke_mm), sp.node if node is None else node, fd)


def encode_raw_setpoint(r: RawSetpoint, node: int, fd: bool = True) -> list[can.Message]:
    """Frames for set-point wire integers already clamped by :func:`setpoint_to_raw`."""
    if fd:
        payload = _STRUCT[ids.MSG_SETPOINT6].pack(r.seq, *r.ref, *r.vel, *r.force_ff, r.mode, r.flags,
                                                  *r.soft_dir, r.k_soft, r.d_soft)
        return [_frame(ids.MSG_SETPOINT6, node, payload, True)]
    if any(r.soft_dir):
        raise ValueError("a soft direction needs CAN FD: classic CAN's SETPOINT_LINK cannot carry it "
                         "(send it on CAN FD as SETPOINT6, or leave soft_dir None)")
    s = _STRUCT[ids.MSG_SETPOINT_LINK]
    return [
        _frame(ids.MSG_SETPOINT_LINK, node,
               s.pack(r.ref[i], r.vel[i], r.force_ff[i], r.seq & 0xFF, i | (r.mode << 4)), False)
        for i in range(N_LINKS)
    ]


def _telemetry_raw(tm: Telemetry):
    link, _, _ = _clamp_round(tm.link_mm, UM_PER_MM, 0, 65535)
    p1, _, _ = _clamp_round(tm.p1_kpa, 100.0, 0, 65535)
    p2, _, _ = _clamp_round(tm.p2_kpa, 100.0, 0, 65535)
    status = int(tm.status) & 0xFFFF
    if tm.wrench is None:
        w = [0] * 6
        status &= ~STATUS_FT_PRESENT
    else:
        wa = np.asarray(tm.wrench, dtype=float).reshape(-1)
        if wa.shape != (6,):
            raise ValueError(f"wrench must have 6 values (Fx, Fy, Fz N, Tx, Ty, Tz N*mm), got {np.shape(tm.wrench)}")
        f, _, _ = _clamp_round(wa[:3], UM_PER_MM, -32768, 32767, n=3)
        t, _, _ = _clamp_round(wa[3:], 10.0, -32768, 32767, n=3)
        w = f + t
        status |= STATUS_FT_PRESENT
    mode = int(tm.mode)
    if mode not in MODES:
        raise ValueError(f"telemetry mode {tm.mode!r} is not a PALP_MODE (0 IDLE, 1 HOLD, 2 FORCE, 3 POSITION)")
    return link, p1, p2, w, status, mode


def encode_telemetry(tm: Telemetry, node: int | None = None, fd: bool = True) -> list[can.Message]:
    """Frames for one telemetry sample (see module docstring for the classic order)."""
    node = tm.node if node is None else node
    link, p1, p2, w, status, mode = _telemetry_raw(tm)
    seq = int(tm.seq) & 0xFFFF
    sp_seq = int(tm.setpoint_seq) & 0xFFFF
    t_us = int(tm.t_us) % BOARD_TICKS
    if fd:
        payload = _STRUCT[ids.MSG_TELEMETRY6].pack(t_us, seq, sp_seq, status, *link, *p1, *p2, mode, *w)
        return [_frame(ids.MSG_TELEMETRY6, node, payload, True)]
    s = _STRUCT[ids.MSG_TELEMETRY_LINK]
    out = [_frame(ids.MSG_TELEMETRY_LINK, node, s.pack(link[i], p1[i], p2[i], seq & 0xFF, i | (mode << 4)), False)
           for i in range(N_LINKS)]
    if tm.wrench is not None:
        out.append(_frame(ids.MSG_WRENCH_FORCE, node, _STRUCT[ids.MSG_WRENCH_FORCE].pack(*w[:3], seq & 0xFF), False))
        out.append(_frame(ids.MSG_WRENCH_TORQUE, node, _STRUCT[ids.MSG_WRENCH_TORQUE].pack(*w[3:], seq & 0xFF),
                          False))
    out.append(_frame(ids.MSG_BOARD_STATUS, node,
                      _STRUCT[ids.MSG_BOARD_STATUS].pack(t_us, status, seq & 0xFF, sp_seq & 0xFF), False))
    return out


# ----------------------------------------------------------------------------- decoding


def _ref_to_physical(raw, mode: int):
    if mode == MODE_FORCE:
        return (np.asarray(raw, dtype=float) - FORCE_OFFSET) / UM_PER_MM
    return np.asarray(raw, dtype=float) / UM_PER_MM


def decode_frame(msg) -> Decoded:
    """Decode one real-time frame. Never raises: anything unusable comes back as Rejected."""
    try:
        can_id = int(msg.arbitration_id)
        data = bytes(msg.data)
    except Exception:
        return Rejected(f"not a CAN message: {type(msg).__name__}", None, b"")
    try:
        return _decode(msg, can_id, data)
    except Exception as exc:  # last line of defence: a decoder bug must not stop the session
        return Rejected(f"decoder error: {exc}", can_id, data)


def _id_check(can_id: int):
    """(message type, node) of a 29-bit real-time id, or the reason it is not one (a str)."""
    if not 0 <= can_id <= ids.ID_MASK:
        return f"id 0x{can_id:x} is not a 29-bit CAN id"
    cls, mt, node = ids.parse_id(can_id)
    if ids.is_control_class(cls):
        return "control-plane frame: feed it to the reassembler"
    want_cls = ids.RT_CLASS.get(mt)
    if want_cls is None:
        return f"unknown real-time message type {mt} (class {cls})"
    if want_cls != cls:
        return f"message {mt} travels in class {want_cls}, got class {cls}"
    if not ids.NODE_MIN <= node <= ids.NODE_MAX:
        return f"node {node} is reserved"
    return mt, node


# the verdict on an id depends on the id alone: remember it (bounded, so fuzzing cannot grow it)
_ID_CACHE: dict[int, object] = {}
_TEL_SCALE = np.array([UM_PER_MM] * 6 + [100.0] * 12)


def _decode(msg, can_id: int, data: bytes) -> Decoded:
    if getattr(msg, "is_error_frame", False):
        return Rejected("CAN error frame", can_id, data)
    if getattr(msg, "is_remote_frame", False):
        return Rejected("remote (RTR) frame", can_id, data)
    if not getattr(msg, "is_extended_id", True):
        return Rejected(f"11-bit id 0x{can_id:03x}: palp uses 29-bit ids only", can_id, data)
    verdict = _ID_CACHE.get(can_id)
    if verdict is None:
        verdict = _id_check(can_id)
        if len(_ID_CACHE) < 4096:
            _ID_CACHE[can_id] = verdict
    if type(verdict) is str:
        return Rejected(verdict, can_id, data)
    mt, node = verdict
    n = len(data)
    if n == 0:
        return Rejected("empty frame: a payload has at least one byte", can_id, data)
    if n > 64:
        return Rejected(f"{n} data bytes: more than one CAN FD frame", can_id, data)
    size = _LEN[mt]
    if n > size and any(data[size:]):
        return Rejected(f"{n - size} bytes past the {size}-byte payload are not zero padding", can_id, data)
    payload = data[:size] if n >= size else data + bytes(size - n)
    v = _STRUCT[mt].unpack(payload)
    if mt == ids.MSG_SETPOINT6:
        mode = v[19]
        if mode not in MODES:
            return Rejected(f"set-point mode {mode} is not a PALP_MODE", can_id, data)
        if v[20] & ~SP_FLAGS:
            return Rejected(f"set-point flags 0x{v[20]:x} hold bits that are not PALP_SP_FLAG", can_id, data)
        soft = None
        if any(v[21:27]):
            if not soft_dir_ok(v[21:27]):
                return Rejected(f"set-point soft direction {list(v[21:27])} (Q14) is not a unit vector "
                                "(squared norm off 2**28 by more than 1 %)", can_id, data)
            soft = np.asarray(v[21:27], dtype=float) / SOFT_Q
        return Setpoint(seq=v[0], mode=mode, ref=_ref_to_physical(v[1:7], mode),
                        vel_mm_s=np.asarray(v[7:13], dtype=float) / 100.0,
                        force_ff_n=np.asarray(v[13:19], dtype=float) / UM_PER_MM, flags=v[20], node=node,
                        soft_dir=soft, k_soft_n_mm=v[27] / SOFT_K_PER_N_MM,
                        d_soft_n_s_mm=v[28] / SOFT_D_PER_N_S_MM)
    if mt == ids.MSG_TELEMETRY6:
        if v[0] >= BOARD_TICKS:
            return Rejected(f"board time t_us {v[0]} is not below 2**30", can_id, data)
        if v[22] not in MODES:
            return Rejected(f"telemetry mode {v[22]} is not a PALP_MODE", can_id, data)
        status = v[3]
        wrench = None
        if status & STATUS_FT_PRESENT:
            w = np.asarray(v[23:29], dtype=float)
            wrench = np.concatenate([w[:3] / UM_PER_MM, w[3:] / 10.0])
        # one conversion and one division (element-wise, so the same values as three)
        a = np.array(v[4:22], dtype=float)
        a /= _TEL_SCALE
        return Telemetry(seq=v[1], setpoint_seq=v[2], t_us=v[0], status=status, mode=v[22],
                         link_mm=a[0:6], p1_kpa=a[6:12], p2_kpa=a[12:18], wrench=wrench, node=node)
    if mt in (ids.MSG_SETPOINT_LINK, ids.MSG_TELEMETRY_LINK):
        link, mode = v[4] & 0x0F, v[4] >> 4
        if link >= N_LINKS:
            return Rejected(f"link index {link} outside 0..5", can_id, data)
        if mode not in MODES:
            return Rejected(f"mode {mode} is not a PALP_MODE", can_id, data)
        if mt == ids.MSG_SETPOINT_LINK:
            ref = (v[0] - FORCE_OFFSET) / UM_PER_MM if mode == MODE_FORCE else v[0] / UM_PER_MM
            return SetpointLink(node, v[3], link, mode, ref, v[1] / 100.0, v[2] / UM_PER_MM)
        return TelemetryLink(node, v[3], link, mode, v[0] / UM_PER_MM, v[1] / 100.0, v[2] / 100.0)
    if mt == ids.MSG_BOARD_STATUS:
        if v[0] >= BOARD_TICKS:
            return Rejected(f"board time t_us {v[0]} is not below 2**30", can_id, data)
        return BoardStatus(node, v[0], v[1], v[2], v[3])
    # WRENCH_FORCE (mN) or WRENCH_TORQUE (0.1 N*mm)
    vals = np.asarray(v[0:3], dtype=float)
    if mt == ids.MSG_WRENCH_FORCE:
        return WrenchHalf(node, v[3], 0, vals / UM_PER_MM)
    return WrenchHalf(node, v[3], 1, vals / 10.0)


# ----------------------------------------------------------------------------- classic assembly


def unwrap_seq8(seq8: int, near: int) -> int:
    """The 16-bit sequence number with low byte seq8 closest at or below ``near`` (mod 65536)."""
    return (near - ((near - seq8) & 0xFF)) & 0xFFFF


class ClassicTelemetryAssembler:
    """Join classic-CAN frames of one sample into a Telemetry.

    The board sends TELEMETRY_LINK 0..5, then (with F/T) WRENCH_FORCE and WRENCH_TORQUE, then
    BOARD_STATUS.
    The status frame closes the sample: it yields a Telemetry when every link frame with the
    same 8-bit seq arrived, else a Rejected naming the missing links. ``last_setpoint_seq``
    (the host's newest sent set-point seq) widens the echoed 8-bit set-point seq to 16 bits.
    """

    def __init__(self) -> None:
        self._links: dict[int, dict[int, TelemetryLink]] = {}
        self._wrench: dict[int, dict[int, WrenchHalf]] = {}
        self._seq16: dict[int, int] = {}
        self.last_setpoint_seq = 0

    def feed(self, d: Decoded) -> Telemetry | Rejected | None:
        if isinstance(d, TelemetryLink):
            per = self._links.setdefault(d.node, {})
            if per and next(iter(per.values())).seq != d.seq:
                per.clear()  # a new sample started: the old one never closed
            per[d.link] = d
            return None
        if isinstance(d, WrenchHalf):
            self._wrench.setdefault(d.node, {})[d.part] = d
            return None
        if not isinstance(d, BoardStatus):
            return None
        per = self._links.pop(d.node, {})
        halves = self._wrench.pop(d.node, {})
        missing = [i for i in range(N_LINKS) if i not in per or per[i].seq != d.seq]
        if missing:
            return Rejected(f"classic telemetry seq {d.seq} from node {d.node} is missing links {missing}",
                            None, b"")
        prev = self._seq16.get(d.node)
        seq16 = d.seq if prev is None else unwrap_seq8(d.seq, (prev + 128) & 0xFFFF)
        self._seq16[d.node] = seq16
        links = [per[i] for i in range(N_LINKS)]
        wrench = None
        if d.status & STATUS_FT_PRESENT:
            if 0 in halves and 1 in halves and halves[0].seq == d.seq == halves[1].seq:
                wrench = np.concatenate([halves[0].values, halves[1].values])
            else:
                return Rejected(f"classic telemetry seq {d.seq} from node {d.node}: wrench halves missing",
                                None, b"")
        return Telemetry(seq=seq16, setpoint_seq=unwrap_seq8(d.setpoint_seq, self.last_setpoint_seq),
                         t_us=d.t_us, status=d.status, mode=links[0].mode,
                         link_mm=np.array([x.link_mm for x in links]),
                         p1_kpa=np.array([x.p1_kpa for x in links]),
                         p2_kpa=np.array([x.p2_kpa for x in links]), wrench=wrench, node=d.node)


def is_finite_setpoint(sp: Setpoint) -> bool:
    """True when every value of the set-point is a finite number."""
    return all(math.isfinite(float(x)) for arr in (sp.ref, sp.vel_mm_s, sp.force_ff_n)
               for x in np.asarray(arr, dtype=float).reshape(-1))
