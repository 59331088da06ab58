"""A fixed-seed slice of the frame fuzzer (tests/firmware/fw_fuzz.py; the full run is
benchmarks/bench_fuzz.py): random frames, mutated golden vectors and hostile control-plane
packets with dropped, duplicated, reordered and interleaved segments never get an exception out
of Board.tick, never reach the tick's guard, never drive an output out of range, never hang."""
import json

import fw_fuzz
import pytest
from fw_paths import ROOT

GOLDEN = ROOT / "protocol" / "vectors" / "golden.json"
CPYTHON_FRAMES = 60_000
MICROPYTHON_FRAMES = 6_000
SEED = 13


# A hang is a tick that does not come back; on a shared, loaded machine a healthy CPython tick
# can take 100 ms+ (scheduling, a collection), so the CI slice calls a hang 2 s, as the
# MicroPython slice does. The tick-time figures themselves are the benchmark's business.
HANG_US = 2_000_000


@pytest.fixture(scope="module")
def cpython_run():
    f = fw_fuzz.Fuzzer(seed=SEED, golden=json.loads(GOLDEN.read_text()), hang_us=HANG_US)
    counts = f.run(CPYTHON_FRAMES)
    return counts, f.first_problem


def test_no_fuzzed_frame_gets_an_exception_out_of_the_tick(cpython_run):
    counts, problem = cpython_run
    assert counts["escaped"] == 0, problem


def test_no_fuzzed_frame_makes_a_decoder_raise_into_the_tick_guard(cpython_run):
    counts, problem = cpython_run
    assert counts["caught"] == 0, problem


def test_no_fuzzed_frame_drives_a_valve_or_a_reference_out_of_range(cpython_run):
    counts, problem = cpython_run
    assert counts["violations"] == 0, problem


def test_no_fuzzed_tick_hangs(cpython_run):
    counts, problem = cpython_run
    assert counts["hangs"] == 0, problem


def test_the_fuzz_reaches_armed_boards_that_apply_set_points_and_the_control_plane(cpython_run):
    counts, _ = cpython_run
    assert counts["armed_ticks"] > counts["ticks"] // 4 and counts["applied"] > 100 and counts["ctrl_packets"] > 1000


def test_the_fuzz_reaches_boards_whose_servo_runs_soft_along_a_direction(cpython_run):
    # SETPOINT6 frames with the soft-direction extension (unit, just off unit, garbage) meet
    # armed boards: the valid ones are applied and the loops run soft; the rest are refused
    counts, _ = cpython_run
    assert counts["soft_ticks"] > 100 and counts["sp_rejected"] > 0


def test_the_fuzzer_counts_a_decoder_that_raises(monkeypatch):
    from palp_fw.comms import Comms

    def broken(self, total):
        raise UnicodeError("a decoder that raises")

    monkeypatch.setattr(Comms, "_rx_param_set", broken)
    f = fw_fuzz.Fuzzer(seed=SEED, golden=None)
    counts = f.run(5_000)
    assert counts["caught"] > 0 and counts["escaped"] == 0


@pytest.mark.micropython
def test_the_same_fuzz_slice_under_micropython_counts_what_cpython_counts(micropython):
    code = (f"import json, fw_fuzz\nf = fw_fuzz.Fuzzer(seed={SEED}, golden=json.load(open('/golden.json')), "
            f"hang_us=2000000)\nprint(fw_fuzz.report(f.run({MICROPYTHON_FRAMES}), f.first_problem))\n")
    r = micropython.run(code=code, data={ROOT / "tests" / "firmware" / "fw_fuzz.py": "/lib/fw_fuzz.py",
                                         GOLDEN: "/golden.json"})
    assert r.returncode == 0, r.stderr
    mp = fw_fuzz.Fuzzer(seed=SEED, golden=json.loads(GOLDEN.read_text()), hang_us=HANG_US)
    expected = fw_fuzz.report(mp.run(MICROPYTHON_FRAMES), mp.first_problem)
    got = [x for x in r.stdout.splitlines() if x.startswith("fuzz: ")][-1]
    strip = lambda line: " ".join(w for w in line.split() if not w.startswith("max_tick_us="))  # noqa: E731
    assert strip(got) == strip(expected.splitlines()[0])
    assert " escaped=0 caught=0 violations=0 hangs=0 " in got
