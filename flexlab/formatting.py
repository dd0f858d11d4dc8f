"""Stable, rounded text for numbers that notebooks print.

Committed notebook outputs are nbval's reference, so printed numbers must not
depend on the last bits of a LAPACK result (``-0.0`` against ``0.0``, a
``1e-17j`` imaginary part on a real pole). These helpers round first and
normalise signed zeros.
"""

from __future__ import annotations

import numpy as np

__all__ = ["format_number", "format_fixed", "format_complex", "format_roots"]


def format_number(x, digits=4):
    """Format a real number with ``digits`` significant digits, never as ``-0``.

    Examples
    --------
    >>> format_number(-0.0)
    '0'
    >>> format_number(3.14159265)
    '3.142'
    """
    x = float(x)
    text = f"{x:.{digits}g}"
    if float(text) == 0.0:
        return "0"
    return text


def format_fixed(x, decimals=1, width=0):
    """Format with a fixed number of decimals, right-aligned in ``width``, never as ``-0.0``.

    Examples
    --------
    >>> format_fixed(-0.04)
    '0.0'
    >>> format_fixed(-2.46, 1, 6)
    '  -2.5'
    """
    text = f"{float(x):.{decimals}f}"
    if float(text) == 0.0:
        text = f"{0.0:.{decimals}f}"
    return text.rjust(width)


def format_complex(z, digits=4, decimals=None):
    """Format a complex number as ``a ± bj``; real values (after rounding) as ``a``.

    Parameters
    ----------
    z : complex
        The number.
    digits : int, optional
        Significant digits of each part (used when ``decimals`` is None).
    decimals : int, optional
        Fixed number of decimals for both parts instead.

    Examples
    --------
    >>> format_complex(-1.2345678 + 2.7182818j)
    '-1.235 + 2.718j'
    >>> format_complex(-50 + 1e-15j)
    '-50'
    >>> format_complex(-1.23456 - 2.71828j, decimals=4)
    '-1.2346 - 2.7183j'
    """
    z = complex(z)
    # a part below the printed precision of |z| is round-off: -50 + 1e-15j is -50
    negligible = abs(z) * 10.0 ** -(digits + 1)
    re = 0.0 if abs(z.real) < negligible else z.real
    im = 0.0 if abs(z.imag) < negligible else z.imag
    fmt = (lambda v: f"{v:.{decimals}f}") if decimals is not None else (lambda v: format_number(v, digits))
    real, imag = fmt(re), fmt(abs(im))
    real = "0" if float(real) == 0.0 else real
    if float(imag) == 0.0:
        return real
    sign = "-" if z.imag < 0 else "+"
    return f"{real} {sign} {imag}j"


def format_roots(roots, digits=4, decimals=None):
    """Format poles or zeros as a comma-separated list, ``(none)`` if empty.

    Examples
    --------
    >>> format_roots([-0.55, -50])
    '-0.55, -50'
    >>> format_roots([])
    '(none)'
    """
    roots = np.asarray(roots, dtype=complex).reshape(-1)  # a column is as good as a row
    if roots.size == 0:
        return "(none)"
    return ", ".join(format_complex(r, digits, decimals) for r in roots)
