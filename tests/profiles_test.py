"""Tests of flexlab.profiles: the kit's signals."""

import numpy as np
import pytest

from flexlab import PROFILES, closed_loop_disturbance, disturbance_steps, input_steps, profile, reference_steps
from flexlab.profiles import staircase


def test_staircase_holds_each_level():
    s = staircase([1.0, -2.0, 3.0], hold=[0.002, 0.003, 0.001], Ts=1e-3)
    assert s.tolist() == [1, 1, -2, -2, -2, 3]


def test_input_steps_go_through_zero_both_ways():
    u, z = input_steps()
    assert u.size == 64_000 and np.all(z == 0)
    assert u.max() == 10 and u.min() == -10
    assert np.any((u[:-1] > 0) & (u[1:] < 0))  # a step from positive to negative voltage


def test_disturbance_steps_have_no_drive():
    u, z = disturbance_steps()
    assert np.all(u == 0) and z.max() == 0.3 and z.min() == -0.3


def test_reference_steps_are_the_design_sequence():
    r, z = reference_steps(hold=1e-3)
    assert r.tolist() == [0, 50, 100, 50, 0, -50, -100, -50, 0]


def test_closed_loop_disturbance_at_three_speeds():
    r, z = closed_loop_disturbance(hold=1e-3)
    assert r.tolist() == [50] * 5 + [0] * 5 + [-50] * 5
    assert z.tolist() == [0, 0.3, 0, -0.3, 0] * 3


def test_profiles_by_name():
    assert set(PROFILES) == {"input_steps", "disturbance_steps", "reference_steps", "closed_loop_disturbance"}
    u, _ = profile("input_steps", hold=0.5)
    assert u.size == 4000
    with pytest.raises(ValueError, match="unknown profile 'sine'; known profiles are"):
        profile("sine")


@pytest.mark.parametrize("kwargs, message", [
    ({"levels": [], "hold": 1.0}, "non-empty"),
    ({"levels": [1.0, np.nan], "hold": 1.0}, "finite numbers"),
    ({"levels": [1.0], "hold": 1e-4}, "at least one sample"),
    ({"levels": [1.0], "hold": 1.0, "Ts": -1}, "Ts must be"),
])
def test_bad_staircases(kwargs, message):
    with pytest.raises(ValueError, match=message):
        staircase(**kwargs)
