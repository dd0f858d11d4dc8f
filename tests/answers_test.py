"""Tests of flexlab.answers: checks by meaning, self-checks that do not give the answer away."""

import control
import numpy as np
import pytest

from flexlab import (PI, J_INCREASED, ShaftParams, VirtualLab, check, design_pi, measure_frequency_response, poles,
                     state_space, transfer_functions, zeros)
from flexlab.answers import ANSWERS, grade_answers

G, GZ = transfer_functions()


def test_transfer_functions_are_compared_by_frequency_response():
    scaled = control.tf(np.array(G.num[0][0]) * 3, np.array(G.den[0][0]) * 3)  # same system, other coefficients
    results = grade_answers(1, {"G": scaled, "Gz": control.ss(GZ)})
    assert all(r.correct for r in results)
    assert not grade_answers(1, {"G": GZ, "Gz": G})[0].correct


def test_roots_are_unordered_sets_with_tolerance():
    eig = poles(state_space())
    results = grade_answers(4, {"eigenvalues_A": eig[::-1] * (1 + 1e-8), "zeros_G": list(zeros(G)), "zeros_Gz": []})
    assert all(r.correct for r in results)
    wrong = grade_answers(4, {"eigenvalues_A": eig[:3], "zeros_G": zeros(G) * 1.01, "zeros_Gz": [1.0]})
    assert not any(r.correct for r in wrong)


def test_task_6_wants_the_increased_inertia():
    nominal = grade_answers(6, {"poles_G": poles(G), "zeros_G": zeros(G)})
    heavy_G, _ = transfer_functions(ShaftParams(J=J_INCREASED))
    heavy = grade_answers(6, {"poles_G": poles(heavy_G), "zeros_G": zeros(heavy_G)})
    assert not any(r.correct for r in nominal) and all(r.correct for r in heavy)


def test_designs_are_judged_by_the_spec():
    good = design_pi(G, 3.0, 60)
    assert sum(r.score for r in grade_answers(7, {"Kp": good.Kp, "Ki": good.Ki})) == 4
    assert sum(r.score for r in grade_answers(7, {"Kp": 1.0, "Ki": 5.0})) == 0
    assert sum(r.score for r in grade_answers(7, {"Kp": -1.0, "Ki": 5.0})) == 0  # invalid, no crash


def test_measured_response_must_come_from_the_rig():
    omegas = np.arange(4.0, 8.01, 0.2)
    rig = measure_frequency_response(VirtualLab(), omegas, progress=False)
    assert grade_answers(8, {"measured": (rig.omega, rig.response)})[0].correct


def test_whole_numbers_are_compared_by_value():
    assert [r.correct for r in grade_answers(3, {"relative_degree_G": 2.0, "relative_degree_Gz": np.int64(4)})] == [
        True, True]
    wrong = grade_answers(3, {"relative_degree_G": True, "relative_degree_Gz": 4.5})
    assert not any(r.correct for r in wrong) and "must be a number, got bool" in wrong[0].message


def test_missing_and_malformed_answers_score_zero():
    results = grade_answers(1, {"G": "not a system"})
    assert [r.correct for r in results] == [False, False]
    assert "is not defined" in results[1].message


def test_self_check_says_right_or_wrong_without_the_answer(capsys):
    check(3, relative_degree_G=2, relative_degree_Gz=3)
    out = capsys.readouterr().out
    assert "✔ relative_degree_G is right." in out
    assert "✘ relative_degree_Gz = 3 is not right. Hint:" in out and "4" not in out
    G_wrong = control.tf([1.0], [1.0, 1.0])
    check(1, G=G_wrong)
    out = capsys.readouterr().out
    assert "✘ G does not match" in out and "1244" not in out


def test_self_check_refuses_unknown_names():
    with pytest.raises(ValueError, match="task 1 has no answer called \\['H'\\]"):
        check(1, H=G)
    with pytest.raises(ValueError, match="task 2 has no graded answers"):
        check(2, G=G)


def test_every_answer_has_points_hint_and_kind():
    for task, answers in ANSWERS.items():
        assert sum(a.points for a in answers) > 0
        for a in answers:
            assert a.task == task and a.hint and a.kind in {"tf", "roots", "int", "design", "companion",
                                                             "frequency_response", "recording"}


def test_recordings_are_checked_by_profile_plant_and_speeds():
    from flexlab import (LinearPlant, closed_loop_disturbance, disturbance_steps, input_steps, record_profile,
                         run_closed_loop, run_open_loop)

    u, z = input_steps(hold=8.0)
    steps = run_open_loop(LinearPlant(), u, z, metadata={"profile": "input_steps"})
    half = run_open_loop(LinearPlant(), u / 2, z, metadata={"profile": "input_steps"})
    untagged = run_open_loop(LinearPlant(), u, z)
    assert [r.correct for r in grade_answers(5, {"steps": steps})][:1] == [True]
    assert not grade_answers(5, {"steps": half})[0].correct  # speeds do not match the profile
    assert "is not a recording of the input_steps" in grade_answers(5, {"steps": untagged})[0].message
    rig = record_profile("input_steps", VirtualLab())
    assert grade_answers(9, {"measured": rig})[0].correct
    assert "not recorded on the virtual rig" in grade_answers(9, {"measured": steps})[0].message
    r, z = closed_loop_disturbance()
    good = design_pi(G, 3.0, 60)
    closed = run_closed_loop(VirtualLab(), good.discrete(), r, z, metadata={"profile": "closed_loop_disturbance"})
    assert grade_answers(10, {"rig_disturbance": closed})[1].correct
