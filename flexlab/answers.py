"""What each task's graded answers are, and how they are checked: by meaning, with tolerances.

One answer specification per task with a checkable result. The same
specifications serve the students' self-checks (:func:`check`, in the
notebooks) and the instructors' grader (:mod:`flexlab.grading`), so the two can
never disagree. A check compares what an answer *means*: transfer functions by
their frequency response, poles and zeros as unordered sets, a controller by
the design specification. It says what is right, what is wrong and gives a
hint, never the expected value.

The references are computed by flexlab for the notebook's default parameters.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import control

__all__ = ["Answer", "ANSWERS", "Result", "check_answer", "check", "grade_answers", "dump_answers", "load_value"]

_CHECK_OMEGA = np.geomspace(0.05, 500.0, 60)


@dataclass(frozen=True)
class Answer:
    """One graded answer: the notebook variable, its points, how it is checked and a hint."""

    task: int
    name: str
    points: float
    kind: str  # "tf", "roots", "int", "design", "companion", "frequency_response", "recording"
    hint: str


@dataclass
class Result:
    """The verdict on one answer."""

    answer: Answer
    correct: bool
    message: str

    @property
    def score(self):
        return self.answer.points if self.correct else 0.0


ANSWERS = {
    1: (Answer(1, "G", 2, "tf", "G is the transfer function from u to y: the first input of the state-space model"),
        Answer(1, "Gz", 2, "tf", "Gz is the transfer function from z to y: the second input")),
    3: (Answer(3, "relative_degree_G", 1, "int", "count poles minus zeros, or read the final slope in dB/decade / -20"),
        Answer(3, "relative_degree_Gz", 1, "int", "the load acts on the far flywheel: how many integrations lie between?")),
    4: (Answer(4, "eigenvalues_A", 2, "roots", "the eigenvalues of sys.A (np.linalg.eigvals)"),
        Answer(4, "zeros_G", 2, "roots", "the zeros of G: the roots of its numerator, or the transmission zeros of sys[0, 0]"),
        Answer(4, "zeros_Gz", 1, "roots", "look at the numerator of Gz")),
    6: (Answer(6, "poles_G", 2, "roots", "the poles of G for the increased inertia J, not the nominal one"),
        Answer(6, "zeros_G", 2, "roots", "the zeros of G for the increased inertia J")),
    7: (Answer(7, "Kp", 4, "design", "follow the hint procedure: crossover first, then Ki for the phase margin, then Kp"),
        Answer(7, "Ki", 0, "companion", "Ki is judged together with Kp")),
    5: (Answer(5, "steps", 2, "recording", "run the input-step profile on the simulator with run_open_loop"),
        Answer(5, "load_steps", 2, "recording", "run the disturbance-step profile on the simulator (u = 0)")),
    8: (Answer(8, "measured", 3, "frequency_response", "measure the virtual rig (not the simulator) at the given omegas"),),
    9: (Answer(9, "measured", 2, "recording", "record the input-step profile on the rig (record_profile)"),
        Answer(9, "measured_load", 2, "recording", "record the disturbance-step profile on the rig")),
    10: (Answer(10, "rig_reference", 2, "recording", "run the reference profile on the rig with the digital PI"),
         Answer(10, "rig_disturbance", 2, "recording", "run the closed-loop disturbance profile on the rig")),
}

#: What each recording answer must be: (profile, plant, its piecewise-constant input, closed loop?)
_RECORDINGS = {
    (5, "steps"): ("input_steps", "simulator", "u", False),
    (5, "load_steps"): ("disturbance_steps", "simulator", "z", False),
    (9, "measured"): ("input_steps", "virtual rig", "u", False),
    (9, "measured_load"): ("disturbance_steps", "virtual rig", "z", False),
    (10, "rig_reference"): ("reference_steps", "virtual rig", "r", True),
    (10, "rig_disturbance"): ("closed_loop_disturbance", "virtual rig", "z", True),
}


# ---------------------------------------------------------------------------- references

@lru_cache(maxsize=None)
def _reference(task):
    from .model import poles, state_space, transfer_functions, zeros
    from .params import J_INCREASED, ShaftParams

    if task == 1:
        return dict(zip(("G", "Gz"), transfer_functions()))
    if task == 3:
        return {"relative_degree_G": 2, "relative_degree_Gz": 4}
    if task == 4:
        G, Gz = transfer_functions()
        return {"eigenvalues_A": poles(state_space()), "zeros_G": zeros(G), "zeros_Gz": zeros(Gz)}
    if task == 6:
        G, _ = transfer_functions(ShaftParams(J=J_INCREASED))
        return {"poles_G": poles(G), "zeros_G": zeros(G)}
    if task == 8:
        from .model import antiresonance_frequency, resonance_frequency
        from .plant import VirtualLab

        rig = VirtualLab().linear_model()[0, 0]
        return {"antiresonance": antiresonance_frequency(rig), "resonance": resonance_frequency(rig)}
    return {}


# ---------------------------------------------------------------------------- values

def load_value(kind, value):
    """Rebuild a value from its JSON form (see :func:`dump_answers`)."""
    if value is None:
        return None
    if kind == "tf":
        if not isinstance(value, dict) or set(value) != {"num", "den"}:
            raise ValueError("expected a transfer function")
        return control.tf(value["num"], value["den"])
    if kind == "roots":
        array = np.asarray(value, dtype=float)
        if array.size == 0:
            return np.array([], dtype=complex)
        if array.ndim == 1:
            return array.astype(complex)
        return array[:, 0] + 1j * array[:, 1]
    if kind == "frequency_response":
        omega = np.asarray(value["omega"], dtype=float)
        response = np.asarray(value["response"], dtype=float)
        return omega, response[:, 0] + 1j * response[:, 1]
    return value


def _encode(kind, value):
    """The JSON form of a live notebook value, as the grader receives it."""
    from .results import to_jsonable

    if kind == "frequency_response":
        return {"omega": to_jsonable(value.omega), "response": to_jsonable(value.response)}
    if kind == "roots":
        return to_jsonable(np.atleast_1d(np.asarray(value, dtype=complex)))
    if kind == "recording":  # a summary: the whole time series would be megabytes
        from .experiment import plateaus

        column = "r" if not np.all(np.isnan(value.r)) else ("u" if np.any(value.u != 0) else "z")
        return {"metadata": to_jsonable(value.metadata), "samples": len(value), "column": column,
                "plateaus": [{k: p[k] for k in ("level", "y_end")} for p in plateaus(value, column)]}
    return to_jsonable(value)


def _as_native(kind, value):
    """A live value through the grader's round trip, so that self-check and grader judge the same thing."""
    if kind in ("int", "design", "companion"):
        return value
    if kind == "recording":
        try:
            return _encode(kind, value)
        except (TypeError, ValueError, AttributeError):
            return value
    try:
        return load_value(kind, _encode(kind, value))
    except (TypeError, ValueError, AttributeError):
        return value  # not of the expected kind: the check says so


