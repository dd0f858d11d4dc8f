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
from dataclasses import dataclass, fields, replace

__all__ = ["ShaftParams", "LabParams", "J_NOMINAL", "J_INCREASED", "check_number", "VARIED", "VARIANT_SPREAD",
           "RIG_VARIANT_ENV", "rig_variant_seed", "rig_constants", "default_rig", "DATASHEET_TOLERANCE",
           "check_whole"]

#: Inertia of each flywheel with its half shaft, kg m² (the manual's value).
J_NOMINAL = 402e-6

#: Task 6's increased inertia, kg m²: twice the nominal value.
J_INCREASED = 804e-6

#: The constants in which one rig differs from another of the kit (:meth:`LabParams.variant`): the mechanics.
#: The motor's data-sheet constants (R, L, Kt, Ku), the control unit's (T1, Ts) and the limits are the same.
VARIED = ("J1", "J2", "f", "d", "Kv1", "Kv2", "Mc", "Ms")
#: How far a variant's constants lie from the shipped ones: each moved by this share at least and at most, up
#: or down. At least 0.5 %, ten times the fit's standard error of the inertias and the spring: a fit tells
#: the rigs apart. At most 1.5 %: a design right on the shipped rig (the fastest the specification allows
#: included) stays right on every variant (tests/params_test.py tries 30).
VARIANT_SPREAD = (0.005, 0.015)
#: The motor's data-sheet constants, which a fit from u to y takes as given (it cannot tell a torque in N m from
#: an inertia in kg m², only their ratio), and their relative standard uncertainty. The manual gives none; these
#: are what a small DC motor's catalogue values hold to (its winding's resistance also drifts 0.4 %/K with the
#: temperature). "Kt" moves Ku with it: in SI units the torque and back-emf constants are one constant of the motor.
#: The motor module's dead zone is known to half its size (a bridge's dead time, which a module may partly make
#: up for): a fit cannot tell it from the friction, which in steady motion needs the same voltage.
DATASHEET_TOLERANCE = {"R": 0.05, "L": 0.2, "Kt": 0.05, "dead_zone": 0.5}
#: The environment variable that makes :class:`flexlab.VirtualLab` a variant: its seed (``flexlab grade`` sets
#: it in each submission's kernel, from a secret of the grading run and the student).
RIG_VARIANT_ENV = "FLEXLAB_RIG_VARIANT"


def rig_variant_seed():
    """The seed of the rig variant this process runs on (:data:`RIG_VARIANT_ENV`), or None: the shipped rig.

    Raises
    ------
    ValueError
        If the variable is set to anything but a whole number >= 0.
    """
    import os

    text = os.environ.get(RIG_VARIANT_ENV, "").strip()
    if not text:
        return None
    if not text.isdigit():
        raise ValueError(f"{RIG_VARIANT_ENV} must be a whole number >= 0 (a rig variant's seed), got {text!r}")
    return int(text)


def check_whole(name, value, minimum=0, below=None):
    """Return ``value`` as an int after checking that it is a whole number >= ``minimum`` (and < ``below``).

    Parameters
    ----------
    name : str
        Name of the parameter, used in the error message.
    value : object
        The value to check (bools are refused; numpy's integers are whole numbers).
    minimum : int, optional
        The least value allowed.
    below : int, optional
        A bound the value must stay under.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        Naming the parameter and what it may be.

    Examples
    --------
    >>> check_whole("lags", 25, minimum=1)
    25
    """
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum
            or (below is not None and value >= below)):
        bound = f" and below {below}" if below is not None else ""
        raise ValueError(f"{name} must be a whole number >= {minimum}{bound}, got {value!r}")
    return int(value)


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


def _validate_fields(obj, rules):
    """Check every field named in ``rules`` (field -> (unit, zero allowed)) and store it as a float."""
    for name, (unit, zero_allowed) in rules.items():
        value = check_number(f"{type(obj).__name__}.{name}", getattr(obj, name), inclusive=zero_allowed, unit=unit)
        object.__setattr__(obj, name, value)  # frozen dataclass: keep the float form of e.g. numpy scalars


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
        _validate_fields(self, self._RULES)


