"""Task 12's fitted rig constants (``constants``): their form, and a judge that weighs their predictions.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..text import quoted
from .encoding import describe, error
from .policy import FIT_FACTOR, FIT_SAMPLES
from .recordings import decode_recording
from .sweeps import decode_sweep
from .verdict import Verdict, right, unreadable, wrong

__all__ = ["encode_constants", "judge_fitted"]


# ---------------------------------------------------------------------------- form

def encode_constants(value):
    """Rig constants: a LabParams (``fit.lab``) or a dict of some of its fields, name -> number."""
    import dataclasses

    from ...params import LabParams

    if isinstance(value, LabParams):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if not isinstance(value, dict) or not value:
        return error(f"must be a LabParams (fit.lab) or a dict of the rig's constants, got {describe(value)}")
    values = {}
    for key, item in value.items():
        if not isinstance(key, str):
            return error(f"names its constants by strings, got {describe(key)}")
        if isinstance(item, np.ndarray) and item.size == 1:
            item = item.reshape(-1)[0]
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Real) or not math.isfinite(item):
            return error(f"must hold numbers: {key} is {describe(item)}")
        values[key] = float(item)
    return {"type": "constants", "values": values}


# ---------------------------------------------------------------------------- judge

def judge_fitted(name, data, others, context, data_names):
    """Fitted rig constants, judged by what they achieve on the student's own (verified) measurements."""
    from dataclasses import fields, replace

    from ...identification import fit_rig, prediction_errors, starting_point
    from ...params import LabParams
    from ...recording import Recording

    bad = unreadable(name, data)
    if bad:
        return bad
    if data.get("type") != "constants" or not isinstance(data.get("values"), dict):
        return wrong(f"{name} must be a LabParams (fit.lab) or a dict of the rig's constants.", "form")
    known = {f.name for f in fields(LabParams)}
    unknown = sorted(str(k) for k in data["values"] if k not in known)
    if unknown:
        return wrong(f"{name} names {quoted(', '.join(unknown), 80)}: not constants of the rig (the fields of "
                      "LabParams).", "form")
    try:  # what the answer does not name stays where a fit starts: nominal values and guesses
        values = {k: int(v) if k == "encoder_counts" else float(v) for k, v in data["values"].items()}
        lab = replace(starting_point(), **values)
    except (TypeError, ValueError) as exc:
        return wrong(f"{name} is not a valid set of constants ({exc}).", "form")
    sweep_name, recording_names = data_names
    sweep = decode_sweep(others.get(sweep_name))
    recordings = []
    for other in recording_names:
        columns, metadata, problem = decode_recording(other, others.get(other))
        if problem is None:
            recordings.append(Recording(columns["t"], columns["r"], columns["u"], columns["z"], columns["y"],
                                        dict(metadata)))
    if sweep is None or len(recordings) != len(recording_names):
        return wrong(f"{name} is judged on the measurements it was fitted to: {sweep_name} and "
                      f"{' and '.join(recording_names)} must be defined.", "no data")
    samples = sum(len(r.t) for r in recordings)
    if samples > FIT_SAMPLES:
        return wrong(f"{name} could not be verified: {' and '.join(recording_names)} hold {samples} samples, more "
                      f"than the grader fits ({FIT_SAMPLES}; record the profiles with their default hold).",
                      "not verified")
    pack = fit_rig(sweep, recordings)
    theirs, ours = prediction_errors(lab, sweep, recordings), prediction_errors(pack.lab, sweep, recordings)
    nominal = prediction_errors(context.params, sweep, recordings)
    shown = ", ".join(f"{k} {theirs[k]:.3g} (the pack's fit {ours[k]:.3g})" for k in theirs)
    worse = [k for k in theirs if not theirs[k] <= FIT_FACTOR * ours[k]]
    if not worse:
        return right(f"{name} predicts your measurements as well as the pack's own fit of the same data (RMS errors: "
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
    return wrong(said + ".", "fit")
