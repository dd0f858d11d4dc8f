"""Tests of flexlab.course.verdicts.transfer_functions: any form by its response, each mistake named."""

import json
from dataclasses import replace

import control
import numpy as np
import pytest

from flexlab import (J_INCREASED, ShaftParams, transfer_functions)
from flexlab.course.verdicts.answers import encode_answers, evaluate, self_check
from flexlab.course.verdicts.policy import MAGNITUDE_TOLERANCE, PARAMETER_SETS, PHASE_TOLERANCE
from answer_corpus import (DEN, G, GZ, NUM, SYS, significant, derived, grader_path_plain, assert_own_hint,
                           assert_read_or_named)


@pytest.mark.parametrize("values, phrase", [
    ({"G": G, "Gz": -GZ}, "opposite sign"),
    ({"G": GZ}, "the other input"),
    ({"G": G * control.tf([0.02, 1], [1])}, "low-pass"),
    ({"G": transfer_functions(ShaftParams(J=J_INCREASED))[0]}, "J = 804e-6"),
    ({"G": control.sample_system(G, 1e-3)}, "discrete-time"),
    ({"G": control.tf(significant(NUM, 3), significant(DEN, 3))}, "not within the 0.5 % and 0.5° needed"),
    ({"G": control.tf(SYS)}, "2 inputs"),
])
def test_hints_name_the_mistake(values, phrase):
    messages = {r.answer.name: r.message for r in grader_path_plain(1, values)}
    assert phrase in " ".join(messages[name] for name in values)


def test_a_near_miss_names_the_precision_needed_never_its_distance():
    three = control.tf(significant(NUM, 3), significant(DEN, 3))
    message = grader_path_plain(1, {"G": three})[0].message
    assert "nearly matches" in message and f"{100 * MAGNITUDE_TOLERANCE:g} % and {PHASE_TOLERANCE:g}°" in message
    assert "1.4" not in message  # how far it is (1.4 % here) would tell the answer's digits


def test_parameter_sets_change_every_constant():
    changed = {key for changes in PARAMETER_SETS for key in changes}
    assert changed == {"J", "R", "Kt", "Ku", "Kv", "f", "T1"}


def realisations(T, seed=0):
    """Exact realisations of the transfer function T, as students make them."""
    import scipy.linalg

    base = control.tf2ss(T)
    n = base.nstates
    w, v = np.linalg.eig(base.A)
    _, real_modal = scipy.linalg.cdf2rdf(w, v)
    rng = np.random.default_rng(seed)
    forms = {"tf2ss": base, "ss": control.ss(T), "zpk": control.zpk(control.zeros(T), control.poles(T), T.num[0][0][0] / T.den[0][0][0]),
             "modal": control.similarity_transform(base, np.linalg.inv(real_modal)),
             "observable": control.canonical_form(base, "observable")[0],
             "reachable": control.canonical_form(base, "reachable")[0],
             "scaled": control.similarity_transform(base, np.diag(10.0 ** np.arange(n)))}
    for k in range(4):
        forms[f"similarity{k}"] = control.similarity_transform(base, rng.normal(size=(n, n)) * 10 ** rng.uniform(
            -3, 3, size=(n, 1)))
    A = np.block([[base.A, np.zeros((n, 1))], [np.zeros((1, n)), -3 * np.eye(1)]])
    forms["non-minimal"] = control.ss(A, np.vstack([base.B, [[1.0]]]), np.hstack([base.C, [[0.0]]]), base.D)
    forms["common factor"] = T * control.tf([1, 3], [1, 3])
    forms["minreal"] = control.minreal(forms["common factor"], verbose=False)
    return forms


@pytest.mark.parametrize("J", [402e-6, J_INCREASED], ids=["nominal", "increased"])
def test_every_exact_realisation_of_the_right_answer_passes(J, capsys):
    params = ShaftParams(J=J)
    G_, Gz_ = transfer_functions(params)
    context_params = None if J == 402e-6 else params
    for name, T in (("G", G_), ("Gz", Gz_)):
        for form, value in realisations(T).items():
            [graded] = [r for r in self_check(1, context_params, **{name: value})]
            assert graded.correct and graded.score == 2, (name, form, graded.message)
            forms = json.loads(json.dumps(encode_answers({name: value}, 1)))
            from flexlab.course.verdicts.answers import default_context
            from flexlab.course.verdicts.verdict import Context

            context = default_context(1) if context_params is None else Context(params)
            [result] = [r for r in evaluate(1, forms, context) if r.answer.name == name]
            assert result.correct, (name, form, result.message)


def without_kv_in_one_coefficient(p):
    c1 = p.Kv + p.Kt * p.Ku / p.R
    P = [p.J**2, p.J * c1, c1 * p.Kv + 2 * p.J * p.f, p.f * (c1 + p.Kv)]  # Kv left out of the s² coefficient
    den = control.tf([1], [p.T1, 1]) * control.tf([1], P)
    return control.tf([p.Kt / p.R * p.J, p.Kt / p.R * p.Kv, p.Kt / p.R * p.f], [1]) * den


def in_hertz(T):
    num, den = T.num[0][0], T.den[0][0]
    k = 2 * np.pi
    return control.tf(num * k ** np.arange(num.size - 1, -1, -1), den * k ** np.arange(den.size - 1, -1, -1))


@pytest.mark.parametrize("task, values, name, phrase, criterion", [
    (1, {"G": without_kv_in_one_coefficient(ShaftParams())}, "G", "the s^2 coefficient of the denominator",
     "a term missing"),
    (1, {"G": control.tf([NUM[0], 0.0, NUM[2]], DEN)}, "G", "the s coefficient of the numerator", "a term missing"),
    (1, {"G": in_hertz(G)}, "G", "not Hz", "Hz for rad/s"),
    (1, {"G": transfer_functions(replace(ShaftParams(), Ku=1e-14))[0]}, "G", "lacks the back-emf", "back-emf missing"),
    (1, {"Gz": transfer_functions(replace(ShaftParams(), Kv=1e-17))[1]}, "Gz", "viscous friction Kv", "friction missing"),
    (1, {"G": ShaftParams().R * G}, "G", "the model's times R: a division by R is missing", "gain factor"),
    (1, {"Gz": GZ / ShaftParams().Kt}, "Gz", "divided by Kt: a factor Kt is missing", "gain factor"),
    (1, {"G": 1.7 * G}, "G", "poles and zeros, but not its gain", "gain factor"),
    (1, {"shaft_transfer_functions": lambda p: (p.R * derived(p)[0], derived(p)[1])}, "shaft_transfer_functions",
     "times R", "gain factor"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    """Transfer functions: the mistake named, the same in the self-check and the grader, never a distance."""
    assert_own_hint(task, values, name, phrase, criterion)


@pytest.mark.parametrize("task, values, name, phrase, criterion, points", [
    (1, {"shaft_transfer_functions": lambda p: derived(p)[0]}, "shaft_transfer_functions", "return G, Gz",
     "returns one", 0),
])
def test_shapes_students_write_are_read_or_named(task, values, name, phrase, criterion, points, capsys):
    """A task-1 function that returns only G is told to return both."""
    assert_read_or_named(task, values, name, phrase, criterion, points)
