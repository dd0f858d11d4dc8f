"""Measured frequency responses (``frequency_response``): their form, and a judge that measures again.
"""

from __future__ import annotations

import math
import threading
from functools import lru_cache

import numpy as np

from ..text import quoted
from .encoding import describe, error, jsonable_metadata
from .policy import REPLAY_BOUNDS
from .references import ripple_of, ripple_text, shipped_rig_message
from .verdict import BudgetedPlant, right, unreadable, wrong

__all__ = ["encode_frequency_response", "sweep_arrays", "decode_sweep", "judge_frequency_response"]


# ---------------------------------------------------------------------------- form

def encode_frequency_response(value):
    from ...frequency import FrequencyResponse

    if not isinstance(value, FrequencyResponse):
        return error(f"must be a FrequencyResponse (what measure_frequency_response returns), got {describe(value)}")
    response = np.asarray(value.response, dtype=complex).reshape(-1)
    return {"type": "frequency_response", "input": str(value.input), "lab_time": float(value.lab_time),
            "omega": [float(w) for w in np.asarray(value.omega, dtype=float).reshape(-1)],
            "requested": [float(w) for w in np.asarray(value.requested, dtype=float).reshape(-1)],
            "response": [[float(h.real), float(h.imag)] for h in response],
            "metadata": jsonable_metadata(value.metadata)}


# ---------------------------------------------------------------------------- judge

@lru_cache(maxsize=64)
def _rig_features(lab):
    from ...model import antiresonance_frequency, resonance_frequency
    from ...plant import VirtualLab

    rig = VirtualLab(lab).linear_model()[0, 0]
    return antiresonance_frequency(rig), resonance_frequency(rig)


def _beyond_bounds(requested, settings):
    """What in a measurement's claimed settings exceeds :data:`REPLAY_BOUNDS`, in words ("" if nothing)."""
    bounds = REPLAY_BOUNDS
    if requested.size > bounds["frequencies"]:
        return f"it has {requested.size} frequencies (at most {bounds['frequencies']})"
    for key in ("settle_time", "max_settle", "min_duration", "min_periods", "steady_windows"):
        value = settings.get(key)
        if value is not None and value > bounds[key]:
            return f"its {key} is {value:g} (at most {bounds[key]:g})"
    if np.any(requested <= 0):
        return ""  # the measurement itself refuses these, with its own message
    windows = np.maximum(settings["min_periods"], np.ceil(settings["min_duration"] * requested / (2 * np.pi)))
    wait = settings["settle_time"] if settings["settle_time"] is not None else settings["max_settle"]
    rig_time = float(np.sum(wait + (2 + settings.get("steady_windows", 0)) * windows * 2 * np.pi / requested))
    if rig_time > bounds["rig_time"]:
        return f"its settings ask for up to {rig_time / 60:.0f} min of rig time (at most {bounds['rig_time'] / 60:g} min)"
    return ""


def sweep_arrays(data):
    """(omega, requested, response) of a frequency response's JSON form; KeyError, TypeError or ValueError if unreadable."""
    return (np.asarray(data["omega"], dtype=float).reshape(-1), np.asarray(data["requested"], dtype=float).reshape(-1),
            np.array([complex(re, im) for re, im in data["response"]], dtype=complex))


def decode_sweep(data):
    from ...frequency import FrequencyResponse

    if not isinstance(data, dict) or data.get("type") != "frequency_response":
        return None
    try:
        omega, requested, response = sweep_arrays(data)
        return FrequencyResponse(omega, response, float(data.get("lab_time", 0.0)), requested, "u",
                                 data.get("metadata") if isinstance(data.get("metadata"), dict) else {})
    except (KeyError, TypeError, ValueError):
        return None


