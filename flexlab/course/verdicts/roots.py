"""Poles, zeros and eigenvalues (``roots``): their form and judge, at three significant figures per part.
"""

from __future__ import annotations

import math

import numpy as np

from .encoding import describe, error
from .policy import ROUND_OFF_ROOT, figures_close
from .references import inertia_text, model_transfer_functions, other_inertia
from .verdict import right, unreadable, wrong

__all__ = ["encode_roots", "judge_roots", "same_roots"]


def encode_roots(value):
    if value is None:
        return error("is None: assign the array of poles or zeros (an empty list, [], if there are none)")
    if isinstance(value, (str, bytes, dict)):
        return error(f"must be numbers (an array of poles or zeros), got {describe(value)}")
    try:
        raw = np.asarray(value, dtype=object).reshape(-1)
    except (TypeError, ValueError):
        raw = np.array([], dtype=object)
    if any(isinstance(v, (str, bytes, bool, np.bool_)) or v is None for v in raw.tolist()):
        return error("must hold numbers, not text, booleans or None (write -50, not \"-50\")")
    try:
        array = np.asarray(value, dtype=complex).reshape(-1)  # any orientation: a column is as good as a row
    except (TypeError, ValueError):
        return error(f"must be numbers (an array of poles or zeros), got {describe(value)}")
    if array.size > 1000:
        return error(f"holds {array.size} values")
    form = {"type": "roots", "values": [[float(z.real), float(z.imag)] for z in array]}
    if np.ndim(value) == 2 and np.shape(value)[1] == 2 and not np.iscomplexobj(np.asarray(value)):
        form["pairs"] = True  # a table of (re, im) rows, maybe: the judge reads it so if that is what is right
    return form


def _root_close(got, want):
    scale = abs(want)
    if scale == 0:
        return abs(got) <= 1e-9
    return figures_close(got.real, want.real, scale) and figures_close(got.imag, want.imag, scale)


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


def _roots_reference(answer_name, reference, params):
    from ...model import poles, state_space, zeros

    G, Gz = model_transfer_functions(params)
    return np.asarray({"poles": lambda: poles(G), "eigenvalues": lambda: poles(state_space(params)),
                       "zeros_G": lambda: zeros(G), "zeros_Gz": lambda: zeros(Gz)}[reference](), dtype=complex)


def judge_roots(name, data, context, reference):
    bad = unreadable(name, data)
    if bad:
        return bad
    values = data.get("values") if data.get("type") == "roots" else None
    if not isinstance(values, list):
        return wrong(f"{name} must be an array of numbers.", "form")
    got = np.array([complex(re, im) for re, im in values], dtype=complex)
    if not np.all(np.isfinite(got)):
        return wrong(f"{name} holds NaN or inf.", "NaN")
    want = _roots_reference(name, reference, context.params)
    plural = f"{got.size} value{'s' if got.size != 1 else ''}"
    if _match_roots(got, want):
        return right(f"{name} is right ({plural}).")
    if np.all(got.imag == 0) and got.size % 2 == 0:  # (re, im) per root: an (n, 2) table's rows, or them flattened
        as_pairs = got.real.reshape(-1, 2) @ np.array([1.0, 1.0j])
        read = _match_roots(as_pairs, want)
        if read and data.get("pairs"):
            return right(f"{name} is right, read as {as_pairs.size} (re, im) pairs.", notes=(
                f"{name} was given as a table of real and imaginary parts; complex numbers (-1+2j, what "
                "np.linalg.eigvals and control's poles() return) need no reading.",))
        if read:  # one flat list: the same numbers, but no telling them from real roots
            return wrong(f"{name} holds {plural}, all real, that are the right roots read as {as_pairs.size} "
                          "(re, im) pairs one after another: in one flat list they cannot be told from real roots. "
                          "Give complex numbers (-1+2j, what np.linalg.eigvals and control's poles() return), or a "
                          "table with a row (re, im) per root.", "pairs flattened")
    paired = np.append(got, np.conj(got[got.imag != 0]))
    if got.size < want.size and paired.size == want.size and _match_roots(paired, want):
        return wrong(f"{name} lists each complex pair once ({plural}): the roots of a real polynomial come in "
                      "conjugate pairs, a ± jb, and both belong in the list.", "pair listed once")
    huge = np.abs(got) > ROUND_OFF_ROOT * max(1.0, float(np.abs(want).max(initial=0.0)))
    if np.any(huge) and _match_roots(got[~huge], want):
        return wrong(f"{name} holds {np.count_nonzero(huge)} value{'s' if np.count_nonzero(huge) > 1 else ''} of "
                      f"size {10.0 ** math.floor(math.log10(np.abs(got[huge]).min())):.0e} or more that no part of this rig has: round-off of a "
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
            return wrong(message, criterion)
    other = other_inertia(context.params)
    if _match_roots(got, _roots_reference(name, reference, other)):
        return wrong(f"{name} holds the values for {inertia_text(other.J)}; it is judged for "
                      f"{inertia_text(context.params.J)}.", "J")
    filter_pole = -1.0 / context.params.T1
    if got.size + 1 == want.size and _match_roots(np.append(got, filter_pole), want):
        return wrong(f"{name} lacks the pole of the measurement low-pass.", "filter pole missing")
    if got.size != want.size:
        return wrong(f"{name} is not right ({plural}; the model has another number).", "count")
    if np.any(want.real != 0) and np.all(got.real == 0) and _match_roots(got, want.imag * 1j):
        return wrong(f"{name} has the right imaginary parts but no real parts: the damping (the real part of each "
                      "pair) was dropped.", "damping dropped")
    if _near(got, want):
        return wrong(f"{name} is close but not within three significant figures in every part (real and "
                      "imaginary) of every value: use more digits.", "precision")
    return wrong(f"{name} is not right ({plural}, the right number).", "wrong")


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
