"""Task 12's fitted rig constants (``constants``): their form, and a judge that weighs their predictions.
"""

from __future__ import annotations

import math
import numbers
from functools import lru_cache

import numpy as np

from ..text import quoted
from .encoding import describe, error
from .policy import FIT_FACTOR, FIT_SAMPLES, SCATTER_FACTOR
from .recordings import decode_recording
from .sweeps import decode_sweep, replayed_sweep
from .verdict import Verdict, right, unreadable, wrong

__all__ = ["encode_constants", "judge_fitted"]


# ---------------------------------------------------------------------------- form

def encode_constants(value):
    """Rig constants: a LabParams (``fit.lab``) or a dict of some of its fields, name -> number."""
    import dataclasses

    from ...params import LabParams

    given = "dict" if isinstance(value, dict) else None  # (a LabParams's form names no kind: it was the first)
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
    return {"type": "constants", "values": values, **({"given": given} if given else {})}


# ---------------------------------------------------------------------------- judge

#: The ripple's seed of the grader's own fresh measurements (apart from any a notebook uses).
FRESH_SEED = 1_000_003


@lru_cache(maxsize=8)
def fresh_measurements(rig):
    """What the grader measures on ``rig`` itself to judge a fit: a sweep, both step profiles and a breakaway ramp.

    New data (another ripple's seed than the student's), which no fit has seen: short, a third of a second.
    """
    from ...experiment import record_profile, run_open_loop
    from ...frequency import measure_frequency_response, sweep_frequencies
    from ...identification import breakaway_ramp
    from ...plant import VirtualLab

    plant = VirtualLab(rig, seed=FRESH_SEED)
    sweep = measure_frequency_response(plant, sweep_frequencies(12), progress=False)
    steps = [record_profile(profile, plant, hold=4.0) for profile in ("input_steps", "disturbance_steps")]
    return sweep, steps, run_open_loop(plant, *breakaway_ramp())


#: How close to a shipped constant an answer's is taken for that constant: on the shipped rig, where a fit lands
#: near them, a part in a million (the inertias' own scatter is 40 times that: no fit lands within it on three
#: constants at once); on another rig of the kit, a part in a thousand, where a fit of its data lies 0.5 to 1.5 %
#: from them (:data:`flexlab.params.VARIANT_SPREAD`) and constants this close predict it no better than the
#: shipped ones, which pass the nominal-model bar of half the points without identifying anything.
SHIPPED_CLOSE = {"shipped rig": 1e-6, "variant": 1e-3}


def _is_shipped(values, rig):
    """Whether the answer holds the rig's shipped constants (data/lab_params.toml) for most of the mechanics it
    names, three at least: that set was not fitted, whatever the others are (nudged by a part in ten thousand,
    on a variant, it is still the shipped set; a few shipped among the nominal model's are :func:`_nothing_fitted`'s)."""
    from ...params import VARIED, LabParams

    shipped = LabParams()
    close = SHIPPED_CLOSE["shipped rig" if rig == shipped else "variant"]
    named = [k for k in VARIED if k in values]
    same = [k for k in named if math.isclose(values[k], getattr(shipped, k), rel_tol=close)]
    return len(same) >= 3 and 2 * len(same) > len(named)


def _nearer_shipped_than_measured(values, fit):
    """Whether most of the mechanics the answer names (three at least) lie nearer the shipped constants than what
    the measurements say (``fit``: the pack's fit of them), of those the measurements tell from the shipped ones
    (beyond three of the fit's standard errors). On a variant the two lie 0.5 to 1.5 % apart and a fit lands
    within a hundredth of a percent of the pack's: constants nearer the shipped ones were not fitted, however they
    were dressed up (each moved by 0.2 %, say, beyond :data:`SHIPPED_CLOSE`)."""
    from ...params import VARIED, LabParams

    shipped = LabParams()
    measured = fit.values
    named = [k for k in VARIED if k in values and k in measured
             and abs(measured[k] - getattr(shipped, k)) > 3 * fit.noise_errors.get(k, 0.0)]
    nearer = [k for k in named if abs(values[k] - getattr(shipped, k)) < abs(values[k] - measured[k])]
    return len(nearer) >= 3 and 2 * len(nearer) > len(named)


def _breaks_away_where_the_rig_does(lab, ramp, rig):
    """Whether the stiction ``lab`` says puts the breakaway voltage where a ramp on ``rig`` finds it (beyond the
    motor module's dead zone, the voltage whose current's torque is the stiction), the ramp read with the rig's own
    sample time, encoder and ripple (the answer's dynamics time the first motion; its ripple, which no prediction
    uses, would widen the resolution at will)."""
    from dataclasses import replace

    from ...identification import stiction_from_ramp

    try:
        Ms, resolution = stiction_from_ramp(ramp, replace(lab, Ts=rig.Ts, encoder_counts=rig.encoder_counts,
                                                          torque_noise=rig.torque_noise))
    except ValueError:  # the answer's dynamics cannot time the rig's breakaway: its Ms is not the rig's
        return False
    return abs(lab.Ms - Ms) <= 2 * resolution


