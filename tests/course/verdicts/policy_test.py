"""Tests of flexlab.course.verdicts.policy: the prose that states a tolerance or a bound states the constant's figure.

Every figure the README, notebook 01 or the policy's own docstring gives for a tolerance is written from the
constant here, so that changing a constant without its prose (or the prose alone) fails.
"""

import json
from pathlib import Path

import pytest

from flexlab.course.verdicts import policy
from flexlab.course.verdicts.policy import (BAND, EXTRA_DAMPING, FAST_DESIGN_SHARE, FIT_FACTOR, MAGNITUDE_TOLERANCE,
                                            PHASE_TOLERANCE, REAL_RIG_TOLERANCE, SCATTER_FACTOR, RECORDING_SAMPLES, REPLAY_BOUNDS,
                                            VERIFY_BUDGET, same_figures)

ROOT = Path(__file__).resolve().parents[3]


def _words(text):
    return " ".join(text.split())


def _readme():
    return _words((ROOT / "README.md").read_text(encoding="utf-8"))


def _notebook_text(name):
    cells = json.loads((ROOT / "notebooks" / name).read_text(encoding="utf-8"))["cells"]
    return _words(" ".join("".join(cell["source"]) for cell in cells))


def _percent(share):
    return f"{100 * share:g} %"


def test_the_transfer_function_tolerance_is_stated_as_the_constants_are():
    stated = f"{_percent(MAGNITUDE_TOLERANCE)} and {PHASE_TOLERANCE:g}°"
    assert f"within {stated} of the model's" in _readme()
    assert (f"within {_percent(MAGNITUDE_TOLERANCE)} in magnitude and {PHASE_TOLERANCE:g}° in phase"
            in _words(policy.__doc__))
    notebook = _notebook_text("01_transfer_functions.ipynb")
    assert f"from {BAND[0]:g} to {BAND[1]:g} rad/s, to {_percent(MAGNITUDE_TOLERANCE)} in magnitude and " \
           f"{PHASE_TOLERANCE:g}° in phase" in notebook
    assert f"({stated})" in notebook
    assert f"from {BAND[0]:g} to {BAND[1]:g} rad/s" in _words(policy.__doc__)
    assert f"({EXTRA_DAMPING:g} rad) off the imaginary axis" in _words(policy.__doc__)


def test_the_design_share_the_budget_and_the_replay_bounds_are_stated_as_the_constants_are():
    readme = _readme()
    assert f"first crossover within {_percent(FAST_DESIGN_SHARE)} of the fastest" in readme
    assert f"within {_percent(FAST_DESIGN_SHARE)} of the fastest one" in _words(policy.__doc__)
    assert f"(default {VERIFY_BUDGET:g};" in readme
    assert (f"at most {REPLAY_BOUNDS['frequencies']} frequencies, {REPLAY_BOUNDS['settle_time']:g} s of settling, "
            f"{REPLAY_BOUNDS['rig_time'] / 3600:g} h of rig time") in readme
    assert f"(at most {RECORDING_SAMPLES:_} samples)".replace("_", " ") in readme


def test_the_real_rig_and_fit_margins_are_stated_as_the_constants_are():
    readme = _readme()
    assert f"within {_percent(REAL_RIG_TOLERANCE)} RMS of the model's prediction" in readme
    assert f"within {FIT_FACTOR:g} times its errors, and on the sweep" in readme
    assert f"within {SCATTER_FACTOR:g} times the scatter of the pack's own prediction" in readme


def test_the_rig_variants_spread_is_stated_as_the_constant_is():
    from flexlab.params import VARIANT_SPREAD

    least, most = (100 * share for share in VARIANT_SPREAD)
    assert f"moved up or down by {least:g} to {most:g} %" in _readme()
    for name in ("08_frequency_response", "09_rig_step_responses", "10_pi_verification", "12_model_identification"):
        assert f"lie up to {most:g} % off the ones you measure here" in _notebook_text(f"{name}.ipynb"), name


@pytest.mark.parametrize("got, want, same", [
    (0.2563, 0.256323, True), (2.115, 2.11504, True), (0.257, 0.2553, False),  # one unit of the third figure
    (4.99, 4.98748, True), (4.97, 4.98748, False), (-0.0249, -0.02488, True),
    (1.9999999, 2.0, True), (0.0, 0.0, True), (1.0, 0.0, False),
    (True, 1.0, False), (float("nan"), 1.0, False), ("1.0", 1.0, False),  # only finite real numbers are figures
])
def test_same_figures_is_three_significant_figures(got, want, same):
    assert same_figures(got, want) is same
