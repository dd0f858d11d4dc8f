"""Tests of flexlab.course.verdicts.kinds: the registry of kinds, encode and judge."""

import pytest

from flexlab.course.verdicts.kinds import encode


def test_encoding_never_raises():
    class Hostile:
        def __getattr__(self, name):
            raise RuntimeError("no")

        def __array__(self, *args, **kwargs):
            raise RuntimeError("no array either")

    for kind in ("tf", "tf_function", "roots", "number", "recording", "frequency_response"):
        form = encode(kind, Hostile())
        assert form["type"] == "error" and form["message"]


def test_every_kind_has_a_form_and_every_form_a_kind():
    from flexlab.course.verdicts.answers import ANSWERS
    from flexlab.course.verdicts.kinds import FORMS, KINDS

    assert {kind.form for kind in KINDS.values()} == set(FORMS)
    used = {answer.kind for answers in ANSWERS.values() for answer in answers}
    assert used == set(KINDS)  # no kind without an answer, no answer of an unknown kind
    assert all(KINDS[k].judge is not None for k in used - {"companion"})


def test_an_unknown_kind_or_form_is_named():
    from flexlab.course.verdicts.answers import Answer
    from flexlab.course.verdicts.kinds import judge
    from flexlab.course.verdicts.verdict import Context

    with pytest.raises(ValueError, match="unknown answer kind 'matrix'; known kinds are"):
        encode("matrix", 1)
    with pytest.raises(ValueError, match="unknown answer kind 'matrix'; the kinds judged are"):
        judge(Answer(1, "M", 1, "matrix", "a hint"), {"type": "number", "value": 1.0}, {}, Context())


def test_a_missing_answer_and_a_judge_that_fails_are_verdicts_not_errors(monkeypatch):
    from flexlab.course.verdicts import kinds
    from flexlab.course.verdicts.answers import Answer
    from flexlab.course.verdicts.verdict import Context

    spec = Answer(3, "relative_degree_G", 1, "whole_number", "a hint", "G")
    missing = kinds.judge(spec, None, {}, Context())
    assert not missing.correct and missing.criterion == "missing" and "not defined" in missing.message

    def broken(*args):
        raise ZeroDivisionError("in the judge")

    monkeypatch.setitem(kinds.KINDS, "whole_number", kinds.Kind("number", broken))
    failed = kinds.judge(spec, {"type": "number", "value": 2.0}, {}, Context())
    assert not failed.correct and failed.criterion == "could not be checked" and "ZeroDivisionError" in failed.message
