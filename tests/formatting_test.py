"""Tests of flexlab.formatting: stable text for printed numbers."""

import numpy as np
import pytest

from flexlab import format_complex, format_number, format_roots


@pytest.mark.parametrize("value, text", [(-0.0, "0"), (-1e-17, "-1e-17"), (22.727272, "22.73"), (-90.909, "-90.91"),
                                         (3.094e4, "3.094e+04")])
def test_format_number(value, text):
    assert format_number(value) == text


def test_signed_zero_parts_are_normalised():
    assert format_complex(complex(-0.0, -0.0)) == "0"
    assert format_complex(complex(-1e-20, 3.0)) == "0 + 3j"
    assert format_complex(complex(-50, -1e-15)) == "-50"
    assert format_complex(complex(-50, -1e-15), decimals=2) == "-50.00"


def test_conjugates_print_symmetrically():
    z = -0.27226372 + 7.03061911j
    assert format_complex(z, decimals=4) == "-0.2723 + 7.0306j"
    assert format_complex(np.conj(z), decimals=4) == "-0.2723 - 7.0306j"


def test_format_roots():
    assert format_roots([]) == "(none)"
    assert format_roots(np.array([-0.55, -50 + 0j])) == "-0.55, -50"