def _read_constants(name, data):
    """(the answer's LabParams, the values it names) or (None, the verdict that says why it cannot be read)."""
    from dataclasses import fields, replace

    from ...identification import starting_point
    from ...params import LabParams

    bad = unreadable(name, data)
    if bad:
        return None, bad
    if data.get("type") != "constants" or not isinstance(data.get("values"), dict):
        return None, wrong(f"{name} must be a LabParams (fit.lab) or a dict of the rig's constants.", "form")
    known = {f.name for f in fields(LabParams)}
    unknown = sorted(str(k) for k in data["values"] if k not in known)
    if unknown:
        return None, wrong(f"{name} names {quoted(', '.join(unknown), 80)}: not constants of the rig (the fields "
                           "of LabParams).", "form")
    whole = {f.name for f in fields(LabParams) if f.type in (int, "int")}  # counts: the encoder's, the detents'
    try:  # what the answer does not name stays where a fit starts: nominal values and guesses
        values = {k: (int(v) if float(v).is_integer() else v) if k in whole else float(v)  # (a fraction: refused)
                  for k, v in data["values"].items()}
        return replace(starting_point(), **values), values
    except (TypeError, ValueError) as exc:
        return None, wrong(f"{name} is not a valid set of constants ({exc}).", "form")


def _students_data(name, others, data_names, context):
    """(sweep, recordings) the answer was fitted to, or (None, the verdict that says what is missing). The sweep
    as the grader's replay measures it (:func:`.sweeps.replayed_sweep`: with its noise, so that the pack's fit
    weights it as the notebook's does), else as handed in."""
    from ...recording import Recording

    sweep_name, recording_names = data_names
    sweep = decode_sweep(others.get(sweep_name))
    if sweep is not None:
        sweep = replayed_sweep(others.get(sweep_name), context) or sweep
    recordings = []
    for other in recording_names:
        columns, metadata, problem = decode_recording(other, others.get(other))
        if problem is None:
            recordings.append(Recording(columns["t"], columns["r"], columns["u"], columns["z"], columns["y"],
                                        dict(metadata)))
    if sweep is None or len(recordings) != len(recording_names):
        return None, wrong(f"{name} is judged on the measurements it was fitted to: {sweep_name} and "
                           f"{' and '.join(recording_names)} must be defined.", "no data")
    samples = sum(len(r.t) for r in recordings)
    if samples > FIT_SAMPLES:
        return None, wrong(f"{name} could not be verified: {' and '.join(recording_names)} hold {samples} samples, "
                           f"more than the grader fits ({FIT_SAMPLES}; record the profiles with their default "
                           "hold).", "not verified")
    return (sweep, recordings), None


def judge_fitted(name, data, others, context, data_names):
    """Fitted rig constants, judged by how well they predict fresh measurements of the rig the notebook ran on.

    The rig is measured anew (:func:`fresh_measurements`: data no fit has seen); the answer's prediction
    errors there are compared with those of the pack's own fit of the student's (verified) measurements: within
    :data:`.policy.FIT_FACTOR` of them on every measurement (on the sweep, or within :data:`.policy.SCATTER_FACTOR`
    times the scatter of the pack's own prediction beyond them: the margin of an estimator less efficient than
    the pack's; for constants that predict the steps so but not the sweep, the same bar of the pack's own
    output-error fit of the steps alone, another valid estimator), and the stiction where a ramp finds the
    breakaway, full points; three times closer than the nominal model, half. The constants that ship with the
    pack earn nothing: the grader's rig is another (:meth:`flexlab.LabParams.variant`), and there constants nearer
    them than what the student's measurements say earn nothing too. Constants handed in as a dict are
    judged alike, with a note that the notebook's later cells need a LabParams.
    """
    from dataclasses import replace

    verdict = _judge_fitted(name, data, others, context, data_names)
    if isinstance(data, dict) and data.get("given") == "dict" and verdict.criterion != "form":
        verdict = replace(verdict, notes=verdict.notes + (
            f"{name} is a dict: the grader reads it (what it does not name stays where a fit starts), but the "
            f"notebook's later cells use {name} as the rig's constants (prediction_errors, VirtualLab({name})) and "
            f"need a LabParams: {name} = replace(starting_point(), **{name}) (from flexlab.identification import "
            "starting_point), or fit.lab itself.",))
    return verdict


