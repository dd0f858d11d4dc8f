"""Tests of flexlab.course.verdicts.designs: a PI design by check_design, its other readings named."""

import control
import numpy as np
import pytest

from flexlab import PI, check_design, design_pi, loop_margins, transfer_functions
from flexlab.course.verdicts.answers import self_check
from answer_corpus import (G, FASTEST, assert_read_or_named)


def test_the_design_bound():
    G_, _ = transfer_functions()
    fastest = loop_margins(G_, FASTEST).first_crossover
    assert 3.3 < fastest < 3.7
    from flexlab import check_design
    assert check_design(FASTEST).passed
    # a clearly faster design (same procedure, 10 % higher crossover) fails the specification
    faster = design_pi(G_, 1.1 * fastest, 45.0)
    assert not check_design(faster).passed


def test_p_only_design_is_checked_on_a_minimal_loop():
    from flexlab import check_design

    report = check_design(PI(0.3, 0.0))
    stable = next(c for c in report.criteria if c.name == "discrete closed loop stable")
    assert stable.passed and report.closed_loop_radius < 0.9999
    # the real closed loop's poles (continuous) are all stable
    loop = control.feedback(G * 0.3, 1)
    assert np.all(np.real(loop.poles()) < 0)


def radians_design(wc=4.0, pm=60.0):
    """Notebook 07's three steps with the phase margin converted to radians first (the angles stay degrees)."""
    G_wc = complex(G(1j * wc))
    Ki = wc * np.tan(np.radians(180.0 + np.degrees(np.angle(G_wc)) - np.radians(pm)))
    return 1.0 / abs(G_wc * (1 - 1j * Ki / wc)), Ki


FULL = design_pi(G, 3.0, 50)  # a full-points design (asserted below)
DEFAULT = design_pi(G, 3.0, 60)  # notebook 07's targets: there 1/Ki and Kp Ki both read as full-points designs


@pytest.mark.parametrize("task, values, name, phrase, criterion, points", [
    (7, {"Ki": FULL.Ki}, "Ki", "check(7, Kp=Kp, Ki=Ki)", "missing", 0),
    (7, {"Kp": FULL.Kp}, "Kp", "check(7, Kp=Kp, Ki=Ki)", "missing", 0),
    (7, {"Kp": FULL.Kp, "Ki": 1 / FULL.Ki}, "Kp", "integral time Ti", "Ti for Ki", 2),
    (7, {"Kp": FULL.Kp, "Ki": FULL.Kp * FULL.Ki}, "Kp", "parallel form", "parallel form", 2),
    # at notebook 07's own targets both readings make full-points designs: both are named, neither is guessed
    (7, {"Kp": DEFAULT.Kp, "Ki": DEFAULT.Kp * DEFAULT.Ki}, "Kp", "integral time Ti (in s) or the integral gain Ki' "
     "of the parallel form", "Ti or parallel form", 2),
    (7, {"Kp": DEFAULT.Kp, "Ki": 1 / DEFAULT.Ki}, "Kp", "Ki = 1/Ti, or Ki'/Kp", "Ti or parallel form", 2),
    (7, dict(zip(("Kp", "Ki"), radians_design())), "Kp", "in radians", "phase margin in radians", 0),
    (7, dict(zip(("Kp", "Ki"), radians_design(wc=3.0))), "Kp", "pm included", "negative Ki", 0),
])
def test_shapes_students_write_are_read_or_named(task, values, name, phrase, criterion, points, capsys):
    """A companion alone, Ti or the parallel form for Ki, a margin in radians."""
    assert_read_or_named(task, values, name, phrase, criterion, points)


def test_the_design_forms_are_told_apart_only_when_the_other_reading_earns_full_points():
    assert self_check(7, Kp=FULL.Kp, Ki=FULL.Ki)[0].score == 4  # the reading the diagnoses are measured against
    for Ki in (1 / FULL.Ki, FULL.Kp * FULL.Ki):
        assert check_design(PI(FULL.Kp, Ki)).grade != "full"
    slow = design_pi(G, 1.5, 50)  # slow in its own right: no other reading of it is full
    [result] = [r for r in self_check(7, Kp=slow.Kp, Ki=slow.Ki) if r.message]
    assert result.criterion == "slow design" and "Ti" not in result.message and "parallel" not in result.message
