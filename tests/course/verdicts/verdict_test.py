"""Tests of flexlab.course.verdicts.verdict: the context an answer is judged in, and its verification budget."""

import time

import pytest

from flexlab import DesignSpec, ShaftParams
from flexlab.course.verdicts.policy import VERIFY_BUDGET
from flexlab.course.verdicts.verdict import Context, OutOfTime, Verdict, right, unreadable, wrong


def test_the_context_defaults_to_the_tasks_constants_and_refuses_others():
    context = Context()
    assert context.params == ShaftParams() and context.spec == DesignSpec() and context.budget == VERIFY_BUDGET
    with pytest.raises(TypeError, match="params must be a ShaftParams, got dict"):
        Context(params={"J": 1.0})
    with pytest.raises(TypeError, match="spec must be a DesignSpec, got tuple"):
        Context(spec=(3.0, 45.0))


def test_the_budget_is_the_judging_threads_cpu_time():
    context = Context(budget=0.05).started()
    context.charge()  # within the budget: nothing
    time.sleep(0.2)  # waiting costs no CPU time
    context.charge()
    with pytest.raises(OutOfTime):
        end = time.thread_time() + 0.2
        while time.thread_time() < end:
            pass
        context.charge()
    Context(budget=0.0).charge()  # a clock never started never runs out


def test_a_verdicts_share_follows_its_finding():
    assert Verdict(True, "fine").share == 1.0 and Verdict(False, "no").share == 0.0
    assert right("ok", 0.5, ["a note"]) == Verdict(True, "ok", 0.5, "", ("a note",))
    assert wrong("no", "sign") == Verdict(False, "no", 0.0, "sign")


def test_a_value_without_a_form_is_unreadable_with_its_own_reason():
    assert unreadable("G", [1, 2]).criterion == "form" and "could not be read" in unreadable("G", [1, 2]).message
    said = unreadable("G", {"type": "error", "message": "must be a transfer function."})
    assert said.message == "G must be a transfer function." and said.criterion == "form"
    # a value described up to an ellipsis ends there, without a stray stop after it (a new user's walk)
    cut = unreadable("fitted", {"type": "error", "message": "must be a LabParams, got ShaftParams ShaftParams(J=4…"})
    assert cut.message.endswith("(J=4…") and unreadable("G", {"type": "error", "message": "is odd"}).message == "G is odd."
    assert unreadable("G", {"type": "lti"}) is None
