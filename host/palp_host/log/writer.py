"""MCAP session log: the loop thread enqueues, a writer (process by default, or thread) encodes and writes.

The ``mcap`` Writer stalls 5-20 ms whenever a chunk closes (docs/TARGETS.md), so the 1 kHz loop must
never call it: ``write`` only appends a tuple to a queue (O(1), never raises, never blocks).
The writer thread JSON-encodes, writes, and closes a chunk + flushes the file every
``flush_interval_s`` (default 50 ms), so a killed writer loses at most about that much
(``palp-host log recover`` salvages the rest). A lockstep simulation, which may wait for its
writer, hands the writer process its batches itself and whole cycles as rows (``LogWriter``).

Every channel is registered up front from ``palp_host.log.topics`` with its JSON schema
(schema encoding ``jsonschema``, message encoding ``json``): no schemaless channels.
"""
from __future__ import annotations

import json
import json.encoder
import math
import os
import pickle
import queue
import struct
import threading
import time
from collections import Counter
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterable, Mapping

from mcap.records import MessageIndex
from mcap.writer import CompressionType, IndexType, Writer

from palp_host import __version__
from palp_host.log import cycle_row, topics

# Pure-Python work on the writer thread holds the GIL; yielding after each small batch (~0.3 ms
# of work) lets the loop thread in quickly instead of after the interpreter's 5 ms switch interval.
_BATCH = 16
_POLL_S = 0.005
# how often the forwarding thread hands the queue to the writer process
_FORWARD_S = 0.005
# the item of a whole logged cycle (LogWriter.write_cycle)
_CYCLE_ROW = -1
# A lossless producer (a lockstep simulation) hands the writer process a batch itself every this
# many items, about 25 simulated ms, instead of through a forwarding thread: every wake of a
# thread that needs the GIL cost the loop ~0.5 ms of a shared VM's scheduling (docs/PERFORMANCE.md).
_INLINE_BATCH = 256
_START_TIMEOUT_S = 60.0
_SUMMARY_METADATA = "palp.log"


class LogError(RuntimeError):
    """The log could not be written (disk full, permission, ...); the message names the file."""


def best_compression() -> CompressionType:
    """zstd if ``zstandard`` is importable, else lz4, else none."""
    try:
        import zstandard  # noqa: F401

        return CompressionType.ZSTD
    except ImportError:
        pass
    try:
        import lz4.frame  # noqa: F401

        return CompressionType.LZ4
    except ImportError:
        return CompressionType.NONE


def flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested dict -> ``{"a.b.c": "value"}`` of strings (MCAP metadata holds only strings)."""
    out: dict[str, str] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        elif isinstance(value, str):
            out[name] = value
        else:
            out[name] = json.dumps(value, default=_json_default)
    return out


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, (bytes, bytearray)):
        return obj.hex()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot log a {type(obj).__name__}")


def _sanitize(obj: Any) -> Any:
    """Replace non-finite floats by None, recursively (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _sanitize(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_sanitize(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _sanitize(obj.tolist())
    return obj


_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"), default=_json_default)
# The C encoder that JSONEncoder.encode builds afresh on every call, built once: for a dict the
# same text (same float repr, separators, ASCII escaping, NaN refused), without ~1 µs of Python
# set-up per message. No circular-reference check: a record is a tree of plain values (a cycle
# ends in RecursionError, counted as an encode error like any unencodable record).
_c_make_encoder = getattr(json.encoder, "c_make_encoder", None)
_C_ENCODE = None if _c_make_encoder is None else _c_make_encoder(
    None, _json_default, json.encoder.encode_basestring_ascii, None, ":", ",", False, False, False)

# orjson writes the same values about 18x faster than the C encoder above (0.5 against 9.5 µs
# for a telemetry record): Python's float repr was most of the writer's time. Its text differs
# but not its values: floats are the shortest text that round-trips (0.00001 where the
# stdlib writes 1e-05; tests/log/test_fast_writer.py reads a million random bit patterns
# back), NaN and inf are null as _sanitize makes them, and non-ASCII is UTF-8 rather than \u
# escapes. numpy values go through _json_default (tolist) as before, not orjson's own numpy
# path, which would write a float32 as its float32 text. A record orjson refuses (an int past
# 64 bits, nesting past 254) takes the stdlib path.
try:
    import orjson

    _ORJSON_OPTS = orjson.OPT_NON_STR_KEYS
    _orjson_dumps = orjson.dumps
except ImportError:  # a declared dependency; without it the stdlib encoder (same values)
    _orjson_dumps = None


def _encode_stdlib(record: Any) -> bytes:
    if _C_ENCODE is not None and type(record) is dict:
        return "".join(_C_ENCODE(record, 0)).encode("utf-8")
    return _ENCODER.encode(record).encode("utf-8")


def _encode(record: Any) -> bytes:
    if _orjson_dumps is not None:
        try:
            return _orjson_dumps(record, default=_json_default, option=_ORJSON_OPTS)
        except TypeError:
            pass
    return _encode_stdlib(record)


def encode_record(record: Any) -> bytes:
    """JSON bytes of a record; NaN/inf become null, numpy values become lists/numbers."""
    try:
        return _encode(record)
    except ValueError:
        return _encode_stdlib(_sanitize(record))


def _encode_record_stock(record: Any) -> bytes:
    """encode_record through ``JSONEncoder.encode``, as before the C encoder and orjson (the
    benchmarks' baseline): the same values as ``encode_record``, the bytes of ``_encode_stdlib``."""
    try:
        return _ENCODER.encode(record).encode("utf-8")
    except ValueError:
        return _ENCODER.encode(_sanitize(record)).encode("utf-8")


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # MCAP Message record: opcode, length, channel, sequence, times
_OPCODE_MESSAGE = 0x05


class _FastWriter(Writer):
    """``mcap.Writer`` whose ``add_message`` writes the same bytes with one struct pack instead of
    a Message object and six small writes (the writer thread's largest cost). It relies on the
    Writer's private chunk builder and statistics; when they are not there (another mcap
    version) it is the stock method."""

    def start(self, *args, **kwargs):
        super().start(*args, **kwargs)
        st = getattr(self, "_Writer__statistics", None)
        cb = getattr(self, "_Writer__chunk_builder", None)
        fin = getattr(self, "_Writer__maybe_finalize_chunk", None)
        ok = (st is not None and cb is not None and fin is not None
              and all(hasattr(cb, a) for a in ("message_indices", "num_messages", "message_start_time",
                                              "message_end_time", "record_writer"))
              and hasattr(cb.record_writer, "_buffer"))
        self._fast = (st, cb, fin) if ok else None

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0):
        fast = self._fast
        if fast is None:
            return super().add_message(channel_id=channel_id, log_time=log_time, data=data,
                                       publish_time=publish_time, sequence=sequence)
        st, cb, finalize = fast
        # Writer.add_message: the file's statistics
        if st.message_count == 0:
            st.message_start_time = log_time
        else:
            st.message_start_time = min(log_time, st.message_start_time)
        st.message_end_time = max(log_time, st.message_end_time)
        st.channel_message_counts[channel_id] += 1
        st.message_count += 1
        # ChunkBuilder.add_message: the chunk's time range and message index, then the record
        if cb.num_messages == 0:
            cb.message_start_time = log_time
        else:
            cb.message_start_time = min(cb.message_start_time, log_time)
        cb.message_end_time = max(cb.message_end_time, log_time)
        buf = cb.record_writer._buffer
        index = cb.message_indices.get(channel_id)
        if not index:
            index = cb.message_indices[channel_id] = MessageIndex(channel_id=channel_id, records=[])
        index.records.append((log_time, buf.tell()))
        cb.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(_OPCODE_MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time))
        buf.write(data)
        finalize()


def scene_record(surface: Any, t_ns: int = 0, offset_mm=(0.0, 0.0, 0.0)) -> dict:
    """The ``/scene`` mesh record of a mesh file path, a mesh or a contact surface (platform frame)."""
    if isinstance(surface, (str, Path)):
        from palp_host.control.meshio import load_mesh

        surface = load_mesh(surface, offset_mm=offset_mm)
    vertices, faces = topics.surface_triangles(surface)
    return topics.scene_mesh_record(t_ns, vertices, faces)


class _Core:
    """Encodes and writes records into one MCAP file: what the writer thread (or the writer
    process) runs. Counters: written/drops per topic, encode errors, bytes, flushes."""

    def __init__(self, file, *, chunk_size: int, compression, scene_hz: float | None, stock: bool,
                 attachments, metadata, now: int):
        self._file = file
        self._drops: Counter = Counter()
        self._written: Counter = Counter()
        self._encode_errors = 0
        self._bytes = 0
        self._flushes = 0
        self._t_first: int | None = None
        self._t_last: int | None = None
        self._scene = topics.SceneDeriver(scene_hz) if scene_hz else None
        # PALP_LOG_WRITER=stock: mcap's own add_message and JSONEncoder.encode (the benchmarks'
        # baseline; the same bytes)
        self._encode = _encode_record_stock if stock else encode_record
        self._mcap = (Writer if stock else _FastWriter)(file, chunk_size=chunk_size, compression=compression,
                                                        index_types=IndexType.ALL)
        self._mcap.start(profile="", library=f"palp-host {__version__}")
        # Channels are declared in the file with their first message (a log declares only the
        # channels it writes); until then a topic has only its local id here.
        self._channel_ids: dict[str, int] = {}
        self._topic_of: dict[int, str] = {}
        self._by_index: list[int] = []
        self._mcap_ids: dict[int, int] = {}
        for cid, t in enumerate(topics.TOPICS.values()):
            self._channel_ids[t.name] = cid
            self._topic_of[cid] = t.name
            self._by_index.append(cid)
        for name, media_type, data in attachments:
            self._mcap.add_attachment(create_time=now, log_time=now, name=str(name),
                                      media_type=str(media_type), data=bytes(data))
        for name, table in metadata:
            self._mcap.add_metadata(str(name), table)
        self._mcap.flush()

    def handle(self, item: tuple) -> None:
        """One queued item: (topic index, t_ns, record), (topic index, t_ns, direction, frame),
        (_CYCLE_ROW, t_ns, row): a cycle's records, or (None, "metadata", name, table)."""
        k = item[0]
        if k is None:
            _, op, name, table = item
            if op == "metadata":
                self._mcap.add_metadata(name, table)
            return
        if k == _CYCLE_ROW:
            try:
                recs = cycle_row.records(*cycle_row.unpack(item[2]))
            except Exception:  # a bad row must not kill the log; it is counted instead
                self._encode_errors += 1
                self._drops[topics.CYCLE] += 1
                return
            for topic, record in recs:
                self.handle((self._channel_ids[topic], item[1], record))
            return
        cid = self._by_index[k]
        topic = self._topic_of[cid]
        try:
            t_ns = int(item[1])
            if t_ns < 0:
                raise ValueError("negative log time")
            if len(item) == 4:
                data = self._encode(topics.can_frame_record(item[2], item[3]))
            else:
                data = self._encode(item[2])
        except Exception:  # a bad record must not kill the log; it is counted instead
            self._encode_errors += 1
            self._drops[topic] += 1
            return
        self._add(cid, topic, t_ns, data)
        if self._scene is not None and len(item) == 3:
            for d_topic, d_t, d_rec in self._scene.feed(topic, t_ns, item[2]):
                self._add(self._channel_ids[d_topic], d_topic, d_t, self._encode(d_rec))

    def _declare(self, cid: int, topic: str) -> int:
        t = topics.TOPICS[topic]
        sid = self._mcap.register_schema(name=t.schema_name, encoding="jsonschema",
                                         data=json.dumps(t.schema).encode("utf-8"))
        mid = self._mcap_ids[cid] = self._mcap.register_channel(topic=topic, message_encoding="json",
                                                                 schema_id=sid)
        return mid

    def _add(self, cid: int, topic: str, t_ns: int, data: bytes) -> None:
        mid = self._mcap_ids.get(cid)
        if mid is None:
            mid = self._declare(cid, topic)
        self._mcap.add_message(channel_id=mid, log_time=t_ns, publish_time=t_ns, data=data,
                               sequence=self._written[topic] & 0xFFFFFFFF)
        self._written[topic] += 1
        if self._t_first is None or t_ns < self._t_first:
            self._t_first = t_ns
        if self._t_last is None or t_ns > self._t_last:
            self._t_last = t_ns

    def flush(self) -> None:
        self._mcap.flush()
        self._flushes += 1
        self._bytes = self._file.tell()

    def counters(self) -> dict:
        return {"written": dict(self._written), "drops": dict(self._drops), "encode_errors": self._encode_errors,
                "bytes": self._bytes, "flushes": self._flushes}

    def finish(self, extra_drops: Mapping[str, int], extra_encode_errors: int = 0) -> None:
        """Summary metadata (with the producer's own drop counts), the MCAP summary, close."""
        drops = Counter(self._drops)
        drops.update(extra_drops)
        summary = {
            "closed_cleanly": "true",
            "messages": str(sum(self._written.values())),
            "dropped": str(sum(drops.values())),
            "encode_errors": str(self._encode_errors + extra_encode_errors),
            "start_ns": str(self._t_first or 0),
            "end_ns": str(self._t_last or 0),
            "flush_interval_s": repr(self._flush_interval_s),
        }
        summary.update({f"written.{k}": str(v) for k, v in sorted(self._written.items())})
        summary.update({f"drops.{k}": str(v) for k, v in sorted(drops.items())})
        self._mcap.add_metadata(_SUMMARY_METADATA, summary)
        self._mcap.finish()
        self._bytes = self._file.tell()
        self._file.close()


def _frame_tuple(msg: Any) -> SimpleNamespace:
    """A can.Message reduced to what ``topics.can_frame_record`` reads (pickles cheaply)."""
    return SimpleNamespace(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id,
                           is_extended_id=msg.is_extended_id, is_fd=getattr(msg, "is_fd", False),
                           bitrate_switch=getattr(msg, "bitrate_switch", False),
                           is_remote_frame=getattr(msg, "is_remote_frame", False),
                           is_error_frame=getattr(msg, "is_error_frame", False), dlc=msg.dlc,
                           data=bytes(msg.data or b""))


_HEAD = struct.Struct("<I")


def _wire_item(item: tuple) -> tuple:
    """A queued item as it crosses to the writer process: a raw CAN frame as ``_frame_tuple``."""
    if len(item) == 4 and item[0] is not None:
        return item[0], item[1], item[2], _frame_tuple(item[3])
    return item


def _send(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEAD.pack(len(data)))
    stream.write(data)
    stream.flush()


def _recv(stream):
    """One framed object, or None at end of stream."""
    head = stream.read(_HEAD.size)
    if len(head) < _HEAD.size:
        return None
    n = _HEAD.unpack(head)[0]
    data = stream.read(n)
    if len(data) < n:
        return None
    return pickle.loads(data)


def _child_main() -> None:
    """The writer process: batches in on stdin, status out on stdout, until "close" or EOF (a
    producer that died: the file is finished all the same, so nothing it had sent is lost)."""
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the session's to handle
    _background_priority()
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    core = None
    error = None
    extra, extra_errors = {}, 0
    try:
        kind, init = _recv(inp)
        assert kind == "init"
        f = open(init["path"], "wb")  # noqa: SIM115 (closed by the core)
        core = _Core(f, chunk_size=init["chunk_size"], compression=CompressionType(init["compression"]),
                     scene_hz=init["scene_hz"], stock=init["stock"], attachments=init["attachments"],
                     metadata=init["metadata"], now=init["now"])
        core._flush_interval_s = init["flush_interval_s"]
        _send(out, ("ready", None))
        interval = init["flush_interval_s"]
        next_flush = time.monotonic() + interval
        dirty = False
        while True:
            msg = _recv(inp)
            if msg is None:
                break
            kind, payload = msg
            if kind == "close":
                extra, extra_errors = payload
                break
            for item in payload:
                core.handle(item)
            dirty = dirty or bool(payload)
            if time.monotonic() >= next_flush:
                if dirty:
                    core.flush()
                    dirty = False
                    _send(out, ("status", core.counters()))
                next_flush = time.monotonic() + interval
        core.finish(extra, extra_errors)
    except BaseException as exc:  # disk full, ...: report it to close()
        error = f"{type(exc).__name__}: {exc}"
        try:
            if core is not None:
                core._file.close()
        except OSError:
            pass
    try:
        _send(out, ("done", {**(core.counters() if core is not None else {}), "error": error}))
    except (OSError, ValueError):
        pass


def _writer_mode() -> str:
    m = os.environ.get("PALP_LOG_WRITER", "").strip().lower() or "process"
    if m not in ("process", "thread", "stock"):
        raise ValueError(f"PALP_LOG_WRITER={m!r}: expected process, thread or stock")
    return m


class LogWriter:
    """A session's MCAP log. ``write``/``write_can``/``event`` are safe on the loop thread.

    ``metadata``: name -> {key: value} (values stringified; nested tables flattened with dots).
    ``attachments``: ``(name, media_type, bytes)``, e.g. the scenario TOML and the mesh file.
    ``queue_size`` bounds memory: at 1 kHz x ~12 channels the default holds ~8 s of backlog.
    ``scene_hz``: rate of the derived Foxglove ``/tf`` and ``/scene`` contact updates, built by
    the writer from ``/host/pose`` and ``/host/contact`` (None: do not derive them).
    Records must not be mutated after ``write``: they are encoded later, by the writer.
    ``lossless``: for offline producers (replay), ``write`` waits for room instead of dropping;
    never use it on the real-time loop.

    Where the encoding runs (``PALP_LOG_WRITER``): ``process`` (default) a writer process, fed
    pickled batches by a forwarding thread every few ms, so JSON encoding and MCAP writing
    (~15 µs a message, ~180 µs per simulated ms of a session) never hold this process's GIL;
    ``thread`` the same work on a thread of this process; ``stock`` a thread with mcap's own
    ``add_message`` and ``JSONEncoder.encode`` (the previous implementation, for benchmarks).
    Every mode writes the same records (the same values; process and thread the same bytes,
    stock the stdlib's float text; chunk boundaries follow the wall-clock flushes in all of
    them). A producer killed outright loses only what it had not yet forwarded
    (≤ ``_FORWARD_S``): the writer process finishes the file on end of input.

    A ``lossless`` log in a writer process (a lockstep simulation) has no forwarding thread: the
    producer hands the process every ``_INLINE_BATCH`` items itself (a killed producer loses at
    most those, ~25 simulated ms), and it may hand over a whole cycle as one row
    (``write_cycle``, ``takes_cycle_rows``; log/cycle_row.py) for the process to build its records.
    """

    def __init__(self, path: str | Path, *, metadata: Mapping[str, Mapping[str, Any]] | None = None,
                 attachments: Iterable[tuple[str, str, bytes]] = (), flush_interval_s: float = 0.05,
                 queue_size: int = 100_000, chunk_size: int = 1 << 20,
                 compression: CompressionType | None = None, scene_hz: float | None = 50.0,
                 lossless: bool = False, clock_ns=time.time_ns):
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self._max_queue = int(queue_size)
        self._lossless = bool(lossless)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._drops: Counter = Counter()  # the producer's: unknown topic, full queue, closed, unpicklable
        self._encode_errors = 0
        self._high_water = 0
        self._closed = False
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._mode = _writer_mode()
        try:
            f = self.path.open("wb")
        except OSError as exc:
            raise LogError(f"{self.path}: cannot open the log for writing: {exc.strerror or exc}") from None
        self._channel_ids: dict[str, int] = {t.name: i for i, t in enumerate(topics.TOPICS.values())}
        self._can_channel = self._channel_ids[topics.CAN_FRAMES]
        now = clock_ns()
        metadata_list = [(str(name), flatten(table)) for name, table in (metadata or {}).items()]
        attachments = [(str(n), str(m), bytes(d)) for n, m, d in attachments]
        comp = best_compression() if compression is None else compression
        if self._mode == "process":
            f.close()
            self._core = None
            self._child_stats: dict = {}
            self._final: dict | None = None
            self._start_process({"path": str(self.path), "chunk_size": int(chunk_size), "compression": comp.value,
                                 "scene_hz": scene_hz, "stock": False, "attachments": attachments,
                                 "metadata": metadata_list, "now": now,
                                 "flush_interval_s": self.flush_interval_s})
            # lossless: the producer may wait for the writer, so it forwards its own batches
            self._inline = self._lossless
            self._pending: list = []
            self._thread = threading.Thread(target=self._forward, name="palp-mcap-forward", daemon=True)
        else:
            try:
                self._core = _Core(f, chunk_size=chunk_size, compression=comp, scene_hz=scene_hz,
                                   stock=self._mode == "stock", attachments=attachments, metadata=metadata_list,
                                   now=now)
            except BaseException:
                f.close()
                raise
            self._core._flush_interval_s = self.flush_interval_s
            self._inline = False
            self._thread = threading.Thread(target=self._run, name="palp-mcap-writer", daemon=True)
        if not self._inline:
            self._thread.start()

    # ----------------------------------------------------------------- loop-thread API
    def write(self, topic: str, t_ns: int, record: dict) -> None:
        """Enqueue one record on ``topic`` at log time ``t_ns`` (ns). Never blocks, never raises."""
        cid = self._channel_ids.get(topic)
        if cid is None or self._closed:
            self._drops[topic] += 1
            return
        if self._inline:
            self._hand_on((cid, t_ns, record))
        elif self._room(topic):
            self._queue.put((cid, t_ns, record))

    def write_cycle(self, t_ns: int, row: bytes) -> None:
        """One logged cycle as ``cycle_row.pack``'s row (inline mode only, ``takes_cycle_rows``):
        the writer process builds its records. Never raises."""
        if self._closed:
            self._drops[topics.CYCLE] += 1
            return
        self._hand_on((_CYCLE_ROW, t_ns, row))

    def _hand_on(self, item: tuple) -> None:
        """Inline mode: keep the item, and hand the writer process a full batch."""
        pending = self._pending
        pending.append(item)
        if len(pending) >= _INLINE_BATCH:
            self._send_pending()

    def _send_pending(self) -> None:
        batch, self._pending = self._pending, []
        if self._error is not None:  # the writer process is gone: what is left is counted, not kept
            for item in batch:
                self._drops[self._topic_name(item)] += 1
            return
        try:
            self._write_batch([_wire_item(it) for it in batch])
        except (OSError, ValueError) as exc:  # the writer process died (disk full, killed)
            self._error = exc
            for item in batch:
                self._drops[self._topic_name(item)] += 1

    @staticmethod
    def _topic_name(item: tuple) -> str:
        if item[0] is None:
            return "metadata"
        return topics.CYCLE if item[0] == _CYCLE_ROW else list(topics.TOPICS.values())[item[0]].name

    def _room(self, topic: str) -> bool:
        """Whether one more item fits the queue; a lossless log waits for the writer instead."""
        n = self._queue.qsize()
        if n >= self._max_queue:
            if not self._lossless:
                self._drops[topic] += 1
                return False
            while self._queue.qsize() >= self._max_queue and self._thread.is_alive():
                time.sleep(0.0005)
        if n > self._high_water:
            self._high_water = n
        return True

    def write_can(self, t_ns: int, direction: str, msg: Any) -> None:
        """Enqueue one raw CAN frame (``can.Message``), ``direction`` "tx" or "rx".

        The record is built by the writer, so the loop pays only the enqueue.
        """
        if self._closed:
            self._drops[topics.CAN_FRAMES] += 1
            return
        if self._inline:
            self._hand_on((self._can_channel, t_ns, direction, msg))
        elif self._room(topics.CAN_FRAMES):
            self._queue.put((self._can_channel, t_ns, direction, msg))

    def event(self, t_ns: int, level: str, source: str, code: str, text: str) -> None:
        """Enqueue a fault or session event on ``/events``."""
        self.write(topics.EVENTS, t_ns, topics.event_record(level, source, code, text, t_ns))

    def write_scene(self, surface: Any, t_ns: int = 0, offset_mm=(0.0, 0.0, 0.0)) -> None:
        """Enqueue the tissue mesh (once, at session start) as a ``/scene`` TriangleList.

        ``surface``: a mesh file path (placed by ``offset_mm``), a mesh, or a contact surface.
        """
        self.write(topics.SCENE, t_ns, scene_record(surface, t_ns, offset_mm))

    def add_metadata(self, name: str, table: Mapping[str, Any]) -> None:
        """Enqueue a metadata record (e.g. the board's parameters once read)."""
        if self._closed:
            return
        item = (None, "metadata", str(name), flatten(table))
        if self._inline:
            self._hand_on(item)
        else:
            self._queue.put(item)

    # ----------------------------------------------------------------- status
    @property
    def takes_cycle_rows(self) -> bool:
        """Whether ``write_cycle`` may be used (a lossless log in a writer process)."""
        return self._inline

    @property
    def closed(self) -> bool:
        return self._closed

    def stats(self) -> dict:
        """Counters: messages written per topic, drops per topic, bytes, queue high-water mark."""
        if self._core is not None:
            c = self._core.counters()
        else:
            c = self._final if self._final is not None else self._child_stats
        written = dict(c.get("written", {}))
        drops = Counter(self._drops)
        drops.update(c.get("drops", {}))
        return {
            "path": str(self.path),
            "messages": sum(written.values()),
            "written": written,
            "dropped": sum(drops.values()),
            "drops": dict(drops),
            "encode_errors": self._encode_errors + c.get("encode_errors", 0),
            "bytes": c.get("bytes", 0),
            "flushes": c.get("flushes", 0),
            "queue_high_water": self._high_water,
            "queued": len(self._pending) if self._inline else self._queue.qsize(),
        }

    # ----------------------------------------------------------------- closing
    def close(self, timeout_s: float = 30.0) -> dict:
        """Drain the queue, write the summary, close the file. Idempotent; returns ``stats()``.

        Raises LogError if the writer failed (the file then holds data up to its last
        successful flush and can be salvaged with ``palp-host log recover``).
        """
        if not self._closed:
            self._closed = True
            self._stop.set()
            if self._inline:
                self._send_pending()
                try:
                    self._end_input()
                except (OSError, ValueError) as exc:
                    self._error = self._error or exc
            else:
                self._thread.join(timeout_s)
            if not self._inline and self._thread.is_alive():
                self._error = self._error or LogError(f"{self.path}: writer thread did not finish in {timeout_s:g} s")
            if self._core is None:
                self._finish_process(timeout_s)
        if self._error is not None:
            err, self._error = self._error, None
            raise LogError(f"{self.path}: {err}") from None
        return self.stats()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ----------------------------------------------------------------- writer thread (thread modes)
    def _run(self) -> None:
        _background_priority()
        q = self._queue
        core = self._core
        next_flush = time.monotonic() + self.flush_interval_s
        dirty = False
        try:
            while True:
                # Poll instead of blocking in q.get(): a consumer woken by every put() would fight
                # the loop thread for the GIL a thousand times a second.
                stopping = self._stop.wait(_POLL_S)
                n = 0
                while True:
                    try:
                        item = q.get_nowait()
                    except queue.Empty:
                        break
                    core.handle(item)
                    dirty = True
                    n += 1
                    if n % _BATCH == 0:
                        time.sleep(0)  # hand the GIL to the loop thread if it is waiting
                if stopping:
                    break
                if time.monotonic() >= next_flush:
                    if dirty:
                        core.flush()
                        dirty = False
                    next_flush = time.monotonic() + self.flush_interval_s
            core.finish(self._drops, self._encode_errors)
        except BaseException as exc:  # disk full, closed file...: report it from close()
            self._error = exc
            try:
                core._file.close()
            except OSError:
                pass

    # ----------------------------------------------------------------- writer process
    def _start_process(self, init: dict) -> None:
        import subprocess
        import sys

        env = dict(os.environ)
        # the child imports this very module: give it this interpreter's search path
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if isinstance(p, str) and p)
        self._proc = subprocess.Popen(
            [sys.executable, "-c", "from palp_host.log.writer import _child_main; _child_main()"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, close_fds=True)
        try:  # room for bursts: up to 1 MiB in the pipe (Linux; elsewhere the default)
            import fcntl

            fcntl.fcntl(self._proc.stdin.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
        except (ImportError, OSError):
            pass
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read_status, name="palp-mcap-status", daemon=True)
        self._reader.start()
        # Wait until the writer has started and written the file's header: records queued while
        # it starts (~0.5 s of imports) would all be lost if the producer were killed then.
        try:
            _send(self._proc.stdin, ("init", init))
        except OSError:
            pass
        if not self._ready.wait(_START_TIMEOUT_S):
            self._proc.kill()
            self._proc.wait()
            raise LogError(f"{self.path}: the writer process did not start within {_START_TIMEOUT_S:g} s")
        if self._final is not None or self._proc.poll() is not None:  # it failed at once
            self._proc.wait()
            why = (self._final or {}).get("error") or f"exit code {self._proc.returncode}"
            raise LogError(f"{self.path}: the writer process failed to start: {why}")

    def _read_status(self) -> None:
        _background_priority()
        out = self._proc.stdout
        while True:
            try:
                msg = _recv(out)
            except Exception:
                msg = None
            if msg is None:
                self._ready.set()  # the writer ended: nobody waits for a "ready" any more
                return
            kind, payload = msg
            if kind == "status":
                self._child_stats = payload
            elif kind == "ready":
                self._ready.set()
            elif kind == "done":
                self._final = payload
                self._ready.set()

    def _pickle_batch(self, batch: list) -> bytes:
        try:
            return pickle.dumps(("batch", batch), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:
            good = []
            for item in batch:
                try:
                    pickle.dumps(item, protocol=pickle.HIGHEST_PROTOCOL)
                except Exception:  # an unencodable record: counted, as the writer would
                    self._encode_errors += 1
                    self._drops[self._topic_name(item)] += 1
                else:
                    good.append(item)
            return pickle.dumps(("batch", good), protocol=pickle.HIGHEST_PROTOCOL)

    def _write_batch(self, batch: list) -> None:
        """One batch down the writer process's stdin (the forwarding thread's, or the producer's
        own in inline mode). OSError: the process is gone."""
        data = self._pickle_batch(batch)
        stream = self._proc.stdin
        stream.write(_HEAD.pack(len(data)))
        stream.write(data)
        stream.flush()

    def _forward(self) -> None:
        _background_priority()
        q = self._queue
        stream = self._proc.stdin
        idle_limit = self.flush_interval_s
        try:
            last_sent = time.monotonic()
            while True:
                stopping = self._stop.wait(_FORWARD_S)
                batch = []
                while True:
                    try:
                        item = q.get_nowait()
                    except queue.Empty:
                        break
                    batch.append(_wire_item(item))
                # an empty batch now and then wakes the writer process for its timed flush
                if batch or time.monotonic() - last_sent >= idle_limit:
                    self._write_batch(batch)
                    last_sent = time.monotonic()
                if stopping:
                    break
            self._end_input()
        except BaseException as exc:  # the writer process died (disk full, killed)
            self._error = exc
        finally:
            try:
                stream.close()
            except OSError:
                pass

    def _end_input(self) -> None:
        """Hand the writer process the producer's own counts and close its input: it then
        finishes the file."""
        stream = self._proc.stdin
        try:
            _send(stream, ("close", (dict(self._drops), self._encode_errors)))
        finally:
            try:
                stream.close()
            except OSError:
                pass

    def _finish_process(self, timeout_s: float) -> None:
        try:
            self._proc.wait(timeout_s)
        except Exception:
            self._proc.kill()
            self._proc.wait()
            self._error = self._error or LogError(f"{self.path}: writer process did not finish in {timeout_s:g} s")
        self._reader.join(timeout_s)
        final = self._final
        if final is None:
            self._error = self._error or LogError(
                f"{self.path}: the writer process ended (exit code {self._proc.returncode}) without finishing the log")
        elif final.get("error"):
            self._error = LogError(final["error"])
        else:
            self._error = None if isinstance(self._error, BrokenPipeError) else self._error
        # the producer's own drops are in the file's summary now; keep them counted here only once
        if final is not None:
            final = dict(final)
            final.pop("error", None)
            self._final = final


def _background_priority() -> None:
    """The writer is background work. In a session that asked for a real-time scheduling class
    (``palp-host run --priority fifo``) its threads, and its process, inherit that class; they keep
    it, one step below the cycle thread, so the cycle and the board preempt them on a shared CPU.
    Dropping them to the normal class would be worse: other programs could then preempt a thread
    while it holds the interpreter lock the cycle thread waits for (a priority inversion that
    stalled 1 kHz sessions for over 20 ms). Linux: the calling thread only."""
    try:
        if os.sched_getscheduler(0) == os.SCHED_FIFO:
            prio = os.sched_getparam(0).sched_priority
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, prio - 1)))
    except (OSError, AttributeError):  # not Linux, or not permitted: the inherited class stays
        pass
