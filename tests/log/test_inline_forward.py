"""A lossless log in the writer process (a lockstep session's) is handed its batches by the
producer itself: no forwarding thread, nothing lost, the same file."""
import threading

import can
from mcap.reader import make_reader

from palp_host.log import topics
from palp_host.log.writer import _INLINE_BATCH, LogError, LogWriter


def _counts(path):
    counts = {}
    with open(path, "rb") as f:
        for _, ch, _ in make_reader(f).iter_messages():
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
    return counts


def test_a_lossless_process_writer_starts_no_forwarding_thread(tmp_path):
    before = {t.name for t in threading.enumerate()}
    log = LogWriter(tmp_path / "a.mcap", lossless=True)
    names = {t.name for t in threading.enumerate()} - before
    log.close()
    assert "palp-mcap-forward" not in names


def test_every_record_of_a_part_batch_reaches_the_file(tmp_path):
    path = tmp_path / "a.mcap"
    log = LogWriter(path, lossless=True)
    msg = can.Message(arbitration_id=0x1234, data=bytes(8), is_extended_id=True)
    n = 3 * _INLINE_BATCH + 7  # ends between two batches
    for i in range(n):
        log.write_can(i * 1000, "tx", msg)
        log.write(topics.CYCLE, i * 1000, topics.cycle_accounting_record(i, 50.0, False, 0, 0, 0))
    log.add_metadata("late", {"k": 1})
    stats = log.close()
    assert stats["dropped"] == 0
    counts = _counts(path)
    assert counts[topics.CAN_FRAMES] == n and counts[topics.CYCLE] == n
    with open(path, "rb") as f:
        assert any(m.name == "late" for m in make_reader(f).iter_metadata())


def test_a_dead_writer_process_is_a_log_error_at_close_and_the_records_are_counted(tmp_path):
    log = LogWriter(tmp_path / "a.mcap", lossless=True)
    log._proc.kill()
    log._proc.wait()
    for i in range(2 * _INLINE_BATCH):
        log.write(topics.CYCLE, i, topics.cycle_accounting_record(i, 50.0, False, 0, 0, 0))
    try:
        log.close()
    except LogError as exc:
        assert "writer process" in str(exc) or "Broken pipe" in str(exc)
    else:
        raise AssertionError("close() did not report the dead writer")
    assert log.stats()["drops"].get(topics.CYCLE, 0) >= _INLINE_BATCH
