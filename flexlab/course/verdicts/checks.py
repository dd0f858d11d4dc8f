"""The tolerance policy, and one judge per kind of answer: what a fair teaching assistant accepts.

A judge takes the JSON form of an answer (:mod:`flexlab.course.verdicts.encoding`) and
the context it is judged in (the notebook's constants and design specification)
and returns a :class:`Verdict`: right or wrong, the share of the points, a
message that says what is right or wrong with a hint (never the expected
value), and a short criterion for the class report. The policy:

* **Numbers and roots** are accepted at engineering precision: every part (real
  and imaginary) of a root, and every number, within one unit of its third
  significant figure (``-0.0249 ± 4.99j`` is the zero pair ``-0.02488 ±
  4.98748j``). Roots are compared as unordered sets, vectors in any
  orientation.
* **Transfer functions** in any LTI form (``tf``, ``ss``, ``zpk``) are compared
  by their frequency response from 0.05 to 500 rad/s: within 0.5 % in magnitude
  and 0.5° in phase. The response is taken along a ray 3° (0.05 rad) off the
  imaginary axis, which reads every pole and zero as if its damping ratio were
  0.05 larger: the exact depth of the sharp notch and peak depends on the fifth
  digit of a coefficient, which printed coefficients (4 significant figures)
  cannot carry, while a dropped damping term, a missing filter pole or a wrong
  inertia are still far outside the tolerance.
* **Refused**, with a hint that names the mistake where it is recognisable:
  NaN or inf anywhere, strings or booleans where numbers are asked, a
  discrete-time model where the continuous one is asked, a wrong sign, Hz for
  rad/s, the inputs swapped, the measurement filter left out, another inertia
  than the notebook's, too few digits.
* **A PI design** must meet every criterion of :func:`flexlab.check_design`
  and, for full points, put its first crossover within 80 % of the fastest one
  the specification allows (:func:`flexlab.pi.fastest_design`); a slower design
  that meets the specification earns half.
* **Recordings and measurements** are judged by their content: the profile is
  recognised from the recorded inputs, and the plant the recording claims is
  verified by replaying its inputs on that plant (the simulator and the virtual
  rig are deterministic), so relabelled or edited data fail and genuine runs
  pass however they were made.
* **Verification is bounded.** Every replay and re-measurement runs with the
  pack's settings, or with the student's settings checked against
  :data:`REPLAY_BOUNDS` first, and within the submission's time budget
  (:attr:`Context.budget`, ``flexlab grade --verify-budget``); an answer that
  cannot be verified within it earns nothing, and its message says so.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ...pi import FAST_DESIGN_SHARE
from .encoding import PARAMETER_SETS, unpack_array
from ..text import printable, quoted

__all__ = ["Context", "Verdict", "MAGNITUDE_TOLERANCE", "PHASE_TOLERANCE", "EXTRA_DAMPING", "BAND",
           "FAST_DESIGN_SHARE", "REPLAY_BOUNDS", "VERIFY_BUDGET", "judge", "same_roots", "same_response"]

#: Relative magnitude error accepted for a transfer function.
MAGNITUDE_TOLERANCE = 0.005
#: Phase error accepted for a transfer function, degrees.
PHASE_TOLERANCE = 0.5
#: Angle of the comparison ray off the imaginary axis, rad (≈ extra damping ratio of every pole and zero).
EXTRA_DAMPING = 0.05
#: Band over which transfer functions are compared, rad/s.
BAND = (0.05, 500.0)

#: Seconds of the grader's CPU time spent verifying one submission's answers by replay, by default.
VERIFY_BUDGET = 60.0
#: The measurement settings the grader re-measures a frequency response with; a claim beyond them is
#: not re-measured (the default sweep: 30 s of settling at most, 3 s windows, about a quarter of an hour).
REPLAY_BOUNDS = {"frequencies": 200, "settle_time": 120.0, "max_settle": 120.0, "min_duration": 60.0,
                 "min_periods": 100, "rig_time": 7200.0}

_OMEGA = np.geomspace(*BAND, 400)
_RAY = 1j * _OMEGA * np.exp(-1j * EXTRA_DAMPING)


@dataclass(frozen=True)
class Context:
    """What an answer is judged against: the notebook's constants and the design specification.

    Attributes
    ----------
    params : ShaftParams
        The model constants the notebook runs with (its ``J``).
    spec : DesignSpec or None
        The task-7 specification (default: :class:`flexlab.DesignSpec`).
    budget : float
        Seconds the verification of one submission's answers may take (replays, re-measurements).
    deadline : float or None
        The ``time.thread_time()`` at which that budget runs out (set by :meth:`started`).
    design : (float, float) or None
        The student's task-7 design (Kp, Ki): task 10's recordings must be of it.
    allow_real_rig : bool
        Whether recordings of a real rig (any plant label but the simulator's and the virtual rig's)
        may earn points, when plausible (``flexlab grade --allow-real-rig``; off by default).
    """

    def started(self):
        """This context with its budget's clock started now.

        The clock is the judging thread's CPU time, so other submissions graded at the same time
        (``--jobs``) do not eat into this one's budget.
        """
        return replace(self, deadline=time.thread_time() + self.budget)

    def charge(self):
        """Raise :class:`OutOfTime` if the budget is spent (called before and during every replay)."""
        if self.deadline is not None and time.thread_time() > self.deadline:
            raise OutOfTime()

    params: object = None
    spec: object = None
    budget: float = VERIFY_BUDGET
    deadline: float = None
    design: tuple = None
    allow_real_rig: bool = False

    def __post_init__(self):
        from ...params import ShaftParams
        from ...pi import DesignSpec

        object.__setattr__(self, "params", ShaftParams() if self.params is None else self.params)
        object.__setattr__(self, "spec", DesignSpec() if self.spec is None else self.spec)
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams, got {type(self.params).__name__}")
        if not isinstance(self.spec, DesignSpec):
            raise TypeError(f"spec must be a DesignSpec, got {type(self.spec).__name__}")


class OutOfTime(Exception):
    """The submission's verification budget is spent."""


class _BudgetedPlant:
    """A plant whose every batch run first checks the budget (the sweep's re-measurement runs through it)."""

    def __init__(self, plant, context):
        self._plant, self._context = plant, context

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def simulate(self, u, z):
        self._context.charge()
        return self._plant.simulate(u, z)


@dataclass(frozen=True)
class Verdict:
    """A judge's finding: right or not, the share of the points, what to tell the student, why."""

    correct: bool
    message: str
    share: float = None
    criterion: str = ""
    notes: tuple = field(default=())
    unverified: bool = False  # accepted without a replay (a real rig's recording, judged for plausibility)

    def __post_init__(self):
        if self.share is None:
            object.__setattr__(self, "share", 1.0 if self.correct else 0.0)


def _right(message, share=1.0, notes=()):
    return Verdict(True, message, share, "", tuple(notes))


def _wrong(message, criterion):
    return Verdict(False, message, 0.0, criterion)


def _unreadable(name, data):
    """A verdict for a value with no form of its kind, or None if ``data`` has the form ``expected``."""
    if not isinstance(data, dict):
        return _wrong(f"{name} could not be read.", "form")
    if data.get("type") == "error":
        return _wrong(f"{name} {data.get('message', 'could not be read')}.".replace("..", "."), "form")
    return None


# ---------------------------------------------------------------------------- references