@dataclass(frozen=True)
class LabParams:
    """Constants of the virtual lab rig, which is close to the nominal model but not equal to it.

    The rig departs from :class:`ShaftParams` the way real hardware does:
    unequal flywheels, a damped spring, Coulomb friction with stiction, motor
    inductance, a quantised encoder, supply and load-current limits, and a
    little torque ripple. The committed values are documented in
    ``data/lab_params.toml``; :meth:`from_toml` loads that file or a real
    rig's calibration in the same format.

    Parameters
    ----------
    J1, J2 : float
        Inertias of the driven and of the load flywheel, kg m² (> 0).
    f : float
        Spring constant, N m/rad (> 0).
    d : float
        Spring damping, N m s/rad (>= 0).
    Kv1, Kv2 : float
        Viscous friction of each bearing, N m s/rad (>= 0).
    Mc : float
        Coulomb friction torque per bearing, N m (>= 0).
    Ms : float
        Stiction (breakaway) torque per bearing, N m (>= Mc).
    R : float
        Resistance of motor 1, Ω (> 0).
    L : float
        Inductance of motor 1, H (> 0); its time constant L/R is shorter than
        Ts, which the exact discretisation handles.
    Kt, Ku : float
        Torque and back-emf constants, N m/A and V s/rad (> 0).
    T1 : float
        Time constant of the digital speed low-pass, s (> 0).
    Ts : float
        Sample time, s (> 0).
    encoder_counts : int
        Encoder counts per revolution (>= 1).
    u_max : float
        Supply limit: the drive voltage is limited to ±u_max, V (> 0).
    z_max : float
        Load-current limit: ±z_max, A (> 0).
    torque_noise : float
        Standard deviation of the torque ripple on flywheel 1 per sample while it turns (the commutator's: a
        flywheel at rest does not feel it), N m (>= 0).
    dead_zone : float
        The motor module's dead zone, V (>= 0): a command within it of zero puts out nothing, one beyond it that
        much less (the dead time of its bridge's switching, the same share of every pulse). A constant of the
        module's data sheet, with the motor's (:data:`DATASHEET_TOLERANCE`).
    brush_drop : float
        The voltage motor 1's brushes take, V (>= 0): its current flows only while the voltage beyond the back-emf
        exceeds it, and with that much less (0: none, the current flows both ways freely).
    cogging_torque : float
        Amplitude of motor 1's cogging torque on flywheel 1, N m (>= 0, below ``Ms`` so that a rig at rest stays
        at rest): ``cogging_torque sin(cogging_periods theta1 + phase)``, locked to the angle, felt at
        standstill too (a stuck flywheel breaks away where its drive and its cogging together exceed ``Ms``). The
        angle the rig rests at when a measurement begins, and so the phase, is its own for each measurement
        (seeded). 0: none.
    cogging_periods : int
        Periods of the cogging torque per revolution (>= 1): the motor's detents.

    Raises
    ------
    TypeError, ValueError
        If a field is not a number of its allowed range; the message names it.
    """

    J1: float = 410e-6
    J2: float = 395e-6
    f: float = 0.0102
    d: float = 1e-4
    Kv1: float = 2.4e-5
    Kv2: float = 2.0e-5
    Mc: float = 0.8e-3
    Ms: float = 1.4e-3
    R: float = 4.05
    L: float = 2e-3
    Kt: float = 0.0398
    Ku: float = 0.0398
    T1: float = 0.02
    Ts: float = 1e-3
    encoder_counts: int = 2000
    u_max: float = 24.0
    z_max: float = 1.0
    torque_noise: float = 2e-5
    dead_zone: float = 0.05
    brush_drop: float = 0.0
    cogging_torque: float = 0.0
    cogging_periods: int = 12

    _RULES = {
        "J1": ("kg m²", False), "J2": ("kg m²", False), "f": ("N m/rad", False), "d": ("N m s/rad", True),
        "Kv1": ("N m s/rad", True), "Kv2": ("N m s/rad", True), "Mc": ("N m", True), "Ms": ("N m", True),
        "R": ("Ω", False), "L": ("H", False), "Kt": ("N m/A", False), "Ku": ("V s/rad", False),
        "T1": ("s", False), "Ts": ("s", False), "u_max": ("V", False), "z_max": ("A", False),
        "torque_noise": ("N m", True), "dead_zone": ("V", True), "brush_drop": ("V", True),
        "cogging_torque": ("N m", True),
    }

    def __post_init__(self):
        object.__setattr__(self, "encoder_counts", check_whole("LabParams.encoder_counts", self.encoder_counts, 1))
        object.__setattr__(self, "cogging_periods", check_whole("LabParams.cogging_periods", self.cogging_periods, 1))
        _validate_fields(self, self._RULES)
        if self.Ms < self.Mc:
            raise ValueError(f"LabParams.Ms (stiction, {self.Ms!r} N m) must be >= LabParams.Mc (Coulomb friction, {self.Mc!r} N m)")
        if self.cogging_torque and self.cogging_torque >= self.Ms:
            raise ValueError(f"LabParams.cogging_torque ({self.cogging_torque!r} N m) must be below LabParams.Ms "
                             f"(stiction, {self.Ms!r} N m): a rig at rest would not stay at rest")

    @classmethod
    def from_toml(cls, path):
        """Load rig constants from a TOML file with a ``[rig]`` table.

        Keys that the file leaves out keep their defaults; an unknown key is an error.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        LabParams

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ValueError
            If the file is not valid TOML, has no ``[rig]`` table, or names an unknown constant.
        """
        import tomllib
        from pathlib import Path

        path = Path(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{path} is not valid TOML: {exc}") from None
        table = data.get("rig")
        if not isinstance(table, dict):
            raise ValueError(f"{path} must have a [rig] table with the rig's constants")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ValueError(f"{path}: unknown rig constants {unknown}; allowed are {sorted(known)}")
        return cls(**table)

    def variant(self, seed):
        """Another rig of the kit: each of :data:`VARIED` moved by 0.5 to 1.5 % (:data:`VARIANT_SPREAD`), up or down.

        The same seed gives the same rig. Stiction stays at least the Coulomb friction, and above the cogging
        torque.

        Parameters
        ----------
        seed : int
            A whole number >= 0.

        Examples
        --------
        >>> shipped = LabParams()
        >>> rig = shipped.variant(7)
        >>> rig == shipped.variant(7), all(0.005 <= abs(getattr(rig, n) / getattr(shipped, n) - 1) <= 0.015
        ...                                 for n in ("J1", "J2", "f"))
        (True, True)
        """
        import numpy as np

        rng = np.random.default_rng([check_whole("seed", seed), 0x7269])  # a stream of its own, apart from the ripple's seeds
        least, most = VARIANT_SPREAD
        shares = rng.uniform(least, most, len(VARIED)) * rng.choice([-1.0, 1.0], len(VARIED))
        changed = {name: getattr(self, name) * (1.0 + float(share)) for name, share in zip(VARIED, shares)}
        # the stiction stays at least the Coulomb friction, and above a cogging torque (the rig rests)
        changed["Ms"] = max(changed["Ms"], changed["Mc"],
                            math.nextafter(self.cogging_torque, math.inf) if self.cogging_torque else 0.0)
        return replace(self, **changed)

    def nominal(self):
        """The closest nominal model: :class:`ShaftParams` with averaged inertias and friction."""
        return ShaftParams(J=(self.J1 + self.J2) / 2, R=self.R, Kt=self.Kt, Ku=self.Ku,
                           Kv=(self.Kv1 + self.Kv2) / 2, f=self.f, T1=self.T1)


def rig_constants(variant):
    """The constants of the kit's rig ``variant`` (:meth:`LabParams.variant`); None: the shipped ones."""
    return LabParams() if variant is None else LabParams().variant(variant)


def default_rig():
    """The constants of the rig this process measures, :class:`flexlab.VirtualLab`'s by default.

    The shipped ones (``data/lab_params.toml``), or the variant :data:`RIG_VARIANT_ENV` names (in a graded run).
    """
    return rig_constants(rig_variant_seed())
