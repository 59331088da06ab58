"""The dialect's identity: protocol version and the 32-bit schema hash.

API:
    PROTOCOL_VERSION: int        the ``<version>`` of protocol/palpation.xml
    SCHEMA_HASH: int             u32, baked in by the generator (identical in firmware/palp_fw/codec.py)
    DIALECT_XML: Path            the source XML in this checkout
    canonical_text(path) -> str  the canonical dialect text the hash covers
    schema_hash_from_xml(path) -> int
    describe_mismatch(...) -> str   the message the host gives when it refuses to arm

The hash is CRC-32 (IEEE 802.3, as ``zlib.crc32``) of the UTF-8 canonical text: one line per
message in id order (id, name, CRC_EXTRA, full and minimum payload length, then every field in
wire order with type, array length, units and an ``ext`` mark for extensions) and one line per
enum entry (enums by name, entries by value). Descriptions are not covered, so documentation
edits keep the hash; any change of layout, scaling (units) or enum value changes it.
"""
from __future__ import annotations

import zlib
from pathlib import Path

from palp_protocol.generated.dialect_info import PROTOCOL_VERSION, SCHEMA_HASH

__all__ = [
    "PROTOCOL_VERSION",
    "SCHEMA_HASH",
    "DIALECT_XML",
    "SchemaError",
    "canonical_text",
    "schema_hash_from_xml",
    "describe_mismatch",
]

DIALECT_XML = Path(__file__).resolve().parent.parent / "palpation.xml"


class SchemaError(ValueError):
    """The dialect XML cannot be read or parsed; the message names the file."""


def _parse(path: str | Path):
    from pymavlink.generator import mavparse

    p = Path(path)
    if not p.is_file():
        raise SchemaError(f"{p}: dialect XML not found")
    try:
        return mavparse.MAVXML(str(p), wire_protocol_version=mavparse.PROTOCOL_2_0)
    except Exception as exc:  # mavparse raises expat errors and MAVParseError alike
        raise SchemaError(f"{p}: not a valid MAVLink dialect: {exc}") from None


def canonical_text(path: str | Path) -> str:
    """The text the schema hash covers (see module docstring)."""
    xml = _parse(path)
    lines = [f"palp dialect version {xml.version}"]
    for m in sorted(xml.message, key=lambda m: m.id):
        lines.append(f"M {m.id} {m.name} crc={m.crc_extra} len={m.wire_length} min={m.wire_min_length}")
        n_base = m.base_fields()
        base = set(f.name for f in m.fields[:n_base])
        for f in m.ordered_fields:
            units = f.units.strip("[]")
            ext = "" if f.name in base else " ext"
            lines.append(f"F {f.name} {f.type}[{f.array_length}] {units}{ext}")
    for e in sorted(xml.enum, key=lambda e: e.name):
        for entry in sorted(e.entry, key=lambda x: x.value):
            if entry.name.endswith("_ENUM_END"):
                continue  # mavparse adds a synthetic *_ENUM_END entry
            lines.append(f"E {e.name} {entry.name} {entry.value}")
    return "\n".join(lines) + "\n"


def schema_hash_from_xml(path: str | Path) -> int:
    """u32 schema hash of the dialect at ``path``."""
    return zlib.crc32(canonical_text(path).encode("utf-8")) & 0xFFFFFFFF


def describe_mismatch(board_protocol: int, board_hash: int, board_fw: str = "",
                      host_protocol: int = PROTOCOL_VERSION, host_hash: int = SCHEMA_HASH) -> str | None:
    """None when host and board speak the same dialect, else a message naming both sides."""
    if board_protocol == host_protocol and board_hash == host_hash:
        return None
    fw = f", firmware {board_fw}" if board_fw else ""
    return (
        f"board speaks protocol v{board_protocol} schema 0x{board_hash:08x}{fw}; "
        f"host speaks protocol v{host_protocol} schema 0x{host_hash:08x}: "
        "regenerate and reflash the firmware codec from the same protocol/palpation.xml"
    )
