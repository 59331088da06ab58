"""Golden vectors: the host codec, the firmware codec and the generated C agree byte for byte.

protocol/vectors/golden.json holds field values and their exact bytes for every message (four
kinds each: ramp, extreme values, truncated tail, all zero). The firmware engineer's MicroPython
harness loads the same file.
"""
import shutil
import struct
import subprocess

import pytest

from palp_fw import codec
from palp_fw import mavlink as fwmav
from palp_protocol.generated import palpation as mav
from palp_tools import gen_protocol


def _args(v):
    return [x.encode() if isinstance(x, str) else x for x in v["fields"].values()]


def _flat(v):
    out = []
    for x in v["fields"].values():
        if isinstance(x, list):
            out.extend(x)
        elif isinstance(x, str):
            out.append(x.encode())
        else:
            out.append(x)
    return out


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0] if isinstance(x, float) else x


def test_vectors_cover_every_message(golden):
    assert {v["id"] for v in golden["vectors"]} == set(mav.mavlink_map)


def test_vectors_were_made_from_this_dialect(golden):
    assert int(golden["schema_hash"], 16) == codec.SCHEMA_HASH


def test_host_codec_reproduces_every_vector(golden):
    for v in golden["vectors"]:
        m = mav.MAVLink(None, srcSystem=golden["sysid"], srcComponent=golden["compid"])
        m.seq = golden["seq"]
        assert mav.mavlink_map[v["id"]](*_args(v)).pack(m).hex() == v["packet_hex"], (v["message"], v["kind"])


def test_host_signed_packets_reproduce_every_vector(golden):
    for v in golden["vectors"]:
        m = mav.MAVLink(None, srcSystem=golden["sysid"], srcComponent=golden["compid"])
        m.seq = golden["seq"]
        m.signing.secret_key = bytes.fromhex(golden["secret_key_hex"])
        m.signing.link_id = golden["link_id"]
        m.signing.timestamp = golden["timestamp"]
        m.signing.sign_outgoing = True
        assert mav.mavlink_map[v["id"]](*_args(v)).pack(m).hex() == v["signed_packet_hex"]


def test_firmware_pack_matches_every_payload(golden):
    buf = bytearray(codec.MAX_PAYLOAD_LEN)
    for v in golden["vectors"]:
        n = getattr(codec, "pack_" + v["message"].lower())(buf, 0, *_args(v))
        assert buf[:n].hex() == v["payload_hex"], (v["message"], v["kind"])


def test_firmware_unpack_recovers_every_field(golden):
    for v in golden["vectors"]:
        up = v["message"].upper()
        out = [None] * getattr(codec, up + "_NVALUES")
        payload = bytes.fromhex(v["payload_hex"])
        assert getattr(codec, "unpack_" + v["message"].lower())(payload, len(payload), out) == min(
            len(payload), getattr(codec, up + "_LEN"))
        assert out == [_f32(x) for x in _flat(v)], (v["message"], v["kind"])


def test_firmware_packer_matches_every_packet(golden):
    for v in golden["vectors"]:
        p = fwmav.Packer(golden["sysid"], golden["compid"])
        p.seq = golden["seq"]
        plen = getattr(codec, "pack_" + v["message"].lower())(p.buf, p.payload_off, *_args(v))
        n = p.finish(v["id"], plen)
        assert p.buf[:n].hex() == v["packet_hex"], (v["message"], v["kind"])


def test_firmware_packer_signs_every_packet_like_the_host(golden):
    for v in golden["vectors"]:
        p = fwmav.Packer(golden["sysid"], golden["compid"])
        p.seq = golden["seq"]
        p.set_key(bytes.fromhex(golden["secret_key_hex"]), golden["link_id"], golden["timestamp"])
        plen = getattr(codec, "pack_" + v["message"].lower())(p.buf, p.payload_off, *_args(v))
        n = p.finish(v["id"], plen)
        assert p.buf[:n].hex() == v["signed_packet_hex"], (v["message"], v["kind"])


