"""The JSON form of an answer: what the self-check judges and what the grader reads out of a kernel.

An answer is encoded where it lives, in the notebook's kernel, into plain JSON
types; :mod:`flexlab.course.verdicts.checks` judges only that form. The self-check
(:func:`flexlab.check`) encodes the live value and judges it in the same
process, the grader encodes it inside the sandboxed kernel after every cell and
judges the file, so both reach the same verdict by the same code.

Encoding never raises: a value that has no form of its kind becomes
``{"type": "error", "message": ...}``, which the checks turn into a verdict
that says what was wrong with it.

Forms by kind:

======================  ====================================================================
kind                    JSON form
======================  ====================================================================
``tf``                  ``{"type": "lti", "num", "den", "dt"}`` (tf, zpk), or ``{"type": "lti",
                        "form": "ss", "A", "B", "C", "D", "dt"}`` (a state-space answer, as it is),
                        or ``{"type": "mimo", "inputs", "outputs"}``
``tf_function``         ``{"type": "tf_function", "cases": [{"params", "G", "Gz"} ...]}``:
                        the function evaluated at :data:`PARAMETER_SETS`
``roots``               ``{"type": "roots", "values": [[re, im], ...]}`` (any shape, flattened)
``number``              ``{"type": "number", "value"}``
``recording``           ``{"type": "recording", "metadata", "columns": {c: packed array}}``
``frequency_response``  ``{"type": "frequency_response", "omega", "response", "requested", ...}``
======================  ====================================================================
"""

from __future__ import annotations

import base64
import math
import numbers
import zlib
from contextlib import contextmanager

import numpy as np

__all__ = ["PARAMETER_SETS", "encode", "pack_array", "unpack_array", "error"]

#: The constants at which a task-1 derivation is evaluated: the nominal ones and three sets that each
#: change a few of them, so that a wrong formula cannot hide behind the nominal numbers.
PARAMETER_SETS = (
    {},
    {"J": 804e-6, "T1": 0.01},
    {"R": 3.0, "Kt": 0.05, "Ku": 0.03},
    {"Kv": 5e-5, "f": 0.02},
)


def error(message):
    """The form of a value that could not be encoded."""
    return {"type": "error", "message": str(message)[:500]}


def _describe(value):
    text = repr(value)
    return f"{type(value).__name__} {text[:40]}{'…' if len(text) > 40 else ''}"


def pack_array(values):
    """A float array as compressed base64 text (exact, NaN kept): recordings are megabytes as JSON numbers."""
    array = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(-1))
    return {"n": int(array.size), "zlib": base64.b64encode(zlib.compress(array.tobytes(), 6)).decode("ascii")}


def unpack_array(packed, limit=10_000_000):
    """The inverse of :func:`pack_array`.

    Raises
    ------
    ValueError
        If ``packed`` is not such a form or declares more than ``limit`` values.
    """
    if not isinstance(packed, dict) or not isinstance(packed.get("n"), int) or not isinstance(packed.get("zlib"), str):
        raise ValueError("not a packed array")
    if not 0 <= packed["n"] <= limit:
        raise ValueError(f"a packed array of {packed['n']} values (at most {limit})")
    try:
        raw = zlib.decompressobj().decompress(base64.b64decode(packed["zlib"], validate=True), 8 * packed["n"] + 1)
    except (ValueError, zlib.error) as exc:
        raise ValueError(f"a packed array that cannot be read ({exc})") from None
    if len(raw) != 8 * packed["n"]:
        raise ValueError("a packed array whose length does not match its count")
    return np.frombuffer(raw, dtype="<f8").astype(float)


def _real_list(values):
    return [float(v) for v in np.real_if_close(np.asarray(values, dtype=complex), tol=1e6).real.reshape(-1)]


def _encode_lti(value):
    import control

    if isinstance(value, control.FrequencyResponseData):
        return error("is frequency-response data, not a transfer function: use control.tf, control.ss or control.zpk")
    if not isinstance(value, control.LTI):
        return error(f"must be a transfer function (control.tf, control.ss or control.zpk), got {_describe(value)}")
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


#: The largest state-space answer encoded (and judged): a model of this lab has 4 or 5 states.
MAX_STATES = 50


