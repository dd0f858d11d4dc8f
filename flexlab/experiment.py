"""Running experiments: open-loop and closed-loop runs of any plant, recorded.

Both runners keep the timing convention of :class:`~flexlab.recording.Recording`:
``y[0]`` comes from ``plant.reset()``, and ``u[n]``, ``z[n]`` act over the
sample after ``y[n]`` was measured, so the last ``u`` and ``z`` have no
measured effect.
"""

from __future__ import annotations

import math

import numpy as np

from .recording import Recording

__all__ = ["run_open_loop", "run_closed_loop", "check_inputs", "plateaus", "record_profile", "step_characteristics"]


def _as_signal(name, value, length=None):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a one-dimensional array of numbers") from None
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty one-dimensional array, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        first = int(np.flatnonzero(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {float(array[first])!r} at sample {first}")
    if length is not None and array.size != length:
        raise ValueError(f"{name} must have the same length as the other signals ({length}), got {array.size}")
    return array


def check_inputs(plant, u, z, clip=False):
    """Validate open-loop inputs against the plant's limits.

    Parameters
    ----------
    plant : Plant
    u, z : array_like
        Drive voltage (V) and load current (A), one value per sample.
    clip : bool, optional
        If False (default), samples beyond ``plant.u_max`` or ``plant.z_max``
        are an error. If True they are clipped to the limits, and the counts are
        returned so the recording can report them.

    Returns
    -------
    u, z : numpy.ndarray
    clipped : dict
        ``{"u": count, "z": count}`` of clipped samples.

    Raises
    ------
    ValueError
        For unequal lengths, NaN or inf, or (without ``clip``) values beyond the limits.
    """
    u = _as_signal("u", u)
    z = _as_signal("z", z, u.size)
    clipped = {}
    for name, signal, limit, unit in (("u", u, plant.u_max, "V"), ("z", z, plant.z_max, "A")):
        beyond = np.abs(signal) > limit
        clipped[name] = int(beyond.sum())
        if clipped[name] and not clip:
            first = int(np.flatnonzero(beyond)[0])
            raise ValueError(f"{name} exceeds the plant's limit of ±{limit:g} {unit} at {clipped[name]} samples "
                             f"(first: {signal[first]:g} at sample {first}); pass clip=True to clip and report")
    return np.clip(u, -plant.u_max, plant.u_max), np.clip(z, -plant.z_max, plant.z_max), clipped


def run_open_loop(plant, u, z, clip=False, metadata=None):
    """Apply ``u`` and ``z`` to ``plant`` from its initial state and record the response.

    Parameters
    ----------
    plant : Plant
        A :class:`~flexlab.plant.LinearPlant`, :class:`~flexlab.plant.VirtualLab` or a real rig.
    u, z : array_like
        Drive voltage (V) and load current (A) per sample.
    clip : bool, optional
        Clip inputs beyond the plant's limits (and report it) instead of refusing them.
    metadata : dict, optional
        Added to the recording's metadata (e.g. the profile's name).

    Returns
    -------
    Recording
        ``r`` is NaN (no reference); the metadata note the plant, ``Ts`` and clip counts.

    Examples
    --------
    >>> from flexlab import LinearPlant
    >>> rec = run_open_loop(LinearPlant(), [6.0] * 1000, [0.0] * 1000)
    >>> len(rec), rec.metadata["mode"]
    (1000, 'open loop')
    """
    u, z, clipped = check_inputs(plant, u, z, clip)
    y = np.empty(u.size)
    y[0] = plant.reset()
    y[1:] = plant.simulate(u[:-1], z[:-1])
    meta = {**plant.metadata(), "mode": "open loop", "clipped_u": clipped["u"], "clipped_z": clipped["z"],
            **(metadata or {})}
    t = np.arange(u.size) * plant.Ts
    return Recording(t=t, r=np.full(u.size, np.nan), u=u, z=z, y=y, metadata=meta)


def run_closed_loop(plant, controller, r, z, metadata=None, progress=False, fast=True):
    """Run ``controller`` in feedback around ``plant`` and record the response.

    At each sample the controller gets the reference and the measurement,
    ``u[n] = controller.step(r[n], y[n])``, and the plant holds ``u[n]`` and
    ``z[n]`` for one period.

    Parameters
    ----------
    plant : Plant
    controller : object
        With ``reset()`` and ``step(r, y) -> u``.
    r, z : array_like
        Reference speed (rad/s) and load current (A) per sample.
    metadata : dict, optional
        Added to the recording's metadata.
    progress : bool, optional
        Show a progress bar (long runs).
    fast : bool, optional
        Take the plant's fast path (:meth:`~flexlab.plant.Plant.stepper`) and the controller's own loop where
        it has one (:meth:`~flexlab.pi.DiscretePI.fast_loop`): the same samples, bit
        for bit. False calls ``plant.step`` and ``controller.step`` once per sample, as a real rig
        without a fast path is run.

    Returns
    -------
    Recording

    Raises
    ------
    ValueError
        For bad ``r`` or ``z`` (lengths, NaN, load beyond the plant's limit), or a
        controller command that is not finite (the sample is named).
    """
    r = _as_signal("r", r)
    z = _as_signal("z", z, r.size)
    if np.any(np.abs(z) > plant.z_max):
        raise ValueError(f"z exceeds the plant's limit of ±{plant.z_max:g} A")
    for method in ("reset", "step"):
        if not callable(getattr(controller, method, None)):
            raise TypeError(f"controller must have a {method}() method")
    from tqdm.auto import tqdm

    y0 = plant.reset()
    controller.reset()
    offer = getattr(plant, "stepper", None) if fast else None  # a real rig may offer only step()
    stepper = offer(r.size - 1) if offer is not None else None  # the plant's fast path: the same samples as step
    bar = tqdm(total=r.size, desc="closed loop", unit="sample", disable=not progress, miniters=1000)
    try:
        u, y = _closed_loop(stepper.step if stepper is not None else plant.step, controller, r.tolist(),
                            z.tolist(), float(y0), plant.Ts, bar, inline=fast)
    finally:
        if stepper is not None:
            stepper.close()
        bar.close()
    meta = {**plant.metadata(), "mode": "closed loop", **(metadata or {})}
    for attribute in ("Kp", "Ki", "Ts", "u_max"):  # what a grader needs to re-run the controller's law
        if isinstance(getattr(controller, attribute, None), (int, float, np.floating)):
            meta.setdefault(attribute, float(getattr(controller, attribute)))
    if isinstance(getattr(controller, "anti_windup", None), bool):
        meta.setdefault("anti_windup", controller.anti_windup)
    t = np.arange(r.size) * plant.Ts
    return Recording(t=t, r=r, u=np.array(u), z=z, y=np.array(y), metadata=meta)


def _bad_command(command, n, Ts):
    return ValueError(f"the controller commanded u = {command!r} at sample {n} (t = {n * Ts:g} s)")


def _closed_loop(step, controller, r, z, y0, Ts, bar, inline=True):
    """The sample loop: ``u[n] = controller.step(r[n], y[n])``, ``y[n+1] = step(u[n], z[n])``; lists out."""
    N = len(r)
    u, y = [0.0] * N, [0.0] * N
    y[0] = y0
    fast = getattr(controller, "fast_loop", None) if inline else None  # a controller's own loop (DiscretePI's)
    if fast is not None:
        u, bad = fast(step, r, z, y, bar.update)
        if bad is not None:
            raise _bad_command(u[bad], bad, Ts)
        return u, y
    for n in range(N):
        command = float(controller.step(r[n], y[n]))
        if not math.isfinite(command):
            raise _bad_command(command, n, Ts)
        u[n] = command
        if n + 1 < N:
            y[n + 1] = step(command, z[n])
        if n % 1000 == 999:
            bar.update(1000)
    bar.update(N % 1000)
    return u, y


def plateaus(recording, column="u"):
    """The stretches where ``column`` is constant, with the speed reached at the end of each.

    Parameters
    ----------
    recording : Recording
    column : {"u", "z", "r"}
        The piecewise-constant signal that defines the stretches.

    Returns
    -------
    list of dict
        One per stretch: ``start`` and ``end`` (s), ``level`` (the column's
        value), ``y_end`` (mean of y over the last 5 % of the stretch, at least
        one sample: the settled speed if the stretch was long enough), and
        ``peak_error`` (largest ``|r - y|`` in the stretch; NaN without a reference).

    Raises
    ------
    ValueError
        For a column other than u, z or r.

    Examples
    --------
    >>> from flexlab import LinearPlant, input_steps
    >>> rec = run_open_loop(LinearPlant(), *input_steps(levels=(0, 6), hold=20.0))
    >>> [round(p["y_end"], 1) for p in plateaus(rec)]
    [0.0, 136.4]
    """
    if column not in ("u", "z", "r"):
        raise ValueError(f"column must be 'u', 'z' or 'r', got {column!r}")
    signal = getattr(recording, column)
    edges = np.flatnonzero(np.diff(signal) != 0) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [signal.size]])
    result = []
    for a, b in zip(starts, ends):
        tail = max(1, (b - a) // 20)
        error = np.abs(recording.r[a:b] - recording.y[a:b])
        result.append({"start": float(recording.t[a]), "end": float(recording.t[b - 1] + recording.Ts),
                       "level": float(signal[a]), "y_end": float(recording.y[b - tail : b].mean()),
                       "peak_error": float(error.max()) if np.all(np.isfinite(error)) else math.nan})
    return result


def record_profile(name, plant, replay_from=None, **options):
    """Run a named open-loop profile on ``plant``, or replay its recording from a folder.

    This is how a notebook switches between the virtual rig and a real rig's
    recordings with one parameter.

    Parameters
    ----------
    name : {"input_steps", "disturbance_steps"}
        The profile (see :mod:`flexlab.profiles`).
    plant : Plant
        Used when ``replay_from`` is None.
    replay_from : str or Path, optional
        A folder holding ``NAME.csv`` or ``NAME.csv.gz`` in the recording format.
    **options
        Passed to the profile (e.g. ``hold``).

    Returns
    -------
    Recording
        With ``metadata["profile"] = name`` (and ``metadata["replayed_from"]`` when replayed).

    Raises
    ------
    TypeError
        If ``name`` is not a string (the plant given first).
    ValueError
        For an unknown or closed-loop profile name.
    FileNotFoundError
        If the folder holds no recording of that profile.
    """
    from pathlib import Path

    from .profiles import PROFILES, profile

    open_loop = ("input_steps", "disturbance_steps")
    if not isinstance(name, str):  # record_profile(plant, name): the order of run_open_loop, not this one's
        raise TypeError(f"name must be the profile's name, one of {list(open_loop)} (record_profile(name, plant): the "
                        f"name comes first), got {type(name).__name__}")
    if name not in open_loop:
        known = f"known open-loop profiles are {list(open_loop)}"
        raise ValueError(f"{name!r} is not an open-loop profile; {known}" if name in PROFILES
                         else f"unknown profile {name!r}; {known}")
    if replay_from is None:
        return run_open_loop(plant, *profile(name, Ts=plant.Ts, **options), metadata={"profile": name})
    folder = Path(replay_from)
    for candidate in (folder / f"{name}.csv", folder / f"{name}.csv.gz"):
        if candidate.exists():
            rec = Recording.from_csv(candidate)
            rec.metadata.setdefault("profile", name)
            rec.metadata["replayed_from"] = candidate.name
            return rec
    raise FileNotFoundError(f"no recording of {name!r} in {folder} (looked for {name}.csv and {name}.csv.gz)")


def step_characteristics(recording, settling_threshold=0.02):
    """Rise time, overshoot and settling time of every reference step in a closed-loop recording.

    Each step of ``r`` is measured from the speed's change relative to the previous
    level, by ``control.step_info`` over the time until the next step.

    Parameters
    ----------
    recording : Recording
        A closed-loop recording (with a piecewise-constant ``r``).
    settling_threshold : float, optional
        Band around the final value for the settling time, as a fraction of the step.

    Returns
    -------
    list of dict
        Per step: ``start`` (s), ``from`` and ``to`` (rad/s), ``rise_time`` and
        ``settling_time`` (s, from the step), ``overshoot`` (% of the step).

    Raises
    ------
    ValueError
        If the recording has no reference (open loop).
    """
    import control

    if np.all(np.isnan(recording.r)):
        raise ValueError("the recording has no reference r: step characteristics need a closed-loop recording")
    stretches = plateaus(recording, "r")
    result = []
    for previous, current in zip(stretches, stretches[1:]):
        step = current["level"] - previous["level"]
        a = int(round(current["start"] / recording.Ts))
        b = int(round(current["end"] / recording.Ts))
        response = recording.y[a:b] - previous["level"]
        try:
            info = control.step_info(response, timepts=recording.t[a:b] - recording.t[a], final_output=step,
                                     SettlingTimeThreshold=settling_threshold)
            rise, settling, overshoot = (float(info[k]) for k in ("RiseTime", "SettlingTime", "Overshoot"))
        except (IndexError, ValueError):  # a response that never rises to the step: no rise, never settled
            rise, settling = math.nan, math.inf
            overshoot = float(max(0.0, 100 * (np.max(response / step) - 1))) if step else 0.0
        result.append({"start": current["start"], "from": previous["level"], "to": current["level"],
                       "rise_time": rise, "settling_time": settling, "overshoot": overshoot})
    return result
