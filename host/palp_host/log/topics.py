"""Every MCAP / live channel palp writes: topic name, JSON schema, and a pure record builder.

Records are plain dicts of JSON types in physical units (mm, N, N·mm, kPa, N/mm, s); arrays are
lists. Non-finite floats become ``null`` (JSON has no NaN, and Foxglove's parser rejects it), which
is why numeric fields are typed ``["number", "null"]``.

The builders take duck-typed objects (docs/ARCHITECTURE.md and issue #7):

- telemetry: ``seq, setpoint_seq, t_us, status, mode, link_mm, p1_kpa, p2_kpa, wrench``
- set-point: ``seq, mode, ref_mm, vel_mm_s, force_ff_n, flags``
- the host pipeline's cycle (``palp_host.control.pipeline.Cycle``): ``h, F_e, w_ext, wrench_world,
  contact, k_target, k_xyz, realized_stiffness, depth_mm, h_r, h_cmd, hdot_cmd`` where ``contact``
  is ``None`` or has ``point_mm, normal, face, force_n`` (platform frame)
- the plant's truth: ``t_s, pose, contact_point, contact_force, leg_lengths``

Foxglove channels (``/scene``, ``/tf``) are in metres (Foxglove's unit), frames ``world`` and
``platform``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from palp_host.control.kinematics import rotation_rpy
from palp_host.log import foxglove_schemas as fx

CAN_FRAMES = "/can/frames"
TELEMETRY = "/board/telemetry"
SETPOINT = "/host/setpoint"
OBSERVER = "/host/observer"
POSE = "/host/pose"
CONTACT = "/host/contact"
STIFFNESS = "/host/stiffness"
CYCLE = "/host/cycle"
TRUTH = "/sim/truth"
EVENTS = "/events"
SCENE = "/scene"
TF = "/tf"

WORLD_FRAME = "world"
PLATFORM_FRAME = "platform"
MESH_ENTITY_ID = "tissue"
CONTACT_ENTITY_ID = "contact"

# --------------------------------------------------------------------------- schema helpers

_NUM = {"type": ["number", "null"]}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}


def _vec(n: int, unit: str, nullable: bool = False) -> dict:
    s = {"type": "array", "items": _NUM, "minItems": n, "maxItems": n, "description": unit}
    if nullable:
        s["type"] = ["array", "null"]
    return s


def _obj(title: str, description: str, props: dict, required: Iterable[str] | None = None) -> dict:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": sorted(props) if required is None else list(required),
    }


@dataclass(frozen=True)
class Topic:
    """One channel: its topic, schema name (as Foxglove / PlotJuggler see it) and JSON schema."""

    name: str
    schema_name: str
    schema: dict


_H = "hand vector [x, y, z, phi, theta, psi] (mm, rad)"


def _event_schema() -> dict:
    """foxglove.Log, plus palp's own event fields."""
    sch = fx.schema("foxglove.Log")
    sch["description"] = "faults and session events (a foxglove.Log with palp's own fields)"
    sch["properties"].update({
        "severity": {"type": "string", "enum": ["debug", "info", "warning", "error", "fault"]},
        "source": _STR,
        "code": _STR,
        "text": _STR,
    })
    sch["required"] = ["timestamp", "level", "message", "severity", "source", "code", "text"]
    return sch