class Delegated(Exception):
    """A student's formula called one of the pack's model functions, converted a state-space model or built one."""


def _delegations():
    """Code object -> what it is, for the functions a student's own formula may not call."""
    import control
    import scipy.signal

    from ... import model

    # a state-space model turned into a transfer function skips the derivation; a transfer function turned
    # into a realisation (control.ss(G), tf2ss) does not, so those stay allowed
    named = {model.transfer_functions: "flexlab's transfer_functions", model.state_space: "flexlab's state_space",
             model.clean_transfer_function: "flexlab's clean_transfer_function",
             control.ss2tf: "control.ss2tf", scipy.signal.ss2tf: "scipy.signal.ss2tf",
             scipy.signal.ss2zpk: "scipy.signal.ss2zpk"}
    return {getattr(f, "__code__", None): label for f, label in named.items() if hasattr(f, "__code__")}


def _constructions():
    """Code object -> a check of the call's frame: what that call of control.tf, control.ss or StateSpace
    converts or builds that the formula question refuses, or None.

    ``control.tf`` of a state-space model (a conversion), and a state-space model built from matrices
    (``control.ss(A, B, C, D)``, ``StateSpace(A, B, C, D)``) by the student's own code: both are the model
    itself, not a derivation of G and Gz, whatever form the function then returns. python-control's
    internal constructions (``control.ss(G)`` of a transfer function builds its matrices) are not the student's.
    """
    import os

    import control

    package = os.path.dirname(control.__file__) + os.sep

    def tf_of(frame):
        args = frame.f_locals.get("args") or ()
        return "control.tf of a state-space model" if args and isinstance(args[0], control.StateSpace) else None

    def ss_of(frame):
        caller = frame.f_back
        if caller is not None and caller.f_code.co_filename.startswith(package):
            return None
        if len(frame.f_locals.get("args") or ()) >= 4:  # A, B, C, D: matrices, not one system to convert
            return "control.ss of matrices (the state-space model itself)"
        return None

    checks = {control.tf: tf_of, control.ss: ss_of, control.StateSpace.__init__: ss_of}
    return {f.__code__: check for f, check in checks.items() if hasattr(f, "__code__")}


@contextmanager
def refusing_delegation():
    """While a student's formula runs: the pack's model functions, ss-to-tf conversions and ss constructions refuse.

    The question asks for the student's own formula, so a function that calls ``transfer_functions``,
    ``state_space``, ``control.ss2tf`` or ``control.tf(state_space)``, or builds a state-space model from
    matrices, raises :class:`Delegated` (``control.ss`` of the student's own G is fine), the
    same in the self-check and in the grader's kernel (a trace hook sees every call, whatever name
    the student imported it under). The hook also notes the first such call, so a function that
    catches the exception (and Python, which stops tracing once a hook raises) changes nothing:
    the context yields that note (a dict; its ``"called"`` is what was called, or None).
    """
    import sys

    forbidden, constructions = _delegations(), _constructions()  # built once: the hook runs on every call
    seen = {"called": None}

    def tracer(frame, event, arg):
        if event == "call":
            label = forbidden.get(frame.f_code)
            if label is None and frame.f_code in constructions:
                label = constructions[frame.f_code](frame)
            if label:
                seen["called"] = seen["called"] or label
                raise Delegated(label)
        return None

    previous = sys.gettrace()
    sys.settrace(tracer)
    try:
        yield seen
    finally:
        sys.settrace(previous)


def _encode_tf_function(value):
    from dataclasses import replace

    from ...params import ShaftParams

    if not callable(value):
        return error(f"must be a function of the constants (a ShaftParams) that returns G and Gz, got {_describe(value)}")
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
            case["G"], case["Gz"] = _encode_lti(G), _encode_lti(Gz)
        cases.append(case)
    return {"type": "tf_function", "cases": cases}


