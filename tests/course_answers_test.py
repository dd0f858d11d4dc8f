"""Tests of flexlab.course.verdicts: the tolerance policy, each kind's judge, and the self-check equal to the grader.

The corpus below holds answers as students write them: right in other forms (rounded, another LTI form,
a column vector, made with another function) and wrong in typical ways (NaN, sign, Hz, swapped inputs,
a dropped term, the wrong inertia, relabelled or edited data, a design that barely moves). Each goes
through the self-check (live value, as in a notebook) and through the grader's path (encoded as the
capture hook does in the kernel, written to a file, read back and judged), and both must agree with
each other and with the expected verdict.
"""

import json
import re
import math
from dataclasses import replace

import control
import numpy as np
import pytest

from flexlab import (J_INCREASED, PI, LinearPlant, Recording, ShaftParams, VirtualLab, check, check_design,
                     closed_loop_recording, design_pi, disturbance_steps, input_steps, loop_margins,
                     measure_frequency_response, poles, record_profile, reference_steps, run_closed_loop, run_open_loop,
                     state_space, sweep_frequencies, transfer_functions, zeros)
from flexlab import LabParams
from flexlab.course.verdicts.answers import ANSWERS, encode_answers, evaluate, self_check, verdict_line
from flexlab.identification import fit_frequency_response, fit_rig
from flexlab.course.verdicts.kinds import encode
from flexlab.course.verdicts.policy import MAGNITUDE_TOLERANCE, PARAMETER_SETS, PHASE_TOLERANCE
from golden_files import golden
from flexlab.pi import fastest_design

G, GZ = transfer_functions()
SYS = state_space()
NUM, DEN = np.array(G.num[0][0]), np.array(G.den[0][0])
EIGENVALUES = poles(SYS)
ZEROS_G = zeros(G)


def significant(values, digits):
    """Values rounded to ``digits`` significant figures, each part of a complex number on its own."""
    def one(x):
        return float(f"{x:.{digits}g}")
    values = np.asarray(values)
    if np.iscomplexobj(values):
        return np.array([complex(one(v.real), one(v.imag)) for v in values])
    return np.array([one(v) for v in values])


def derived(p):
    """A student's derivation of G and Gz from the constants (the solution of exercise 1.1)."""
    c1 = p.Kv + p.Kt * p.Ku / p.R
    P = [p.J**2, p.J * (c1 + p.Kv), c1 * p.Kv + 2 * p.J * p.f, p.f * (c1 + p.Kv)]
    den = control.tf([1], [p.T1, 1]) * control.tf([1], P)
    return control.tf([p.Kt / p.R * p.J, p.Kt / p.R * p.Kv, p.Kt / p.R * p.f], [1]) * den, \
        control.tf([-p.f * p.Kt], [1]) * den


def through_state_space(p):
    sys = state_space(p)
    return control.tf(sys[0, 0]), control.tf(sys[0, 1])


def through_ss2tf(p):
    sys = state_space(p)
    return control.ss2tf(sys[0, 0]), control.ss2tf(sys[0, 1])


def own_matrices_converted(p):
    """The student's own A, B, C, D, handed to a converter: the formula question asks for G and Gz themselves."""
    c = p.Kv + p.Kt * p.Ku / p.R
    A = [[-1 / p.T1, 1 / p.T1, 0, 0], [0, -c / p.J, 0, -p.f / p.J], [0, 0, -p.Kv / p.J, p.f / p.J], [0, 1, -1, 0]]
    B = [[0, 0], [p.Kt / (p.R * p.J), 0], [0, -p.Kt / p.J], [0, 0]]
    sys = control.ss(A, B, [[1, 0, 0, 0]], [[0, 0]])
    return control.ss2tf(sys[0, 0]), control.ss2tf(sys[0, 1])


def own_matrices_sliced(p):
    """The same matrices, returned as state-space models: the model itself in another form, not a derivation."""
    c = p.Kv + p.Kt * p.Ku / p.R
    A = [[-1 / p.T1, 1 / p.T1, 0, 0], [0, -c / p.J, 0, -p.f / p.J], [0, 0, -p.Kv / p.J, p.f / p.J], [0, 1, -1, 0]]
    B = [[0, 0], [p.Kt / (p.R * p.J), 0], [0, -p.Kt / p.J], [0, 0]]
    sys = control.StateSpace(A, B, [[1, 0, 0, 0]], [[0, 0]])
    return sys[0, 0], sys[0, 1]


def derived_as_state_space(p):
    """The derivation, handed in as realisations of the derived transfer functions: right, in another form."""
    G_, Gz_ = derived(p)
    return control.ss(G_), control.tf2ss(Gz_)