@lru_cache(maxsize=64)
def _transfer_functions(params):
    from ...model import transfer_functions

    return transfer_functions(params)


def _ray_response(num, den, scale=1.0):
    """num/den along the comparison ray, its frequency scaled by ``scale`` (2π: a model written in Hz)."""
    return np.polyval(num, scale * _RAY) / np.polyval(den, scale * _RAY)


@lru_cache(maxsize=64)
def _reference_responses(params):
    G, Gz = _transfer_functions(params)
    return {name: _ray_response(tf.num[0][0], tf.den[0][0]) for name, tf in (("G", G), ("Gz", Gz))}


def _other_inertia(params):
    """The inertia a student most likely used by mistake: the task-6 one, or the nominal one."""
    from ...params import J_INCREASED, J_NOMINAL

    return replace(params, J=J_INCREASED if math.isclose(params.J, J_NOMINAL) else J_NOMINAL)


def _mismatch(got, want):
    """(largest relative magnitude error, largest phase error in degrees) of two responses."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = got / want
    if not np.all(np.isfinite(ratio)):
        return math.inf, 180.0
    return float(np.abs(np.abs(ratio) - 1).max()), float(np.degrees(np.abs(np.angle(ratio))).max())


def _close(mismatch):
    return mismatch[0] <= MAGNITUDE_TOLERANCE and mismatch[1] <= PHASE_TOLERANCE


def _inertia_text(J):
    return f"J = {J * 1e6:.0f}e-6 kg m²"


# ---------------------------------------------------------------------------- transfer functions

def _lti_response(name, data):
    """(response along the ray, None) or (None, Verdict) for an encoded LTI."""
    bad = _unreadable(name, data)
    if bad:
        return None, bad
    if data.get("type") == "mimo":
        return None, _wrong(f"{name} has {data['inputs']} inputs and {data['outputs']} outputs: a single-input "
                            "single-output transfer function is asked (sys[0, 0] is the one from u, sys[0, 1] the "
                            "one from z).", "not SISO")
    if data.get("type") != "lti":
        return None, _wrong(f"{name} is not a transfer function.", "form")
    dt = np.asarray(data.get("dt"), dtype=float)
    if data.get("form") == "ss":
        return _state_space_response(name, data, dt)
    num, den = (np.asarray(data.get(k), dtype=float) for k in ("num", "den"))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        return None, _wrong(f"{name} holds NaN or inf in its coefficients.", "NaN")
    discrete = _discrete(name, dt)
    if discrete:
        return None, discrete
    if not np.any(den):
        return None, _wrong(f"{name} has a zero denominator.", "form")
    return _ray_response(num, den), None


def _discrete(name, dt):
    if dt.size == 1 and float(dt) == 0.0:
        return None
    what = "a discrete-time model" + (f" (dt = {float(dt):g} s)" if np.isfinite(dt).all() else "")
    return _wrong(f"{name} is {what}: the continuous-time transfer function is asked.", "discretised")


#: The largest state-space answer judged (a model of this lab has 4 or 5 states).
MAX_STATES = 50


def _state_space_response(name, data, dt):
    """C (sI - A)^-1 B + D along the ray, straight from the matrices (any realisation gives the same)."""
    try:
        A, B, C, D = (np.asarray(data[k], dtype=float) for k in ("A", "B", "C", "D"))
    except (KeyError, TypeError, ValueError):
        return None, _wrong(f"{name} could not be read.", "form")
    n = A.shape[0] if A.ndim == 2 else -1
    if not (A.shape == (n, n) and B.shape == (n, 1) and C.shape == (1, n) and D.shape == (1, 1)) or n > MAX_STATES:
        return None, _wrong(f"{name} is not a single-input single-output state-space model of at most "
                            f"{MAX_STATES} states.", "form")
    if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
        return None, _wrong(f"{name} holds NaN or inf in its matrices.", "NaN")
    discrete = _discrete(name, dt)
    if discrete:
        return None, discrete
    if n == 0:
        return np.full(_RAY.shape, D[0, 0], dtype=complex), None
    pencils = _RAY[:, None, None] * np.eye(n) - A  # (points, n, n)
    try:
        x = np.linalg.solve(pencils, np.broadcast_to(B, (_RAY.size, n, 1)))
    except np.linalg.LinAlgError:
        return None, _wrong(f"{name} has a pole on the comparison ray (a singular sI - A).", "form")
    return (C @ x)[:, 0, 0] + D[0, 0], None


def _judge_tf(name, data, context, reference_name):
    """The verdict on one transfer function, with the hints that name a recognisable mistake."""
    got, bad = _lti_response(name, data)
    if bad:
        return bad
    refs = _reference_responses(context.params)
    want = refs[reference_name]
    fit = _mismatch(got, want)
    if _close(fit):
        return _right(f"{name} is right: its frequency response matches the model's.")
    other = "Gz" if reference_name == "G" else "G"
    T1 = context.params.T1
    diagnoses = [
        (_mismatch(-got, want), f"{name} has the right magnitude but the opposite sign: check the sign of the input "
                                "where it acts.", "sign"),
        (_mismatch(got, refs[other]), f"{name} is the response to the other input: {reference_name} goes from "
                                      f"{'u' if reference_name == 'G' else 'z'} to y.", "inputs swapped"),
        (_mismatch(got / (T1 * _RAY + 1), want), f"{name} lacks the measurement low-pass 1/(T1 s + 1): y is the "
                                                 "filtered speed.", "filter pole missing"),
    ]
    other_params = _other_inertia(context.params)
    diagnoses.append((_mismatch(got, _reference_responses(other_params)[reference_name]),
                      f"{name} is the transfer function for {_inertia_text(other_params.J)}; this notebook runs with "
                      f"{_inertia_text(context.params.J)}.", "J"))
    for constant, message, criterion in _LEFT_OUT:  # the model with one damping term gone
        without = replace(context.params, **{constant: getattr(context.params, constant) * 1e-12})
        diagnoses.append((_mismatch(got, _reference_responses(without)[reference_name]), message.format(name=name),
                          criterion))
    reference = _transfer_functions(context.params)[0 if reference_name == "G" else 1]
    num, den = reference.num[0][0], reference.den[0][0]
    for factor in (2 * np.pi, 1 / (2 * np.pi)):  # s in Hz: G(2π s) or G(s / 2π)
        diagnoses.append((_mismatch(got, _ray_response(num, den, factor)),
                          f"{name} has its frequency scaled by 2π: s is in rad/s, not Hz (ω = 2π f).", "Hz for rad/s"))
    for candidate, message, criterion in diagnoses:
        if _close(candidate):
            return _wrong(message, criterion)
    factor = _gain_factor(name, got, want, context.params)
    if factor:
        return _wrong(factor, "gain factor")
    term = _coefficient_diagnosis(name, data, num, den)
    if term:
        return _wrong(term, "a term missing")
    if fit[0] < 0.05 and fit[1] < 5:
        # the mistake is named (too few figures), never how far the answer is from the model's
        return _wrong(f"{name} nearly matches the model's frequency response, but not within the "
                      f"{100 * MAGNITUDE_TOLERANCE:g} % and {PHASE_TOLERANCE:g}° needed: use more significant figures "
                      "(or the exact constants).", "precision")
    return _wrong(f"{name} does not match the model's frequency response.", "wrong")


#: Damping terms a derivation can drop whole: (constant set to nothing, hint, criterion).
_LEFT_OUT = (
    ("Ku", "{name} lacks the back-emf: the motor's induced voltage Ku ω1 brakes flywheel 1 like a damper, so its "
           "damping is c1 = Kv + Kt Ku / R, not Kv alone.", "back-emf missing"),
    ("Kv", "{name} lacks the bearings' viscous friction Kv (on both flywheels).", "friction missing"),
)


def _gain_factor(name, got, want, params):
    """A hint when the answer has the model's poles and zeros but another gain; None otherwise.

    The factor itself is not said (it would give the answer away), only a constant it equals: a
    division by R left out is the commonest.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = got / want
    if not np.all(np.isfinite(ratio)):
        return None
    k = float(np.median(np.abs(ratio)))
    if abs(k - 1) <= 0.05:  # within the precision hint's band: digits, not a factor
        return None
    if not (np.abs(np.abs(ratio) / k - 1).max() <= MAGNITUDE_TOLERANCE
            and np.degrees(np.abs(np.angle(ratio))).max() <= PHASE_TOLERANCE):
        return None
    named = [("R", params.R), ("Kt / R", params.Kt / params.R), ("Kt", params.Kt), ("Ku", params.Ku), ("J", params.J),
             ("f", params.f), ("T1", params.T1)]  # the likeliest first; some are equal at the nominal constants
    for times, template in ((True, "{name} has the model's poles and zeros, but its gain is the model's times {c}: a "
                                   "division by {c} is missing, or a factor {c} too many"),
                            (False, "{name} has the model's poles and zeros, but its gain is the model's divided by "
                                    "{c}: a factor {c} is missing, or a division by {c} too many")):
        equal = [label for label, value in named
                 if math.isclose(k, value if times else 1 / value, rel_tol=MAGNITUDE_TOLERANCE)]
        if equal:
            also = f" ({equal[0]} equals {' and '.join(equal[1:])} at these constants)" if len(equal) > 1 else ""
            return template.format(name=name, c=equal[0]) + also + "."
    return (f"{name} has the model's poles and zeros, but not its gain: look at the constants in front (the motor's "
            "Kt / R for G, Kt for Gz).")


