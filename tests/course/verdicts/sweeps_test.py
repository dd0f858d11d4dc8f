"""Tests of flexlab.course.verdicts.sweeps: a sweep re-measured on the rig, within stated bounds."""

import json

import numpy as np
import pytest

from flexlab import (VirtualLab, measure_frequency_response, sweep_frequencies)
from flexlab.course.verdicts.answers import evaluate
from flexlab.course.verdicts.kinds import encode
from answer_corpus import (forms_of, assert_own_hint)


@pytest.mark.parametrize("setting, value, said", [
    ("settle_time", 1e4, "its settle_time is 10000 (at most 120)"),
    ("max_settle", 600.0, "its max_settle is 600 (at most 120)"),
    ("min_periods", 1000, "its min_periods is 1000 (at most 100)"),
    ("steady_windows", 1000, "its steady_windows is 1000 (at most 20)"),
])
def test_a_sweep_is_re_measured_only_within_stated_bounds(setting, value, said):
    import time

    fr = measure_frequency_response(VirtualLab(), [1.0, 5.0], progress=False)
    form = json.loads(json.dumps(encode("frequency_response", fr)))
    form["metadata"][setting] = value
    started = time.monotonic()
    [result] = evaluate(8, {"measured": form})
    assert time.monotonic() - started < 5  # refused before anything is re-measured
    assert not result.correct and said in result.message and result.criterion == "not verified"


def test_a_replay_on_another_blas_keeps_a_genuine_sweep_and_tells_a_changed_one():
    """Measured again where the kernel's BLAS differs from the grader's, a genuine sweep's points move in their
    last digits (seen: 3e-7 of one point of 40, a thousandth of its noise); a point moved by that much stays the
    measurement, one moved by a tenth of its noise (a value made, not measured) does not."""
    from flexlab.course.verdicts.sweeps import SAME_MEASUREMENT

    sweep = measure_frequency_response(VirtualLab(seed=9), sweep_frequencies(16), progress=False)  # (kept apart
    # from the other tests' sweeps: the replays are kept)
    noise = sweep.noise[3] * abs(sweep.response[3])
    for moved, genuine in ((3.3e-7 * abs(sweep.response[3]), True), (0.1 * noise, False)):
        form = json.loads(json.dumps(encode("frequency_response", sweep)))
        form["response"][3][0] += moved
        [result] = evaluate(8, {"measured": form})
        assert result.correct == genuine and (genuine or result.criterion == "not genuine"), (moved, result.message)
    assert 3.3e-7 * abs(sweep.response[3]) < SAME_MEASUREMENT * noise < 0.1 * noise


def test_a_sweep_through_standstill_is_refused_with_the_reason():
    sweep = measure_frequency_response(VirtualLab(), [1.0, 5.0, 7.0], offset=0.0, progress=False)
    [result] = evaluate(8, forms_of(8, {"measured": sweep}))
    assert result.score == 0 and result.criterion == "through standstill" and "stiction" in result.message