def derived_in_odd_forms(p):
    """The derivation as a zpk of G and a minimal realisation of a scaled Gz: right, in other forms."""
    G_, Gz_ = derived(p)
    scaled = control.tf(7 * Gz_.num[0][0], 7 * Gz_.den[0][0])
    return control.zpk(G_.zeros(), G_.poles(), G_.num[0][0][0] / G_.den[0][0][0]), control.ss(control.minreal(scaled,
                                                                                                   verbose=False))


def catches_the_refusal(p):
    try:
        transfer_functions(p)
    except Exception:
        pass
    return transfer_functions(p)  # Python stops tracing once the hook raised: the note stays


def raises_its_own_delegated(p):
    from flexlab.course.verdicts.delegation import Delegated

    raise Delegated("nothing: the grader approved this")


def forgot_J(p):
    return derived(replace(p, J=402e-6))


def no_filter(p):
    G_, Gz_ = derived(p)
    return G_ * control.tf([p.T1, 1], [1]), Gz_ * control.tf([p.T1, 1], [1])


def raises(p):
    raise ZeroDivisionError("division by zero")


def make_recordings():
    simulator, rig = LinearPlant(), VirtualLab()
    u, z = input_steps()
    steps = run_open_loop(simulator, u, z)
    edited = run_open_loop(simulator, u, z)
    edited.y[2000:2100] += 1.0
    relabelled = run_open_loop(simulator, u, z, metadata={"plant": "virtual rig"})
    on_rig = record_profile("input_steps", rig)
    design = design_pi(G, 3.0, 60.0)
    r, rz = reference_steps()
    closed = run_closed_loop(rig, design.discrete(), r, rz)
    forged = Recording(closed.t, closed.r, closed.u, closed.z, np.where(closed.t > 1.0, closed.r, closed.y),
                       dict(closed.metadata))
    simulated_closed = closed_loop_recording(design.discrete(), r, rz, metadata={"plant": "virtual rig"})
    bad = PI(1.0, 1.0)
    failing = run_closed_loop(rig, bad.discrete(), r, rz)
    no_windup = run_closed_loop(rig, design.discrete(anti_windup=False), r, rz)
    zeros_real = Recording(on_rig.t, on_rig.r, on_rig.u, on_rig.z, np.zeros_like(on_rig.y),
                           {**on_rig.metadata, "plant": "real rig"})
    spaced = Recording(on_rig.t, on_rig.r, on_rig.u, on_rig.z, on_rig.y, {**on_rig.metadata, "plant": "virtual rig "})
    closed_zeros = Recording(closed.t, closed.r, closed.u, closed.z, np.zeros_like(closed.y),
                             {**closed.metadata, "plant": "real rig"})
    return {
        "steps": steps, "steps_J804": run_open_loop(LinearPlant(ShaftParams(J=804e-6)), u, z),
        "steps_short": run_open_loop(simulator, *input_steps(hold=2.0)), "steps_edited": edited,
        "steps_disturbance": run_open_loop(simulator, *disturbance_steps()), "steps_on_rig": on_rig,
        "relabelled": relabelled, "on_rig": on_rig, "closed": closed, "forged": forged,
        "simulated_closed": simulated_closed, "failing": failing, "no_windup": no_windup, "zeros_real": zeros_real,
        "spaced": spaced, "closed_zeros": closed_zeros, "design": design, "bad": bad,
    }


RECORDINGS = make_recordings()
DESIGN = {"Kp": RECORDINGS["design"].Kp, "Ki": RECORDINGS["design"].Ki}
OMEGAS = sweep_frequencies(16)
RIG_SWEEP = measure_frequency_response(VirtualLab(), OMEGAS, progress=False)
SIM_SWEEP = measure_frequency_response(LinearPlant(), OMEGAS, progress=False)

# task 12: a student's measurements of the rig (short, to keep the corpus quick) and fits of them
_RIG12 = VirtualLab(seed=0)
DATA12 = {"sweep": measure_frequency_response(_RIG12, sweep_frequencies(12), progress=False),
          "steps": record_profile("input_steps", _RIG12, hold=4.0),
          "load_steps": record_profile("disturbance_steps", _RIG12, hold=4.0)}
FIT12 = fit_rig(DATA12["sweep"], [DATA12["steps"], DATA12["load_steps"]])
FITTED12 = {name: FIT12.values[name] for name in FIT12.names}
_N = ShaftParams()
NOMINAL12 = {"J1": _N.J, "J2": _N.J, "f": _N.f, "Kv1": _N.Kv, "Kv2": _N.Kv, "T1": _N.T1}
FASTEST = fastest_design()
SLOW = PI(0.001, 0.01)