def _coefficient_diagnosis(name, data, num, den):
    """A hint when a polynomial answer matches the model's coefficients but one or two (a term left out).

    None when the answer is not in polynomial form, has another structure, or differs in every
    coefficient alike (then the precision hint says more).
    """
    if data.get("form") == "ss":
        return None
    got_num, got_den = (np.trim_zeros(np.asarray(data.get(k), dtype=float), "f") for k in ("num", "den"))
    want_num, want_den = (np.trim_zeros(np.asarray(c, dtype=float), "f") for c in (num, den))
    if got_num.size != want_num.size or got_den.size != want_den.size or not got_den.size or got_den[0] == 0:
        return None
    scale = want_den[0] / got_den[0]
    off, worst_fine = [], 0.0
    for which, got_c, want_c in (("numerator", got_num * scale, want_num), ("denominator", got_den * scale, want_den)):
        degree = want_c.size - 1
        for k, (g, w) in enumerate(zip(got_c, want_c)):
            error = abs(g / w - 1) if w != 0 else (math.inf if g != 0 else 0.0)
            if error > 0.01:
                power = degree - k
                off.append((f"the {'constant' if power == 0 else 's' if power == 1 else f's^{power}'} coefficient of "
                            f"the {which}", error))
            else:
                worst_fine = max(worst_fine, error)
    if not off or len(off) > 2 or worst_fine > 2e-3:
        return None
    listed = " and ".join(where if math.isfinite(error) else f"{where} (zero in the model, not in yours)"
                          for where, error in off)  # named, never how far off: that would give the coefficient
    return (f"{name} has the model's coefficients except {listed}: a term is missing or wrong there (look at each "
            "constant that enters it, e.g. the bearings' viscous friction Kv, or the damping of the zeros).")


def _judge_tf_function(name, data, context):
    from ...params import ShaftParams

    bad = _unreadable(name, data)
    if bad:
        return bad
    cases = data.get("cases") if data.get("type") == "tf_function" else None
    if not isinstance(cases, list) or len(cases) != len(PARAMETER_SETS):
        return _wrong(f"{name} must be a function of the constants that returns (G, Gz).", "form")
    for changes, case in zip(PARAMETER_SETS, cases):
        where = ("at the nominal constants" if not changes else
                 "for " + ", ".join(f"{k} = {v:g}" for k, v in changes.items()) + " (the other constants nominal)")
        if "delegated" in case:
            return _wrong(f"{name} calls {case['delegated']}: the question asks for your own formula for G and Gz in "
                          "the constants (p.J, p.R, ...) as transfer functions, so a function that hands the work to "
                          "the pack's model, builds the state-space model from its matrices or converts one to a "
                          "transfer function earns no points (control.ss of your own G and Gz is fine).", "delegates")
        if "error" in case:
            return _wrong(f"{name} raised {quoted(case['error'])} {where}.", "raises")
        if "returns" in case:
            return _wrong(f"{name} returns {printable(str(case['returns']))[:60]} {where}: it must return both transfer "
                          "functions, return G, Gz.", "returns one")
        params = replace(ShaftParams(), **changes)
        for part in ("G", "Gz"):
            verdict = _judge_tf(part, case.get(part), Context(params, context.spec), part)
            if not verdict.correct:
                criterion = "derivation" if changes else verdict.criterion
                hint = (f" It is right at the nominal constants, so look at how {', '.join(changes)} enter "
                        "your formulas." if changes and all(_judge_tf(p, cases[0].get(p), Context(), p).correct
                                                           for p in ("G", "Gz")) else "")
                return _wrong(f"{name}: {verdict.message[:-1]} {where}.{hint}", criterion)
    return _right(f"{name} is right: G and Gz follow the model at the nominal constants and at "
                  f"{len(PARAMETER_SETS) - 1} other sets of constants.")


# ---------------------------------------------------------------------------- numbers and roots

def _unit(x):
    """One unit in the third significant figure of ``x``."""
    return 10.0 ** (math.floor(math.log10(abs(x))) - 2)


def _part_close(got, want, scale):
    """A real or imaginary part at three significant figures; a part that is zero is held to the root's size."""
    tolerance = _unit(want) if abs(want) > 1e-6 * scale else _unit(scale)
    return abs(got - want) <= tolerance * (1 + 1e-9)


def same_figures(got, want):
    """Whether two numbers are one at the pack's precision: three significant figures.

    Examples
    --------
    >>> same_figures(0.2563, 0.256323), same_figures(2.115, 2.11504), same_figures(0.257, 0.2553)
    (True, True, False)
    """
    if isinstance(got, bool) or isinstance(want, bool) or not all(isinstance(v, (int, float)) for v in (got, want)):
        return False
    if not (math.isfinite(got) and math.isfinite(want)):
        return False
    return got == want or (want != 0 and _part_close(got, want, abs(want)))


def _root_close(got, want):
    scale = abs(want)
    if scale == 0:
        return abs(got) <= 1e-9
    return _part_close(got.real, want.real, scale) and _part_close(got.imag, want.imag, scale)


def _pairs(got, want):
    """Each root of ``got`` with the root of ``want`` it stands for (unordered sets: the closest assignment)."""
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(got[:, None] - want[None, :]) / np.maximum(np.abs(want[None, :]), 1e-12)
    rows, cols = linear_sum_assignment(cost)
    return [(got[i], want[j]) for i, j in zip(rows, cols)]


