"""The README's figures in prose are those the tests use and the committed notebooks print.

A figure the README repeats in words (how many seeded rigs, how much smaller the errors, what share of the rig
time) drifts when a notebook or a test changes and nobody reads the README again: each is read back here.
"""

import math
import re
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
WORDS = {"two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "a half": 1 / 2, "a third": 1 / 3,
         "a quarter": 1 / 4, "a fifth": 1 / 5, "a sixth": 1 / 6}


def said(pattern):
    """The groups of the README's one sentence that matches ``pattern`` (its lines joined)."""
    found = [m.groups() for m in re.finditer(pattern, " ".join(README.split()))]
    assert len(found) == 1, (pattern, found)
    return found[0]


def printed(notebook, pattern):
    """The groups of the one committed output line of ``notebook`` that matches ``pattern``."""
    nb = nbformat.read(ROOT / "notebooks" / notebook, as_version=4)
    lines = [line for cell in nb.cells if cell.cell_type == "code" for output in cell.get("outputs", [])
             for line in (output.get("text") or "").splitlines()]
    found = [m.groups() for m in map(re.compile(pattern).search, lines) if m]
    assert len(found) == 1, (pattern, found)
    return found[0]


def test_the_calibration_is_what_the_readme_says():
    from identification_test import CALIBRATION_RUNS, CONDITIONS

    runs, conditions = said(r"over (\d+) seeded rigs in each of (\w+) conditions")
    assert int(runs) == CALIBRATION_RUNS and WORDS[conditions] == len(CONDITIONS)


def test_the_fits_gain_is_what_notebook_12_prints():
    steps_orders, sweep_orders = said(r"errors shrink by about (\w+) orders of magnitude on the steps and (\w+) "
                                      r"on the sweep")
    gains = {name: float(printed("12_model_identification.ipynb", rf"^{name}\s+\S+\s+\S+\s+(\d+)x$")[0])
             for name in ("frequency", "input_steps", "disturbance_steps")}
    assert round(math.log10(gains["frequency"])) == WORDS[sweep_orders], gains
    assert all(round(math.log10(gains[name])) == WORDS[steps_orders] for name in ("input_steps", "disturbance_steps"))


def test_the_validation_and_the_multisine_are_what_notebook_12_prints():
    within = float(said(r"about (\d+) % within ±2σ")[0])
    assert abs(float(printed("12_model_identification.ipynb", r"residuals within ±2σ\s+(\d+)%")[0]) - within) <= 2
    share = WORDS[said(r"measures the same response in (a \w+) of that sweep's rig time")[0]]
    sweep, multisine = map(float, printed("12_model_identification.ipynb",
                                          r"the sweep ([\d.]+) min, the multisine ([\d.]+) min"))
    assert abs(multisine / sweep / share - 1) < 0.2, (multisine / sweep, share)
    # and against task 8's sweep, which takes no steady windows: about half the steady sweep's time
    of_task8 = WORDS[said(r"rig time \((a \w+) of task 8's\)")[0]]
    task8 = float(printed("08_frequency_response.ipynb", r"lab time of the sweep: ([\d.]+) min")[0])
    assert abs(multisine / task8 / of_task8 - 1) < 0.2, (multisine / task8, of_task8)
    said(r"task 8's sweep, without them, takes half the rig time")
    assert abs(task8 / sweep - 0.5) < 0.1, (task8, sweep)