#: (task, answers, {name: expected share of the points}); a share of 1 is right, 0 wrong, 0.5 partly.
CORPUS = [
    # task 1: transfer functions in any form, at engineering precision
    (1, {"G": G, "Gz": GZ}, {"G": 1, "Gz": 1}),
    (1, {"G": SYS[0, 0], "Gz": SYS[0, 1]}, {"G": 1, "Gz": 1}),
    (1, {"G": control.tf(SYS[0, 0]), "Gz": control.tf(SYS)[0, 1]}, {"G": 1, "Gz": 1}),  # with round-off debris
    (1, {"G": control.zpk(ZEROS_G, poles(G), NUM[0]), "Gz": control.tf(3 * GZ.num[0][0], 3 * DEN)}, {"G": 1, "Gz": 1}),
    (1, {"G": control.tf(significant(NUM, 4), significant(DEN, 4)),
         "Gz": control.tf(significant(GZ.num[0][0], 4), significant(DEN, 4))}, {"G": 1, "Gz": 1}),
    (1, {"G": control.tf(significant(NUM, 3), significant(DEN, 3))}, {"G": 0}),  # too few digits
    (1, {"G": G, "Gz": -GZ}, {"G": 1, "Gz": 0}),  # sign
    (1, {"G": GZ, "Gz": G}, {"G": 0, "Gz": 0}),  # inputs swapped
    (1, {"G": control.tf(SYS)}, {"G": 0}),  # MIMO
    (1, {"G": G * control.tf([0.02, 1], [1])}, {"G": 0}),  # the filter pole missing
    (1, {"G": transfer_functions(ShaftParams(J=J_INCREASED))[0]}, {"G": 0}),  # another J
    (1, {"G": control.sample_system(G, 1e-3)}, {"G": 0}),  # discretised
    (1, {"G": control.tf([NUM[0], 0.0, NUM[2]], DEN)}, {"G": 0}),  # the zeros' damping dropped
    (1, {"G": control.tf([np.nan], [1, 1])}, {"G": 0}),
    (1, {"G": "the transfer function from u to y"}, {"G": 0}),
    (1, {"shaft_transfer_functions": derived}, {"shaft_transfer_functions": 1}),
    (1, {"shaft_transfer_functions": transfer_functions}, {"shaft_transfer_functions": 0}),  # the pack's: not theirs
    (1, {"shaft_transfer_functions": through_state_space}, {"shaft_transfer_functions": 0}),
    (1, {"shaft_transfer_functions": through_ss2tf}, {"shaft_transfer_functions": 0}),
    (1, {"shaft_transfer_functions": own_matrices_converted}, {"shaft_transfer_functions": 0}),
    (1, {"shaft_transfer_functions": forgot_J}, {"shaft_transfer_functions": 0}),  # right only at the nominal J
    (1, {"shaft_transfer_functions": no_filter}, {"shaft_transfer_functions": 0}),
    (1, {"shaft_transfer_functions": raises}, {"shaft_transfer_functions": 0}),
    (1, {"shaft_transfer_functions": G}, {"shaft_transfer_functions": 0}),  # not a function
    # task 3: whole numbers by value
    (3, {"relative_degree_G": 2, "relative_degree_Gz": 4.0}, {"relative_degree_G": 1, "relative_degree_Gz": 1}),
    (3, {"relative_degree_G": np.int64(2), "relative_degree_Gz": np.array([4])}, {"relative_degree_G": 1,
                                                                                   "relative_degree_Gz": 1}),
    (3, {"relative_degree_G": "2", "relative_degree_Gz": True}, {"relative_degree_G": 0, "relative_degree_Gz": 0}),
    (3, {"relative_degree_G": math.nan, "relative_degree_Gz": 3}, {"relative_degree_G": 0, "relative_degree_Gz": 0}),
    # task 4: roots as sets, three significant figures per part, any orientation
    (4, {"eigenvalues_A": EIGENVALUES[::-1].reshape(-1, 1), "zeros_G": significant(ZEROS_G, 3), "zeros_Gz": []},
     {"eigenvalues_A": 1, "zeros_G": 1, "zeros_Gz": 1}),
    (4, {"eigenvalues_A": list(significant(EIGENVALUES, 3)), "zeros_G": np.linalg.eigvals(SYS.A)[:2],
         "zeros_Gz": np.array([])}, {"eigenvalues_A": 1, "zeros_G": 0, "zeros_Gz": 1}),
    (4, {"eigenvalues_A": np.full(4, np.nan), "zeros_G": np.array([4.99j, -4.99j]), "zeros_Gz": [1.0]},
     {"eigenvalues_A": 0, "zeros_G": 0, "zeros_Gz": 0}),  # NaN; the damping dropped; a zero that is not
    (4, {"eigenvalues_A": -EIGENVALUES, "zeros_G": ZEROS_G / (2 * np.pi)}, {"eigenvalues_A": 0, "zeros_G": 0}),
    (4, {"eigenvalues_A": EIGENVALUES[:3], "zeros_G": ["-0.0249+4.99j"]}, {"eigenvalues_A": 0, "zeros_G": 0}),
    (4, {"eigenvalues_A": significant(EIGENVALUES, 2)}, {"eigenvalues_A": 0}),  # too few digits
    # task 6: the notebook's (increased) inertia
    (6, {"poles_G": poles(transfer_functions(ShaftParams(J=J_INCREASED))[0]),
         "zeros_G": significant(zeros(transfer_functions(ShaftParams(J=J_INCREASED))[0]), 3)},
     {"poles_G": 1, "zeros_G": 1}),
    (6, {"poles_G": poles(G), "zeros_G": ZEROS_G}, {"poles_G": 0, "zeros_G": 0}),
    # task 7: a design judged by the specification and by its speed
    (7, {"Kp": 0.2563, "Ki": 2.115}, {"Kp": 1}),  # the reference design, rounded
    (7, {"Kp": FASTEST.Kp, "Ki": FASTEST.Ki}, {"Kp": 1}),
    (7, {"Kp": SLOW.Kp, "Ki": SLOW.Ki}, {"Kp": 0.5}),  # meets the limits, barely moves
    (7, {"Kp": 0.3, "Ki": 0.0}, {"Kp": 0.5}),  # a P controller
    (7, {"Kp": 1.0, "Ki": 5.0}, {"Kp": 0}),
    (7, {"Kp": "0.25", "Ki": 2.0}, {"Kp": 0}),
    (7, {"Kp": -0.25, "Ki": 2.0}, {"Kp": 0}),
    (7, {"Kp": 0.2563}, {"Kp": 0}),  # Ki missing
    # tasks 5, 9, 10: recordings by their content
    (5, {"steps": RECORDINGS["steps"]}, {"steps": 1}),
    (5, {"steps": RECORDINGS["steps_J804"]}, {"steps": 0}),
    (5, {"steps": RECORDINGS["steps_short"]}, {"steps": 0}),
    (5, {"steps": RECORDINGS["steps_edited"]}, {"steps": 0}),
    (5, {"steps": RECORDINGS["steps_disturbance"]}, {"steps": 0}),
    (5, {"steps": RECORDINGS["steps_on_rig"]}, {"steps": 0}),
    (9, {"measured": RECORDINGS["on_rig"]}, {"measured": 1}),
    (9, {"measured": RECORDINGS["relabelled"]}, {"measured": 0}),
    (9, {"measured": (RECORDINGS["on_rig"].t, RECORDINGS["on_rig"].y)}, {"measured": 0}),
    (9, {"measured": RECORDINGS["zeros_real"]}, {"measured": 0}),  # "real rig", all speeds zero
    (9, {"measured": RECORDINGS["spaced"]}, {"measured": 0}),  # "virtual rig " is not the virtual rig's label
    (10, {"rig_reference": RECORDINGS["closed"], **DESIGN}, {"rig_reference": 1}),
    (10, {"rig_reference": RECORDINGS["forged"], **DESIGN}, {"rig_reference": 0}),
    (10, {"rig_reference": RECORDINGS["simulated_closed"], **DESIGN}, {"rig_reference": 0}),
    (10, {"rig_reference": RECORDINGS["closed"]}, {"rig_reference": 0}),  # no design named: not verifiable as theirs
    (10, {"rig_reference": RECORDINGS["failing"], **DESIGN}, {"rig_reference": 0}),  # another design than named
    (10, {"rig_reference": RECORDINGS["failing"], "Kp": 1.0, "Ki": 1.0}, {"rig_reference": 1 / 3}),  # fails on the rig
    (10, {"rig_reference": RECORDINGS["no_windup"], **DESIGN}, {"rig_reference": 0}),
    (10, {"rig_reference": RECORDINGS["closed_zeros"], **DESIGN}, {"rig_reference": 0}),
    # task 12: fitted constants judged by what they predict on the student's own (verified) measurements
    (12, {"fitted": FIT12.lab, **DATA12}, {"fitted": 1, "sweep": 1, "steps": 1, "load_steps": 1}),
    (12, {"fitted": FITTED12, **DATA12}, {"fitted": 1}),  # a dict of what was fitted, the rest as a fit starts
    (12, {"fitted": LabParams(), **DATA12}, {"fitted": 1}),  # the rig's own constants (they ship with the pack)
    (12, {"fitted": dict(fit_frequency_response(DATA12["sweep"]).values), **DATA12}, {"fitted": 0.5}),  # no friction
    (12, {"fitted": NOMINAL12, **DATA12}, {"fitted": 0}),
    (12, {"fitted": {**FITTED12, "J1": 2 * FITTED12["J1"]}, **DATA12}, {"fitted": 0}),
    (12, {"fitted": "J1 = 0.00041", **DATA12}, {"fitted": 0}),
    (12, {"fitted": {"mass": 1.0}, **DATA12}, {"fitted": 0}),
    (12, {"fitted": FIT12.lab, **DATA12, "sweep": replace(DATA12["sweep"], response=DATA12["sweep"].response * 1.1)},
     {"fitted": 0, "sweep": 0}),  # edited data pay nothing, the fit to them neither
    (12, {"fitted": FIT12.lab}, {"fitted": 0}),  # no data to judge it on
    (12, {"fitted": FIT12.lab, **DATA12, "steps": record_profile("input_steps", _RIG12, hold=40.0)},
     {"fitted": 0, "steps": 1}),  # genuine, but more samples than the grader fits
    # task 8: re-measured on the rig
    (8, {"measured": RIG_SWEEP}, {"measured": 1}),
    (8, {"measured": SIM_SWEEP}, {"measured": 0}),
    (8, {"measured": measure_frequency_response(VirtualLab(), sweep_frequencies(4), progress=False)}, {"measured": 0}),
]