def _match_roots(got, want):
    """Whether ``got`` and ``want`` are the same set of roots at three significant figures."""
    return got.size == want.size and all(_root_close(g, w) for g, w in _pairs(got, want))


def _near(got, want, share=0.02):
    """Whether ``got`` is ``want`` to within ``share`` (a near miss, for the hint)."""
    return got.size == want.size != 0 and all(abs(g - w) <= share * max(abs(w), 1.0) for g, w in _pairs(got, want))


#: A root this many times larger than the largest of the model's (or than 1 rad/s) is round-off of a conversion:
#: the fastest time constant of the rig is the measurement filter's, tens of ms.
ROUND_OFF_ROOT = 1e3


def _roots_reference(answer_name, reference, params):
    from ...model import poles, state_space, zeros

    G, Gz = _transfer_functions(params)
    return np.asarray({"poles": lambda: poles(G), "eigenvalues": lambda: poles(state_space(params)),
                       "zeros_G": lambda: zeros(G), "zeros_Gz": lambda: zeros(Gz)}[reference](), dtype=complex)


def _judge_roots(name, data, context, reference):
    bad = _unreadable(name, data)
    if bad:
        return bad
    values = data.get("values") if data.get("type") == "roots" else None
    if not isinstance(values, list):
        return _wrong(f"{name} must be an array of numbers.", "form")
    got = np.array([complex(re, im) for re, im in values], dtype=complex)
    if not np.all(np.isfinite(got)):
        return _wrong(f"{name} holds NaN or inf.", "NaN")
    want = _roots_reference(name, reference, context.params)
    plural = f"{got.size} value{'s' if got.size != 1 else ''}"
    if _match_roots(got, want):
        return _right(f"{name} is right ({plural}).")
    if data.get("pairs") and np.all(got.imag == 0):  # an (n, 2) table of real numbers: (re, im) per row
        as_pairs = got.real.reshape(-1, 2) @ np.array([1.0, 1.0j])
        if _match_roots(as_pairs, want):
            return _right(f"{name} is right, read as {as_pairs.size} (re, im) pairs.", notes=(
                f"{name} was given as a table of real and imaginary parts; complex numbers (-1+2j, what "
                "np.linalg.eigvals and control's poles() return) need no reading.",))
    paired = np.append(got, np.conj(got[got.imag != 0]))
    if got.size < want.size and paired.size == want.size and _match_roots(paired, want):
        return _wrong(f"{name} lists each complex pair once ({plural}): the roots of a real polynomial come in "
                      "conjugate pairs, a ± jb, and both belong in the list.", "pair listed once")
    huge = np.abs(got) > ROUND_OFF_ROOT * max(1.0, float(np.abs(want).max(initial=0.0)))
    if np.any(huge) and _match_roots(got[~huge], want):
        return _wrong(f"{name} holds {np.count_nonzero(huge)} value{'s' if np.count_nonzero(huge) > 1 else ''} of "
                      f"size {np.abs(got[huge]).min():.0e} or more that no part of this rig has: round-off of a "
                      "state-space model converted to a transfer function (a leading numerator coefficient such as "
                      "1e-14 that is really 0). Take the transmission zeros of the state-space model itself "
                      "(sys[0, 0].zeros() for G, sys[0, 1].zeros() for Gz), or the roots of a numerator without such "
                      "coefficients.", "round-off")
    diagnoses = [
        (-got, f"{name} has the right values with the opposite sign: a pole or zero p is a root, s = p.", "sign"),
        (got * 2 * np.pi, f"{name} is off by a factor 2π: rad/s are asked, not Hz.", "Hz for rad/s"),
        (got / (2 * np.pi), f"{name} is off by a factor 2π: rad/s are asked.", "Hz for rad/s"),
        (np.conj(got), f"{name} has the imaginary parts' signs mixed up.", "sign"),
    ]
    for candidate, message, criterion in diagnoses:
        if _match_roots(candidate, want):
            return _wrong(message, criterion)
    other = _other_inertia(context.params)
    if _match_roots(got, _roots_reference(name, reference, other)):
        return _wrong(f"{name} holds the values for {_inertia_text(other.J)}; this notebook runs with "
                      f"{_inertia_text(context.params.J)}.", "J")
    filter_pole = -1.0 / context.params.T1
    if got.size + 1 == want.size and _match_roots(np.append(got, filter_pole), want):
        return _wrong(f"{name} lacks the pole of the measurement low-pass.", "filter pole missing")
    if got.size != want.size:
        return _wrong(f"{name} is not right ({plural}; the model has another number).", "count")
    if np.any(want.real != 0) and np.all(got.real == 0) and _match_roots(got, want.imag * 1j):
        return _wrong(f"{name} has the right imaginary parts but no real parts: the damping (the real part of each "
                      "pair) was dropped.", "damping dropped")
    if _near(got, want):
        return _wrong(f"{name} is close but not within three significant figures in every part (real and "
                      "imaginary) of every value: use more digits.", "precision")
    return _wrong(f"{name} is not right ({plural}, the right number).", "wrong")


def _number(name, data):
    bad = _unreadable(name, data)
    if bad:
        return None, bad
    value = data.get("value") if data.get("type") == "number" else None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None, _wrong(f"{name} must be a number.", "form")
    if not math.isfinite(value):
        return None, _wrong(f"{name} is {value!r}: a finite number is asked.", "NaN")
    return float(value), None


def _whole_number_reference(reference, params):
    """The relative degree of G or Gz, computed from the model: no answer is written into the pack's files."""
    from ...model import relative_degree

    G, Gz = _transfer_functions(params)
    return relative_degree({"G": G, "Gz": Gz}[reference])


def _judge_whole_number(name, data, want):
    value, bad = _number(name, data)
    if bad:
        return bad
    if value == want:  # by meaning: 4.0 is as good as 4
        return _right(f"{name} is right.")
    if same_figures(value, float(want)):  # 1.9999999 from a computed slope: the pack's precision, 3 figures
        return _right(f"{name} is right ({value:.3g} at three significant figures).")
    return _wrong(f"{name} = {value:g} is not right.", "wrong")


# ---------------------------------------------------------------------------- the PI design

def _judge_design(name, data, others, context):
    from ...pi import PI, check_design

    Kp, bad = _number("Kp", data)
    if bad:
        return bad
    Ki, bad = _number("Ki", others.get("Ki"))
    if bad:
        return bad if others.get("Ki") is not None else _wrong(
            "Ki is not defined: Kp and Ki are judged together (check(7, Kp=Kp, Ki=Ki)).", "missing")
    try:
        design = PI(Kp, Ki)
    except (TypeError, ValueError) as exc:
        if Kp > 0 and Ki < 0:
            return _wrong(f"Kp and Ki are not a valid PI: {exc}. A negative Ki is the tangent of more than 90°: the "
                          "phase the PI takes away at the crossover, 180° + ∠G(j wc) - pm, must lie between 0 and 90° "
                          "(check that every angle in it is in degrees, pm included).", "negative Ki")
        return _wrong(f"Kp and Ki are not a valid PI: {exc}.", "invalid gains")
    report = check_design(design, context.params, context.spec)  # its grade is the one verdict everywhere
    criterion = {"full": "", "half": "no integral action" if Ki == 0 else "slow design"}.get(
        report.grade, next((c.name for c in report.criteria if not c.passed), "fails"))
    if report.grade != "full":
        named = _design_form(Kp, Ki, report, context)
        if named is not None:
            return Verdict(False, f"{report.verdict} {named[0]}", report.share, named[1])
    return Verdict(report.grade == "full", report.verdict, report.share, criterion)


