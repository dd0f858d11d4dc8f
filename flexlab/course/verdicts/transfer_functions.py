"""Transfer functions (``tf``) and task 1's function of the constants (``tf_function``): their forms and judges.

A transfer function in any LTI form is compared by its frequency response along a ray just off the imaginary
axis (:data:`.policy.EXTRA_DAMPING`), within :data:`.policy.MAGNITUDE_TOLERANCE` and
:data:`.policy.PHASE_TOLERANCE`; a miss is told the mistake it shows (sign, inputs, filter, inertia, Hz, a
term or a gain) where one is recognisable.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..text import printable, quoted
from .delegation import refusing_delegation
from .encoding import describe, error
from .policy import BAND, EXTRA_DAMPING, MAGNITUDE_TOLERANCE, MAX_STATES, PARAMETER_SETS, PHASE_TOLERANCE
from .references import inertia_text, model_transfer_functions, other_inertia
from .verdict import Context, right, unreadable, wrong

__all__ = ["encode_lti", "encode_tf_function", "lti_response", "mismatch", "response_close", "judge_tf",
           "judge_tf_function", "same_response"]


# ---------------------------------------------------------------------------- forms

def _real_list(values):
    return [float(v) for v in np.real_if_close(np.asarray(values, dtype=complex), tol=1e6).real.reshape(-1)]


def encode_lti(value):
    import control

    if isinstance(value, control.FrequencyResponseData):
        return error("is frequency-response data, not a transfer function: use control.tf, control.ss or control.zpk")
    if not isinstance(value, control.LTI):
        return error(f"must be a transfer function (control.tf, control.ss or control.zpk), got {describe(value)}")
    if value.ninputs != 1 or value.noutputs != 1:
        return {"type": "mimo", "inputs": int(value.ninputs), "outputs": int(value.noutputs)}
    dt = value.dt
    dt = 0.0 if dt in (0, None) else (float("nan") if dt is True else float(dt))
    if isinstance(value, control.StateSpace):
        # the matrices themselves: any realisation (companion, modal, balanced, a similarity transform, a
        # non-minimal one) is judged by the response they give, with no conversion that could misread it
        if value.nstates > MAX_STATES:
            return error(f"has {value.nstates} states; a model of this lab has 4 or 5 (at most {MAX_STATES} are judged)")
        matrices = {k: np.asarray(getattr(value, k), dtype=float) for k in ("A", "B", "C", "D")}
        return {"type": "lti", "form": "ss", **{k: m.tolist() for k, m in matrices.items()}, "dt": dt}
    if not isinstance(value, control.TransferFunction):
        return error(f"is a {type(value).__name__}, not a transfer function")
    num, den = value.num[0][0], value.den[0][0]
    if np.iscomplexobj(num) and np.abs(np.imag(num)).max() > 0 or np.iscomplexobj(den) and np.abs(np.imag(den)).max() > 0:
        return error("has complex coefficients")
    return {"type": "lti", "num": _real_list(num), "den": _real_list(den), "dt": dt}


def encode_tf_function(value):
    from dataclasses import replace

    from ...params import ShaftParams

    if not callable(value):
        return error(f"must be a function of the constants (a ShaftParams) that returns G and Gz, got {describe(value)}")
    cases = []
    for changes in PARAMETER_SETS:
        params = replace(ShaftParams(), **changes)
        case = {"params": changes}
        seen = {"called": None}
        try:
            with refusing_delegation() as seen:
                result = value(params)
            if isinstance(result, dict):
                result = (result.get("G"), result.get("Gz"))
            if not isinstance(result, (tuple, list)) or len(result) != 2:
                case["returns"] = (f"one {type(result).__name__}" if not isinstance(result, (tuple, list))
                                   else f"{len(result)} values")
            else:
                G, Gz = result
        except Exception as exc:  # the student's function: whatever it raises becomes the verdict
            if not seen["called"]:
                case["error"] = f"{type(exc).__name__}: {exc}"[:300]
        if seen["called"]:  # the pack's own label, whatever the function did with the exception
            case["delegated"] = seen["called"]
        elif "error" not in case and "returns" not in case:
            case["G"], case["Gz"] = encode_lti(G), encode_lti(Gz)
        cases.append(case)
    return {"type": "tf_function", "cases": cases}


# ---------------------------------------------------------------------------- judges

_OMEGA = np.geomspace(*BAND, 400)
_RAY = 1j * _OMEGA * np.exp(-1j * EXTRA_DAMPING)


def _ray_response(num, den, scale=1.0):
    """num/den along the comparison ray, its frequency scaled by ``scale`` (2π: a model written in Hz)."""
    return np.polyval(num, scale * _RAY) / np.polyval(den, scale * _RAY)


@lru_cache(maxsize=64)
def _reference_responses(params):
    G, Gz = model_transfer_functions(params)
    return {name: _ray_response(tf.num[0][0], tf.den[0][0]) for name, tf in (("G", G), ("Gz", Gz))}


def mismatch(got, want):
    """(largest relative magnitude error, largest phase error in degrees) of two responses."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = got / want
    if not np.all(np.isfinite(ratio)):
        return math.inf, 180.0
    return float(np.abs(np.abs(ratio) - 1).max()), float(np.degrees(np.abs(np.angle(ratio))).max())