TOPICS: dict[str, Topic] = {
    t.name: t
    for t in [
        Topic("/can/frames", "palp.CanFrame", _obj("palp.CanFrame", "one raw CAN frame, either direction", {
            "t_s": {"type": "number", "description": "the frame's own timestamp, s"},
            "direction": {"type": "string", "enum": ["tx", "rx"]},
            "id": {"type": "integer", "minimum": 0},
            "extended": _BOOL,
            "fd": _BOOL,
            "brs": _BOOL,
            "remote": _BOOL,
            "error": _BOOL,
            "dlc": {"type": "integer", "minimum": 0, "maximum": 64},
            "data": {"type": "string", "description": "payload bytes, lowercase hex"},
        })),
        Topic("/board/telemetry", "palp.Telemetry", _obj("palp.Telemetry", "decoded board telemetry", {
            "seq": _INT,
            "setpoint_seq": _INT,
            "t_us": {"type": "integer", "description": "board time, us"},
            "status": {"type": "integer", "description": "status flag bits"},
            "status_flags": {"type": "array", "items": _STR, "description": "names of the set bits"},
            "mode": _INT,
            "link_mm": _vec(6, "link displacement, mm"),
            "p1_kpa": _vec(6, "head-side pressure, kPa gauge"),
            "p2_kpa": _vec(6, "rod-side pressure, kPa gauge"),
            "wrench": _vec(6, "F/T wrench [fx, fy, fz (N), tx, ty, tz (N mm)], null without sensor", True),
        })),
        Topic("/host/setpoint", "palp.Setpoint", _obj("palp.Setpoint", "set-point sent to the board", {
            "seq": _INT,
            "mode": _INT,
            "ref_mm": _vec(6, "link reference, mm (N in force mode)"),
            "vel_mm_s": _vec(6, "velocity feed-forward, mm/s"),
            "force_ff_n": _vec(6, "force feed-forward, N"),
            "flags": _INT,
            "soft_dir": _vec(6, "board render mode: the servo's soft direction, unit vector in link space "
                                "(absent: none)"),
            "k_soft_n_mm": {"type": "number", "description": "link-space stiffness along soft_dir, N/mm"},
            "d_soft_n_s_mm": {"type": "number", "description": "link-space damping along soft_dir, N s/mm"},
        }, required=sorted(["seq", "mode", "ref_mm", "vel_mm_s", "force_ff_n", "flags"]))),
        Topic("/host/observer", "palp.Observer", _obj("palp.Observer", "disturbance observer estimates", {
            "f_e_n": _vec(6, "per-link external load F_e, N (positive compresses the link)"),
            "w_ext": _vec(6, "external wrench -J^T F_e: force (N, world axes), generalised torque (N mm/rad)"),
            "wrench_world": _vec(6, "operator wrench: force (N) and torque about world x, y, z (N mm)", True),
        }, required=["f_e_n", "w_ext"])),
        Topic("/host/pose", "palp.Pose", _obj("palp.Pose", "platform pose and compliance references", {
            "h": _vec(6, "measured " + _H),
            "h_r": _vec(6, "compliance reference H_r " + _H),
            "h_cmd": _vec(6, "reference-model output " + _H),
            "hdot_cmd": _vec(6, "reference-model velocity (mm/s, rad/s)"),
        })),
        Topic("/host/contact", "palp.Contact", _obj("palp.Contact", "detected contact (Eq. 9 line with the mesh)", {
            "in_contact": _BOOL,
            "point_mm": _vec(3, "contact point, platform frame, mm", True),
            "point_world_mm": _vec(3, "contact point, world frame, mm", True),
            "normal": _vec(3, "outward surface normal, platform frame", True),
            "face": {"type": ["integer", "null"], "description": "mesh face index"},
            "force_n": _vec(3, "operator's force f_t, N, platform axes", True),
            "force_world_n": _vec(3, "operator's force f_t, N, world axes", True),
            "force_mag_n": _NUM,
        })),
        Topic("/host/stiffness", "palp.Stiffness", _obj("palp.Stiffness", "target and realized stiffness", {
            "k_target_n_mm": _NUM,
            "k_alloc_n_mm": _vec(3, "allocated [Kx, Ky, Kz], N/mm", True),
            "k_realized_n_mm": _NUM,
            "depth_mm": _NUM,
        }, required=["k_target_n_mm", "k_alloc_n_mm", "k_realized_n_mm"])),
        Topic("/host/cycle", "palp.Cycle", _obj("palp.Cycle", "per-cycle deadline accounting", {
            "seq": _INT,
            "compute_us": _NUM,
            "late": {"type": "boolean", "description": "this cycle's set-point missed its deadline"},
            "missed_telemetry": {"type": "integer", "description": "telemetry frames skipped before this one"},
            "late_total": _INT,
            "missed_total": _INT,
        }, required=["compute_us", "late", "missed_telemetry"])),
        Topic("/sim/truth", "palp.Truth", _obj("palp.Truth", "simulator ground truth", {
            "t_s": _NUM,
            "h": _vec(6, "true " + _H),
            "contact_point_mm": _vec(3, "true contact point, platform frame, mm", True),
            "contact_force_n": _vec(3, "force of the finger on the model, N, world", True),
            "leg_length_mm": _vec(6, "joint-to-joint leg lengths, mm"),
            "link_mm": _vec(6, "true link displacement, mm", True),
            "link_force_n": _vec(6, "pneumatic link force p1 A1 - p2 A2, N", True),
            "velocity": _vec(6, "platform velocity [vx, vy, vz (mm/s), wx, wy, wz (rad/s)], world", True),
            "finger_mm": _vec(3, "fingertip pad centre, world, mm", True),
        }, required=["t_s", "h", "contact_point_mm", "contact_force_n", "leg_length_mm"])),
        Topic("/events", "foxglove.Log", _event_schema()),
        Topic("/scene", "foxglove.SceneUpdate", fx.schema("foxglove.SceneUpdate")),
        Topic("/tf", "foxglove.FrameTransform", fx.schema("foxglove.FrameTransform")),
    ]
}