def _design_form(Kp, Ki, report, context):
    """(what the student most likely wrote instead, criterion) for a design short of full points, or None.

    The pack's PI is ``Gr(s) = Kp (1 + Ki/s)``: Ki is the inverse of the integral time. Written as the integral
    time Ti, or as the parallel form's integral gain ``Kp Ki``, a full-points design loses its points; one
    designed for a phase margin given in radians has a margin of a degree or two.
    """
    from ...pi import PI, check_design

    achieved = report.margins.phase_margins
    if not report.passed and achieved.size and 0 < float(achieved.min()) <= math.pi:
        return (f"A phase margin of {float(achieved.min()):.2g}° looks like one meant in radians: phase margins "
                "(pm, DesignSpec, the design procedure) are in degrees.", "phase margin in radians")
    forms = []
    if Ki > 0:
        forms.append((1.0 / Ki, "Ki looks like the integral time Ti (in s): the pack's PI is Kp (1 + Ki/s), so "
                                "Ki = 1/Ti.", "Ti for Ki"))
        forms.append((Ki / Kp, "Ki looks like the integral gain of the parallel form Kp + Ki'/s: the pack's PI is "
                               "Kp (1 + Ki/s), so its Ki is Ki'/Kp.", "parallel form"))
    for other, message, criterion in forms:
        try:
            if check_design(PI(Kp, other), context.params, context.spec).grade == "full":
                return message, criterion
        except (TypeError, ValueError):
            continue
    return None


# ---------------------------------------------------------------------------- recordings

#: The defining input of each profile (the one whose first change gives the hold time).
_PROFILE_INPUTS = {"input_steps": ("u", "z", "u"), "disturbance_steps": ("u", "z", "z"),
                   "reference_steps": ("r", "z", "r"), "closed_loop_disturbance": ("r", "z", "z")}
_DEFAULT_HOLD = {"input_steps": 8.0, "disturbance_steps": 8.0, "reference_steps": 4.0, "closed_loop_disturbance": 3.0}


def _recognise_profile(columns, Ts):
    """(profile name, hold time) of the recorded inputs, or (None, None)."""
    from ...profiles import profile

    for name, (first, second, defining) in _PROFILE_INPUTS.items():
        signal = columns[defining]
        if not np.all(np.isfinite(signal)):
            continue
        changes = np.flatnonzero(np.diff(signal) != 0)
        if changes.size == 0:
            continue
        hold = (changes[0] + 1) * Ts
        try:
            a, b = profile(name, Ts=Ts, hold=hold)
        except ValueError:
            continue
        if a.size == columns[first].size and np.array_equal(a, columns[first]) and np.array_equal(b, columns[second]):
            return name, hold
    return None, None


def _replay(kind, columns, metadata, context, params=None):
    """The speeds the named plant gives for the recorded inputs (open loop), or None.

    ``params``: the simulator's constants, if not the context's.
    """
    from ...experiment import run_open_loop
    from ...plant import LinearPlant, VirtualLab

    context.charge()
    if kind == "simulator":
        plant = LinearPlant(context.params if params is None else params)
    else:
        seed = metadata.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            return None
        plant = VirtualLab(seed=seed)
    try:
        return run_open_loop(plant, columns["u"], columns["z"]).y
    except ValueError:
        return None


def _same(a, b):
    return a is not None and np.allclose(a, b, rtol=0, atol=1e-9 * max(1.0, float(np.abs(b).max())))


def _pi_commands(columns, metadata, context):
    """The digital PI's commands for the recorded r and y, with the gains the recording names, or None."""
    from ...pi import DiscretePI

    context.charge()
    try:
        controller = DiscretePI(metadata["Kp"], metadata["Ki"], metadata.get("Ts", 1e-3),
                                metadata.get("u_max", 18.0), metadata.get("anti_windup", True))
    except (KeyError, TypeError, ValueError):
        return None
    step, commands = controller.step, []
    r, y = columns["r"].tolist(), columns["y"].tolist()
    for start in range(0, len(r), 20_000):  # stoppable at the budget, however long the recording
        context.charge()
        commands += [step(a, b) for a, b in zip(r[start:start + 20_000], y[start:start + 20_000])]
    return np.array(commands)


#: The integrator updates of discretisations other than Tustin's, as students write them: I += Ki Ts times
#: the previous error (forward Euler) or the present one (backward Euler).
_EULER_RULES = {"forward-Euler": lambda e, e_previous: e_previous, "backward-Euler": lambda e, e_previous: e}


def _other_discretisation(columns, metadata, context):
    """The name of the Euler rule whose PI gives the recorded commands (with or without the clamp), or ""."""
    try:
        Kp, Ki = float(metadata["Kp"]), float(metadata["Ki"])
        Ts, u_max = float(metadata.get("Ts", 1e-3)), float(metadata.get("u_max", 18.0))
    except (KeyError, TypeError, ValueError):
        return ""
    r, y, recorded = columns["r"].tolist(), columns["y"].tolist(), columns["u"]
    for rule, error_of in _EULER_RULES.items():
        for anti_windup in (True, False):
            context.charge()
            integral, e_previous, commands = 0.0, 0.0, []
            for a, b in zip(r, y):
                e = a - b
                candidate = integral + Ki * Ts * error_of(e, e_previous)
                u = Kp * (e + candidate)
                if abs(u) > u_max:
                    if anti_windup and e * u > 0:
                        candidate = integral
                    u = math.copysign(u_max, u)
                integral, e_previous = candidate, e
                commands.append(u)
            if _same(np.array(commands), recorded):
                return rule
    return ""


def _decode_recording(name, data):
    from ...recording import COLUMNS

    bad = _unreadable(name, data)
    if bad:
        return None, None, bad
    if data.get("type") != "recording" or not isinstance(data.get("columns"), dict):
        return None, None, _wrong(f"{name} must be a Recording.", "form")
    try:  # each column's declared length is checked before a byte of it is decompressed
        columns = {c: unpack_array(data["columns"][c], limit=RECORDING_SAMPLES) for c in COLUMNS}
    except (KeyError, ValueError) as exc:
        return None, None, _wrong(f"{name} could not be read ({exc}; the profiles at their default hold need at most "
                                  f"{_longest_profile()} samples).", "form")
    sizes = {c: v.size for c, v in columns.items()}
    if len(set(sizes.values())) != 1 or sizes["t"] < 2:
        return None, None, _wrong(f"{name} has columns of different lengths or fewer than two samples.", "form")
    if not all(np.all(np.isfinite(columns[c])) for c in ("t", "u", "z", "y")):
        return None, None, _wrong(f"{name} holds NaN or inf.", "NaN")
    metadata = data.get("metadata") if isinstance(data.get("metadata"), dict) else {}
    return columns, metadata, None