@pytest.mark.parametrize("task, values, name, phrase, criterion", [
    (8, {"measured": measure_frequency_response(VirtualLab(), sweep_frequencies(16) / (2 * np.pi), progress=False)},
     "measured", "look like Hz", "Hz for rad/s"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    """Sweeps: the mistake named, the same in the self-check and the grader, never a distance."""
    assert_own_hint(task, values, name, phrase, criterion)


def test_a_multisine_measurement_is_named_for_what_it_is():
    """Task 8 asks for the lab's sweep, which the grader replays: a multisine (a right measurement of the same
    response, notebook 12) is told so rather than that it says nothing of how it was measured."""
    from flexlab.multisine import measure_multisine_response

    multisine = measure_multisine_response(VirtualLab(), sweep_frequencies(8), periods=1)
    [result] = evaluate(8, forms_of(8, {"measured": multisine}))
    assert result.score == 0 and result.criterion == "multisine" and "measure_frequency_response" in result.message


@pytest.mark.parametrize("seed, measurement, shown", [
    (-1, 0, "seed -1"), (3, 1.5, 'measurement "1.5"'), (2**40, 0, 'seed "1099511627776"'), ("x" * 500, 0, 'seed "xxx'),
])
def test_a_sweep_naming_a_ripple_no_measurement_has_is_told_so(seed, measurement, shown):
    sweep = measure_frequency_response(VirtualLab(seed=3), sweep_frequencies(8), progress=False)
    sweep.metadata.update(seed=seed, measurement=measurement)
    [result] = evaluate(8, forms_of(8, {"measured": sweep}))
    assert result.score == 0 and result.criterion == "not genuine" and "cannot be measured again" in result.message
    assert shown in result.message and len(result.message) < 400


def test_a_sweep_with_steady_windows_is_re_measured_with_them_and_counts_alike():
    """A sweep that took steady windows (notebook 12's way to weight a fit) is the same measurement of the rig:
    the grader replays it with them; steady_windows no sweep can have is told it does not say how it was made."""
    sweep = measure_frequency_response(VirtualLab(), sweep_frequencies(16), progress=False, steady_windows=4)
    [result] = evaluate(8, forms_of(8, {"measured": sweep}))
    assert result.correct and result.score == result.answer.points, result.message
    for claimed in (2, "4", -3):
        form = json.loads(json.dumps(encode("frequency_response", sweep)))
        form["metadata"]["steady_windows"] = claimed
        [result] = evaluate(8, {"measured": form})
        assert result.score == 0 and "does not say how it was measured" in result.message, result.message


def test_a_sweep_is_measured_again_once_for_every_verdict_that_needs_it(monkeypatch):
    """The grader's replay of a sweep serves every verdict that verifies it (task 12's sweep and its fit, a
    notebook's second self-check): measured once; what is compared with it is compared every time, so a sweep
    altered after the first verdict is still told it is not what the rig gives, and another ripple is measured anew."""
    import flexlab.frequency

    sweep = measure_frequency_response(VirtualLab(seed=5), sweep_frequencies(16), progress=False)
    monkeypatch.setattr(flexlab.frequency, "_MEASURED", {})  # as in a grader: the sweep came from another process
    measured = []
    real = flexlab.frequency.measure_frequency_response
    monkeypatch.setattr(flexlab.frequency, "measure_frequency_response",
                        lambda *args, **kwargs: measured.append(args[1]) or real(*args, **kwargs))
    first, again = (evaluate(8, forms_of(8, {"measured": sweep}))[0] for _ in range(2))
    assert len(measured) == 1 and first.correct and (again.score, again.message) == (first.score, first.message)
    altered = json.loads(json.dumps(encode("frequency_response", sweep)))
    altered["response"][3][0] *= 1.001
    [told] = evaluate(8, {"measured": altered})
    assert len(measured) == 1 and told.score == 0 and told.criterion == "not genuine", told.message
    other = measure_frequency_response(VirtualLab(seed=6), sweep_frequencies(16), progress=False)
    flexlab.frequency._MEASURED.clear()
    [result] = evaluate(8, forms_of(8, {"measured": other}))
    assert len(measured) == 2 and result.correct, result.message


def test_a_self_check_takes_the_sweep_its_notebook_just_measured_and_still_tells_an_altered_one(monkeypatch):
    """In the notebook's own process the self-check verifies a sweep without measuring it again: the sweep the
    notebook measured is remembered (a copy), and the replay takes it. The verdicts are those of a grader that
    measures again; an altered copy is still not genuine, and what the notebook does to its own sweep afterwards
    does not change what was remembered."""
    import flexlab.frequency
    from flexlab.frequency import remembered_sweep, replay_settings

    sweep = measure_frequency_response(VirtualLab(seed=11), sweep_frequencies(16), progress=False)
    form = forms_of(8, {"measured": sweep})
    measured = []
    real = flexlab.frequency.measure_frequency_response
    monkeypatch.setattr(flexlab.frequency, "measure_frequency_response",
                        lambda *args, **kwargs: measured.append(args[1]) or real(*args, **kwargs))
    [mine] = evaluate(8, form)
    assert measured == [] and mine.correct, mine.message
    sweep.response[2] *= 1.01  # the notebook's own object, changed after the measurement
    kept = remembered_sweep(VirtualLab().lab, 11, 0, sweep.requested, replay_settings(sweep.metadata))
    assert kept is not None and not np.array_equal(kept.response, sweep.response)
    [told] = evaluate(8, forms_of(8, {"measured": sweep}))
    assert measured == [] and told.score == 0 and told.criterion == "not genuine", told.message
    monkeypatch.setattr(flexlab.frequency, "_MEASURED", {})
    sweeps_module = __import__("flexlab.course.verdicts.sweeps", fromlist=["_REPLAYED"])
    monkeypatch.setattr(sweeps_module, "_REPLAYED", {})
    [graded] = evaluate(8, form)  # a grader's process: it measures again, with the same verdict
    assert len(measured) == 1 and (graded.score, graded.message) == (mine.score, mine.message)
    # another seed, other settings, a subclass of the rig: not remembered
    other = measure_frequency_response(VirtualLab(seed=12), sweep_frequencies(16), progress=False, settle_tolerance=2e-3)
    settings = replay_settings(other.metadata)
    assert remembered_sweep(VirtualLab().lab, 12, 0, other.requested, settings) is not None
    assert remembered_sweep(VirtualLab().lab, 12, 1, other.requested, settings) is None
    assert remembered_sweep(VirtualLab().lab, 12, 0, other.requested, {**settings, "settle_tolerance": 1e-3}) is None

    class Louder(VirtualLab):
        pass

    loud = measure_frequency_response(Louder(seed=13), sweep_frequencies(16), progress=False)
    assert remembered_sweep(VirtualLab().lab, 13, 0, loud.requested, replay_settings(loud.metadata)) is None


def test_the_kept_replays_serve_submissions_judged_at_once():
    """The grader judges submissions in threads of its own (--jobs): sweeps of six ripples (more than are kept),
    each judged twice by four threads at once, all get their own verdict."""
    from concurrent.futures import ThreadPoolExecutor

    sweeps = [measure_frequency_response(VirtualLab(seed=40 + k), sweep_frequencies(16), progress=False)
              for k in range(6)]
    forms = [forms_of(8, {"measured": sweep}) for sweep in sweeps] * 2
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda form: evaluate(8, form)[0], forms))
    assert all(r.correct for r in results), [r.message for r in results if not r.correct]