EVENT_LEVELS = ("debug", "info", "warning", "error", "fault")


# --------------------------------------------------------------------------- value helpers


def _f(x: Any) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _floats(a: Any, n: int | None = None) -> list | None:
    """Array-like to a list of floats (non-finite -> None); None stays None."""
    if a is None:
        return None
    if type(a) is list and all(type(v) is float for v in a):
        vals = a[:]  # what the writer process's cycle rows hold (log/cycle_row.py): no numpy trip
    elif isinstance(a, np.ndarray) and a.dtype == np.float64:
        vals = a.ravel().tolist()
    else:
        vals = np.asarray(a, dtype=float).ravel().tolist()
    if n is not None and len(vals) != n:
        raise ValueError(f"expected {n} values, got {len(vals)}")
    total = sum(vals)
    if total - total == 0.0:  # fast path: every value finite (a NaN or inf anywhere makes this NaN)
        return vals
    return [v if math.isfinite(v) else None for v in vals]


def _optional(obj: Any, name: str, n: int) -> list | None:
    """Attribute ``name`` as n floats, or None when the object lacks it."""
    value = getattr(obj, name, None)
    return None if value is None else _floats(value, n)


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    for name in names:
        v = getattr(obj, name, None)
        if v is not None:
            return v
    return default


def rotation_matrix(h: Any) -> np.ndarray:
    """R = Rz(phi) Ry(theta) Rx(psi) for h = [x, y, z, phi, theta, psi] (Paul's RPY, seed 1)."""
    return rotation_rpy(float(h[3]), float(h[4]), float(h[5]))