def _hint(answer):
    return answer.hint if answer.hint.endswith(("?", ".", "!")) else answer.hint + "."


def _same_roots(got, want, rtol=1e-4):
    if got.size != want.size:
        return False
    remaining = list(want)
    for root in got:  # unordered: match each root to its nearest, once
        if not remaining:
            return False
        k = int(np.argmin([abs(root - w) for w in remaining]))
        if abs(root - remaining[k]) > rtol * max(1.0, abs(remaining[k])):
            return False
        remaining.pop(k)
    return True


def check_answer(answer, value, others=None):
    """Check one answer (a live value or its JSON form already loaded); return a :class:`Result`.

    Parameters
    ----------
    answer : Answer
    value : object
        The submitted value (None if the notebook did not define it).
    others : dict, optional
        The other answers of the task (a design is judged from Kp and Ki together).
    """
    if value is None:
        return Result(answer, False, f"{answer.name} is not defined. Hint: {_hint(answer)}")
    reference = _reference(answer.task)
    try:
        if answer.kind == "tf":
            want = reference[answer.name]
            if not isinstance(value, control.LTI) or value.ninputs != 1 or value.noutputs != 1:
                return Result(answer, False, f"{answer.name} must be a SISO transfer function. Hint: {_hint(answer)}")
            got_response, want_response = value(1j * _CHECK_OMEGA), want(1j * _CHECK_OMEGA)
            ok = np.allclose(got_response, want_response, rtol=1e-6, atol=1e-9 * np.abs(want_response).max())
            if ok:
                return Result(answer, True, f"{answer.name} is right: its frequency response matches the model's.")
            if np.allclose(np.abs(got_response), np.abs(want_response), rtol=1e-6):
                return Result(answer, False, f"{answer.name} has the right magnitude but the wrong phase (a sign?). "
                                             f"Hint: {_hint(answer)}")
            return Result(answer, False, f"{answer.name} does not match the model's frequency response. Hint: {_hint(answer)}")
        if answer.kind == "int":
            want = reference[answer.name]
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                return Result(answer, False, f"{answer.name} must be a number, got {type(value).__name__}.")
            if value == want:  # by meaning: 4.0 is as good as 4
                return Result(answer, True, f"{answer.name} is right.")
            return Result(answer, False, f"{answer.name} = {value:g} is not right. Hint: {_hint(answer)}")
        if answer.kind == "roots":
            want = np.asarray(reference[answer.name], dtype=complex)
            got = np.atleast_1d(np.asarray(value, dtype=complex))
            if _same_roots(got, want):
                return Result(answer, True, f"{answer.name} is right ({got.size} value{'s' if got.size != 1 else ''}).")
            count = "right number" if got.size == want.size else f"{got.size} values, expected another number"
            return Result(answer, False, f"{answer.name} is not right ({count}). Hint: {_hint(answer)}")
        if answer.kind == "design":
            from .pi import PI, check_design

            others = others or {}
            Kp, Ki = others.get("Kp"), others.get("Ki")
            if Ki is None:
                return Result(answer, False, f"Ki is not defined. Hint: {_hint(answer)}")
            try:
                report = check_design(PI(float(Kp), float(Ki)))
            except (TypeError, ValueError) as exc:
                return Result(answer, False, f"Kp and Ki are not a valid PI: {exc}")
            if report.passed:
                return Result(answer, True, "the design with these Kp and Ki meets every criterion of the specification.")
            failed = "; ".join(c.name for c in report.criteria if not c.passed)
            return Result(answer, False, f"the design fails: {failed}. Hint: {_hint(answer)}")
        if answer.kind == "recording":
            return _check_recording(answer, value)
        if answer.kind == "companion":  # judged with another answer; nothing of its own to say
            return Result(answer, True, "")
        if answer.kind == "frequency_response":
            omega, response = value
            from .frequency import FrequencyResponse

            fr = FrequencyResponse(np.asarray(omega), np.asarray(response), 0.0, np.asarray(omega))
            try:
                w_ar, w_r = fr.antiresonance(), fr.resonance()
            except ValueError as exc:
                return Result(answer, False, f"{answer.name} shows no antiresonance or resonance ({exc}). Hint: {_hint(answer)}")
            ok = (abs(w_ar / reference["antiresonance"] - 1) < 0.03 and abs(w_r / reference["resonance"] - 1) < 0.03)
            return Result(answer, ok, "the measured antiresonance and resonance are where the rig puts them." if ok else
                          f"the measured antiresonance or resonance is off by more than 3 %. Hint: {_hint(answer)}")
    except Exception as exc:  # a value of the wrong shape must not crash a check
        return Result(answer, False, f"{answer.name} could not be checked ({type(exc).__name__}: {exc}).")
    raise ValueError(f"unknown answer kind {answer.kind!r}")