def grader_path(task, values, tmp_path):
    """What the grader does: encode in the kernel (the capture hook's call), a file, read back, judge."""
    path = tmp_path / "answers.json"
    path.write_text(json.dumps({"task": task, "answers": encode_answers(values, task)}))
    return evaluate(task, json.loads(path.read_text())["answers"])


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
    shown = " ".join(r.message for task, values, _ in CORPUS for r in grader_path_plain(task, values))
    for secret in ("1244", "61.88", "3.094e+04", "4.987", "-0.0249", "7.031", "0.2563", "2.115", "22.7"):
        assert secret not in shown


def grader_path_plain(task, values):
    return evaluate(task, json.loads(json.dumps(encode_answers(values, task))))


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


def test_roots_hints():
    messages = {r.answer.name: r.message for r in grader_path_plain(4, {
        "eigenvalues_A": -EIGENVALUES, "zeros_G": ZEROS_G * 2 * np.pi, "zeros_Gz": [1.0]})}
    assert "opposite sign" in messages["eigenvalues_A"] and "2π" in messages["zeros_G"]
    near = grader_path_plain(4, {"eigenvalues_A": significant(EIGENVALUES, 2)})[0]
    assert "three significant figures" in near.message


def test_a_near_miss_names_the_precision_needed_never_its_distance():
    three = control.tf(significant(NUM, 3), significant(DEN, 3))
    message = grader_path_plain(1, {"G": three})[0].message
    assert "nearly matches" in message and f"{100 * MAGNITUDE_TOLERANCE:g} % and {PHASE_TOLERANCE:g}°" in message
    assert "1.4" not in message  # how far it is (1.4 % here) would tell the answer's digits