def quaternion_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of rotation matrix R (Shepperd's method, w >= 0)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


def platform_to_world(h: Any, p_mm: Any) -> np.ndarray:
    """A platform-frame point (mm) in world coordinates at pose h."""
    h = np.asarray(h, dtype=float)
    return rotation_matrix(h) @ np.asarray(p_mm, dtype=float) + h[:3]


# --------------------------------------------------------------------------- record builders


def can_frame_record(direction: str, msg: Any) -> dict:
    """``/can/frames`` from a ``can.Message`` (or anything with its attributes)."""
    if direction not in ("tx", "rx"):
        raise ValueError(f"direction must be 'tx' or 'rx', got {direction!r}")
    data = bytes(msg.data or b"")
    return {
        "t_s": float(msg.timestamp or 0.0),
        "direction": direction,
        "id": int(msg.arbitration_id),
        "extended": bool(msg.is_extended_id),
        "fd": bool(getattr(msg, "is_fd", False)),
        "brs": bool(getattr(msg, "bitrate_switch", False)),
        "remote": bool(getattr(msg, "is_remote_frame", False)),
        "error": bool(getattr(msg, "is_error_frame", False)),
        "dlc": int(msg.dlc),
        "data": data.hex(),
    }


@functools.lru_cache(maxsize=1)
def board_status_names() -> dict[int, str]:
    """Bit value -> name of the dialect's PALP_STATUS flags (``armed``, ``watchdog``, ...)."""
    try:
        from palp_protocol.generated import palpation as mav
    except ImportError:  # protocol not built: bits are logged by number
        return {}
    out = {}
    for key in dir(mav):
        value = getattr(mav, key)
        if key.startswith("PALP_STATUS_") and not key.endswith("ENUM_END") and isinstance(value, int):
            if value and value & (value - 1) == 0:
                out[value] = key[len("PALP_STATUS_"):].lower()
    return out


# PALP_FAULT code -> (what happened, how to show its value). The board's own text is at most 40
# characters (char[40]) and gets cut; these are the host's full wording. Values are in the units
# the firmware reports them in (palp_fw.safety: ms, 0.01 kPa, um, raw counts).
_FAULT_WORDING = {
    1: ("watchdog: no valid set-point within the watchdog period", lambda v: f"{v:g} ms since the last one"),
    2: ("chamber pressure above p_max_kpa", lambda v: f"{v / 100:.1f} kPa"),
    3: ("link left its soft position limits", lambda v: f"at {v / 1000:.2f} mm"),
    4: ("sensor implausible (pressure ADC on its rail, encoder jump or stuck reading)",
        lambda v: f"raw value {v:g}"),
    5: ("supply pressure lost: a fed chamber is not filling", lambda v: f"chamber at {v / 100:.1f} kPa"),
    6: ("control tick overran its period", lambda v: f"{v:g} us"),
    7: ("CAN controller error (bus-off or overflow)", lambda v: f"controller error code {v:g}"),
    8: ("calibration failed", lambda v: f"link or channel {v:g}"),
    9: ("internal firmware error", None),
}


def board_fault_text(code: int, link: int, value: float, board_text: str = "") -> str:
    """One board fault report (PALP_FAULT) as a sentence: where, what, and its value with a unit.

    ``link`` 255 is the board as a whole; links are numbered from 0 as on the wire."""
    where = "board" if link == 255 else f"link {link}"
    board_text = board_text.rstrip("\0").strip()
    what, show = _FAULT_WORDING.get(int(code), (None, None))
    if what is None:
        return f"{where}: fault code {code}: {board_text or 'no detail'} (value {value:g})"
    if show is None:  # the board's text is the detail (an exception's message)
        return f"{where}: {what}" + (f": {board_text}" if board_text else "")
    return f"{where}: {what} ({show(value)})"


def status_flag_names(status: int, names: Mapping[int, str] | None = None) -> list[str]:
    """Names of the set bits of ``status``; ``names`` maps bit value (1 << n) to a name
    (default: the dialect's PALP_STATUS flags); unnamed bits read ``bitN``."""
    if names is None:
        names = board_status_names()
    out = []
    status = int(status)
    bit = 0
    while status >> bit:
        value = 1 << bit
        if status & value:
            out.append(names.get(value, f"bit{bit}"))
        bit += 1
    return out


def telemetry_record(tel: Any, flag_names: Mapping[int, str] | None = None) -> dict:
    """``/board/telemetry`` from a decoded telemetry frame."""
    status = int(tel.status)
    wrench = getattr(tel, "wrench", None)
    return {
        "seq": int(tel.seq),
        "setpoint_seq": int(tel.setpoint_seq),
        "t_us": int(tel.t_us),
        "status": status,
        "status_flags": status_flag_names(status, flag_names),
        "mode": int(getattr(tel, "mode", 0) or 0),
        "link_mm": _floats(tel.link_mm, 6),
        "p1_kpa": _floats(tel.p1_kpa, 6),
        "p2_kpa": _floats(tel.p2_kpa, 6),
        "wrench": _floats(wrench, 6) if wrench is not None else None,
    }


def setpoint_record(sp: Any) -> dict:
    """``/host/setpoint`` from the set-point the host sent (with the board render mode's soft
    direction, k_soft and d_soft when it carries one)."""
    rec = {
        "seq": int(sp.seq),
        "mode": int(sp.mode),
        "ref_mm": _floats(_get(sp, "ref_mm", "ref"), 6),
        "vel_mm_s": _floats(sp.vel_mm_s, 6),
        "force_ff_n": _floats(sp.force_ff_n, 6),
        "flags": int(getattr(sp, "flags", 0) or 0),
    }
    soft = getattr(sp, "soft_dir", None)
    if soft is not None:  # board render mode only: the other modes' records stay as they were
        rec["soft_dir"] = _floats(soft, 6)
        rec["k_soft_n_mm"] = _f(sp.k_soft_n_mm)
        rec["d_soft_n_s_mm"] = _f(sp.d_soft_n_s_mm)
    return rec


def observer_record(cycle: Any) -> dict:
    """``/host/observer``: F_e per link, w_ext = -J^T F_e and the Cartesian wrench_world."""
    ww = getattr(cycle, "wrench_world", None)
    return {"f_e_n": _floats(cycle.F_e, 6), "w_ext": _floats(cycle.w_ext, 6),
            "wrench_world": _floats(ww, 6) if ww is not None else None}


def pose_record(cycle: Any) -> dict:
    """``/host/pose``: measured pose h, compliance reference h_r, reference-model h_cmd."""
    zeros = np.zeros(6)
    return {
        "h": _floats(cycle.h, 6),
        "h_r": _floats(_get(cycle, "h_r", default=zeros), 6),
        "h_cmd": _floats(_get(cycle, "h_cmd", default=zeros), 6),
        "hdot_cmd": _floats(_get(cycle, "hdot_cmd", default=zeros), 6),
    }


def _force_fields(force: Any) -> tuple[list | None, float | None]:
    if force is None:
        return None, None
    arr = np.asarray(force, dtype=float).ravel()
    if arr.size == 1:
        return None, _f(arr[0])
    vec = _floats(arr[:3], 3)
    if None in vec:
        return vec, None
    return vec, math.sqrt(vec[0] * vec[0] + vec[1] * vec[1] + vec[2] * vec[2])


def contact_record(cycle: Any) -> dict:
    """``/host/contact`` from the cycle's contact (None = no contact)."""
    c = getattr(cycle, "contact", None)
    if c is None:
        return {"in_contact": False, "point_mm": None, "point_world_mm": None, "normal": None,
                "face": None, "force_n": None, "force_world_n": None, "force_mag_n": None}
    point = np.asarray(c.point_mm, dtype=float)
    h = np.asarray(cycle.h, dtype=float)
    R = rotation_matrix(h)
    force, mag = _force_fields(getattr(c, "force_n", None))
    force_world = None if force is None else _floats(R @ np.asarray(c.force_n, dtype=float)[:3], 3)
    normal = getattr(c, "normal", None)
    face = getattr(c, "face", None)
    return {
        "in_contact": True,
        "point_mm": _floats(point, 3),
        "point_world_mm": _floats(R @ point + h[:3], 3),
        "normal": _floats(normal, 3) if normal is not None else None,
        "face": int(face) if face is not None and int(face) >= 0 else None,
        "force_n": force,
        "force_world_n": force_world,
        "force_mag_n": mag,
    }


def stiffness_record(cycle: Any) -> dict:
    """``/host/stiffness``: target K_d(R), allocation [Kx, Ky, Kz], realized |f_t|/|delta|."""
    alloc = _get(cycle, "k_xyz", "k_alloc")
    if alloc is not None:
        a = np.asarray(alloc, dtype=float)
        alloc = np.diag(a)[:3] if a.ndim == 2 else a.ravel()[:3]
    return {
        "k_target_n_mm": _f(getattr(cycle, "k_target", None)),
        "k_alloc_n_mm": _floats(alloc, 3) if alloc is not None else None,
        "k_realized_n_mm": _f(_get(cycle, "realized_stiffness", "k_realized")),
        "depth_mm": _f(getattr(cycle, "depth_mm", None)),
    }


def cycle_accounting_record(seq: int, compute_us: float, late: bool, missed_telemetry: int,
                            late_total: int, missed_total: int) -> dict:
    """``/host/cycle``: per-cycle deadline accounting."""
    return {
        "seq": int(seq),
        "compute_us": _f(compute_us),
        "late": bool(late),
        "missed_telemetry": int(missed_telemetry),
        "late_total": int(late_total),
        "missed_total": int(missed_total),
    }


def truth_record(truth: Any) -> dict:
    """``/sim/truth`` from the plant's ground truth."""
    cp = getattr(truth, "contact_point", None)
    cf = getattr(truth, "contact_force", None)
    return {
        "t_s": _f(truth.t_s),
        "h": _floats(truth.pose, 6),
        "contact_point_mm": _floats(cp, 3) if cp is not None else None,
        "contact_force_n": _floats(cf, 3) if cf is not None else None,
        "leg_length_mm": _floats(_get(truth, "leg_lengths", "leg_length_mm", "link_lengths"), 6),
        "link_mm": _optional(truth, "link_mm", 6),
        "link_force_n": _optional(truth, "link_force_n", 6),
        "velocity": _optional(truth, "velocity", 6),
        "finger_mm": _optional(truth, "finger_mm", 3),
    }


# palp's severities as foxglove.LogLevel: a fault latched the board, Foxglove's FATAL
_FOXGLOVE_LEVEL = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fault": 5}


def event_record(level: str, source: str, code: str, text: str, t_ns: int = 0) -> dict:
    """``/events`` as a ``foxglove.Log`` (Foxglove's Log panel shows it) that also keeps palp's
    own fields: ``severity`` (debug … fault), ``source``, ``code`` and ``text``. An unknown level
    becomes ``error`` so a fault is never hidden."""
    level = str(level).lower()
    if level == "warn":
        level = "warning"
    if level not in EVENT_LEVELS:
        level = "error"
    source, code, text = str(source), str(code), str(text)
    return {"timestamp": fx.timestamp(t_ns), "level": _FOXGLOVE_LEVEL[level], "message": f"{code}: {text}",
            "name": source, "file": "", "line": 0,
            "severity": level, "source": source, "code": code, "text": text}


def event_severity(record: dict) -> str:
    """palp's severity of an ``/events`` record, also of logs written before it was a foxglove.Log."""
    sev = record.get("severity")
    if isinstance(sev, str):
        return sev
    level = record.get("level")
    return level if isinstance(level, str) else "error"


CYCLE_TOPICS = (OBSERVER, POSE, CONTACT, STIFFNESS)


def cycle_records(cycle: Any) -> list[tuple[str, dict]]:
    """The host-estimate ``(topic, record)`` pairs of one pipeline cycle (what replay reproduces)."""
    return [
        (OBSERVER, observer_record(cycle)),
        (POSE, pose_record(cycle)),
        (CONTACT, contact_record(cycle)),
        (STIFFNESS, stiffness_record(cycle)),
    ]


# --------------------------------------------------------------------------- Foxglove records

_MM = 1e-3  # Foxglove's 3D panel is in metres
_IDENTITY_POSE = {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                  "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict:
    return {"r": r, "g": g, "b": b, "a": a}


def tf_record(t_ns: int, h: Any) -> dict:
    """``/tf``: world -> platform from pose h (mm, rad), in metres."""
    h = np.asarray(h, dtype=float)
    x, y, z, w = quaternion_xyzw(rotation_matrix(h))
    return {
        "timestamp": fx.timestamp(t_ns),
        "parent_frame_id": WORLD_FRAME,
        "child_frame_id": PLATFORM_FRAME,
        "translation": {"x": h[0] * _MM, "y": h[1] * _MM, "z": h[2] * _MM},
        "rotation": {"x": x, "y": y, "z": z, "w": w},
    }


def scene_mesh_record(t_ns: int, vertices_mm: Any, faces: Any,
                      color: tuple[float, float, float, float] = (0.93, 0.75, 0.68, 0.85)) -> dict:
    """``/scene``: the tissue mesh, once, as an indexed TriangleList in the platform frame."""
    v = np.asarray(vertices_mm, dtype=float) * _MM
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must be (n, 3), got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"faces must be (m, 3), got shape {f.shape}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError("faces index outside the vertex list")
    points = [{"x": a, "y": b, "z": c} for a, b, c in v.tolist()]
    return {
        "deletions": [],
        "entities": [{
            "timestamp": fx.timestamp(t_ns),
            "frame_id": PLATFORM_FRAME,
            "id": MESH_ENTITY_ID,
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True,
            "metadata": [{"key": "faces", "value": str(len(f))}],
            "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "texts": [], "models": [],
            "triangles": [{
                "pose": _IDENTITY_POSE,
                "points": points,
                "color": _color(*color),
                "colors": [],
                "indices": f.ravel().tolist(),
            }],
        }],
    }


def _arrow_pose(tail_m: np.ndarray, direction: np.ndarray) -> dict:
    """Pose whose +x axis points along ``direction`` (Foxglove arrows point along +x)."""
    d = direction / np.linalg.norm(direction)
    x_axis = np.array([1.0, 0.0, 0.0])
    c = float(np.dot(x_axis, d))
    axis = np.cross(x_axis, d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        q = (0.0, 0.0, 0.0, 1.0) if c > 0 else (0.0, 0.0, 1.0, 0.0)
    else:
        half = math.atan2(s, c) / 2.0
        ax = axis / s * math.sin(half)
        q = (float(ax[0]), float(ax[1]), float(ax[2]), math.cos(half))
    return {"position": {"x": float(tail_m[0]), "y": float(tail_m[1]), "z": float(tail_m[2])},
            "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}}


def scene_contact_record(t_ns: int, point_world_mm: Any | None, force_n: Any | None,
                         mm_per_n: float = 20.0) -> dict:
    """``/scene``: the contact point sphere and a force arrow ending at it, world frame.

    No contact (``point_world_mm`` None) deletes the contact entity. The arrow is ``mm_per_n``
    long per newton and points along the force (into the surface).
    """
    ts = fx.timestamp(t_ns)
    if point_world_mm is None:
        return {"deletions": [{"timestamp": ts, "type": 0, "id": CONTACT_ENTITY_ID}], "entities": []}
    p = np.asarray(point_world_mm, dtype=float) * _MM
    arrows = []
    if force_n is not None:
        f = np.asarray(force_n, dtype=float).ravel()[:3]
        mag = float(np.linalg.norm(f))
        if mag > 1e-9 and math.isfinite(mag):
            length = mag * mm_per_n * _MM
            tail = p - f / mag * length
            arrows.append({
                "pose": _arrow_pose(tail, f),
                "shaft_length": 0.75 * length,
                "shaft_diameter": 0.0015,
                "head_length": 0.25 * length,
                "head_diameter": 0.004,
                "color": _color(1.0, 1.0, 1.0),
            })
    return {
        "deletions": [],
        "entities": [{
            "timestamp": ts,
            "frame_id": WORLD_FRAME,
            "id": CONTACT_ENTITY_ID,
            "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False,
            "metadata": [],
            "arrows": arrows,
            "spheres": [{
                "pose": {"position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                         "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "size": {"x": 0.004, "y": 0.004, "z": 0.004},
                "color": _color(0.9, 0.1, 0.1),
            }],
            "cubes": [], "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
        }],
    }



class SceneDeriver:
    """Derives the Foxglove channels from the host records, decimated to ``hz`` (default 50 Hz).

    Fed every record (on the writer thread, off the loop), it remembers the last ``/host/pose``
    and, on each ``/host/contact`` at least 1/hz after the previous one, returns a ``/tf``
    (world -> platform) and a ``/scene`` update (contact sphere + force arrow, or its deletion).
    """

    def __init__(self, hz: float = 50.0):
        self.period_ns = int(1e9 / hz)
        self._h: list | None = None
        self._last_ns: int | None = None
        self._had_contact = False

    def feed(self, topic: str, t_ns: int, record: dict) -> list[tuple[str, int, dict]]:
        if topic == POSE:
            self._h = record.get("h")
            return []
        if topic != CONTACT or self._h is None:
            return []
        if self._last_ns is not None and t_ns - self._last_ns < self.period_ns:
            return []
        self._last_ns = t_ns
        h = [0.0 if v is None else v for v in self._h]
        out = [(TF, t_ns, tf_record(t_ns, h))]
        point = record.get("point_world_mm")
        if record.get("in_contact") and point is not None and None not in point:
            force = record.get("force_world_n")
            if force is not None and None in force:
                force = None
            out.append((SCENE, t_ns, scene_contact_record(t_ns, point, force)))
            self._had_contact = True
        elif self._had_contact:
            out.append((SCENE, t_ns, scene_contact_record(t_ns, None, None)))
            self._had_contact = False
        return out


def surface_triangles(surface: Any) -> tuple[np.ndarray, np.ndarray]:
    """(vertices mm, faces) of a contact surface, platform frame, for the Foxglove scene.

    Accepts a trimesh-like mesh, an object holding one as ``.mesh``, or an analytic sphere
    with ``radius_mm`` (or ``radius``) and ``centre_mm`` (drawn as an icosphere; only its upper
    half is real tissue but the whole sphere is shown).
    """
    mesh = getattr(surface, "mesh", surface)
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)
    radius = _get(surface, "radius_mm", "radius")
    if radius is not None:
        import trimesh

        centre = _get(surface, "centre_mm", "center_mm", default=(0.0, 0.0, 0.0))
        centre = np.asarray(centre, dtype=float)
        ico = trimesh.creation.icosphere(subdivisions=3, radius=float(radius))
        return np.asarray(ico.vertices) + centre, np.asarray(ico.faces, dtype=np.int64)
    raise TypeError(f"cannot draw a {type(surface).__name__}: expected a mesh or a sphere surface")