def _profile_levels(profile, column):
    """The successive levels of ``column`` in the named profile with its default options."""
    from .profiles import profile as make_profile

    first, second = make_profile(profile)
    signal = first if column in ("u", "r") else second
    edges = np.flatnonzero(np.diff(signal) != 0) + 1
    return [float(signal[k]) for k in np.concatenate([[0], edges])]


def _check_recording(answer, summary):
    from .model import transfer_functions

    from .recording import Recording

    profile, plant, column, closed = _RECORDINGS[(answer.task, answer.name)]
    if isinstance(summary, Recording):  # a live value: summarise it as the grader does
        summary = _encode("recording", summary)
    if not isinstance(summary, dict) or "plateaus" not in summary:
        return Result(answer, False, f"{answer.name} must be a Recording. Hint: {_hint(answer)}")
    meta = summary.get("metadata", {})
    if meta.get("profile") != profile:
        return Result(answer, False, f"{answer.name} is not a recording of the {profile} profile. Hint: {_hint(answer)}")
    if meta.get("plant") != plant and not (plant == "virtual rig" and "replayed_from" in meta):
        return Result(answer, False, f"{answer.name} was not recorded on the {plant}. Hint: {_hint(answer)}")
    if (meta.get("mode") == "closed loop") != closed:
        return Result(answer, False, f"{answer.name} should be {'closed' if closed else 'open'}-loop. Hint: {_hint(answer)}")
    stretches = summary["plateaus"]
    if [p["level"] for p in stretches] != _profile_levels(profile, summary.get("column")):
        return Result(answer, False, f"{answer.name} does not hold the levels of the {profile} profile (its defaults). "
                                     f"Hint: {_hint(answer)}")
    if closed:  # the controller holds each reference speed: the speed ends near it
        ok = summary.get("column") == "r" and all(abs(p["y_end"] - p["level"]) < 2.0 for p in stretches)
    else:
        G, Gz = transfer_functions()
        gain = float(G.dcgain() if column == "u" else Gz.dcgain())
        tolerance = 0.05 if plant == "simulator" else 0.2  # the rig's friction costs up to ~15 % at low speed
        ok = all(abs(p["y_end"] - gain * p["level"]) <= tolerance * abs(gain) * max(abs(q["level"]) for q in stretches)
                 for p in stretches)
    if ok:
        return Result(answer, True, f"{answer.name} is a recording of the {profile} profile on the {plant}, "
                                    "and its speeds are where they should be.")
    return Result(answer, False, f"{answer.name} has the right profile, but its speeds are not where they should "
                                 f"be (was the whole profile run?). Hint: {_hint(answer)}")