def replayed_sweep(data, context):
    """The student's sweep measured again on the grader's rig, with all a measurement holds (its noise, which a
    fit weights by: the handed-in form carries none), or None where it is not a sweep of that rig within
    :data:`.policy.REPLAY_BOUNDS` that replays to the same response (the sweep's own verdict says why)."""
    from ...frequency import replay_settings

    try:
        omega, requested, response = sweep_arrays(data)
    except (KeyError, TypeError, ValueError):
        return None
    metadata = data.get("metadata") if isinstance(data.get("metadata"), dict) else {}
    settings, ripple = replay_settings(metadata), ripple_of(metadata)
    if (settings is None or ripple is None or metadata.get("plant") != "virtual rig" or data.get("input") != "u"
            or omega.size != response.size or _beyond_bounds(requested, settings)
            or abs(settings["offset"]) <= abs(settings["amplitude"])):
        return None
    try:
        return _measured_again(context.rig, requested, settings, ripple, omega, response, context)
    except ValueError:
        return None


#: How close a sweep measured again must come to the one handed in, per point: this share of the point's own noise.
#: Where the kernel computes as the grader's process does the replay is the same bit for bit; on another BLAS
#: kernel a point's last digits move (an encoder count flipped somewhere in twelve minutes of rig time: 3e-7 of
#: the point, a thousandth of its noise), never by the noise that tells one measurement from another.
SAME_MEASUREMENT = 0.01


def _same_measurement(again, response):
    """Whether ``response`` is the sweep ``again`` measured (:data:`SAME_MEASUREMENT`), point by point."""
    measured = np.asarray(again.response, dtype=complex)
    noise = np.asarray(again.noise if again.noise is not None else np.zeros(measured.size), dtype=float)
    allowed = np.maximum(SAME_MEASUREMENT * noise, 1e-9) * np.abs(measured)
    return response.shape == measured.shape and bool(np.all(np.abs(response - measured) <= allowed))


#: The last few sweeps measured again, by all that decides a measurement (the rig, the requested frequencies, the
#: settings and the ripple): a sweep is verified once where its answer and task 12's fit both need it, and a
#: notebook's second self-check does not measure it again.
_REPLAYED = {}
_REPLAYS_KEPT = 4
_REPLAYED_LOCK = threading.Lock()  # the grader judges submissions in threads of its own (--jobs)


def _measured_again(rig, requested, settings, ripple, omega, response, context):
    """The sweep measured again on the virtual rig ``rig`` with its settings and ripple, if that gives the same
    frequencies and responses; else None."""
    from ...frequency import measure_frequency_response, remembered_sweep
    from ...plant import VirtualLab

    key = (rig, requested.tobytes(), tuple(sorted(settings.items())), ripple["seed"], ripple["measurement"])
    with _REPLAYED_LOCK:
        again = _REPLAYED.get(key)
    if again is None:  # a self-check's: the notebook's process measured it a moment ago
        again = remembered_sweep(rig, ripple["seed"], ripple["measurement"], requested, settings)
    if again is None:  # measured outside the lock: two threads may both measure it, never wait for each other
        again = measure_frequency_response(BudgetedPlant(VirtualLab(rig, **ripple), context), requested,
                                           progress=False, **settings)
    with _REPLAYED_LOCK:
        _REPLAYED.pop(key, None)
        _REPLAYED[key] = again  # the newest last: the oldest goes first
        while len(_REPLAYED) > _REPLAYS_KEPT:
            del _REPLAYED[next(iter(_REPLAYED))]
    return again if np.array_equal(again.omega, omega) and _same_measurement(again, response) else None


