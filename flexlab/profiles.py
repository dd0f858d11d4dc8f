"""The kit's test signals (its function selector) as named profiles.

Each profile is a sequence of levels, each held for a while, sampled at ``Ts``.
Open-loop profiles give ``(u, z)``; closed-loop profiles give ``(r, z)``. The
defaults are documented per function; every one can be changed by keyword.

=========================  =========  ============================================
profile                    kit        what is applied
=========================  =========  ============================================
``input_steps``            fcnsel 2   voltage steps up, down through zero, back
``disturbance_steps``      fcnsel 3   u = 0, positive and negative load steps
``reference_steps``        fcnsel 4   speed steps 0, 50, 100, 50, 0, -50, ... rad/s
``closed_loop_disturbance`` fcnsel 5  at +50, 0, -50 rad/s: load steps + and -
=========================  =========  ============================================
"""

from __future__ import annotations

import numpy as np

from .params import check_number

__all__ = ["PROFILES", "profile", "staircase", "input_steps", "disturbance_steps", "reference_steps",
           "closed_loop_disturbance"]


def staircase(levels, hold, Ts=1e-3):
    """Piecewise-constant signal: each of ``levels`` held for ``hold`` seconds.

    Parameters
    ----------
    levels : sequence of float
        The levels, in order.
    hold : float or sequence of float
        Duration of each level in s (one value for all, or one per level).
    Ts : float, optional
        Sample time in s.

    Returns
    -------
    numpy.ndarray
        ``round(hold / Ts)`` samples per level.

    Raises
    ------
    ValueError
        For no levels, non-finite levels, or holds shorter than one sample.

    Examples
    --------
    >>> staircase([0, 1], hold=2e-3, Ts=1e-3)
    array([0., 0., 1., 1.])
    """
    Ts = check_number("Ts", Ts, unit="s")
    levels = np.asarray(levels, dtype=float).reshape(-1)
    if levels.size == 0 or not np.all(np.isfinite(levels)):
        raise ValueError("levels must be a non-empty sequence of finite numbers")
    holds = np.broadcast_to(np.asarray(hold, dtype=float), levels.shape)
    if not np.all(np.isfinite(holds)) or np.any(holds < Ts):
        raise ValueError(f"hold must be finite and at least one sample (Ts = {Ts} s) long")
    counts = np.rint(holds / Ts).astype(int)
    return np.repeat(levels, counts)


def input_steps(Ts=1e-3, levels=(0.0, 5.0, 10.0, 5.0, -5.0, -10.0, -5.0, 0.0), hold=8.0):
    """Open loop, fcnsel 2: drive-voltage steps up, down through zero speed and back (V).

    Returns
    -------
    u, z : numpy.ndarray
        ``z`` is zero throughout.
    """
    u = staircase(levels, hold, Ts)
    return u, np.zeros_like(u)


def disturbance_steps(Ts=1e-3, levels=(0.0, 0.3, 0.0, -0.3, 0.0), hold=8.0):
    """Open loop, fcnsel 3: ``u = 0`` and load-current steps, positive and negative (A).

    Returns
    -------
    u, z : numpy.ndarray
    """
    z = staircase(levels, hold, Ts)
    return np.zeros_like(z), z


def reference_steps(Ts=1e-3, levels=(0.0, 50.0, 100.0, 50.0, 0.0, -50.0, -100.0, -50.0, 0.0), hold=4.0):
    """Closed loop, fcnsel 4: a sequence of speed steps (rad/s).

    Returns
    -------
    r, z : numpy.ndarray
        ``z`` is zero throughout.
    """
    r = staircase(levels, hold, Ts)
    return r, np.zeros_like(r)


def closed_loop_disturbance(Ts=1e-3, speeds=(50.0, 0.0, -50.0), loads=(0.0, 0.3, 0.0, -0.3, 0.0), hold=3.0):
    """Closed loop, fcnsel 5: at each reference speed, load-current steps + and -.

    Parameters
    ----------
    speeds : sequence of float
        Reference speeds in rad/s, each held for the whole load sequence.
    loads : sequence of float
        Load-current levels in A applied at each speed.
    hold : float
        Duration of each load level in s.

    Returns
    -------
    r, z : numpy.ndarray
    """
    speeds = np.asarray(speeds, dtype=float).reshape(-1)
    z_one = staircase(loads, hold, Ts)
    r = staircase(speeds, hold * len(loads), Ts)
    z = np.tile(z_one, speeds.size)
    return r, z[: r.size]


PROFILES = {
    "input_steps": input_steps,
    "disturbance_steps": disturbance_steps,
    "reference_steps": reference_steps,
    "closed_loop_disturbance": closed_loop_disturbance,
}


def profile(name, **options):
    """A profile by name, e.g. ``profile("input_steps", hold=3.0)``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; known profiles are {sorted(PROFILES)}")
    return PROFILES[name](**options)
