"""Independent, closed-form results that the tests compare the package against.

Eliminating the twist from eq. (1.11) by hand, with ``a = Kv + Kt Ku / R`` and ``b = Kt / R``:

    W1 = (b (J s² + Kv s + f) U - f Kt Z) / D3,   Y = W1 / (T1 s + 1),
    D3 = J² s³ + J (a + Kv) s² + (2 J f + a Kv) s + f (a + Kv).
"""

import numpy as np

from flexlab import ShaftParams


def closed_form(p=None):
    """(num_G, num_Gz, den) of the hand derivation, coefficients highest power first."""
    p = ShaftParams() if p is None else p
    a = p.Kv + p.Kt * p.Ku / p.R
    b = p.Kt / p.R
    d3 = np.array([p.J**2, p.J * (a + p.Kv), 2 * p.J * p.f + a * p.Kv, p.f * (a + p.Kv)])
    den = np.polymul([p.T1, 1.0], d3)
    return b * np.array([p.J, p.Kv, p.f]), np.array([-p.f * p.Kt]), den


def antiresonance(p=None):
    """Damped frequency of the zeros of J s² + Kv s + f, rad/s."""
    p = ShaftParams() if p is None else p
    return float(np.sqrt(p.f / p.J - (p.Kv / (2 * p.J)) ** 2))


def resonance(p=None):
    """Damped frequency of the complex pole pair of the closed-form denominator, rad/s."""
    roots = np.roots(closed_form(p)[2])
    return float(max(roots.imag))


def dc_gains(p=None):
    """Steady-state gains of G and Gz from the torque balance over the whole shaft."""
    p = ShaftParams() if p is None else p
    braking = 2 * p.Kv + p.Kt * p.Ku / p.R
    return p.Kt / p.R / braking, -p.Kt / braking
