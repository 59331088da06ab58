"""Parameter table, sensor scaling and the fixed-point loops (unit level, CPython)."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_fw.board import Board, seq_delta
from palp_fw.control import DAC_CENTRE, MODE_FORCE, MODE_HOLD, MODE_IDLE, MODE_POSITION, LinkControl
from palp_fw.params import TABLE, Params
from palp_fw.stub import StubPlant, StubPort


def _ctl(**params):
    p = Params()
    for k, v in params.items():
        assert p.set(k, v) == 0
    c = LinkControl()
    c.configure(p, 1000)
    return c


def test_unknown_parameter_is_refused_with_code_1():
    assert Params().set("no_such_param", 1.0) == 1


def test_out_of_range_parameter_is_refused_with_code_2_and_kept():
    p = Params()
    assert p.set("wd_timeout_s", 100.0) == 2 and p.get("wd_timeout_s") == pytest.approx(0.020)


def test_nan_parameter_is_refused():
    assert Params().set("x_kp_n_mm", math.nan) == 2


def test_every_default_is_inside_its_range():
    assert all(lo <= d <= hi for _, d, lo, hi in TABLE)


def test_parameter_names_fit_the_16_character_wire_field():
    assert all(len(name) <= 16 for name, *_ in TABLE)


def test_board_set_param_takes_effect_in_the_loop_gains():
    b = Board(StubPort(StubPlant()))
    before = b.ctl.kp_q10
    b.set_param("x_kp_n_mm", 1.2)
    assert b.ctl.kp_q10 == round(1.2 * 1024) != before


def test_encoder_counts_become_micrometres():
    c = _ctl()
    c.measure([2500] * 6, [0] * 12)
    assert list(c.pos_um) == [25000] * 6


def test_full_scale_pressure_counts_become_500_kpa():
    c = _ctl()
    c.measure([0] * 6, [4095] * 12)
    assert abs(c.p1[0] - 50000) <= 1


def test_force_is_p1_a1_minus_p2_a2_in_millinewtons():
    c = _ctl()
    c.measure([0] * 6, [1638] * 6 + [819] * 6)  # 200 kPa and 100 kPa
    expected = 200.0 * 67.93 - 100.0 * 60.86   # kPa * mm^2 = mN
    assert abs(c.force_mn[0] - expected) < 15


def test_idle_commands_the_servo_valve_centre():
    c = _ctl()
    c.measure([2500] * 6, [1500] * 12)
    c.run(MODE_IDLE)
    assert list(c.dac) == [DAC_CENTRE] * 6


def test_idle_vents_the_regulator():
    c = _ctl(valve_type=1.0)
    c.measure([2500] * 6, [1500] * 12)
    c.run(MODE_IDLE)
    assert list(c.dac) == [0] * 6


def test_positive_position_error_opens_the_servo_valve_towards_the_head_side():
    c = _ctl()
    c.measure([2500] * 6, [1344] * 6 + [1500] * 6)  # p1 A1 = p2 A2: no force yet
    for i in range(6):
        c.ref_um[i] = 27000
    c.run(MODE_POSITION)
    assert all(d > DAC_CENTRE for d in c.dac)


def test_hold_tracks_the_latched_position_not_the_reference():
    c = _ctl()
    c.measure([2500] * 6, [1500] * 12)
    c.latch_hold()
    for i in range(6):
        c.ref_um[i] = 40000
    c.run(MODE_HOLD)
    assert list(c.fref_mn) == [0] * 6


def test_regulator_static_inverse_sets_head_pressure_for_the_force():
    c = _ctl(valve_type=1.0, r_kp_kpa_n=0.0, r_ki_kpa_n_s=0.0)
    c.measure([2500] * 6, [0] * 6 + [1638] * 6)  # rod side 200 kPa
    c.fff_mn[0] = 1000
    c.run(MODE_FORCE)
    p1_kpa = (1000 + 200.0 * 60.86) / 67.93
    assert abs(c.dac[0] - p1_kpa * 4095 / 500) <= 2


_counts = st.integers(0, 4095)


@settings(max_examples=300, deadline=None)
@given(enc=st.lists(st.integers(0, 5000), min_size=6, max_size=6),
       pres=st.lists(_counts, min_size=12, max_size=12),
       ref=st.integers(0, 65535), vff=st.integers(-327670, 327670), fff=st.integers(-32768, 32767),
       mode=st.sampled_from([MODE_IDLE, MODE_HOLD, MODE_FORCE, MODE_POSITION]),
       valve=st.sampled_from([0.0, 1.0]),
       kp=st.floats(0.0, 40.0), kd=st.floats(0.0, 1.0), tpn=st.floats(0.0005, 1.0))
def test_valve_commands_stay_12_bit_and_ints_stay_small_for_any_input(enc, pres, ref, vff, fff, mode, valve, kp, kd, tpn):
    c = _ctl(valve_type=valve, x_kp_n_mm=kp, x_kd_n_mm_s=kd, f_tpn_s=tpn)
    for _ in range(3):
        c.measure(enc, pres)
        for i in range(6):
            c.ref_um[i] = ref
            c.vff_ums[i] = vff
            c.fff_mn[i] = fff
        c.run(mode)
    assert all(0 <= d <= 4095 for d in c.dac)
    # every stored state fits MicroPython's 31-bit small int (no heap ints on a 32-bit board)
    for arr in (c.xint, c.fint, c.vel_ums, c.force_mn, c.fref_mn):
        assert all(-(1 << 30) <= x < (1 << 30) for x in arr)


@given(a=st.integers(0, 65535), d=st.integers(-32768, 32767))
def test_seq_delta_undoes_16_bit_wrap(a, d):
    assert seq_delta((a + d) & 0xFFFF, a) == d


def test_the_position_integrators_sum_stays_a_small_int_at_the_top_of_its_ranges():
    from palp_fw.kernels import _E_POS_MAX

    c = _ctl(x_ki_n_mm_s=1000.0, x_ilim_n=15.0)
    assert c.ilim_q16 + c.ki_q16 * _E_POS_MAX < 1 << 30
