"""Numbers (``number``): their form, and the judge of a whole number (a relative degree).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .encoding import describe, error
from .policy import same_figures
from .references import model_transfer_functions
from .verdict import right, unreadable, wrong

__all__ = ["encode_number", "read_number", "whole_number_reference", "judge_whole_number"]


def encode_number(value):
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(-1)[0]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return error(f"must be a number, got {describe(value)}")
    return {"type": "number", "value": float(value)}


def read_number(name, data):
    bad = unreadable(name, data)
    if bad:
        return None, bad
    value = data.get("value") if data.get("type") == "number" else None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None, wrong(f"{name} must be a number.", "form")
    if not math.isfinite(value):
        return None, wrong(f"{name} is {value!r}: a finite number is asked.", "NaN")
    return float(value), None


def whole_number_reference(reference, params):
    """The relative degree of G or Gz, computed from the model: no answer is written into the pack's files."""
    from ...model import relative_degree

    G, Gz = model_transfer_functions(params)
    return relative_degree({"G": G, "Gz": Gz}[reference])


def judge_whole_number(name, data, want):
    value, bad = read_number(name, data)
    if bad:
        return bad
    if value == want:  # by meaning: 4.0 is as good as 4
        return right(f"{name} is right.")
    if same_figures(value, float(want)):  # 1.9999999 from a computed slope: the pack's precision, 3 figures
        return right(f"{name} is right ({value:.3g} at three significant figures).")
    return wrong(f"{name} = {value:g} is not right.", "wrong")
