"""Tests of flexlab.course.verdicts.encoding: packed arrays exact both ways, and refused before they are unpacked."""

import base64
import zlib

import numpy as np
import pytest

from flexlab.course.verdicts.encoding import describe, error, jsonable_metadata, pack_array, unpack_array


def test_a_packed_array_comes_back_exactly():
    values = np.array([0.0, -1.5e-300, np.pi, np.nan, np.inf, -0.0, 1e300])
    back = unpack_array(pack_array(values))
    assert back.dtype == float and np.array_equal(back, values, equal_nan=True)
    assert np.signbit(back[5])  # even the sign of a zero
    assert unpack_array(pack_array([])).size == 0


@pytest.mark.parametrize("packed, said", [
    ({"n": 3, "zlib": base64.b64encode(zlib.compress(bytes(16))).decode()}, "does not match its count"),
    ({"n": 2, "zlib": "not base64!"}, "cannot be read"),
    ({"n": -1, "zlib": ""}, "a packed array of -1 values"),
    ({"n": "2", "zlib": ""}, "not a packed array"),
    ([1.0, 2.0], "not a packed array"),
])
def test_a_bad_packed_array_is_refused_saying_why(packed, said):
    with pytest.raises(ValueError, match=said):
        unpack_array(packed)


def test_the_declared_count_is_checked_before_decompressing():
    bomb = {"n": 10**8, "zlib": base64.b64encode(zlib.compress(bytes(8 * 10**6), 9)).decode()}
    with pytest.raises(ValueError, match="a packed array of 100000000 values \\(at most 1000\\)"):
        unpack_array(bomb, limit=1000)


def test_errors_and_descriptions_are_short():
    assert error("x" * 2000) == {"type": "error", "message": "x" * 500}
    assert describe("a" * 100) == "str '" + "a" * 39 + "…"
    assert jsonable_metadata({"plant": "virtual rig", "seed": 3, "f": object(), 4: [1, 2]}) == {
        "plant": "virtual rig", "seed": 3, "4": [1, 2]}  # what JSON cannot hold is left out, keys as text
