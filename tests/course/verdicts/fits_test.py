"""Tests of flexlab.course.verdicts.fits: fitted constants judged by what they predict."""

import pytest

from answer_corpus import (DATA12, FITTED12, assert_own_hint)


@pytest.mark.parametrize("task, values, name, phrase, criterion", [
    (12, {"fitted": {**FITTED12, "f": 1.3 * FITTED12["f"]}, **DATA12}, "fitted", "What mends it most is f", "fit"),
    (12, {"fitted": {**FITTED12, "J1": 1.25 * FITTED12["J1"], "J2": 0.8 * FITTED12["J2"]}, **DATA12}, "fitted",
     "What mends it most is J", "fit"),
    (12, {"fitted": FITTED12, **DATA12, "steps": DATA12["load_steps"]}, "fitted", "steps did not pass",
     "data not verified"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    """Fitted constants: the mistake named, the same in the self-check and the grader, never a distance."""
    assert_own_hint(task, values, name, phrase, criterion)
