"""One logged host cycle as one row of float64: what a lockstep session hands its writer process.

A logged cycle is eight records (telemetry, set-point, observer, pose, contact, stiffness, cycle
accounting, ground truth). Built on the loop, their dicts, lists and floats were the largest
cost of a logged simulated millisecond (docs/PERFORMANCE.md). Packed here, the loop copies the
cycle's numbers into one row, and the writer process rebuilds the same records from it with the
same builders (``topics.*_record``), so the file holds the very bytes the per-record path writes:
every value is a float64 copied exactly (an int below 2**53 too), and an absent field (no
contact, no wrench, no soft direction) is a bit of ``PRESENT``, not a NaN, so a NaN stays a NaN.

    row = pack(tel, sp, cycle, truth, acct)            # the loop (bytes, ~13 µs)
    for topic, record in records(*unpack(row)): ...    # the writer
    records(tel, sp, cycle, truth, acct)               # the same list, from the live objects

``acct`` is the cycle accounting's ``(seq, compute_us, late, missed_telemetry, late_total,
missed_total)``. A cycle whose fields do not fit the layout (a vector of another length, a value
that is not a number) makes ``pack`` raise ValueError or TypeError; the caller then logs it
record by record.
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from palp_host.log import topics

# (owner, attribute, width, optional): the order of the row
_LAYOUT = (
    ("tel", "seq", 1, False), ("tel", "setpoint_seq", 1, False), ("tel", "t_us", 1, False),
    ("tel", "status", 1, False), ("tel", "mode", 1, False), ("tel", "link_mm", 6, False),
    ("tel", "p1_kpa", 6, False), ("tel", "p2_kpa", 6, False), ("tel", "wrench", 6, True),
    ("sp", "seq", 1, False), ("sp", "mode", 1, False), ("sp", "flags", 1, False), ("sp", "ref", 6, False),
    ("sp", "vel_mm_s", 6, False), ("sp", "force_ff_n", 6, False), ("sp", "soft_dir", 6, True),
    ("sp", "k_soft_n_mm", 1, False), ("sp", "d_soft_n_s_mm", 1, False),
    ("cycle", "F_e", 6, False), ("cycle", "w_ext", 6, False), ("cycle", "wrench_world", 6, True),
    ("cycle", "h", 6, False), ("cycle", "h_r", 6, False), ("cycle", "h_cmd", 6, False),
    ("cycle", "hdot_cmd", 6, False), ("cycle", "k_target", 1, False), ("cycle", "k_xyz", 3, True),
    ("cycle", "realized_stiffness", 1, False), ("cycle", "depth_mm", 1, False),
    ("contact", "point_mm", 3, False), ("contact", "normal", 3, True), ("contact", "face", 1, True),
    ("contact", "force_n", 3, True),
    ("acct", 0, 1, False), ("acct", 1, 1, False), ("acct", 2, 1, False), ("acct", 3, 1, False),
    ("acct", 4, 1, False), ("acct", 5, 1, False),
    ("truth", "t_s", 1, False), ("truth", "pose", 6, False), ("truth", "contact_point", 3, True),
    ("truth", "contact_force", 3, True), ("truth", "leg_lengths", 6, False), ("truth", "link_mm", 6, False),
    ("truth", "link_force_n", 6, False), ("truth", "velocity", 6, False), ("truth", "finger_mm", 3, False),
)
# the row: PRESENT (bits: has contact, has truth, then one per optional field), then the fields
_OFFSETS = []
_o = 1
_bit = 2
for _owner, _name, _n, _opt in _LAYOUT:
    _OFFSETS.append((_owner, _name, _n, _o, (1 << _bit) if _opt else 0))
    _o += _n
    _bit += 1 if _opt else 0
WIDTH = _o
_HAS_CONTACT, _HAS_TRUTH = 1, 2
assert _bit <= 52  # PRESENT is exact in a float64


def _k_xyz(cycle: Any) -> Any:
    """The allocation as ``topics.stiffness_record`` reads it (3 values, a 3×3's diagonal)."""
    alloc = getattr(cycle, "k_xyz", None)
    if alloc is None:
        alloc = getattr(cycle, "k_alloc", None)
    if alloc is None:
        return None
    a = np.asarray(alloc, dtype=float)
    return np.diag(a)[:3] if a.ndim == 2 else a.ravel()[:3]


def _realized(cycle: Any) -> Any:
    v = getattr(cycle, "realized_stiffness", None)
    return getattr(cycle, "k_realized", None) if v is None else v


# pack's plan: per owner, (attribute, offset, width, presence bit); the three fields whose value
# is not the attribute as it is are read apart
_DERIVED = {("sp", "ref"), ("cycle", "k_xyz"), ("cycle", "realized_stiffness")}
_PLAN = {owner: tuple((name, o, n, bit) for ow, name, n, o, bit in _OFFSETS
                      if ow == owner and (ow, name) not in _DERIVED)
         for owner in ("tel", "sp", "cycle", "contact", "truth")}
_AT = {(ow, name): (o, n, bit) for ow, name, n, o, bit in _OFFSETS}
_ACCT_O = _AT[("acct", 0)][0]


def _put(row, obj, plan, present: int) -> int:
    for name, o, n, bit in plan:
        value = getattr(obj, name, None)
        if value is None:
            if not bit:
                raise ValueError(f"{name} is None")
            continue
        present |= bit
        if n == 1:
            row[o] = value
        else:
            row[o:o + n] = value  # ValueError for another length
    return present


def pack(tel: Any, sp: Any, cycle: Any, truth: Any, acct: tuple) -> bytes:
    """The row of one cycle, as bytes (``WIDTH`` float64). ValueError: a field does not fit."""
    row = np.zeros(WIDTH)
    contact = getattr(cycle, "contact", None)
    present = _put(row, tel, _PLAN["tel"], 0)
    present = _put(row, sp, _PLAN["sp"], present)
    o, _, _ = _AT[("sp", "ref")]
    ref = getattr(sp, "ref_mm", None)
    row[o:o + 6] = sp.ref if ref is None else ref
    present = _put(row, cycle, _PLAN["cycle"], present)
    alloc = _k_xyz(cycle)
    if alloc is not None:
        o, _, bit = _AT[("cycle", "k_xyz")]
        row[o:o + 3] = alloc
        present |= bit
    realized = _realized(cycle)
    if realized is None:
        raise ValueError("realized_stiffness is None")
    row[_AT[("cycle", "realized_stiffness")][0]] = realized
    if contact is not None:
        present = _put(row, contact, _PLAN["contact"], present | _HAS_CONTACT)
    if truth is not None:
        present = _put(row, truth, _PLAN["truth"], present | _HAS_TRUTH)
    row[_ACCT_O:_ACCT_O + 6] = acct
    row[0] = present
    return row.tobytes()


def unpack(data: bytes) -> tuple:
    """``(tel, sp, cycle, truth, acct)`` rebuilt from a row: namespaces holding the very values
    that ``records`` reads (vectors as lists of floats, ids and counters as ints)."""
    vals = np.frombuffer(data, dtype=np.float64).tolist()
    present = int(vals[0])
    parts = {"tel": {}, "sp": {}, "cycle": {}, "contact": {}, "truth": {}}
    for owner, name, n, o, bit in _OFFSETS:
        if owner == "acct":
            continue
        if bit and not present & bit:
            value = None
        elif n == 1:
            value = vals[o]
        else:
            value = vals[o:o + n]
        parts[owner][name] = value
    for owner, name in (("tel", "seq"), ("tel", "setpoint_seq"), ("tel", "t_us"), ("tel", "status"),
                        ("tel", "mode"), ("sp", "seq"), ("sp", "mode"), ("sp", "flags"), ("contact", "face")):
        if parts[owner][name] is not None:
            parts[owner][name] = int(parts[owner][name])
    cycle = SimpleNamespace(**parts["cycle"])
    cycle.contact = SimpleNamespace(**parts["contact"]) if present & _HAS_CONTACT else None
    truth = SimpleNamespace(**parts["truth"]) if present & _HAS_TRUTH else None
    a = vals[_ACCT_O:_ACCT_O + 6]
    acct_t = (int(a[0]), a[1], bool(a[2]), int(a[3]), int(a[4]), int(a[5]))
    return SimpleNamespace(**parts["tel"]), SimpleNamespace(**parts["sp"]), cycle, truth, acct_t


def records(tel: Any, sp: Any, cycle: Any, truth: Any, acct: tuple) -> list[tuple[str, dict]]:
    """The ``(topic, record)`` pairs a logged cycle writes, in the order it writes them."""
    out = [(topics.TELEMETRY, topics.telemetry_record(tel)), (topics.SETPOINT, topics.setpoint_record(sp))]
    out += topics.cycle_records(cycle)
    out.append((topics.CYCLE, topics.cycle_accounting_record(*acct)))
    if truth is not None:
        out.append((topics.TRUTH, topics.truth_record(truth)))
    return out