def response_close(mismatch):
    return mismatch[0] <= MAGNITUDE_TOLERANCE and mismatch[1] <= PHASE_TOLERANCE


def lti_response(name, data):
    """(response along the ray, None) or (None, Verdict) for an encoded LTI."""
    bad = unreadable(name, data)
    if bad:
        return None, bad
    if data.get("type") == "mimo":
        return None, wrong(f"{name} has {data['inputs']} inputs and {data['outputs']} outputs: a single-input "
                            "single-output transfer function is asked (sys[0, 0] is the one from u, sys[0, 1] the "
                            "one from z).", "not SISO")
    if data.get("type") != "lti":
        return None, wrong(f"{name} is not a transfer function.", "form")
    dt = np.asarray(data.get("dt"), dtype=float)
    if data.get("form") == "ss":
        return _state_space_response(name, data, dt)
    num, den = (np.asarray(data.get(k), dtype=float) for k in ("num", "den"))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        return None, wrong(f"{name} holds NaN or inf in its coefficients.", "NaN")
    discrete = _discrete(name, dt)
    if discrete:
        return None, discrete
    if not np.any(den):
        return None, wrong(f"{name} has a zero denominator.", "form")
    return _ray_response(num, den), None


def _discrete(name, dt):
    if dt.size == 1 and float(dt) == 0.0:
        return None
    what = "a discrete-time model" + (f" (dt = {float(dt):g} s)" if np.isfinite(dt).all() else "")
    return wrong(f"{name} is {what}: the continuous-time transfer function is asked.", "discretised")


def _state_space_response(name, data, dt):
    """C (sI - A)^-1 B + D along the ray, straight from the matrices (any realisation gives the same)."""
    try:
        A, B, C, D = (np.asarray(data[k], dtype=float) for k in ("A", "B", "C", "D"))
    except (KeyError, TypeError, ValueError):
        return None, wrong(f"{name} could not be read.", "form")
    n = A.shape[0] if A.ndim == 2 else -1
    if not (A.shape == (n, n) and B.shape == (n, 1) and C.shape == (1, n) and D.shape == (1, 1)) or n > MAX_STATES:
        return None, wrong(f"{name} is not a single-input single-output state-space model of at most "
                            f"{MAX_STATES} states.", "form")
    if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
        return None, wrong(f"{name} holds NaN or inf in its matrices.", "NaN")
    discrete = _discrete(name, dt)
    if discrete:
        return None, discrete
    if n == 0:
        return np.full(_RAY.shape, D[0, 0], dtype=complex), None
    pencils = _RAY[:, None, None] * np.eye(n) - A  # (points, n, n)
    try:
        x = np.linalg.solve(pencils, np.broadcast_to(B, (_RAY.size, n, 1)))
    except np.linalg.LinAlgError:
        return None, wrong(f"{name} has a pole on the comparison ray (a singular sI - A).", "form")
    return (C @ x)[:, 0, 0] + D[0, 0], None