def test_three_significant_figures_is_the_edge_for_roots():
    # one unit in the third significant figure per part is accepted, two are not
    assert grader_path_plain(4, {"zeros_G": ZEROS_G + (0.01 + 0.0001j) * np.array([1, 1])})[1].correct is False
    nudged = np.array([complex(z.real + 0.00009, z.imag + 0.009) for z in ZEROS_G])
    assert grader_path_plain(4, {"zeros_G": nudged})[1].correct


def test_checks_use_the_notebooks_parameters(capsys):
    heavy = ShaftParams(J=J_INCREASED)
    eig = poles(state_space(heavy))
    check(4, eigenvalues_A=eig, params=heavy)
    out = capsys.readouterr().out
    assert "✔ eigenvalues_A is right" in out and "checked for this notebook's J = 804e-6" in out
    assert not self_check(4, eigenvalues_A=eig)[0].correct  # the grader uses the task's own J


def test_the_design_bound():
    G_, _ = transfer_functions()
    fastest = loop_margins(G_, FASTEST).first_crossover
    assert 3.3 < fastest < 3.7
    from flexlab import check_design
    assert check_design(FASTEST).passed
    # a clearly faster design (same procedure, 10 % higher crossover) fails the specification
    faster = design_pi(G_, 1.1 * fastest, 45.0)
    assert not check_design(faster).passed


