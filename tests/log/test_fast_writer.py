"""The writer's fast paths: the very bytes of mcap.Writer's records, and JSON of the very values
the stdlib writes (orjson's text differs, its values do not)."""
import io
import json
import math

import numpy as np
import sample
from mcap.writer import CompressionType, Writer

from palp_host.log import topics
from palp_host.log.writer import _ENCODER, _encode_stdlib, _FastWriter, encode_record


def _write(cls, compression) -> bytes:
    buf = io.BytesIO()
    w = cls(buf, chunk_size=4096, compression=compression)
    w.start(profile="", library="test")
    sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
    cids = [w.register_channel(topic=f"/t{i}", message_encoding="json", schema_id=sid) for i in range(3)]
    for i in range(2000):
        t = (i * 7919) % 1000 * 1000 + i  # out of order, to exercise the time ranges
        w.add_message(channel_id=cids[i % 3], log_time=t, publish_time=t + 1, sequence=i,
                      data=encode_record(topics.telemetry_record(sample.telemetry(i))))
    w.finish()
    return buf.getvalue()


def test_fast_add_message_writes_the_stock_bytes():
    for compression in (CompressionType.NONE, CompressionType.ZSTD):
        assert _write(_FastWriter, compression) == _write(Writer, compression)


def _records():
    recs = [topics.telemetry_record(sample.telemetry(i)) for i in range(50)]
    recs += [{"a": 1.0e-5, "b": [1e16, -0.0, 3], "c": "é\n", "d": None, "e": True, "f": np.float64(2.5)},
             {"k": {"nested": [[1.5], {"x": 1234567890123456789}]}},
             {"g": np.float32(0.1), "h": np.int64(7), "i": np.arange(3.0), "j": (1, 2)}]
    return recs


def test_encode_record_writes_the_values_the_stdlib_writes():
    for r in _records():
        assert json.loads(encode_record(r)) == json.loads(_ENCODER.encode(r))


def test_a_float32_is_written_as_the_float64_it_converts_to():
    # orjson's own numpy path would write float32 0.1 as "0.1", another value once read back
    assert json.loads(encode_record({"g": np.float32(0.1)}))["g"] == float(np.float32(0.1))


def test_the_c_encoder_gives_the_stock_text():
    for r in _records():
        assert _encode_stdlib(r) == _ENCODER.encode(r).encode("utf-8")


def test_every_finite_double_reads_back_bit_for_bit():
    bits = np.random.default_rng(1).integers(0, 2**64, size=1_000_000, dtype=np.uint64)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)]
    back = np.array(json.loads(encode_record({"v": values.tolist()}))["v"])
    assert np.array_equal(back.view(np.uint64), values.view(np.uint64))


def test_non_finite_values_are_null():
    assert json.loads(encode_record({"x": math.nan, "y": [math.inf], "z": np.array([-np.inf])})) == \
        {"x": None, "y": [None], "z": [None]}


def test_a_record_orjson_refuses_takes_the_stdlib_path():
    big = {"x": 12345678901234567890123}  # past 64 bits
    assert encode_record(big) == _ENCODER.encode(big).encode("utf-8")