def test_firmware_parser_accepts_every_signed_vector(golden):
    for v in golden["vectors"]:
        pkt = bytearray.fromhex(v["signed_packet_hex"])
        ps = fwmav.Parser(bytes.fromhex(golden["secret_key_hex"]))
        assert ps.parse(pkt, len(pkt)) == v["id"]
        assert ps.check_signature(pkt, len(pkt)) == fwmav.SIG_OK


# ----------------------------------------------------------------------------- C


def _c_lit(ftype, x):
    if ftype == "char":
        return '"' + x + '"'
    if ftype in ("float", "double"):
        return f"({ftype}){float(x).hex()}"
    if x == -(2**63):
        return "(-9223372036854775807LL - 1)"
    return f"({ftype}){x}{'ULL' if x >= 2**63 else 'LL'}"


def _c_program(golden):
    from pymavlink.generator import mavparse

    xml = mavparse.MAVXML(str(gen_protocol.XML), wire_protocol_version=mavparse.PROTOCOL_2_0)
    by_id = {m.id: m for m in xml.message}
    key = ", ".join(str(b) for b in bytes.fromhex(golden["secret_key_hex"]))
    lines = ["#include <stdio.h>", "#include <string.h>", '#include "palpation/mavlink.h"',
             "static void out(const mavlink_message_t *m) {", "  uint8_t b[MAVLINK_MAX_PACKET_LEN];",
             "  uint16_t n = mavlink_msg_to_send_buffer(b, m);",
             '  for (uint16_t i = 0; i < n; i++) printf("%02x", b[i]);', '  printf("\\n");', "}",
             "int main(void) {", "  mavlink_message_t msg;", "  mavlink_signing_t sg;",
             "  mavlink_status_t *st = mavlink_get_channel_status(MAVLINK_COMM_0);"]
    for k, v in enumerate(golden["vectors"]):
        m = by_id[v["id"]]
        args = []
        for f in m.fields:
            x = v["fields"][f.name]
            if f.type == "char":
                # the C API copies the full array length: pass a full, NUL-padded buffer
                arr = f"c{k}_{f.name}"
                lines.append(f"  static const char {arr}[{f.array_length}] = {_c_lit('char', x)};")
                args.append(arr)
            elif f.array_length:
                arr = f"a{k}_{f.name}"
                lines.append(f"  static const {f.type} {arr}[{f.array_length}] = {{"
                             + ", ".join(_c_lit(f.type, e) for e in x) + "};")
                args.append(arr)
            else:
                args.append(_c_lit(f.type, x))
        call = (f"mavlink_msg_{m.name.lower()}_pack({golden['sysid']}, {golden['compid']}, &msg, "
                + ", ".join(args) + ");")
        lines += ["  st->signing = NULL;", f"  st->current_tx_seq = {golden['seq']};", "  " + call,
                  "  out(&msg);",
                  "  memset(&sg, 0, sizeof sg);", f"  sg.link_id = {golden['link_id']};",
                  f"  sg.timestamp = {golden['timestamp']}ULL;", "  sg.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;",
                  f"  {{ const uint8_t k[32] = {{{key}}}; memcpy(sg.secret_key, k, 32); }}",
                  "  st->signing = &sg;", f"  st->current_tx_seq = {golden['seq']};", "  " + call, "  out(&msg);"]
    lines += ["  return 0;", "}"]
    return "\n".join(lines) + "\n"


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_generated_c_matches_every_vector(golden, tmp_path):
    gen_protocol.generate_c(gen_protocol.XML, tmp_path / "c")
    src = tmp_path / "vectors.c"
    src.write_text(_c_program(golden))
    exe = tmp_path / "vectors"
    build = subprocess.run(["gcc", "-std=c99", "-O0", "-w", "-I", str(tmp_path / "c"), str(src), "-o", str(exe)],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr[-2000:]
    got = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=True).stdout.split()
    want = [h for v in golden["vectors"] for h in (v["packet_hex"], v["signed_packet_hex"])]
    assert len(got) == len(want)
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        v = golden["vectors"][i // 2]
        assert g == w, (v["message"], v["kind"], "signed" if i % 2 else "unsigned")
