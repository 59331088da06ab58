"""Worst-case CAN bus load of the real-time traffic (bit stuffing included), plus heartbeat.

API:
    frame_bits(n_bytes, fd) -> (nominal_bits, data_bits)   worst case for one 29-bit-id frame
    frame_time_us(n_bytes, fd, bitrate, data_bitrate) -> float
    bus_load(rate_hz, fd, bitrate=1e6, data_bitrate=5e6, links=6, wrench=True, heartbeat_hz=1.0,
             soft=True) -> dict
        {"load": fraction of bus time, "load_pct", "frames": [per-frame rows], ...}
        soft: every SETPOINT6 carries a soft direction (56 B, DLC 64; False: 40 B, DLC 48). At
        1 kHz on CAN FD 1/5 Mbit/s with the wrench: 38.6 % (35.4 % without).

Frame lengths (worst case: every stuffable bit sequence stuffs, payloads not truncated):
  classic, extended id (Davis et al., "CAN schedulability analysis: refuted, revisited and
  revised", 2007): 54 + 8n + 13 + floor((54 + 8n - 1) / 4) bits.
  CAN FD, extended id, bit-rate switch (ISO 11898-1:2015): at the nominal rate SOF..BRS
  (36 bits, up to 8 stuff bits) and CRC delimiter, ACK, EOF, intermission (13 bits); at the data
  rate ESI + DLC (5), the data, their dynamic stuff bits (the rest of floor((41 + 8n - 1) / 4)),
  stuff count (4) + CRC (17 for n <= 16, else 21) with one fixed stuff bit per 4 bits.
"""
from __future__ import annotations

import math

from palp_protocol import frames, ids
from palp_protocol.generated import palpation as mav
from palp_protocol.generated.dialect_info import MSG_MIN_LEN


def frame_bits(n_bytes: int, fd: bool) -> tuple[int, int]:
    """(bits at the nominal rate, bits at the data rate) of one frame carrying n_bytes."""
    if fd:
        dlc_bytes = frames.fd_len(n_bytes)
        dyn_total = (36 + 5 + 8 * dlc_bytes - 1) // 4
        dyn_nominal = (36 - 1) // 4
        crc = 17 if dlc_bytes <= 16 else 21
        fixed = math.ceil((4 + crc) / 4)
        data = 5 + 8 * dlc_bytes + (dyn_total - dyn_nominal) + 4 + crc + fixed
        return 36 + dyn_nominal + 13, data
    if n_bytes > 8:
        raise ValueError(f"classic CAN carries at most 8 bytes, not {n_bytes}")
    return 54 + 8 * n_bytes + 13 + (54 + 8 * n_bytes - 1) // 4, 0


def frame_time_us(n_bytes: int, fd: bool, bitrate: float, data_bitrate: float) -> float:
    nominal, data = frame_bits(n_bytes, fd)
    return 1e6 * (nominal / bitrate + data / data_bitrate)


def _ctrl_frames(packet_len: int, fd: bool) -> list[int]:
    """Frame sizes of one control-plane transfer of packet_len bytes."""
    chunk = 63 if fd else 7
    sizes = []
    left = packet_len
    while left > 0:
        take = min(chunk, left)
        sizes.append(take + 1)
        left -= take
    return sizes


def bus_load(rate_hz: float, fd: bool, bitrate: float = 1e6, data_bitrate: float = 5e6, links: int = 6,
             wrench: bool = True, heartbeat_hz: float = 1.0, soft: bool = True) -> dict:
    """Worst-case share of bus time for set-points and telemetry at rate_hz, plus heartbeat."""
    if not rate_hz > 0:
        raise ValueError(f"rate must be positive, got {rate_hz!r} Hz")
    if not 1 <= links <= frames.N_LINKS:
        raise ValueError(f"links must be 1..{frames.N_LINKS}, got {links!r}")
    if not bitrate > 0 or not data_bitrate > 0:
        raise ValueError(f"bit rates must be positive, got {bitrate!r} and {data_bitrate!r}")
    if not fd:
        data_bitrate = bitrate
    L = {m: c.unpacker.size for m, c in ((m, mav.mavlink_map[m]) for m in ids.RT_CLASS)}
    rows = []

    def add(name, direction, n_bytes, per_s):
        nominal, data = frame_bits(n_bytes, fd)
        t = frame_time_us(n_bytes, fd, bitrate, data_bitrate)
        rows.append({"frame": name, "direction": direction, "bytes": n_bytes,
                     "frame_bytes": frames.fd_len(n_bytes) if fd else n_bytes,
                     "bits_nominal": nominal, "bits_data": data, "time_us": round(t, 3),
                     "per_s": per_s, "load_pct": round(100 * t * per_s / 1e6, 3)})

    if fd:
        add("SETPOINT6" + (" +soft" if soft else ""), "host->board",
            L[ids.MSG_SETPOINT6] if soft else MSG_MIN_LEN[ids.MSG_SETPOINT6], rate_hz)
        add("TELEMETRY6" + (" +wrench" if wrench else ""), "board->host",
            L[ids.MSG_TELEMETRY6] if wrench else MSG_MIN_LEN[ids.MSG_TELEMETRY6], rate_hz)
    else:
        add("SETPOINT_LINK", "host->board", L[ids.MSG_SETPOINT_LINK], rate_hz * links)
        add("TELEMETRY_LINK", "board->host", L[ids.MSG_TELEMETRY_LINK], rate_hz * links)
        if wrench:
            add("WRENCH_FORCE", "board->host", L[ids.MSG_WRENCH_FORCE], rate_hz)
            add("WRENCH_TORQUE", "board->host", L[ids.MSG_WRENCH_TORQUE], rate_hz)
        add("BOARD_STATUS", "board->host", L[ids.MSG_BOARD_STATUS], rate_hz)
    if heartbeat_hz > 0:
        hb_packet = 10 + mav.MAVLink_palp_heartbeat_message.unpacker.size + 2 + 13  # signed: worst case
        for k, size in enumerate(_ctrl_frames(hb_packet, fd)):
            add(f"PALP_HEARTBEAT[{k}]", "board->host", size, heartbeat_hz)
    busy_us = sum(r["time_us"] * r["per_s"] for r in rows)
    load = busy_us / 1e6
    return {
        "rate_hz": rate_hz, "fd": fd, "bitrate": bitrate, "data_bitrate": data_bitrate, "links": links,
        "wrench": wrench, "soft": soft, "heartbeat_hz": heartbeat_hz, "frames": rows,
        "busy_us_per_s": round(busy_us, 1), "load": load, "load_pct": round(100 * load, 2),
    }

