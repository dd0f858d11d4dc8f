"""Physical constants of the flexible shaft and their validation.

The nominal model of the manual (eq. 1.11) has seven constants, kept in the
frozen dataclass :class:`ShaftParams`. Every value is checked when the object
is built, so a typo (``J=0``, ``J='big'``, a NaN from an earlier cell) fails at
once with a message that names the field and what it allows, instead of
surfacing later as a singular matrix deep inside numpy.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

__all__ = ["ShaftParams", "J_NOMINAL", "J_INCREASED", "check_number"]

#: Inertia of each flywheel with its half shaft, kg m² (the manual's value).
J_NOMINAL = 402e-6

#: Task 6's increased inertia, kg m²: twice the nominal value.
J_INCREASED = 804e-6


def check_number(name, value, *, minimum=0.0, inclusive=False, unit=""):
    """Return ``value`` as a float after checking that it is a finite real number.

    Parameters
    ----------
    name : str
        Name of the parameter, used in the error message.
    value : object
        The value to check.
    minimum : float, optional
        Lower bound (default 0).
    inclusive : bool, optional
        If True the bound itself is allowed (``value >= minimum``), otherwise
        ``value > minimum`` is required.
    unit : str, optional
        Unit shown in the error message.

    Returns
    -------
    float
        The validated value.

    Raises
    ------
    TypeError
        If ``value`` is not a real number (strings, complex numbers and bools
        are refused).
    ValueError
        If ``value`` is NaN, infinite or below the bound.

    Examples
    --------
    >>> check_number("J", 402e-6, unit="kg m²")
    0.000402
    """
    relation = ">=" if inclusive else ">"
    allowed = f"a finite real number {relation} {minimum:g}" + (f" (in {unit})" if unit else "")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be {allowed}, got {value!r} of type {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    if value < minimum or (value == minimum and not inclusive):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return value


@dataclass(frozen=True)
class ShaftParams:
    """Constants of the nominal flexible-shaft model (manual eq. 1.11).

    Both flywheels are taken as equal, the spring as undamped and both motors
    as equal, as the manual assumes for the nominal model.

    Parameters
    ----------
    J : float
        Inertia of each flywheel with its half shaft, kg m² (> 0).
    R : float
        Motor resistance, Ω (> 0).
    Kt : float
        Torque constant, N m/A (> 0).
    Ku : float
        Back-emf constant, V s/rad (> 0).
    Kv : float
        Viscous friction coefficient of each bearing, N m s/rad (>= 0).
    f : float
        Spring constant, N m/rad (> 0).
    T1 : float
        Time constant of the speed-measurement low-pass, s (> 0).

    Raises
    ------
    TypeError
        If a field is not a real number.
    ValueError
        If a field is NaN, infinite or outside its range; the message names
        the field and its allowed range.

    Examples
    --------
    >>> from dataclasses import replace
    >>> p = ShaftParams()
    >>> p.J
    0.000402
    >>> replace(p, J=J_INCREASED).J
    0.000804
    """

    J: float = J_NOMINAL
    R: float = 4.0
    Kt: float = 0.04
    Ku: float = 0.04
    Kv: float = 2.0e-5
    f: float = 0.01
    T1: float = 0.02

    #: field -> (unit, zero allowed)
    _RULES = {
        "J": ("kg m²", False),
        "R": ("Ω", False),
        "Kt": ("N m/A", False),
        "Ku": ("V s/rad", False),
        "Kv": ("N m s/rad", True),
        "f": ("N m/rad", False),
        "T1": ("s", False),
    }

    def __post_init__(self):
        for field in fields(self):
            unit, zero_allowed = self._RULES[field.name]
            value = check_number(
                f"ShaftParams.{field.name}",
                getattr(self, field.name),
                inclusive=zero_allowed,
                unit=unit,
            )
            # frozen dataclass: store the float form of e.g. numpy scalars
            object.__setattr__(self, field.name, value)