def _figures(values):
    """The most significant figures any mechanical constant the answer names carries (three at least named), or
    None."""
    from ...params import VARIED

    named = [values[k] for k in VARIED if k in values and values[k] != 0]
    if len(named) < 3:
        return None
    return max(len(f"{abs(v):.15e}".split("e")[0].replace(".", "").rstrip("0")) for v in named)


def _nothing_fitted(values):
    """Whether every mechanical constant the answer names (three at least) is one no fit gives: the nominal
    model's, the shipped rig's or where the pack's fit starts (a fit of a variant never lands on one exactly)."""
    from ...identification import starting_point
    from ...params import VARIED, LabParams, ShaftParams

    nominal = ShaftParams()
    known = {k: [getattr(LabParams(), k), getattr(starting_point(), k)] for k in VARIED}
    for k, value in {"J1": nominal.J, "J2": nominal.J, "f": nominal.f, "d": 0.0, "Kv1": nominal.Kv,
                     "Kv2": nominal.Kv, "Mc": 0.0, "Ms": 0.0}.items():
        known[k].append(value)
    named = [k for k in VARIED if k in values]
    return len(named) >= 3 and all(any(math.isclose(values[k], v, rel_tol=1e-9, abs_tol=0.0) for v in known[k])
                                   for k in named)


