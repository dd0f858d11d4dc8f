"""Tests of flexlab.course.verdicts.answers: the self-check equal to the grader over the whole corpus, the task table."""

import json
import os

import pytest

from flexlab import (J_INCREASED, PI, ShaftParams, VirtualLab, check, poles, reference_steps, run_closed_loop,
                     state_space)
from flexlab.course.verdicts.answers import ANSWERS, evaluate, self_check, verdict_line
from golden_files import golden
from answer_corpus import (G, RECORDINGS, DESIGN, CORPUS, grader_path, grader_path_plain, forms_of)


def test_the_corpus_is_large_and_mixed():
    verdicts = [share for _, _, expected in CORPUS for share in expected.values()]
    assert len(verdicts) >= 40 and verdicts.count(1) >= 15 and verdicts.count(0) >= 15


@pytest.mark.parametrize("task, values, expected", CORPUS, ids=[f"{t}-{k}" for k, (t, _, _) in enumerate(CORPUS)])
def test_self_check_and_grader_agree_and_are_right(task, values, expected, tmp_path, capsys):
    graded = {r.answer.name: r for r in grader_path(task, values, tmp_path)}
    checked = {r.answer.name: r for r in self_check(task, **values)}
    for name, share in expected.items():
        answer = graded[name].answer
        assert graded[name].score == pytest.approx(share * answer.points), (name, graded[name].message)
        assert (checked[name].score, checked[name].message) == (graded[name].score, graded[name].message)
    check(task, **values)  # what the student sees is the grader's verdict, line for line
    printed = capsys.readouterr().out.splitlines()
    assert [line for line in printed if not line.startswith("  note:")] == [
        verdict_line(checked[name]) for name in values if checked[name].message]


def test_messages_never_give_the_answer_away():
    # (task 10 names the student's own task-7 design beside the one a recording was run with: theirs, from their
    # 07 notebook or results file, and here the corpus's design, which is the reference)
    shown = " ".join(r.message for task, values, _ in CORPUS for r in grader_path_plain(task, values)
                     if r.criterion != "another design")
    for secret in ("1244", "61.88", "3.094e+04", "4.987", "-0.0249", "7.031", "0.2563", "2.115", "22.7"):
        assert secret not in shown


def test_checks_use_the_notebooks_parameters(capsys):
    heavy = ShaftParams(J=J_INCREASED)
    eig = poles(state_space(heavy))
    check(4, eigenvalues_A=eig, params=heavy)
    out = capsys.readouterr().out
    assert "✔ eigenvalues_A is right" in out and "checked for this notebook's J = 804e-6" in out
    assert not self_check(4, eigenvalues_A=eig)[0].correct  # the grader uses the task's own J


def test_every_answer_has_points_hint_and_kind():
    from flexlab.course.verdicts.answers import ENCODERS

    for task, answers in ANSWERS.items():
        assert sum(a.points for a in answers) > 0
        for a in answers:
            assert a.task == task and a.hint and a.kind in ENCODERS


def test_self_check_refuses_unknown_names():
    with pytest.raises(ValueError, match=r"task 1 has no answer called \['H'\]"):
        check(1, H=G)
    with pytest.raises(ValueError, match="task 2 has no graded answers"):
        check(2, G=G)


def test_task_10_takes_the_design_from_the_results_file_first():
    closed = RECORDINGS["closed"]
    design = RECORDINGS["design"]
    saved = {"task07": {"Kp": design.Kp, "Ki": design.Ki}}
    [right, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": closed, "Kp": 1.0, "Ki": 1.0}), results=saved)
    assert right.score == 2, right.message  # the results file's design, whatever the notebook names
    assert any("this notebook names Kp = 1, Ki = 1" in n and "the grader takes the results file's" in n
               for n in right.notes)  # and both are named


def test_task_10_takes_the_design_as_notebook_07_prints_it():
    exact = RECORDINGS["design"]
    printed = PI(float(f"{exact.Kp:.4f}"), float(f"{exact.Ki:.4f}"))  # 0.2563, 2.1150: as 07 prints them
    assert (printed.Kp, printed.Ki) != (exact.Kp, exact.Ki)
    r, rz = reference_steps()
    closed = run_closed_loop(VirtualLab(), printed.discrete(), r, rz)
    saved = {"task07": {"Kp": exact.Kp, "Ki": exact.Ki}}  # the results file holds all the figures
    for results in (saved, None):  # 07 run first, or 10 run first with the gains typed in
        forms = forms_of(10, {"rig_reference": closed, "Kp": printed.Kp, "Ki": printed.Ki})
        [right, _, _, _] = evaluate(10, forms, results=results)
        assert right.score == 2, right.message
        assert not any("the grader takes" in n for n in right.notes)  # one design at the pack's precision
    other = {"task07": {"Kp": 0.1, "Ki": 1.0}}
    [wrong, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": closed, **DESIGN}), results=other)
    assert wrong.score == 0 and "not your task-7 design, Kp = 0.1, Ki = 1." in wrong.message  # both named
    assert f"was run with Kp = {closed.metadata['Kp']:g}, Ki = {closed.metadata['Ki']:g}" in wrong.message
    [partial, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": RECORDINGS["failing"]}),
                                  results={"task07": {"Kp": 1.0, "Ki": 1.0}})
    assert partial.score == pytest.approx(2 / 3) and "clamp" in partial.message and "settling" in partial.message


def test_every_verdict_of_the_corpus_is_the_golden_one():
    found = {}
    for k, (task, values, _) in enumerate(CORPUS):
        found[f"{k:03d}-task{task:02d}"] = [[r.answer.name, round(r.score, 9), r.criterion, r.message,
                                             sorted(r.notes)] for r in evaluate(task, forms_of(task, values))]
    golden("corpus_verdicts", found)


# ---------------------------------------------------------------------------- the grader's rig variants (31.6)

VARIANT_CORPUS = """
import json, sys
import answer_corpus
from flexlab.course.verdicts.answers import evaluate
shares = [{r.answer.name: round(r.score / r.answer.points, 9) if r.answer.points else 0.0
           for r in evaluate(task, answer_corpus.forms_of(task, values))} for task, values, _ in answer_corpus.CORPUS]
json.dump(shares, sys.stdout)
"""

#: The variants every run tries; FLEXLAB_FULL_VARIANTS=1 (the CI's full run) tries 20.
VARIANTS = list(range(20)) if os.environ.get("FLEXLAB_FULL_VARIANTS") else [3, 11]


@pytest.mark.parametrize("seed", VARIANTS)
def test_right_work_keeps_its_verdict_on_every_rig_variant(seed):
    """The corpus made on a variant of the rig (as a graded notebook measures it) and judged there: the same
    verdicts as on the shipped rig, wrong answers included (the constants that ship with the pack earn nothing)."""
    import subprocess
    import sys
    from pathlib import Path

    tests = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", VARIANT_CORPUS], capture_output=True, text=True, timeout=900,
                          env={**os.environ, "FLEXLAB_RIG_VARIANT": str(seed), "PYTHONPATH": str(tests)})
    assert done.returncode == 0, done.stderr[-3000:]
    found = json.loads(done.stdout)
    differ = [(k, task, name, share, found[k][name]) for k, (task, _, expected) in enumerate(CORPUS)
              for name, share in expected.items() if found[k][name] != pytest.approx(share)]
    assert not differ, differ
