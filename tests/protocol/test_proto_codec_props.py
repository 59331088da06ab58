"""Property tests: for random in-range field values, the firmware codec and the host's
mavgen codec produce the same bytes and read back the same values, for every message."""
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.generator import mavparse

from palp_fw import codec
from palp_protocol import ids
from palp_protocol.generated import palpation as mav
from palp_protocol.schema import DIALECT_XML

XML = mavparse.MAVXML(str(DIALECT_XML), wire_protocol_version=mavparse.PROTOCOL_2_0)
MSGS = sorted(XML.message, key=lambda m: m.id)

_INT = {"uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1), "uint16_t": (0, 2**16 - 1),
        "int16_t": (-(2**15), 2**15 - 1), "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
        "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1)}


def _scalar(ftype):
    if ftype == "float":
        return st.floats(width=32, allow_nan=False)
    return st.integers(*_INT[ftype])


def _field(f):
    if f.type == "char":
        return st.text(alphabet="abcXYZ09-_", max_size=f.array_length).map(str.encode)
    if f.array_length:
        return st.lists(_scalar(f.type), min_size=f.array_length, max_size=f.array_length)
    return _scalar(f.type)


def _flat(values):
    out = []
    for v in values:
        out.extend(v) if isinstance(v, list) else out.append(v)
    return out


@pytest.mark.parametrize("m", MSGS, ids=[m.name for m in MSGS])
@settings(max_examples=100, deadline=None, database=None)
@given(data=st.data())
def test_firmware_and_host_codecs_agree(m, data):
    values = [data.draw(_field(f), label=f.name) for f in m.fields]
    cls = mav.mavlink_map[m.id]
    host = bytes(cls(*values).pack(mav.MAVLink(None, 1, 1)))
    host_payload = host[10:10 + host[1]]
    buf = bytearray(codec.MAX_PAYLOAD_LEN + 4)
    n = getattr(codec, "pack_" + m.name.lower())(buf, 2, *values)
    assert bytes(buf[2:2 + n]) == host_payload
    out = [None] * getattr(codec, m.name.upper() + "_NVALUES")
    getattr(codec, "unpack_" + m.name.lower())(buf, n, out, 2)
    want = [struct.unpack("<f", struct.pack("<f", v))[0] if isinstance(v, float) else v for v in _flat(values)]
    assert out == [v.rstrip(b"\0") if isinstance(v, bytes) else v for v in want]


@settings(max_examples=2000, deadline=None, database=None)
@given(cls=st.integers(0, 7), mt=st.integers(0, ids.TYPE_MASK), node=st.integers(ids.NODE_MIN, ids.NODE_MAX))
def test_can_id_fields_round_trip_and_match_the_firmware(cls, mt, node):
    can_id = ids.make_id(cls, mt, node)
    assert can_id <= ids.ID_MASK and ids.parse_id(can_id) == (cls, mt, node)
    assert codec.make_id(cls, mt, node) == can_id
    assert (codec.id_class(can_id), codec.id_type(can_id), codec.id_node(can_id)) == (cls, mt, node)


@pytest.mark.parametrize("bad", [(8, 0, 1), (0, 2**18, 1), (0, 0, 0), (0, 0, 255)])
def test_make_id_names_the_field_out_of_range(bad):
    with pytest.raises(ValueError, match="class|message type|node"):
        ids.make_id(*bad)


def test_setpoints_outrank_telemetry_and_telemetry_outranks_control():
    sp = ids.rt_id(ids.MSG_SETPOINT6, 254)
    tm = ids.rt_id(ids.MSG_TELEMETRY6, 1)
    assert sp < tm < ids.ctrl_id(1, to_board=True) < ids.ctrl_id(1, to_board=False)


def test_firmware_real_time_classes_match_the_host():
    assert codec.RT_CLASS == ids.RT_CLASS