def _judge_fitted(name, data, others, context, data_names):
    from dataclasses import replace

    from ...identification import (FREQUENCY_FIT, STEP_FIT, FitError, fit_rig, fit_step_responses, prediction_errors,
                                   prediction_spread)
    from ...params import LabParams

    lab, values = _read_constants(name, data)
    if lab is None:
        return values
    figures = _figures(values)
    if _is_shipped(values, context.rig):
        # on the shipped rig a fit rounded to four figures lands on them
        rounded = (f" (If they are your fit's, rounded to {figures} significant figures: hand in fit.lab, or the "
                   "seven figures the table prints.)" if context.rig == LabParams() and (figures or 99) <= 5 else "")
        return wrong(f"{name} holds the constants that ship with the pack (data/lab_params.toml, the rig's column of "
                     "the notebook's table), not what your measurements say: the grader runs this notebook on a rig "
                     "of its own, whose constants differ. Hand in what your fit found (fit.lab)." + rounded,
                     "shipped constants")
    if _nothing_fitted(values):
        return wrong(f"{name} holds no constant a fit of your measurements gives: each it names is the nominal "
                     "model's, the shipped rig's (data/lab_params.toml) or where the pack's fit starts. The grader "
                     "runs this notebook on a rig of its own: hand in what your fit found (fit.lab).", "nothing fitted")
    measured, problem = _students_data(name, others, data_names, context)
    if problem is not None:
        return problem
    context.charge()
    try:  # without the data sheet and what the sweep's uncertainty does to the steps': they leave the values
        # and the sweep's noise errors read here as they are, and would cost a simulation per constant
        pack = fit_rig(*measured, datasheet=None, carry=False)
    except FitError as exc:  # genuine data (verified above) the pack cannot fit: say why, never guess
        return wrong(f"{name} cannot be judged: the pack's own fit of your measurements refuses them ({exc}). "
                     "Measure with the defaults.", "data not fittable")
    if context.rig != LabParams() and _nearer_shipped_than_measured(values, pack):  # on the shipped rig the two
        # coincide: SHIPPED_CLOSE tells them there
        return wrong(f"{name} lies nearer the constants that ship with the pack (data/lab_params.toml) than what your "
                     "measurements say, for most of those they tell apart: the grader runs this notebook on a rig of "
                     "its own, whose constants differ. Hand in what your fit found (fit.lab).", "shipped constants")
    context.charge()
    sweep, recordings, ramp = fresh_measurements(context.rig)

    def errors(candidate):
        return prediction_errors(candidate, sweep, recordings)

    def sweep_allowed(fit, predicted):  # the sweep's bar for a yardstick fit and its errors
        scatter = math.sqrt(float(np.mean(prediction_spread(fit, sweep.omega) ** 2)))
        return max(FIT_FACTOR * predicted["frequency"], math.hypot(predicted["frequency"], SCATTER_FACTOR * scatter))

    theirs, ours, nominal = errors(lab), errors(pack.lab), errors(context.params)
    allowed = {k: FIT_FACTOR * ours[k] for k in ours}
    allowed["frequency"] = sweep_allowed(pack, ours)
    margin = (f"at most {FIT_FACTOR:g} times its errors, on the sweep {SCATTER_FACTOR:g} times the scatter of its own "
              "prediction beyond them")
    yardstick = {k: ("the pack's fit", ours[k]) for k in ours}
    worse = [k for k in theirs if not theirs[k] <= allowed[k]]
    if worse == ["frequency"]:  # the steps as well as the pack's fit, the sweep not: a fit of the steps alone
        # (output error on all the constants) is a valid estimator too, whose own scatter on the sweep is larger
        # (3 to 14 times the sweep fit's over rig variants): measured by the pack's fit of that kind
        context.charge()
        try:
            steps_fit = fit_step_responses(measured[1], pack.lab, names=FREQUENCY_FIT + STEP_FIT, datasheet=None)
        except FitError:
            steps_fit = None
        if steps_fit is not None:
            alike = errors(steps_fit.lab)
            steps_allowed = sweep_allowed(steps_fit, alike)
            if theirs["frequency"] <= steps_allowed:
                worse = []
                allowed["frequency"] = steps_allowed
                yardstick["frequency"] = ("the pack's output-error fit of your steps alone", alike["frequency"])
    shown = ", ".join(f"{k} {theirs[k]:.3g} ({yardstick[k][0]} {yardstick[k][1]:.3g}, at most {allowed[k]:.3g})"
                      for k in theirs)
    if not worse and _breaks_away_where_the_rig_does(lab, ramp, context.rig):
        return right(f"{name} predicts fresh measurements of the rig (a new sweep, both step profiles and a "
                     f"breakaway ramp, which no fit has seen) as well as the pack's own fit of your data (RMS errors: "
                     f"{shown}; {margin}).")
    if not worse:
        return Verdict(False, f"{name} predicts fresh measurements of the rig as well as the pack's own fit of your "
                              "data, but its stiction Ms does not put the breakaway where the rig breaks loose from "
                              "rest: fit Ms with a slow ramp from rest (fit_rig(..., ramp=...)). Half the points.",
                       0.5, "stiction")

    def with_the_packs(key):
        changed = {key: pack.values[key]}
        if key == "Mc":
            changed["Ms"] = max(lab.Ms, pack.values[key])
        if key == "Ms":
            changed["Mc"] = min(lab.Mc, pack.values[key])
        return replace(lab, **changed)

    # the mistake is, of the constants that really differ from what the data say (beyond three of the fit's
    # standard errors from the noise: both fits take the same data sheet), the one whose value from the data
    # would mend the most: once mended, it is not named again
    def differs(key):
        return abs(getattr(lab, key) - pack.values[key]) > 3 * max(pack.noise_errors.get(key, 0.0),
                                                                    1e-6 * abs(pack.values[key]))

    def badness(candidate):  # how many times what is allowed, summed over the measurements it misses
        return sum(errors(candidate)[k] / allowed[k] for k in worse)

    suspects = [k for k in pack.names if differs(k)]
    # a constant a fit takes as given (the data sheet, the sample time, the brushes' drop) is a suspect too where
    # the rig's value mends some of the miss
    as_given = {k: badness(replace(lab, **{k: getattr(pack.lab, k)})) for k in values
                if k not in pack.names and k not in ("Ms", "Mc")
                and not math.isclose(values[k], getattr(pack.lab, k), rel_tol=1e-9)}
    now = sum(theirs[k] / allowed[k] for k in worse)  # badness(lab), from the errors already computed
    given = [k for k, mended in as_given.items() if mended < now]
    culprit = min(suspects + given or list(pack.names),
                  key=lambda k: as_given[k] if k in given else badness(with_the_packs(k)))
    said = (f"{name} predicts fresh measurements of the rig ({', '.join(worse)}) less well than the pack's own fit of "
            f"your data ({margin}). What mends it most is {culprit}: ")
    if culprit in given:
        said += "it is not the rig's (a fit takes it as given: data/lab_params.toml)"
    else:
        said += f"yours is {'above' if getattr(lab, culprit) > pack.values[culprit] else 'below'} what your data say"

    def rounding():  # said only where the pack's own fit, rounded as the answer is, misses as well
        if figures is None or figures > 5:
            return ""
        rounded = replace(pack.lab, **{k: float(f"{v:.{figures}g}") for k, v in pack.values.items()})
        missed = errors(rounded)
        if all(missed[k] <= allowed[k] for k in missed):
            return ""
        return (f" Your constants carry at most {figures} significant figures: rounded so, the pack's own fit of "
                "your data misses as well (hand in fit.lab, or the seven figures the table prints).")

    if all(theirs[k] * 3 <= nominal[k] for k in theirs):
        return Verdict(False, said + " (still three times closer than the nominal model: half the points)."
                       + rounding(), 0.5, "fit")
    return wrong(said + "." + rounding(), "fit")