def judge_frequency_response(name, data, context):
    from ...frequency import FrequencyResponse, measure_frequency_response, replay_settings
    from ...plant import LinearPlant

    bad = unreadable(name, data)
    if bad:
        return bad
    if data.get("type") != "frequency_response":
        return wrong(f"{name} must be a FrequencyResponse.", "form")
    try:
        omega, requested, response = sweep_arrays(data)
    except (KeyError, TypeError, ValueError):
        return wrong(f"{name} could not be read: it needs frequencies and complex responses.", "form")
    if omega.size != response.size or omega.size == 0:
        return wrong(f"{name} has {omega.size} frequencies and {response.size} responses.", "form")
    if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(response))):
        return wrong(f"{name} holds NaN or inf.", "NaN")
    if data.get("input") != "u":
        return wrong(f"{name} is a response to the load current z; G (from the voltage u) is asked.", "inputs swapped")
    metadata = data.get("metadata") if isinstance(data.get("metadata"), dict) else {}
    settings = replay_settings(metadata)
    if settings is None and metadata.get("experiment") == "multisine":
        return wrong(f"{name} was measured with a multisine: the task asks for the lab's sweep, one frequency after "
                     "another (measure_frequency_response), which the grader replays.", "multisine")
    if settings is None:
        return wrong(f"{name} does not say how it was measured: use measure_frequency_response.", "form")
    if abs(settings["offset"]) <= abs(settings["amplitude"]):
        return wrong(f"{name} was measured around {settings['offset']:g} V with an amplitude of "
                      f"{settings['amplitude']:g} V: the drive voltage passes through 0 V, where the shaft stops and "
                      "stiction distorts the response. The manual measures around a constant offset that keeps the "
                      "shaft turning (the default offset, 6 V).", "through standstill")
    beyond = _beyond_bounds(requested, settings)
    if beyond:
        return wrong(f"{name} could not be verified: {beyond}, more than the grader re-measures "
                      "(measure with the default settings).", "not verified")
    ripple = ripple_of(metadata)
    if metadata.get("plant") == "virtual rig" and ripple is None:
        return wrong(f"{name} names a ripple of the virtual rig that no measurement has ({ripple_text(metadata)}): it "
                     "cannot be measured again.", "not genuine")
    if metadata.get("plant") == "virtual rig":
        def made_on(rig):
            return _measured_again(rig, requested, settings, ripple, omega, response, context) is not None

        if not made_on(context.rig):
            return shipped_rig_message(name, context, made_on) or wrong(
                f"{name} is not what the virtual rig gives at these frequencies (measured again, it differs).",
                "not genuine")
    else:
        again = measure_frequency_response(BudgetedPlant(LinearPlant(context.params), context), requested,
                                           progress=False, **settings)
        if np.allclose(again.response, response, rtol=1e-9, atol=0):
            return wrong(f"{name} was measured on the simulator; the task asks for the rig.", "plant")
        return wrong(f"{name} was not measured on the virtual rig (its metadata names "
                      f"{quoted(metadata.get('plant'), 60)}).",
                      "plant")
    try:
        measured = FrequencyResponse(omega, response, 0.0, requested)
        w_ar, w_r = measured.antiresonance(), measured.resonance()
    except (ValueError, np.linalg.LinAlgError):
        w_ar = w_r = math.nan
    ar, r = _rig_features(context.rig)
    near = np.count_nonzero((requested >= 4) & (requested <= 8))
    near_in_hz = np.count_nonzero((2 * np.pi * requested >= 4) & (2 * np.pi * requested <= 8))
    if not (abs(w_ar / ar - 1) < 0.03 and abs(w_r / r - 1) < 0.03) and near_in_hz >= max(5, 3 * near):
        return wrong(f"{name} was measured at frequencies that look like Hz (dense around 4-8 rad/s only once "
                      "multiplied by 2π): measure_frequency_response takes rad/s, ω = 2π f.", "Hz for rad/s")
    if not (abs(w_ar / ar - 1) < 0.03 and abs(w_r / r - 1) < 0.03):
        return wrong(f"{name} is a genuine measurement of the rig, but its frequencies are too sparse around "
                      "4-8 rad/s to show the antiresonance and the resonance.", "too few frequencies")
    return right(f"{name} is a measurement of the virtual rig that shows its antiresonance and resonance.")