def judge_tf(name, data, context, reference_name):
    """The verdict on one transfer function, with the hints that name a recognisable mistake."""
    got, bad = lti_response(name, data)
    if bad:
        return bad
    refs = _reference_responses(context.params)
    want = refs[reference_name]
    fit = mismatch(got, want)
    if response_close(fit):
        return right(f"{name} is right: its frequency response matches the model's.")
    other = "Gz" if reference_name == "G" else "G"
    T1 = context.params.T1
    diagnoses = [
        (mismatch(-got, want), f"{name} has the right magnitude but the opposite sign: check the sign of the input "
                                "where it acts.", "sign"),
        (mismatch(got, refs[other]), f"{name} is the response to the other input: {reference_name} goes from "
                                      f"{'u' if reference_name == 'G' else 'z'} to y.", "inputs swapped"),
        (mismatch(got / (T1 * _RAY + 1), want), f"{name} lacks the measurement low-pass 1/(T1 s + 1): y is the "
                                                 "filtered speed.", "filter pole missing"),
    ]
    other_params = other_inertia(context.params)
    diagnoses.append((mismatch(got, _reference_responses(other_params)[reference_name]),
                      f"{name} is the transfer function for {inertia_text(other_params.J)}; it is judged for "
                      f"{inertia_text(context.params.J)}.", "J"))
    for constant, message, criterion in _LEFT_OUT:  # the model with one damping term gone
        without = replace(context.params, **{constant: getattr(context.params, constant) * 1e-12})
        diagnoses.append((mismatch(got, _reference_responses(without)[reference_name]), message.format(name=name),
                          criterion))
    reference = model_transfer_functions(context.params)[0 if reference_name == "G" else 1]
    num, den = reference.num[0][0], reference.den[0][0]
    for factor in (2 * np.pi, 1 / (2 * np.pi)):  # s in Hz: G(2π s) or G(s / 2π)
        diagnoses.append((mismatch(got, _ray_response(num, den, factor)),
                          f"{name} has its frequency scaled by 2π: s is in rad/s, not Hz (ω = 2π f).", "Hz for rad/s"))
    for candidate, message, criterion in diagnoses:
        if response_close(candidate):
            return wrong(message, criterion)
    factor = _gain_factor(name, got, want, context.params)
    if factor:
        return wrong(factor, "gain factor")
    term = _coefficient_diagnosis(name, data, num, den)
    if term:
        return wrong(term, "a term missing")
    if fit[0] < 0.05 and fit[1] < 5:
        # the mistake is named (too few figures), never how far the answer is from the model's
        return wrong(f"{name} nearly matches the model's frequency response, but not within the "
                      f"{100 * MAGNITUDE_TOLERANCE:g} % and {PHASE_TOLERANCE:g}° needed: use more significant figures "
                      "(or the exact constants).", "precision")
    return wrong(f"{name} does not match the model's frequency response.", "wrong")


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


def judge_tf_function(name, data, context):
    from ...params import ShaftParams

    bad = unreadable(name, data)
    if bad:
        return bad
    cases = data.get("cases") if data.get("type") == "tf_function" else None
    if not isinstance(cases, list) or len(cases) != len(PARAMETER_SETS):
        return wrong(f"{name} must be a function of the constants that returns (G, Gz).", "form")
    for changes, case in zip(PARAMETER_SETS, cases):
        where = ("at the nominal constants" if not changes else
                 "for " + ", ".join(f"{k} = {v:g}" for k, v in changes.items()) + " (the other constants nominal)")
        if "delegated" in case:
            return wrong(f"{name} calls {case['delegated']}: the question asks for your own formula for G and Gz in "
                          "the constants (p.J, p.R, ...) as transfer functions, so a function that hands the work to "
                          "the pack's model, builds the state-space model from its matrices or converts one to a "
                          "transfer function earns no points (control.ss of your own G and Gz is fine).", "delegates")
        if "error" in case:
            return wrong(f"{name} raised {quoted(case['error'])} {where}.", "raises")
        if "returns" in case:
            return wrong(f"{name} returns {printable(str(case['returns']))[:60]} {where}: it must return both transfer "
                          "functions, return G, Gz.", "returns one")
        params = replace(ShaftParams(), **changes)
        for part in ("G", "Gz"):
            verdict = judge_tf(part, case.get(part), Context(params, context.spec), part)
            if not verdict.correct:
                criterion = "derivation" if changes else verdict.criterion
                hint = (f" It is right at the nominal constants, so look at how {', '.join(changes)} enter "
                        "your formulas." if changes and all(judge_tf(p, cases[0].get(p), Context(), p).correct
                                                           for p in ("G", "Gz")) else "")
                return wrong(f"{name}: {verdict.message[:-1]} {where}.{hint}", criterion)
    return right(f"{name} is right: G and Gz follow the model at the nominal constants and at "
                  f"{len(PARAMETER_SETS) - 1} other sets of constants.")


def same_response(a, b):
    """Whether two SISO LTI systems (any form) agree as the checks compare them (0.5 %, 0.5° on the ray).

    Examples
    --------
    >>> import control
    >>> same_response(control.tf([2], [1, 1]), control.ss(-1, 1, 2.004, 0)), same_response(control.tf([2], [1, 1]), control.tf([2.1], [1, 1]))
    (True, False)
    """
    responses = []
    for value in (a, b):
        try:  # as kinds.encode would (this module is below it): an odd value is a form that says so
            form = encode_lti(value)
        except Exception as exc:
            form = error(f"could not be read ({type(exc).__name__}: {exc})")
        response, bad = lti_response("the system", form)
        if bad:
            raise ValueError(bad.message)
        responses.append(response)
    return response_close(mismatch(*responses))
