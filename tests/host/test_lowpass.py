"""control/lowpass.py: the first-order low-pass the F/T wrench and the contact line share."""
import math

import numpy as np
import pytest

from palp_host.control.lowpass import FirstOrderLowPass


def test_a_step_after_the_first_input_rises_as_one_minus_e_to_the_minus_t_over_tau():
    lp = FirstOrderLowPass(0.02, "test")
    lp.update(np.zeros(2), 1e-3)
    for _ in range(20):
        y = lp.update(np.ones(2), 1e-3)
    np.testing.assert_allclose(y, 1.0 - math.exp(-0.02 / 0.02), rtol=1e-12)


def test_it_starts_at_the_first_input_and_again_after_a_reset():
    lp = FirstOrderLowPass(0.5, "test")
    np.testing.assert_array_equal(lp.update([3.0, -1.0], 1e-3), [3.0, -1.0])
    lp.reset()
    np.testing.assert_array_equal(lp.update([7.0, 2.0], 1e-3), [7.0, 2.0])


def test_a_zero_time_constant_passes_the_input_through():
    lp = FirstOrderLowPass(0.0, "test")
    lp.update([1.0], 1e-3)
    np.testing.assert_array_equal(lp.update([5.0], 1e-3), [5.0])


def test_a_time_step_that_is_not_positive_is_refused_naming_the_filter():
    lp = FirstOrderLowPass(0.02, "contact line filter")
    with pytest.raises(ValueError, match="contact line filter: time step must be > 0 s"):
        lp.update([1.0], 0.0)