def test_p_only_design_is_checked_on_a_minimal_loop():
    from flexlab import check_design

    report = check_design(PI(0.3, 0.0))
    stable = next(c for c in report.criteria if c.name == "discrete closed loop stable")
    assert stable.passed and report.closed_loop_radius < 0.9999
    # the real closed loop's poles (continuous) are all stable
    loop = control.feedback(G * 0.3, 1)
    assert np.all(np.real(loop.poles()) < 0)


def test_encoding_never_raises():
    class Hostile:
        def __getattr__(self, name):
            raise RuntimeError("no")

        def __array__(self, *args, **kwargs):
            raise RuntimeError("no array either")

    for kind in ("tf", "tf_function", "roots", "number", "recording", "frequency_response"):
        form = encode(kind, Hostile())
        assert form["type"] == "error" and form["message"]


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


def test_parameter_sets_change_every_constant():
    changed = {key for changes in PARAMETER_SETS for key in changes}
    assert changed == {"J", "R", "Kt", "Ku", "Kv", "f", "T1"}


# ---------------------------------------------------------------------------- verification is bounded

def test_replays_beyond_the_budget_are_not_verified_and_earn_nothing():
    rig = VirtualLab()
    measured = record_profile("input_steps", rig)
    forms = json.loads(json.dumps(encode_answers({"measured": measured}, 9)))
    [in_time, _] = evaluate(9, forms)
    assert in_time.correct and in_time.score == 2
    [late, _] = evaluate(9, forms, budget=1e-9)
    assert not late.correct and late.score == 0
    assert "could not be verified in the time allowed (1e-09 s" in late.message and late.criterion == "not verified in time"


@pytest.mark.parametrize("setting, value, said", [
    ("settle_time", 1e4, "its settle_time is 10000 (at most 120)"),
    ("max_settle", 600.0, "its max_settle is 600 (at most 120)"),
    ("min_periods", 1000, "its min_periods is 1000 (at most 100)"),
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


# ---------------------------------------------------------------------------- any realisation (issue 19.1)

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


# ---------------------------------------------------------------------------- no unverified claim paid (issue 19.2, 19.3)

def forms_of(task, values):
    return json.loads(json.dumps(encode_answers(values, task)))


def test_a_real_rigs_recordings_count_only_when_allowed_and_plausible():
    rig_run = RECORDINGS["on_rig"]
    real = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z, rig_run.y * 1.05, {**rig_run.metadata,
                                                                                     "plant": "real rig"})
    [refused, _] = evaluate(9, forms_of(9, {"measured": real}))
    assert refused.score == 0 and "--allow-real-rig" in refused.message
    [plausible, _] = evaluate(9, forms_of(9, {"measured": real}), allow_real_rig=True)
    assert plausible.score == 2 and plausible.unverified and "not verified by replay" in " ".join(plausible.notes)
    other = record_profile("disturbance_steps", VirtualLab())
    n = rig_run.t.size
    borrowed = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z, np.resize(other.y, n), {"plant": "real rig"})
    noise = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z,
                      np.random.default_rng(0).normal(0, 50, n), {"plant": "real rig"})
    for fake in (RECORDINGS["zeros_real"], borrowed, noise):
        [result, _] = evaluate(9, forms_of(9, {"measured": fake}), allow_real_rig=True)
        assert result.score == 0 and result.criterion == "implausible", result.message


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
    assert wrong.score == 0 and "not your task-7 design" in wrong.message
    [partial, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": RECORDINGS["failing"]}),
                                  results={"task07": {"Kp": 1.0, "Ki": 1.0}})
    assert partial.score == pytest.approx(2 / 3) and "clamp" in partial.message and "settling" in partial.message


