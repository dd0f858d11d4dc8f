"""The registry of answer kinds: each kind's JSON form and judge, and the two entry points that use it.

:func:`encode` makes a value's form where the value lives (the notebook's kernel); :func:`judge` gives the
verdict on a form. Each kind's form and judge live in its own module (:mod:`.transfer_functions`,
:mod:`.roots`, :mod:`.scalars`, :mod:`.designs`, :mod:`.recordings`, :mod:`.sweeps`, :mod:`.fits`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .designs import judge_design
from .encoding import error
from .fits import encode_constants, judge_fitted
from .recordings import encode_recording, judge_recording
from .roots import encode_roots, judge_roots
from .scalars import encode_number, judge_whole_number, whole_number_reference
from .sweeps import encode_frequency_response, judge_frequency_response
from .transfer_functions import encode_lti, encode_tf_function, judge_tf, judge_tf_function
from .verdict import OutOfTime, wrong

__all__ = ["Kind", "FORMS", "KINDS", "encode", "judge"]


@dataclass(frozen=True)
class Kind:
    """One kind of answer: the JSON form it is encoded in (:func:`flexlab.course.verdicts.encoding.encode`) and
    its judge, ``judge(name, data, others, context, reference) -> Verdict`` (None: judged with another answer)."""

    form: str
    judge: object = None


#: The JSON forms, each made by its kind's module (a kind names one; a design's Kp and Ki are numbers).
FORMS = {
    "constants": encode_constants,
    "tf": encode_lti,
    "tf_function": encode_tf_function,
    "roots": encode_roots,
    "number": encode_number,
    "recording": encode_recording,
    "frequency_response": encode_frequency_response,
}


def _recording_kind(name, data, others, context, reference):
    profile, plant, closed = reference
    return judge_recording(name, data, context, profile, plant, closed)


#: Every kind of answer, in one table: a new kind is a module with its judge (and, if it needs one, its form).
KINDS = {
    "tf": Kind("tf", lambda name, data, others, context, reference: judge_tf(name, data, context, reference)),
    "tf_function": Kind("tf_function", lambda name, data, others, context, reference: judge_tf_function(
        name, data, context)),
    "roots": Kind("roots", lambda name, data, others, context, reference: judge_roots(name, data, context,
                                                                                      reference)),
    "whole_number": Kind("number", lambda name, data, others, context, reference: judge_whole_number(
        name, data, whole_number_reference(reference, context.params))),
    "design": Kind("number", lambda name, data, others, context, reference: judge_design(name, data, others,
                                                                                         context)),
    "companion": Kind("number"),  # Ki of a design, or the design a task-10 notebook names: judged with another
    "recording": Kind("recording", _recording_kind),
    "frequency_response": Kind("frequency_response", lambda name, data, others, context, reference:
                               judge_frequency_response(name, data, context)),
    "fitted_constants": Kind("constants", judge_fitted),
}


def encode(kind, value):
    """The JSON form of ``value`` as an answer of ``kind``; never raises.

    Examples
    --------
    >>> encode("number", 2)
    {'type': 'number', 'value': 2.0}
    >>> encode("number", "0.25")["message"]
    "must be a number, got str '0.25'"
    >>> encode("roots", [[-1.0], [-2.0]])["values"]
    [[-1.0, 0.0], [-2.0, 0.0]]
    """
    if kind not in FORMS:
        raise ValueError(f"unknown answer kind {kind!r}; known kinds are {sorted(FORMS)}")
    try:
        return FORMS[kind](value)
    except Exception as exc:  # a value of an unexpected shape must not stop a check or a grading run
        return error(f"could not be read ({type(exc).__name__}: {exc})")


def judge(spec, data, others, context):
    """The verdict on one answer.

    Parameters
    ----------
    spec : flexlab.course.verdicts.answers.Answer
        What the answer is (its kind and the reference it is compared with).
    data : dict or None
        Its JSON form; None if the notebook did not define it.
    others : dict
        The JSON forms of the task's other answers (a design is Kp and Ki together).
    context : Context

    Returns
    -------
    Verdict
    """
    name = spec.name
    if data is None:
        return wrong(f"{name} is not defined.", "missing")
    if context.deadline is None:
        context = context.started()
    kind = KINDS.get(spec.kind)
    if kind is None or kind.judge is None:
        raise ValueError(f"unknown answer kind {spec.kind!r}; the kinds judged are "
                         f"{sorted(k for k, v in KINDS.items() if v.judge)}")
    try:
        return kind.judge(name, data, others, context, spec.reference)
    except OutOfTime:
        return wrong(f"{name} could not be verified in the time allowed ({context.budget:g} s for a submission's "
                      "replays): it earns no points.", "not verified in time")
    except Exception as exc:  # a judge must never stop a batch: say what could not be checked
        return wrong(f"{name} could not be checked ({type(exc).__name__}: {exc}).", "could not be checked")
