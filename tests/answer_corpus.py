"""The answer corpus: answers as students write them, and the two paths every verdict takes.

Right in other forms (rounded, another LTI form, a column vector, made with another function) and wrong in
typical ways (NaN, sign, Hz, swapped inputs, a dropped term, the wrong inertia, relabelled or edited data, a
design that barely moves). The tests of each kind's judge (tests/course/verdicts/) take their cases from here;
each case goes through the self-check (the live value, as in a notebook) and through the grader's path (encoded
as the capture hook does in the kernel, written to a file, read back and judged).
"""

import json
import re
import math
from dataclasses import replace

import control
import numpy as np

from flexlab import (J_INCREASED, PI, LinearPlant, Recording, ShaftParams, VirtualLab, closed_loop_recording,
                     design_pi, disturbance_steps, input_steps, measure_frequency_response, poles, record_profile,
                     reference_steps, run_closed_loop, run_open_loop, state_space, sweep_frequencies,
                     transfer_functions, zeros)
from flexlab import LabParams
from flexlab.course.verdicts.answers import encode_answers, evaluate, self_check
from flexlab.identification import (FREQUENCY_FIT, breakaway_ramp, fit_frequency_response, stiction_from_ramp,
                                    fit_rig, fit_step_responses, measured_response, starting_point)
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
DATA12 = {"sweep": measure_frequency_response(_RIG12, sweep_frequencies(16), progress=False),
          "steps": record_profile("input_steps", _RIG12, hold=4.0),
          "load_steps": record_profile("disturbance_steps", _RIG12, hold=4.0)}
RAMP12 = run_open_loop(_RIG12, *breakaway_ramp())  # not an answer: the fit's stiction comes from it
FIT12 = fit_rig(DATA12["sweep"], [DATA12["steps"], DATA12["load_steps"]], ramp=RAMP12)
FITTED12 = {name: FIT12.values[name] for name in FIT12.names}
#: The notebook's own way (exercise 12.1): the sweep with four steady windows, whose scatter weights the fit
STEADY12 = {**DATA12, "sweep": measure_frequency_response(_RIG12, sweep_frequencies(16), progress=False,
                                                          steady_windows=4)}
STEADY_FIT12 = fit_rig(STEADY12["sweep"], [STEADY12["steps"], STEADY12["load_steps"]], ramp=RAMP12)
NO_RAMP12 = fit_rig(DATA12["sweep"], [DATA12["steps"], DATA12["load_steps"]])  # stiction left at the fit's guess
_N = ShaftParams()
NOMINAL12 = {"J1": _N.J, "J2": _N.J, "f": _N.f, "Kv1": _N.Kv, "Kv2": _N.Kv, "T1": _N.T1}
#: Nothing fitted: the nominal model's constants and the shipped rig's frictions (a new user's walk: it had half).
NOTHING_FITTED12 = {**NOMINAL12, "d": LabParams().d, "Mc": LabParams().Mc, "Ms": LabParams().Ms}


def _with_the_frictions(lab):
    """fit_rig's later stages on ``lab``'s linear constants: the ramp's stiction, then the steps' Coulomb friction."""
    Ms, _ = stiction_from_ramp(RAMP12, lab)
    return fit_step_responses([DATA12["steps"], DATA12["load_steps"]], replace(lab, Ms=Ms, Mc=min(lab.Mc, Ms))).lab


def _own_sweep_fit(weight):
    """A student's own fit of the sweep's linear constants (scipy's least_squares on the complex error over
    ``weight``, from where the pack's fits start), then the pack's friction stages."""
    from scipy.optimize import least_squares

    sweep, start = DATA12["sweep"], starting_point()
    scale = np.array([getattr(start, n) for n in FREQUENCY_FIT])

    def lab_at(x):
        return replace(start, **dict(zip(FREQUENCY_FIT, x * scale)))

    def error(x):
        e = (measured_response(lab_at(x), sweep.omega) - sweep.response) / weight
        return np.concatenate([e.real, e.imag])

    solution = least_squares(error, np.ones(scale.size), x_scale="jac", bounds=(1e-3, 1e3))  # none below zero
    return _with_the_frictions(lab_at(solution.x))


