"""A logged cycle packed into one row and rebuilt by the writer gives the very records (and JSON
bytes) the loop would have built from the cycle itself."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palp_host.log import cycle_row
from palp_host.log.writer import encode_record

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


def vec(n):
    return st.lists(FLOATS, min_size=n, max_size=n).map(np.array)


def pose():
    # the FK pose is finite (the contact record takes its rotation's cosines)
    return st.lists(st.floats(-1e6, 1e6), min_size=6, max_size=6).map(np.array)


def maybe(strategy):
    return st.one_of(st.none(), strategy)


@st.composite
def cycles(draw):
    tel = SimpleNamespace(seq=draw(st.integers(0, 0xFFFF)), setpoint_seq=draw(st.integers(0, 0xFFFF)),
                          t_us=draw(st.integers(0, 2**30 - 1)), status=draw(st.integers(0, 0xFFFF)),
                          mode=draw(st.integers(0, 3)), link_mm=draw(vec(6)), p1_kpa=draw(vec(6)),
                          p2_kpa=draw(vec(6)), wrench=draw(maybe(vec(6))))
    sp = SimpleNamespace(seq=draw(st.integers(0, 0xFFFF)), mode=draw(st.integers(0, 3)), flags=draw(st.integers(0, 3)),
                         ref=draw(vec(6)), vel_mm_s=draw(vec(6)), force_ff_n=draw(vec(6)),
                         soft_dir=draw(maybe(vec(6))), k_soft_n_mm=draw(FLOATS), d_soft_n_s_mm=draw(FLOATS))
    contact = draw(maybe(st.builds(SimpleNamespace, point_mm=vec(3), normal=maybe(vec(3)),
                                   face=maybe(st.integers(-1, 40000)), force_n=maybe(vec(3)))))
    cycle = SimpleNamespace(F_e=draw(vec(6)), w_ext=draw(vec(6)), wrench_world=draw(maybe(vec(6))), h=draw(pose()),
                            h_r=draw(vec(6)), h_cmd=draw(vec(6)), hdot_cmd=draw(vec(6)), contact=contact,
                            k_target=draw(FLOATS), k_xyz=draw(maybe(vec(3))), realized_stiffness=draw(FLOATS),
                            depth_mm=draw(FLOATS))
    truth = draw(maybe(st.builds(SimpleNamespace, t_s=FLOATS, pose=vec(6), contact_point=maybe(vec(3)),
                                 contact_force=maybe(vec(3)), leg_lengths=vec(6), link_mm=vec(6),
                                 link_force_n=vec(6), velocity=vec(6), finger_mm=vec(3))))
    acct = (draw(st.integers(0, 0xFFFF)), draw(FLOATS), draw(st.booleans()), draw(st.integers(0, 10**6)),
            draw(st.integers(0, 10**6)), draw(st.integers(0, 10**6)))
    return tel, sp, cycle, truth, acct


def _encoded(parts):
    return [(topic, encode_record(rec)) for topic, rec in cycle_row.records(*parts)]


@settings(max_examples=300, deadline=None)
@given(cycles())
def test_a_rebuilt_cycle_writes_the_bytes_of_the_cycle_itself(parts):
    with np.errstate(invalid="ignore", over="ignore"):
        assert _encoded(cycle_row.unpack(cycle_row.pack(*parts))) == _encoded(parts)


@settings(max_examples=20, deadline=None)
@given(cycles())
def test_a_row_is_width_float64s(parts):
    assert len(cycle_row.pack(*parts)) == 8 * cycle_row.WIDTH


@settings(max_examples=20, deadline=None)
@given(cycles())
def test_a_vector_of_another_length_is_refused_for_the_record_path(parts):
    tel, sp, cycle, truth, acct = parts
    tel.link_mm = np.zeros(5)
    with pytest.raises(ValueError):
        cycle_row.pack(tel, sp, cycle, truth, acct)


@settings(max_examples=20, deadline=None)
@given(cycles())
def test_a_nan_stays_a_nan_and_an_absent_field_stays_absent(parts):
    tel, sp, cycle, truth, acct = parts
    tel.wrench, cycle.k_xyz = None, np.array([math.nan, 1.0, 2.0])
    tel2, _, cycle2, _, _ = cycle_row.unpack(cycle_row.pack(tel, sp, cycle, truth, acct))
    assert tel2.wrench is None and math.isnan(cycle2.k_xyz[0]) and list(cycle2.k_xyz[1:]) == [1.0, 2.0]
