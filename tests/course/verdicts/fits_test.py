"""Tests of flexlab.course.verdicts.fits: fitted constants judged by what they predict."""

import numpy as np
import pytest

from answer_corpus import (DATA12, FITTED12, NOTHING_FITTED12, assert_own_hint)


@pytest.mark.parametrize("task, values, name, phrase, criterion", [
    (12, {"fitted": {**FITTED12, "f": 1.3 * FITTED12["f"]}, **DATA12}, "fitted", "What mends it most is f", "fit"),
    (12, {"fitted": {**FITTED12, "J1": 1.25 * FITTED12["J1"], "J2": 0.8 * FITTED12["J2"]}, **DATA12}, "fitted",
     "What mends it most is J", "fit"),
    (12, {"fitted": FITTED12, **DATA12, "steps": DATA12["load_steps"]}, "fitted", "steps did not pass",
     "data not verified"),
    (12, {"fitted": NOTHING_FITTED12, **DATA12}, "fitted", "holds no constant a fit of your measurements gives",
     "nothing fitted"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    """Fitted constants: the mistake named, the same in the self-check and the grader, never a distance."""
    assert_own_hint(task, values, name, phrase, criterion)


#: Students measuring independently: 3 in make test, 30 with FLEXLAB_FULL_CALIBRATION=1 (the CI's full run).
REPEATS = 30 if __import__("os").environ.get("FLEXLAB_FULL_CALIBRATION") else 3


def test_the_margin_is_the_packs_own_estimators_scatter():
    """Students who measure as the notebook does (each with another seed of the ripple: independent
    measurements) and fit as it does (fit_rig with a ramp) earn full points. The judge's reference is the
    pack's fit of the same data as the grader replays it, noise and all, so weighted as the notebook weights it
    (without the ramp, which is not handed in): their prediction errors then differ only by the frictions, within
    10 %. (The reference once fitted the handed-in sweep, which carries no noise, weighted otherwise: one
    student in 30 then came out 1.6 times worse on the fresh sweep than that reference, beyond FIT_FACTOR.)"""
    from flexlab import VirtualLab, measure_frequency_response, record_profile, run_open_loop, sweep_frequencies
    from flexlab.course.verdicts.answers import evaluate
    from flexlab.course.verdicts.fits import fresh_measurements
    from flexlab.course.verdicts.policy import FIT_FACTOR
    from flexlab.course.verdicts.sweeps import decode_sweep
    from flexlab.identification import breakaway_ramp, fit_rig, prediction_errors

    from answer_corpus import forms_of

    sweep, recordings, _ = fresh_measurements(None)
    worst = 0.0
    for seed in range(REPEATS):
        rig = VirtualLab(seed=2000 + seed)
        data = {"sweep": measure_frequency_response(rig, sweep_frequencies(16), progress=False),
                "steps": record_profile("input_steps", rig, hold=4.0),
                "load_steps": record_profile("disturbance_steps", rig, hold=4.0)}
        fit = fit_rig(data["sweep"], [data["steps"], data["load_steps"]], ramp=run_open_loop(rig, *breakaway_ramp()))
        forms = forms_of(12, {"fitted": fit.lab, **data})
        [graded] = [r for r in evaluate(12, forms) if r.answer.name == "fitted"]
        assert graded.score == 3, (seed, graded.message)
        # the judge's: its replay of the sweep is the sweep itself, noise and all (the notebook's fit, less the ramp)
        assert np.array_equal(decode_sweep(forms["sweep"]).response, data["sweep"].response)
        reference = fit_rig(data["sweep"], [data["steps"], data["load_steps"]]).lab
        theirs, ours = (prediction_errors(lab, sweep, recordings) for lab in (fit.lab, reference))
        worst = max(worst, *(theirs[k] / ours[k] for k in theirs))
    assert worst <= 1.1 <= FIT_FACTOR, worst


def test_constants_handed_in_as_a_dict_count_and_say_what_the_notebook_needs():
    """A dict of the fitted constants earns what fit.lab earns, with a note that the notebook's later cells
    (prediction_errors, VirtualLab(fitted)) need a LabParams, and how to make one; fit.lab has no such note."""
    from answer_corpus import FIT12, forms_of
    from flexlab.course.verdicts.answers import evaluate

    as_dict, as_lab = (next(r for r in evaluate(12, forms_of(12, {"fitted": fitted, **DATA12}))
                            if r.answer.name == "fitted") for fitted in (FITTED12, FIT12.lab))
    assert as_dict.score == as_lab.score > 0 and not as_lab.notes
    assert any("is a dict" in n and "replace(starting_point(), **fitted)" in n for n in as_dict.notes), as_dict.notes


def test_the_shipped_constants_nudged_earn_nothing_on_the_graders_rig():
    """On a variant of the rig (as the grader measures it), the constants that ship with the pack earn nothing
    however they are dressed up: one nudged by a part in ten thousand, or all of them, is still the shipped set
    (which, without identifying anything, is three times closer than the nominal model there: it once earned
    half the points so), nor does one moved by 0.2 % each, nearer the shipped set than the data. A fit of the
    sweep alone, which identified the linear constants, keeps its half, and a fit of the variant's own data lies
    far enough from the shipped constants (issue 31.6)."""
    from dataclasses import replace

    from flexlab import LabParams, VirtualLab, measure_frequency_response, record_profile, sweep_frequencies
    from flexlab.course.verdicts.answers import evaluate
    from flexlab.identification import fit_frequency_response
    from flexlab.params import VARIED

    from answer_corpus import forms_of

    shipped = LabParams()
    variant = shipped.variant(7)
    rig = VirtualLab(variant, seed=31)
    data = {"sweep": measure_frequency_response(rig, sweep_frequencies(16), progress=False),
            "steps": record_profile("input_steps", rig, hold=4.0),
            "load_steps": record_profile("disturbance_steps", rig, hold=4.0)}

    def judged(fitted):
        [graded] = [r for r in evaluate(12, forms_of(12, {"fitted": fitted, **data}), rig=variant)
                    if r.answer.name == "fitted"]
        return graded

    one = judged(replace(shipped, Mc=shipped.Mc * 1.0001))
    assert one.score == 0 and one.criterion == "shipped constants", one.message
    every = judged(replace(shipped, **{k: getattr(shipped, k) * (1 + 1e-4) for k in VARIED}))
    assert every.score == 0 and every.criterion == "shipped constants", every.message
    # moved by 0.2 % each, up and down (beyond SHIPPED_CLOSE): still nearer the shipped set than what the data say
    # (a variant lies 0.5 to 1.5 % away), where they once passed the nominal-model bar for half the points
    moved = judged(replace(shipped, **{k: getattr(shipped, k) * (1 + 0.002 * (-1) ** n) for n, k in enumerate(VARIED)}))
    assert moved.score == 0 and moved.criterion == "shipped constants", moved.message
    linear = judged(dict(fit_frequency_response(data["sweep"]).values))
    assert linear.score == 1.5, linear.message


@pytest.fixture(scope="module")
def variant7():
    """Variant 7 of the rig, as the grader measures it: (the variant, the notebook's data there, the whole fit)."""
    from flexlab import LabParams, VirtualLab, measure_frequency_response, record_profile, run_open_loop
    from flexlab import sweep_frequencies
    from flexlab.identification import breakaway_ramp, fit_rig

    variant = LabParams().variant(7)
    rig = VirtualLab(variant, seed=31)
    data = {"sweep": measure_frequency_response(rig, sweep_frequencies(16), progress=False),
            "steps": record_profile("input_steps", rig, hold=4.0),
            "load_steps": record_profile("disturbance_steps", rig, hold=4.0)}
    fitted = fit_rig(data["sweep"], [data["steps"], data["load_steps"]], ramp=run_open_loop(rig, *breakaway_ramp())).lab
    return variant, data, fitted


def _judged_on(variant, data, fitted):
    from flexlab.course.verdicts.answers import evaluate

    from answer_corpus import forms_of

    [graded] = [r for r in evaluate(12, forms_of(12, {"fitted": fitted, **data}), rig=variant)
                if r.answer.name == "fitted"]
    return graded


def test_a_shipped_stiction_earns_nothing_on_the_graders_rig(variant7):
    """Ms is judged (issue 31.6): on a variant, a whole fit of its data (a ramp included) earns full points, and
    the same fit with the shipped stiction in place of the ramp's loses the stiction's half. The ramp times the
    breakaway from the shaft's first motion to a fifth of the least a variant moves Ms (0.5 %); read off the first
    encoder count alone, it lay 2.4 % late, and a shipped Ms passed within twice that."""
    from dataclasses import replace

    from flexlab import LabParams

    shipped = LabParams()
    variant, data, fitted = variant7
    assert abs(variant.Ms / shipped.Ms - 1) >= 0.005
    whole = _judged_on(variant, data, fitted)
    assert whole.score == 3 and whole.criterion == "", whole.message
    stiction = _judged_on(variant, data, replace(fitted, Ms=shipped.Ms))
    assert stiction.score == 1.5 and stiction.criterion == "stiction", stiction.message
    assert "breakaway" in stiction.message and f"{shipped.Ms:g}" not in stiction.message
    # the rig's ramp is read with the rig's ripple: a loud one in the answer (no prediction uses it) widened the
    # bootstrap's resolution until the shipped Ms passed
    loud = _judged_on(variant, data, replace(fitted, Ms=shipped.Ms, torque_noise=1e-3))
    assert loud.score == 1.5 and loud.criterion == "stiction", loud.message
    # the rig's ramp is read with the rig's own encoder: an answer's odd one (which no prediction uses) was "could
    # not be checked", with a hint to ramp higher
    coarse = _judged_on(variant, data, replace(fitted, encoder_counts=2))
    assert coarse.score == 3, coarse.message


def test_a_rounded_fit_is_told_so_and_a_given_constant_is_named(variant7):
    """A fit handed in with three significant figures misses on the variant by its rounding, and is told that, as
    the pack's own fit rounded so misses too (with four it predicts as well as the pack's output-error fit of the
    steps, and passes); one
    whose fitted constants are the data's but whose brushes' drop is not the rig's is told that constant, not
    sent after a fitted one (it was told 'What mends it most is J1', which was the data's)."""
    from dataclasses import fields, replace

    variant, data, fitted = variant7
    rounded = {f.name: float(f"{getattr(fitted, f.name):.3g}") for f in fields(fitted) if f.name != "encoder_counts"}
    told = _judged_on(variant, data, rounded)
    assert told.score < 3 and "carry at most 3 significant figures: rounded so, the pack's own fit" in told.message
    four = {f.name: float(f"{getattr(fitted, f.name):.4g}") for f in fields(fitted) if f.name != "encoder_counts"}
    assert _judged_on(variant, data, four).score == 3
    # a mistake that is not the rounding is not blamed on it: four figures and Kv1 20 % off
    other = _judged_on(variant, data, {**four, "Kv1": 1.2 * four["Kv1"]})
    assert other.score < 3 and "What mends it most is Kv1" in other.message and "figures" not in other.message
    brushes = _judged_on(variant, data, replace(fitted, brush_drop=0.01))
    assert brushes.score < 3 and "What mends it most is brush_drop: it is not the rig's" in brushes.message, \
        brushes.message
    assert "significant figures" not in _judged_on(variant, data, fitted).message


def test_whole_number_constants_are_read_whole_and_a_fraction_refused_by_name():
    """An answer's counts (the encoder's, the detents') come in as numbers like the rest: 2000.0 is 2000, and
    2000.5 is refused with the constant named (it was truncated to 2000 without a word)."""
    from flexlab.course.verdicts.fits import _read_constants, encode_constants

    lab, values = _read_constants("fitted", encode_constants({"J1": 4.1e-4, "encoder_counts": 2000.0,
                                                              "cogging_periods": 8}))
    assert lab.encoder_counts == 2000 and lab.cogging_periods == 8 and isinstance(lab.encoder_counts, int)
    for name in ("encoder_counts", "cogging_periods"):
        refused, verdict = _read_constants("fitted", encode_constants({"J1": 4.1e-4, name: 2000.5}))
        assert refused is None and verdict.criterion == "form" and name in verdict.message, verdict.message