#: Valid estimators besides the notebook's, which predict fresh data of every rig variant as well as it (on the
#: fresh sweep within a few times the scatter of the pack's own prediction: policy.SCATTER_FACTOR): the pack's
#: fit with its points' noise floored lower (``tolerance=1e-4``), and a student's own least squares of the
#: complex error, unweighted, weighted by each point's spread (which measures the settling transient more than
#: the noise) or by 1/|G| (a relative error)
OWN12 = {"floor 1e-4": _with_the_frictions(fit_frequency_response(DATA12["sweep"], tolerance=1e-4).lab),
         "unweighted": _own_sweep_fit(1.0),
         "spread-weighted": _own_sweep_fit(np.maximum(DATA12["sweep"].spread, 1e-6) * np.abs(DATA12["sweep"].response)),
         "relative": _own_sweep_fit(np.abs(DATA12["sweep"].response)),
         # a time-domain output-error fit of every constant to the steps, from the whole fit (issue 31.6: it beat
         # the pack's step errors and earned half, predicting the sweep 6 to 13 times the sweep fit's scatter away)
         "output error": fit_step_responses([DATA12["steps"], DATA12["load_steps"]], FIT12.lab,
                                            names=FREQUENCY_FIT + ("Mc",), datasheet=None).lab}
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
    (12, {"fitted": STEADY_FIT12.lab, **STEADY12}, {"fitted": 1, "sweep": 1, "steps": 1, "load_steps": 1}),
    (12, {"fitted": {**STEADY_FIT12.values, "Kv1": 1.2 * STEADY_FIT12.values["Kv1"]}, **STEADY12}, {"fitted": 0.5}),
    (12, {"fitted": LabParams(), **DATA12}, {"fitted": 0}),  # the constants that ship with the pack: no fit
    (12, {"fitted": {k: float(f"{getattr(LabParams(), k):.4g}") for k in FITTED12}, **DATA12}, {"fitted": 0}),
    (12, {"fitted": NO_RAMP12.lab, **DATA12}, {"fitted": 0.5}),  # everything but the stiction
    (12, {"fitted": dict(fit_frequency_response(DATA12["sweep"]).values), **DATA12}, {"fitted": 0.5}),  # no friction
    # the fitted constants copied as notebook 12's table prints them (seven figures; at five, f moves beyond its
    # interval and the copy earns half on the grader's rig variants)
    (12, {"fitted": {k: float(f"{v:.7g}") for k, v in FITTED12.items()}, **DATA12}, {"fitted": 1}),
    (12, {"fitted": OWN12["floor 1e-4"], **DATA12}, {"fitted": 1}),
    (12, {"fitted": OWN12["unweighted"], **DATA12}, {"fitted": 1}),
    (12, {"fitted": OWN12["spread-weighted"], **DATA12}, {"fitted": 1}),
    (12, {"fitted": OWN12["relative"], **DATA12}, {"fitted": 1}),
    (12, {"fitted": OWN12["output error"], **DATA12}, {"fitted": 1}),
    # a viscous friction 20 % off: far beyond the scatter of any valid estimator, still far closer than nominal
    (12, {"fitted": {**FITTED12, "Kv1": 1.2 * FITTED12["Kv1"]}, **DATA12}, {"fitted": 0.5}),
    (12, {"fitted": NOMINAL12, **DATA12}, {"fitted": 0}),
    (12, {"fitted": NOTHING_FITTED12, **DATA12}, {"fitted": 0}),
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


def grader_path_plain(task, values):
    return evaluate(task, json.loads(json.dumps(encode_answers(values, task))))


def forms_of(task, values):
    return json.loads(json.dumps(encode_answers(values, task)))


def assert_own_hint(task, values, name, phrase, criterion):
    """The answer ``name`` earns nothing, and its message names its mistake (``phrase``), never a distance."""
    [graded] = [r for r in evaluate(task, forms_of(task, values)) if r.answer.name == name]
    checked = {r.answer.name: r for r in self_check(task, **values)}[name]
    assert graded.score == 0 and graded.criterion == criterion and phrase in graded.message, graded.message
    assert (checked.score, checked.message) == (graded.score, graded.message)
    assert "NaN" not in graded.message and "more significant figures" not in graded.message
    assert not re.search(r"\d\s*%", graded.message), graded.message  # the mistake named, never a distance


def assert_read_or_named(task, values, name, phrase, criterion, points):
    """A shape students write: read (its points) or named (``phrase``), the same in the self-check and the grader."""
    [graded] = [r for r in evaluate(task, forms_of(task, values)) if r.answer.name == name] or [None]
    checked = {r.answer.name: r for r in self_check(task, **values)}[name]
    assert phrase in checked.message + " ".join(checked.notes), checked.message
    assert checked.criterion == criterion and checked.score == points, (checked.criterion, checked.score)
    if graded is not None and graded.message:  # a companion alone is said only by the self-check
        assert (graded.score, graded.message) == (checked.score, checked.message)
    assert not re.search(r"\d\s*%", checked.message), checked.message