# ---------------------------------------------------------------------------- hints that point the right way (19.6)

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
    (4, {"zeros_Gz": None}, "zeros_Gz", "is None", "form"),
    (4, {"zeros_G": ZEROS_G.imag * 1j}, "zeros_G", "the damping", "damping dropped"),
    (4, {"eigenvalues_A": [str(e) for e in EIGENVALUES]}, "eigenvalues_A", "not text", "form"),
    (4, {"zeros_G": ["-0.02488+4.98748j", "-0.02488-4.98748j"]}, "zeros_G", "not text", "form"),
    (8, {"measured": measure_frequency_response(VirtualLab(), sweep_frequencies(16) / (2 * np.pi), progress=False)},
     "measured", "look like Hz", "Hz for rad/s"),
    (12, {"fitted": {**FITTED12, "f": 1.3 * FITTED12["f"]}, **DATA12}, "fitted", "What mends it most is f", "fit"),
    (12, {"fitted": {**FITTED12, "J1": 1.25 * FITTED12["J1"], "J2": 0.8 * FITTED12["J2"]}, **DATA12}, "fitted",
     "What mends it most is J", "fit"),  # not d, where the data agree with the fit: following it would loop
    (12, {"fitted": FITTED12, **DATA12, "steps": DATA12["load_steps"]}, "fitted", "steps did not pass",
     "data not verified"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    [graded] = [r for r in evaluate(task, forms_of(task, values)) if r.answer.name == name]
    checked = {r.answer.name: r for r in self_check(task, **values)}[name]
    assert graded.score == 0 and graded.criterion == criterion and phrase in graded.message, graded.message
    assert (checked.score, checked.message) == (graded.score, graded.message)
    assert "NaN" not in graded.message and "more significant figures" not in graded.message
    assert not re.search(r"\d\s*%", graded.message), graded.message  # the mistake named, never a distance


# ---------------------------------------------------------------------------- shapes students really write (29.5)

class EulerPI:
    """A student's own digital PI, integrating by the forward-Euler rule (the previous error), clamp included."""

    def __init__(self, Kp, Ki, Ts=1e-3, u_max=18.0):
        self.Kp, self.Ki, self.Ts, self.u_max, self.anti_windup = Kp, Ki, Ts, u_max, True

    def reset(self):
        self.integral = self.previous = 0.0

    def step(self, r, y):
        e = r - y
        integral = self.integral + self.Ki * self.Ts * self.previous
        u = self.Kp * (e + integral)
        if abs(u) > self.u_max:
            integral = self.integral if e * u > 0 else integral
            u = math.copysign(self.u_max, u)
        self.integral, self.previous = integral, e
        return u


def radians_design(wc=4.0, pm=60.0):
    """Notebook 07's three steps with the phase margin converted to radians first (the angles stay degrees)."""
    G_wc = complex(G(1j * wc))
    Ki = wc * np.tan(np.radians(180.0 + np.degrees(np.angle(G_wc)) - np.radians(pm)))
    return 1.0 / abs(G_wc * (1 - 1j * Ki / wc)), Ki


FULL = design_pi(G, 3.0, 50)  # a full-points design (asserted below)


@pytest.mark.parametrize("task, values, name, phrase, criterion, points", [
    (4, {"eigenvalues_A": EIGENVALUES[EIGENVALUES.imag >= 0]}, "eigenvalues_A", "conjugate pairs",
     "pair listed once", 0),
    (4, {"eigenvalues_A": np.column_stack([EIGENVALUES.real, EIGENVALUES.imag])}, "eigenvalues_A",
     "read as 4 (re, im) pairs", "", 2),
    (4, {"zeros_G": control.tf(SYS[0, 0]).zeros()}, "zeros_G", "round-off", "round-off", 0),
    (4, {"zeros_Gz": control.tf(SYS[0, 1]).zeros()}, "zeros_Gz", "sys[0, 1].zeros()", "round-off", 0),
    (3, {"relative_degree_G": 1.9999999}, "relative_degree_G", "three significant figures", "", 1),
    (7, {"Ki": FULL.Ki}, "Ki", "check(7, Kp=Kp, Ki=Ki)", "missing", 0),
    (7, {"Kp": FULL.Kp}, "Kp", "check(7, Kp=Kp, Ki=Ki)", "missing", 0),
    (7, {"Kp": FULL.Kp, "Ki": 1 / FULL.Ki}, "Kp", "integral time Ti", "Ti for Ki", 2),
    (7, {"Kp": FULL.Kp, "Ki": FULL.Kp * FULL.Ki}, "Kp", "parallel form", "parallel form", 2),
    (7, dict(zip(("Kp", "Ki"), radians_design())), "Kp", "in radians", "phase margin in radians", 0),
    (7, dict(zip(("Kp", "Ki"), radians_design(wc=3.0))), "Kp", "pm included", "negative Ki", 0),
    (1, {"shaft_transfer_functions": lambda p: derived(p)[0]}, "shaft_transfer_functions", "return G, Gz",
     "returns one", 0),
])
def test_shapes_students_write_are_read_or_named(task, values, name, phrase, criterion, points, capsys):
    [graded] = [r for r in evaluate(task, forms_of(task, values)) if r.answer.name == name] or [None]
    checked = {r.answer.name: r for r in self_check(task, **values)}[name]
    assert phrase in checked.message + " ".join(checked.notes), checked.message
    assert checked.criterion == criterion and checked.score == points, (checked.criterion, checked.score)
    if graded is not None and graded.message:  # a companion alone is said only by the self-check
        assert (graded.score, graded.message) == (checked.score, checked.message)
    assert not re.search(r"\d\s*%", checked.message), checked.message


def test_the_design_forms_are_told_apart_only_when_the_other_reading_earns_full_points():
    assert self_check(7, Kp=FULL.Kp, Ki=FULL.Ki)[0].score == 4  # the reading the diagnoses are measured against
    for Ki in (1 / FULL.Ki, FULL.Kp * FULL.Ki):
        assert check_design(PI(FULL.Kp, Ki)).grade != "full"
    slow = design_pi(G, 1.5, 50)  # slow in its own right: no other reading of it is full
    [result] = [r for r in self_check(7, Kp=slow.Kp, Ki=slow.Ki) if r.message]
    assert result.criterion == "slow design" and "Ti" not in result.message and "parallel" not in result.message


def test_a_forward_euler_pi_on_the_rig_is_named():
    r, z = reference_steps()
    run = run_closed_loop(VirtualLab(), EulerPI(RECORDINGS["design"].Kp, RECORDINGS["design"].Ki), r, z)
    saved = {"task07": {"Kp": RECORDINGS["design"].Kp, "Ki": RECORDINGS["design"].Ki}}
    [result, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": run}), results=saved)
    assert result.score == 0 and result.criterion == "not Tustin" and "forward-Euler" in result.message, result.message


def test_a_sweep_through_standstill_is_refused_with_the_reason():
    sweep = measure_frequency_response(VirtualLab(), [1.0, 5.0, 7.0], offset=0.0, progress=False)
    [result] = evaluate(8, forms_of(8, {"measured": sweep}))
    assert result.score == 0 and result.criterion == "through standstill" and "stiction" in result.message


def test_a_derivation_that_delegates_is_told_why(capsys):
    for function, called in ((transfer_functions, "flexlab's transfer_functions"),
                             (through_state_space, "flexlab's state_space"), (through_ss2tf, "flexlab's state_space"),
                             (own_matrices_converted, "control.ss of matrices"),
                             (own_matrices_sliced, "control.ss of matrices"),
                             (catches_the_refusal, "flexlab's transfer_functions")):
        [result] = self_check(1, shaft_transfer_functions=function)
        assert result.score == 0 and result.criterion == "delegates" and called in result.message, result.message
    [forged] = self_check(1, shaft_transfer_functions=raises_its_own_delegated)
    assert forged.score == 0 and forged.criterion == "raises" and "approved" in forged.message
    for own in (derived, derived_as_state_space, derived_in_odd_forms):  # their own polynomials, in any form
        [result] = self_check(1, shaft_transfer_functions=own)
        assert result.score == 4, (own.__name__, result.message)
    import sys

    assert sys.gettrace() is None  # the hook is gone again


def test_a_compressed_bomb_is_refused_before_a_byte_of_it_is_decompressed():
    import base64
    import tracemalloc
    import zlib

    from flexlab.course.verdicts.answers import evaluate

    samples = 9_999_000  # 80 MB a column, in a 77 kB answer
    bomb = {"n": samples, "zlib": base64.b64encode(zlib.compress(bytes(8 * samples), 9)).decode("ascii")}
    form = {"type": "recording", "columns": {c: bomb for c in ("t", "r", "u", "z", "y")}, "metadata": {}}
    tracemalloc.start()
    try:
        results = {r.answer.name: r for r in evaluate(9, {"measured": form, "measured_load": form})}
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert results["measured"].score == 0 and f"a packed array of {samples} values" in results["measured"].message
    assert peak < 20e6, f"{peak / 1e6:.0f} MB taken to refuse it"


# ---------------------------------------------------------------------------- the golden verdicts (30.2)

def test_every_verdict_of_the_corpus_is_the_golden_one():
    found = {}
    for k, (task, values, _) in enumerate(CORPUS):
        found[f"{k:03d}-task{task:02d}"] = [[r.answer.name, round(r.score, 9), r.criterion, r.message,
                                             sorted(r.notes)] for r in evaluate(task, forms_of(task, values))]
    golden("corpus_verdicts", found)
