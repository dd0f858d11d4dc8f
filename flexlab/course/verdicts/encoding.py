"""The JSON form of an answer: what the self-check judges and what the grader reads out of a kernel.

An answer is encoded where it lives, in the notebook's kernel, into plain JSON
types; each kind's judge (:mod:`.kinds`) reads only that form. The self-check
(:func:`flexlab.check`) encodes the live value and judges it in the same
process, the grader encodes it inside the sandboxed kernel after every cell and
judges the file, so both reach the same verdict by the same code.

Encoding never raises: a value that has no form of its kind becomes
``{"type": "error", "message": ...}``, which the judges turn into a verdict
that says what was wrong with it.

The forms (each made by its kind's module; :func:`.kinds.encode` picks it):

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
import zlib

import numpy as np

__all__ = ["error", "describe", "pack_array", "unpack_array", "jsonable_metadata"]


def error(message):
    """The form of a value that could not be encoded."""
    return {"type": "error", "message": str(message)[:500]}


def describe(value):
    text = repr(value)
    return f"{type(value).__name__} {text[:40]}{'…' if len(text) > 40 else ''}"


def pack_array(values):
    """A float array as compressed base64 text (exact, NaN kept): recordings are megabytes as JSON numbers."""
    array = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(-1))
    # level 1: measured floats (their low bits are noise) shrink as little at 6, which takes two to four times as long
    return {"n": int(array.size), "zlib": base64.b64encode(zlib.compress(array.tobytes(), 1)).decode("ascii")}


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


def jsonable_metadata(metadata):
    import json

    clean = {}
    for key, item in dict(metadata).items():
        try:
            json.dumps(item, allow_nan=True)
        except (TypeError, ValueError):
            continue
        clean[str(key)] = item
    return clean