def _judge_recording(name, data, context, profile, plant, closed):
    columns, metadata, bad = _decode_recording(name, data)
    if bad:
        return bad
    Ts = float(columns["t"][1] - columns["t"][0])
    if not math.isclose(Ts, 1e-3, rel_tol=1e-6):
        return _wrong(f"{name} is sampled at {Ts * 1e3:g} ms; the plants run at 1 ms.", "form")
    recorded_closed = not np.all(np.isnan(columns["r"]))
    if recorded_closed != closed:
        return _wrong(f"{name} is a{' closed' if recorded_closed else 'n open'}-loop recording; the task asks for "
                      f"a{' closed' if closed else 'n open'}-loop one.", "loop")
    found, hold = _recognise_profile(columns, Ts)
    if found is None:
        return _wrong(f"{name} does not hold the inputs of the {profile} profile (its levels in order, each held "
                      "equally long, to the end).", "profile")
    if found != profile:
        return _wrong(f"{name} is a recording of the {found} profile; the task asks for {profile}.", "profile")
    if hold < 0.5 * _DEFAULT_HOLD[profile] - 1e-9:
        return _wrong(f"{name} holds each level for {hold:g} s: too short for the responses to settle (at least "
                      f"{0.5 * _DEFAULT_HOLD[profile]:g} s).", "hold")
    claimed = metadata.get("plant")
    y = columns["y"]
    simulated = _replay("simulator", columns, metadata, context)
    notes = []
    if plant == "simulator":
        if not _same(simulated, y):
            if _same(_replay("virtual rig", columns, metadata, context), y):
                return _wrong(f"{name} was recorded on the virtual rig; the task asks for the simulator.", "plant")
            J = metadata.get("J")
            if isinstance(J, float) and J > 0 and not math.isclose(J, context.params.J) and _same(
                    _replay("simulator", columns, metadata, context, replace(context.params, J=J)), y):
                return _wrong(f"{name} was simulated with {_inertia_text(J)}; this notebook runs with "
                              f"{_inertia_text(context.params.J)}.", "J")
            return _wrong(f"{name} is not the simulator's response to its own inputs: replayed on the simulator, the "
                          "speeds differ.", "not genuine")
    else:
        if _same(simulated, y):
            return _wrong(f"{name} holds the simulator's speeds (whatever its metadata says); the task asks for the "
                          "rig.", "relabelled")
        if claimed == "virtual rig":  # the label exactly: "virtual rig " is another plant's
            if not _same(_replay("virtual rig", columns, metadata, context), y):
                return _wrong(f"{name} is not the virtual rig's response to its own inputs (replayed with seed "
                              f"{metadata.get('seed', 0)}, the speeds differ).", "not genuine")
        elif claimed == "simulator":
            return _wrong(f"{name} says it was made on the simulator; the task asks for the rig.", "plant")
        else:
            real = _judge_real_rig(name, claimed, simulated, y, context)
            if real is not None:
                return real
            notes.append(f"{name} was recorded on {quoted(claimed, 60)}, which the grader cannot replay: it was "
                         f"accepted as plausible (within {100 * REAL_RIG_TOLERANCE:g} % of the model's prediction for its inputs), "
                         "not verified by replay.")
    unverified = bool(notes)
    if closed:
        commands = _pi_commands(columns, metadata, context)
        if commands is None:
            return _wrong(f"{name} does not say which PI ran (its metadata has no Kp and Ki): run it with "
                          "run_closed_loop and the digital PI.", "controller")
        if not _same(commands, columns["u"]):
            rule = _other_discretisation(columns, metadata, context)
            if rule:
                return _wrong(f"{name}'s voltages are the commands of a {rule} PI (Kp = {metadata['Kp']:g}, "
                              f"Ki = {metadata['Ki']:g}); the task runs the Tustin (trapezoidal) PI the control unit "
                              "runs: controller.discrete(), or DiscretePI.", "not Tustin")
            return _wrong(f"{name}'s voltages are not the commands of the digital PI (Kp = {metadata['Kp']:g}, "
                          f"Ki = {metadata['Ki']:g}) for its reference and speeds.", "not genuine")
        if plant != "simulator":
            verdict = _judge_design_on_rig(name, columns, metadata, context, profile)
            if verdict is not None:
                return replace(verdict, notes=tuple(notes) + verdict.notes, unverified=unverified)
    where = "the simulator" if plant == "simulator" else ("the virtual rig" if claimed == "virtual rig" else
                                                           quoted(claimed, 60))
    return replace(_right(f"{name} is a recording of the {profile} profile on {where}"
                          + (", with your design and the digital PI" if closed else "") + ".", notes=notes),
                   unverified=unverified)


#: How far a real rig's recording may lie from the model's prediction for its inputs (RMS of the speed
#: difference / RMS of the predicted speed) to count as plausible; the virtual rig, which the model does not
#: know exactly either, lies within 3 % (input steps) to 17 % (load steps at standstill).
REAL_RIG_TOLERANCE = 0.3


def _judge_real_rig(name, claimed, predicted, y, context):
    """None if a real rig's recording may count (allowed, and plausible); else the verdict that says why not."""
    if not context.allow_real_rig:
        return _wrong(f"{name} says it was recorded on {quoted(claimed, 60)}, which the grader cannot replay; a "
                      "real rig's recordings count only where the instructor allows them for the class (flexlab grade "
                      "--allow-real-rig). Record the virtual rig.", "not verified")
    if predicted is None:
        return _wrong(f"{name} could not be compared with the model's prediction for its inputs.", "not verified")
    scale = float(np.sqrt(np.mean(predicted**2)))
    mismatch = float(np.sqrt(np.mean((y - predicted) ** 2))) / scale if scale > 0 else math.inf
    if not mismatch <= REAL_RIG_TOLERANCE:
        return _wrong(f"{name} is not plausible as a recording of this rig: its speeds differ from the model's "
                      f"prediction for the same inputs by {100 * mismatch:.0f} % (RMS; a real rig lies within "
                      f"{100 * REAL_RIG_TOLERANCE:g} %).", "implausible")
    return None


def _judge_design_on_rig(name, columns, metadata, context, profile):
    """None if a closed-loop rig recording is of the student's design and meets the specification on the rig."""
    from ...pi import check_on_rig
    from ...recording import Recording

    design = context.design
    if design is None:
        return _wrong(f"{name} cannot be matched with your task-7 design: run notebook 07 to its last cell (it saves "
                      "Kp and Ki in the results file), or name Kp and Ki in this notebook.", "no design")
    Kp, Ki = metadata.get("Kp"), metadata.get("Ki")
    if not all(same_figures(v, w) for v, w in ((Kp, design[0]), (Ki, design[1]))):  # as notebook 07 prints it
        return _wrong(f"{name} was run with Kp = {Kp:g}, Ki = {Ki:g}: not your task-7 design (the one in your results "
                      "file, or named in this notebook). Task 10 verifies your own controller.", "another design")
    spec = context.spec
    if metadata.get("anti_windup", True) is not True or not math.isclose(float(metadata.get("u_max", spec.u_max)),
                                                                         spec.u_max):
        return _wrong(f"{name} ran the PI without the pack's anti-windup and ±{spec.u_max:g} V clamp "
                      "(use controller.discrete()).", "anti-windup")
    recording = Recording(columns["t"], columns["r"], columns["u"], columns["z"], columns["y"], {})
    criteria = check_on_rig(recording, profile, spec)
    missed = [c for c in criteria if not c.passed]
    if not missed:
        return None
    share = 1 - len(missed) / len(criteria)
    return Verdict(False, f"{name} is your design on the rig, but it misses the specification there: "
                          + "; ".join(f"{c.name} ({c.reason})" for c in missed) + ".", share, "response on the rig")