def _task(task):
    if task not in ANSWERS:
        raise ValueError(f"task {task!r} has no graded answers; tasks with answers are {sorted(ANSWERS)}")
    return ANSWERS[task]


def grade_answers(task, values):
    """Check every answer of ``task`` from a dict of values (live or loaded); return the list of Results."""
    answers = _task(task)
    return [check_answer(a, values.get(a.name), values) for a in answers]


def check(task, **values):
    """The students' self-check: say what is right and what is wrong, with hints, never the answer.

    Examples
    --------
    >>> from flexlab import transfer_functions
    >>> G, Gz = transfer_functions()
    >>> check(1, G=G, Gz=-Gz)
    ✔ G is right: its frequency response matches the model's.
    ✘ Gz has the right magnitude but the wrong phase (a sign?). Hint: Gz is the transfer function from z to y: the second input.
    """
    answers = {a.name: a for a in _task(task)}
    unknown = sorted(set(values) - set(answers))
    if unknown:
        raise ValueError(f"task {task} has no answer called {unknown}; its answers are {sorted(answers)}")
    native = {name: _as_native(answers[name].kind, value) for name, value in values.items()}
    for name in values:
        result = check_answer(answers[name], native[name], native)
        if result.message:
            print(("✔ " if result.correct else "✘ ") + result.message)


def dump_answers(namespace, task, path):
    """Write the answers of ``task`` found in ``namespace`` (a notebook's globals) to a JSON file.

    The grader appends a cell that calls this at the end of a submission. Values
    that cannot be serialised are recorded as missing, with the reason.
    """
    data, problems = {}, {}
    for answer in _task(task):
        if answer.name not in namespace:
            continue
        value = namespace[answer.name]
        try:
            value = _encode(answer.kind, value)
            json.dumps(value)
            data[answer.name] = value
        except Exception as exc:
            problems[answer.name] = f"{type(exc).__name__}: {exc}"
    with open(path, "w", encoding="utf-8") as fh:
        json.dump({"task": task, "answers": data, "problems": problems}, fh)