def _encode_roots(value):
    if value is None:
        return error("is None: assign the array of poles or zeros (an empty list, [], if there are none)")
    if isinstance(value, (str, bytes, dict)):
        return error(f"must be numbers (an array of poles or zeros), got {_describe(value)}")
    try:
        raw = np.asarray(value, dtype=object).reshape(-1)
    except (TypeError, ValueError):
        raw = np.array([], dtype=object)
    if any(isinstance(v, (str, bytes, bool, np.bool_)) or v is None for v in raw.tolist()):
        return error("must hold numbers, not text, booleans or None (write -50, not \"-50\")")
    try:
        array = np.asarray(value, dtype=complex).reshape(-1)  # any orientation: a column is as good as a row
    except (TypeError, ValueError):
        return error(f"must be numbers (an array of poles or zeros), got {_describe(value)}")
    if array.size > 1000:
        return error(f"holds {array.size} values")
    form = {"type": "roots", "values": [[float(z.real), float(z.imag)] for z in array]}
    if np.ndim(value) == 2 and np.shape(value)[1] == 2 and not np.iscomplexobj(np.asarray(value)):
        form["pairs"] = True  # a table of (re, im) rows, maybe: the judge reads it so if that is what is right
    return form


def _encode_number(value):
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(-1)[0]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return error(f"must be a number, got {_describe(value)}")
    return {"type": "number", "value": float(value)}


def _jsonable_metadata(metadata):
    import json

    clean = {}
    for key, item in dict(metadata).items():
        try:
            json.dumps(item, allow_nan=True)
        except (TypeError, ValueError):
            continue
        clean[str(key)] = item
    return clean


def _encode_recording(value):
    from ...recording import COLUMNS, Recording

    if not isinstance(value, Recording):
        return error(f"must be a Recording (what run_open_loop, run_closed_loop and record_profile return), "
                     f"got {_describe(value)}")
    return {"type": "recording", "metadata": _jsonable_metadata(value.metadata),
            "columns": {c: pack_array(getattr(value, c)) for c in COLUMNS}}


def _encode_frequency_response(value):
    from ...frequency import FrequencyResponse

    if not isinstance(value, FrequencyResponse):
        return error(f"must be a FrequencyResponse (what measure_frequency_response returns), got {_describe(value)}")
    response = np.asarray(value.response, dtype=complex).reshape(-1)
    return {"type": "frequency_response", "input": str(value.input), "lab_time": float(value.lab_time),
            "omega": [float(w) for w in np.asarray(value.omega, dtype=float).reshape(-1)],
            "requested": [float(w) for w in np.asarray(value.requested, dtype=float).reshape(-1)],
            "response": [[float(h.real), float(h.imag)] for h in response],
            "metadata": _jsonable_metadata(value.metadata)}


def _encode_constants(value):
    """Rig constants: a LabParams (``fit.lab``) or a dict of some of its fields, name -> number."""
    import dataclasses

    from ...params import LabParams

    if isinstance(value, LabParams):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if not isinstance(value, dict) or not value:
        return error(f"must be a LabParams (fit.lab) or a dict of the rig's constants, got {_describe(value)}")
    values = {}
    for key, item in value.items():
        if not isinstance(key, str):
            return error(f"names its constants by strings, got {_describe(key)}")
        if isinstance(item, np.ndarray) and item.size == 1:
            item = item.reshape(-1)[0]
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Real) or not math.isfinite(item):
            return error(f"must hold numbers: {key} is {_describe(item)}")
        values[key] = float(item)
    return {"type": "constants", "values": values}


_ENCODERS = {
    "constants": _encode_constants,
    "tf": _encode_lti,
    "tf_function": _encode_tf_function,
    "roots": _encode_roots,
    "number": _encode_number,
    "recording": _encode_recording,
    "frequency_response": _encode_frequency_response,
}


def encode(kind, value):
    """The JSON form of ``value`` as an answer of ``kind``; never raises.

    Examples
    --------
    >>> encode("number", 2)
    {'type': 'number', 'value': 2.0}
    >>> encode("number", "0.25")["message"]
    "must be a number, got str '0.25'"
    >>> encode("roots", [[-1.0], [-2.0]])["values"]
    [[-1.0, 0.0], [-2.0, 0.0]]
    """
    if kind not in _ENCODERS:
        raise ValueError(f"unknown answer kind {kind!r}; known kinds are {sorted(_ENCODERS)}")
    try:
        return _ENCODERS[kind](value)
    except Exception as exc:  # a value of an unexpected shape must not stop a check or a grading run
        return error(f"could not be read ({type(exc).__name__}: {exc})")