# ---------------------------------------------------------------------------- the frequency response

@lru_cache(maxsize=8)
def _rig_features():
    from ...model import antiresonance_frequency, resonance_frequency
    from ...plant import VirtualLab

    rig = VirtualLab().linear_model()[0, 0]
    return antiresonance_frequency(rig), resonance_frequency(rig)


def _beyond_bounds(requested, settings):
    """What in a measurement's claimed settings exceeds :data:`REPLAY_BOUNDS`, in words ("" if nothing)."""
    bounds = REPLAY_BOUNDS
    if requested.size > bounds["frequencies"]:
        return f"it has {requested.size} frequencies (at most {bounds['frequencies']})"
    for key in ("settle_time", "max_settle", "min_duration", "min_periods"):
        value = settings.get(key)
        if value is not None and value > bounds[key]:
            return f"its {key} is {value:g} (at most {bounds[key]:g})"
    if np.any(requested <= 0):
        return ""  # the measurement itself refuses these, with its own message
    windows = np.maximum(settings["min_periods"], np.ceil(settings["min_duration"] * requested / (2 * np.pi)))
    wait = settings["settle_time"] if settings["settle_time"] is not None else settings["max_settle"]
    rig_time = float(np.sum(wait + 2 * windows * 2 * np.pi / requested))
    if rig_time > bounds["rig_time"]:
        return f"its settings ask for up to {rig_time / 60:.0f} min of rig time (at most {bounds['rig_time'] / 60:g} min)"
    return ""


def _sweep_arrays(data):
    """(omega, requested, response) of a frequency response's JSON form; KeyError, TypeError or ValueError if unreadable."""
    return (np.asarray(data["omega"], dtype=float).reshape(-1), np.asarray(data["requested"], dtype=float).reshape(-1),
            np.array([complex(re, im) for re, im in data["response"]], dtype=complex))


def _judge_frequency_response(name, data, context):
    from ...frequency import FrequencyResponse, measure_frequency_response, replay_settings
    from ...plant import LinearPlant, VirtualLab

    bad = _unreadable(name, data)
    if bad:
        return bad
    if data.get("type") != "frequency_response":
        return _wrong(f"{name} must be a FrequencyResponse.", "form")
    try:
        omega, requested, response = _sweep_arrays(data)
    except (KeyError, TypeError, ValueError):
        return _wrong(f"{name} could not be read: it needs frequencies and complex responses.", "form")
    if omega.size != response.size or omega.size == 0:
        return _wrong(f"{name} has {omega.size} frequencies and {response.size} responses.", "form")
    if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(response))):
        return _wrong(f"{name} holds NaN or inf.", "NaN")
    if data.get("input") != "u":
        return _wrong(f"{name} is a response to the load current z; G (from the voltage u) is asked.", "inputs swapped")
    metadata = data.get("metadata") if isinstance(data.get("metadata"), dict) else {}
    settings = replay_settings(metadata)
    if settings is None:
        return _wrong(f"{name} does not say how it was measured: use measure_frequency_response.", "form")
    if abs(settings["offset"]) <= abs(settings["amplitude"]):
        return _wrong(f"{name} was measured around {settings['offset']:g} V with an amplitude of "
                      f"{settings['amplitude']:g} V: the drive voltage passes through 0 V, where the shaft stops and "
                      "stiction distorts the response. The manual measures around a constant offset that keeps the "
                      "shaft turning (the default offset, 6 V).", "through standstill")
    beyond = _beyond_bounds(requested, settings)
    if beyond:
        return _wrong(f"{name} could not be verified: {beyond}, more than the grader re-measures "
                      "(measure with the default settings).", "not verified")
    seed = metadata.get("seed", 0)
    if metadata.get("plant") == "virtual rig" and isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
        again = measure_frequency_response(_BudgetedPlant(VirtualLab(seed=seed), context), requested, progress=False,
                                           **settings)
        if not (np.array_equal(again.omega, omega) and np.allclose(again.response, response, rtol=1e-9, atol=0)):
            return _wrong(f"{name} is not what the virtual rig gives at these frequencies (measured again, it differs).",
                          "not genuine")
    else:
        again = measure_frequency_response(_BudgetedPlant(LinearPlant(context.params), context), requested,
                                           progress=False, **settings)
        if np.allclose(again.response, response, rtol=1e-9, atol=0):
            return _wrong(f"{name} was measured on the simulator; the task asks for the rig.", "plant")
        return _wrong(f"{name} was not measured on the virtual rig (its metadata names "
                      f"{quoted(metadata.get('plant'), 60)}).",
                      "plant")
    try:
        measured = FrequencyResponse(omega, response, 0.0, requested)
        w_ar, w_r = measured.antiresonance(), measured.resonance()
    except (ValueError, np.linalg.LinAlgError):
        w_ar = w_r = math.nan
    ar, r = _rig_features()
    near = np.count_nonzero((requested >= 4) & (requested <= 8))
    near_in_hz = np.count_nonzero((2 * np.pi * requested >= 4) & (2 * np.pi * requested <= 8))
    if not (abs(w_ar / ar - 1) < 0.03 and abs(w_r / r - 1) < 0.03) and near_in_hz >= max(5, 3 * near):
        return _wrong(f"{name} was measured at frequencies that look like Hz (dense around 4-8 rad/s only once "
                      "multiplied by 2π): measure_frequency_response takes rad/s, ω = 2π f.", "Hz for rad/s")
    if not (abs(w_ar / ar - 1) < 0.03 and abs(w_r / r - 1) < 0.03):
        return _wrong(f"{name} is a genuine measurement of the rig, but its frequencies are too sparse around "
                      "4-8 rad/s to show the antiresonance and the resonance.", "too few frequencies")
    return _right(f"{name} is a measurement of the virtual rig that shows its antiresonance and resonance.")


#: Task 12: fitted constants are right when they predict every measurement within this factor of the RMS error
#: of the pack's own fit of the same data (half the points when they still beat the nominal model threefold).
FIT_FACTOR = 1.5
#: The most recorded samples the grader fits (every step of a fit simulates them all): three times the default
#: profiles' 104 000.
FIT_SAMPLES = 300_000
#: The most samples a recording may hold to be replayed (checked before it is decompressed): about 17 minutes of
#: rig time, the longest of the kit's profiles (:func:`_longest_profile`) at fifteen times its default hold; a
#: few tens of MB for the grader, whatever the columns claim.
RECORDING_SAMPLES = 1_000_000


def _longest_profile():
    from ...profiles import PROFILES, profile

    return max(len(profile(name)[0]) for name in PROFILES)


def _decode_sweep(data):
    from ...frequency import FrequencyResponse

    if not isinstance(data, dict) or data.get("type") != "frequency_response":
        return None
    try:
        omega, requested, response = _sweep_arrays(data)
        return FrequencyResponse(omega, response, float(data.get("lab_time", 0.0)), requested, "u",
                                 data.get("metadata") if isinstance(data.get("metadata"), dict) else {})
    except (KeyError, TypeError, ValueError):
        return None


def _judge_fitted(name, data, others, context, data_names):
    """Fitted rig constants, judged by what they achieve on the student's own (verified) measurements."""
    from dataclasses import fields, replace

    from ...identification import fit_rig, prediction_errors, starting_point
    from ...params import LabParams
    from ...recording import Recording

    bad = _unreadable(name, data)
    if bad:
        return bad
    if data.get("type") != "constants" or not isinstance(data.get("values"), dict):
        return _wrong(f"{name} must be a LabParams (fit.lab) or a dict of the rig's constants.", "form")
    known = {f.name for f in fields(LabParams)}
    unknown = sorted(str(k) for k in data["values"] if k not in known)
    if unknown:
        return _wrong(f"{name} names {quoted(', '.join(unknown), 80)}: not constants of the rig (the fields of "
                      "LabParams).", "form")
    try:  # what the answer does not name stays where a fit starts: nominal values and guesses
        values = {k: int(v) if k == "encoder_counts" else float(v) for k, v in data["values"].items()}
        lab = replace(starting_point(), **values)
    except (TypeError, ValueError) as exc:
        return _wrong(f"{name} is not a valid set of constants ({exc}).", "form")
    sweep_name, recording_names = data_names
    sweep = _decode_sweep(others.get(sweep_name))
    recordings = []
    for other in recording_names:
        columns, metadata, problem = _decode_recording(other, others.get(other))
        if problem is None:
            recordings.append(Recording(columns["t"], columns["r"], columns["u"], columns["z"], columns["y"],
                                        dict(metadata)))
    if sweep is None or len(recordings) != len(recording_names):
        return _wrong(f"{name} is judged on the measurements it was fitted to: {sweep_name} and "
                      f"{' and '.join(recording_names)} must be defined.", "no data")
    samples = sum(len(r.t) for r in recordings)
    if samples > FIT_SAMPLES:
        return _wrong(f"{name} could not be verified: {' and '.join(recording_names)} hold {samples} samples, more "
                      f"than the grader fits ({FIT_SAMPLES}; record the profiles with their default hold).",
                      "not verified")
    pack = fit_rig(sweep, recordings)
    theirs, ours = prediction_errors(lab, sweep, recordings), prediction_errors(pack.lab, sweep, recordings)
    nominal = prediction_errors(context.params, sweep, recordings)
    shown = ", ".join(f"{k} {theirs[k]:.3g} (the pack's fit {ours[k]:.3g})" for k in theirs)
    worse = [k for k in theirs if not theirs[k] <= FIT_FACTOR * ours[k]]
    if not worse:
        return _right(f"{name} predicts your measurements as well as the pack's own fit of the same data (RMS errors: "
                      f"{shown}; at most {FIT_FACTOR:g}x).")

    def badness(candidate):  # how many times the pack's errors, summed over the measurements it misses
        errors = prediction_errors(candidate, sweep, recordings)
        return sum(errors[k] / ours[k] for k in worse)

    def with_the_packs(key):
        changed = {key: pack.values[key]}
        if key == "Mc":
            changed["Ms"] = max(lab.Ms, pack.values[key])
        if key == "Ms":
            changed["Mc"] = min(lab.Mc, pack.values[key])
        return replace(lab, **changed)

    # the mistake is, of the constants that really differ from what the data say (beyond three of the fit's
    # standard errors), the one whose value from the data would mend the most: once mended, it is not named again
    def differs(key):
        return abs(getattr(lab, key) - pack.values[key]) > 3 * max(pack.errors.get(key, 0.0), 1e-6 * abs(pack.values[key]))

    suspects = [k for k in pack.names if differs(k)] or list(pack.names)
    culprit = min(suspects, key=lambda k: badness(with_the_packs(k)))
    high = getattr(lab, culprit) > pack.values[culprit]
    misses = ", ".join(worse)
    said = (f"{name} predicts your measurements ({misses}) less well than the pack's own fit of the same data (at most "
            f"{FIT_FACTOR:g} times its errors). What mends it most is {culprit}: yours is "
            f"{'above' if high else 'below'} what the data say")
    if all(theirs[k] * 3 <= nominal[k] for k in theirs):
        return Verdict(False, said + " (still three times closer than the nominal model: half the points).", 0.5,
                       "fit")
    return _wrong(said + ".", "fit")


# ---------------------------------------------------------------------------- the policy, for the notebooks' given cells

def same_roots(a, b):
    """Whether two sets of roots agree as the checks compare them (three significant figures per part).

    A notebook's given cell compares with this, so that it never contradicts the check.

    Examples
    --------
    >>> same_roots([-50, -0.55], [-0.5504, -50.02]), same_roots([-50], [-51])
    (True, False)
    """
    got, want = (np.asarray(x, dtype=complex).reshape(-1) for x in (a, b))
    return bool(_match_roots(got, want))


def same_response(a, b):
    """Whether two SISO LTI systems (any form) agree as the checks compare them (0.5 %, 0.5° on the ray).

    Examples
    --------
    >>> import control
    >>> same_response(control.tf([2], [1, 1]), control.ss(-1, 1, 2.004, 0)), same_response(control.tf([2], [1, 1]), control.tf([2.1], [1, 1]))
    (True, False)
    """
    from .encoding import encode

    responses = []
    for value in (a, b):
        response, bad = _lti_response("the system", encode("tf", value))
        if bad:
            raise ValueError(bad.message)
        responses.append(response)
    return _close(_mismatch(*responses))


# ---------------------------------------------------------------------------- dispatch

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
        return _wrong(f"{name} is not defined.", "missing")
    if context.deadline is None:
        context = context.started()
    kind = KINDS.get(spec.kind)
    if kind is None or kind.judge is None:
        raise ValueError(f"unknown answer kind {spec.kind!r}; the kinds judged are "
                         f"{sorted(k for k, v in KINDS.items() if v.judge)}")
    try:
        return kind.judge(name, data, others, context, spec.reference)
    except OutOfTime:
        return _wrong(f"{name} could not be verified in the time allowed ({context.budget:g} s for a submission's "
                      "replays): it earns no points.", "not verified in time")
    except Exception as exc:  # a judge must never stop a batch: say what could not be checked
        return _wrong(f"{name} could not be checked ({type(exc).__name__}: {exc}).", "could not be checked")


@dataclass(frozen=True)
class Kind:
    """One kind of answer: the JSON form it is encoded in (:func:`flexlab.course.verdicts.encoding.encode`) and
    its judge, ``judge(name, data, others, context, reference) -> Verdict`` (None: judged with another answer)."""

    form: str
    judge: object = None


def _recording_kind(name, data, others, context, reference):
    profile, plant, closed = reference
    return _judge_recording(name, data, context, profile, plant, closed)


#: Every kind of answer, in one table: a new kind is a judge here (and, if it needs one, a new form in encoding).
KINDS = {
    "tf": Kind("tf", lambda name, data, others, context, reference: _judge_tf(name, data, context, reference)),
    "tf_function": Kind("tf_function", lambda name, data, others, context, reference: _judge_tf_function(
        name, data, context)),
    "roots": Kind("roots", lambda name, data, others, context, reference: _judge_roots(name, data, context,
                                                                                       reference)),
    "whole_number": Kind("number", lambda name, data, others, context, reference: _judge_whole_number(
        name, data, _whole_number_reference(reference, context.params))),
    "design": Kind("number", lambda name, data, others, context, reference: _judge_design(name, data, others,
                                                                                          context)),
    "companion": Kind("number"),  # Ki of a design, or the design a task-10 notebook names: judged with another
    "recording": Kind("recording", _recording_kind),
    "frequency_response": Kind("frequency_response", lambda name, data, others, context, reference:
                               _judge_frequency_response(name, data, context)),
    "fitted_constants": Kind("constants", _judge_fitted),
}
