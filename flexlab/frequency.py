"""Frequency-response measurement, the lab's procedure (task 8).

Sines of distinct frequencies are applied one after another on a constant
offset (6 V keeps the shaft turning, away from stiction). For each frequency
the plant is first given time to become stationary, then a whole number of
periods is recorded, spanning a whole number of samples; the Goertzel DFT of
input and output over that window gives ``H(jω) = Y/U``.

* **Snapping.** A whole number ``P`` of periods fits a whole number ``N`` of
  samples only for ``ω = 2πP/(N Ts)``; each requested frequency is moved to
  the nearest such one, and the frequency actually used is reported.
* **Settling, adaptively.** After each change of frequency the plant's transients decay with its own poles
  (for the shaft the lightly damped resonance, about 0.27 1/s, is the slowest). The response is estimated
  over successive windows of whole periods; the estimates converge geometrically as the transients decay,
  and the sweep moves on when two successive estimates agree to ``settle_tolerance`` (relative). The last
  three estimates, where they still converge, are extrapolated to their limit (Aitken's Δ²), which removes
  most of what is left of a transient. If successive estimates stop converging (measurement noise, not a
  transient, is left) or ``max_settle`` seconds have passed, the last estimate is taken.
* **Steady windows** (optional, ``steady_windows``). Once settled, more windows are measured; their mean is the
  response and their scatter its noise, which a fit can weight by: repeated periods in steady state, the
  textbook's nonparametric noise model (Pintelon & Schoukens), at the cost of those windows' rig time.
* **Spread.** The scatter of the last windows' estimates (the first window at a frequency left out) is
  kept (:attr:`FrequencyResponse.spread`): on a rig it is the measurement's repeatability (encoder
  quantisation, torque ripple); on a noise-free simulator, what was left of the transients while it was
  measured (the extrapolated estimate is closer to the truth than that).
"""

from __future__ import annotations

import copy
import math
import threading
from dataclasses import dataclass, field

import numpy as np
import control

from .goertzel import goertzel
from .params import check_number, check_whole

__all__ = [
    "DEFAULT_OMEGAS",
    "sweep_frequencies",
    "FrequencyResponse",
    "snap_frequency",
    "settling_time",
    "measure_frequency_response",
    "remembered_sweep",
    "measure_disturbance_response",
    "replay_settings",
]

#: Default sweep, rad/s: 0.5 to 50, logarithmic, denser between 4 and 8 rad/s (antiresonance, resonance).
_LOG = np.geomspace(0.5, 50.0, 22)
DEFAULT_OMEGAS = np.round(np.concatenate([_LOG[_LOG < 3.9], np.arange(4.0, 8.01, 0.2), _LOG[_LOG > 8.1]]), 3)


def sweep_frequencies(count=None):
    """The default sweep, or ``count`` of its frequencies spread evenly over it (for quick runs).

    Parameters
    ----------
    count : int, optional
        Number of frequencies (>= 2); all of :data:`DEFAULT_OMEGAS` if None or 0.

    Returns
    -------
    numpy.ndarray
        Frequencies in rad/s, ascending; a subset keeps the sweep's density around 4-8 rad/s.

    Examples
    --------
    >>> sweep_frequencies(3)
    array([ 0.5,  6. , 50. ])
    """
    if count is None or count == 0:
        return DEFAULT_OMEGAS.copy()
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 2 <= count <= DEFAULT_OMEGAS.size:
        raise ValueError(f"count must be a whole number from 2 to {DEFAULT_OMEGAS.size} (or 0 for all), got {count!r}")
    return DEFAULT_OMEGAS[np.unique(np.linspace(0, DEFAULT_OMEGAS.size - 1, count).round().astype(int))]


@dataclass
class FrequencyResponse:
    """A measured frequency response.

    Attributes
    ----------
    omega : numpy.ndarray
        Frequencies as measured (snapped to whole periods in whole samples), rad/s.
    response : numpy.ndarray of complex
        ``H(jω) = Y/U`` at each frequency.
    lab_time : float
        Rig time the sweep takes, s.
    requested : numpy.ndarray
        The frequencies asked for, rad/s.
    input : str
        ``"u"`` (G) or ``"z"`` (Gz).
    metadata : dict
        The sweep's settings.
    spread : numpy.ndarray
        Relative spread (standard deviation) of ``|H|`` over the last windows measured at each frequency.
    phase_spread : numpy.ndarray
        Spread of the phase over the same windows, degrees.
    settle_times : numpy.ndarray
        Time spent at each frequency, s.
    noise : numpy.ndarray or None
        The measurement's own noise at each frequency, relative to ``|H|``: the standard deviation of the complex
        estimate, read off the output's spectrum next to the excitation (the DFT lines around it in the last
        window hold no sine, only the noise and what is left of the transient). None where it is unknown (a
        response made by hand).
    coherence : numpy.ndarray or None
        The share of the output's power at each frequency that the input explains, where the experiment tells
        it (:func:`flexlab.multisine.measure_multisine_response`, over its periods); None for a sweep.
    """

    omega: np.ndarray
    response: np.ndarray
    lab_time: float
    requested: np.ndarray
    input: str = "u"
    metadata: dict = field(default_factory=dict)
    spread: np.ndarray = None
    phase_spread: np.ndarray = None
    settle_times: np.ndarray = None
    noise: np.ndarray = None
    coherence: np.ndarray = None

    def __post_init__(self):
        for name in ("spread", "phase_spread", "settle_times"):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(np.asarray(self.omega).size))

    def __len__(self):
        return self.omega.size

    @property
    def magnitude(self):
        """``|H|``."""
        return np.abs(self.response)

    @property
    def phase(self):
        """Phase of ``H`` in degrees, unwrapped along the frequency."""
        return np.degrees(np.unwrap(np.angle(self.response)))

    def to_frd(self, name=None):
        """The measurement as a ``control.FrequencyResponseData`` (for ``control.bode_plot`` and friends)."""
        return control.frd(self.response, self.omega, name=name or f"measured ({self.input} → y)")

    def _extremum(self, sign, feature):
        """Most prominent local maximum of ``sign * log|H|``, refined by a parabola through its neighbours."""
        from scipy.signal import find_peaks

        order = np.argsort(self.omega)
        w, m = self.omega[order], np.log(self.magnitude[order])
        peaks, properties = find_peaks(sign * m, prominence=0.0)
        if peaks.size == 0:
            raise ValueError(f"the measured magnitude has no local {'maximum' if sign > 0 else 'minimum'}: no {feature}")
        k = int(peaks[np.argmax(properties["prominences"])])
        a, b, _ = np.polyfit(w[k - 1 : k + 2], m[k - 1 : k + 2], 2)
        vertex = -b / (2 * a)
        return float(vertex) if w[k - 1] < vertex < w[k + 1] else float(w[k])

    def resonance(self):
        """Frequency of the resonance: the most prominent peak of ``|H|``, refined between points, rad/s.

        Raises
        ------
        ValueError
            If the magnitude has no local maximum.
        """
        return self._extremum(+1, "resonance")

    def antiresonance(self):
        """Frequency of the antiresonance: the most prominent notch of ``|H|``, refined between points, rad/s.

        Raises
        ------
        ValueError
            If the magnitude has no local minimum.
        """
        return self._extremum(-1, "antiresonance")


def snap_frequency(omega, Ts, periods):
    """The frequency nearest ``omega`` at which ``periods`` whole periods span whole samples.

    Parameters
    ----------
    omega : float
        Requested frequency, rad/s.
    Ts : float
        Sample time, s.
    periods : int
        Number of periods to measure.

    Returns
    -------
    omega_used : float
        ``2π periods / (N Ts)``.
    samples : int
        ``N``.

    Examples
    --------
    >>> w, n = snap_frequency(5.0, 1e-3, 4)
    >>> n, round(w, 6)
    (5027, 4.999551)
    """
    samples = max(2, round(periods * 2 * math.pi / (omega * Ts)))
    return 2 * math.pi * periods / (samples * Ts), samples


def settling_time(model, tolerance=0.01):
    """Time after which transients of ``model`` have decayed to ``tolerance`` of their size.

    Parameters
    ----------
    model : control.LTI
        A stable model of the plant.
    tolerance : float, optional
        Remaining fraction, 0 < tolerance < 1.

    Returns
    -------
    float
        ``ln(1/tolerance) / σ`` with ``σ`` the smallest decay rate ``-Re p`` of the poles.

    Raises
    ------
    ValueError
        If the model is not asymptotically stable, or ``tolerance`` is outside (0, 1).
    """
    if not 0 < tolerance < 1:
        raise ValueError(f"tolerance must lie strictly between 0 and 1, got {tolerance!r}")
    decay = -np.real(model.poles()).max()
    if not decay > 0:
        raise ValueError("the settle model must be asymptotically stable to budget a settling time")
    return math.log(1 / tolerance) / decay


def excitation_frequencies(omegas):
    """``omegas`` as an array of frequencies to excite (rad/s), :data:`DEFAULT_OMEGAS` if None.

    Raises
    ------
    ValueError
        Unless a non-empty sequence of finite frequencies > 0.
    """
    omegas = DEFAULT_OMEGAS if omegas is None else np.atleast_1d(np.asarray(omegas, dtype=float))
    if omegas.ndim != 1 or omegas.size == 0 or not np.all(np.isfinite(omegas)) or np.any(omegas <= 0):
        raise ValueError("omegas must be a non-empty sequence of finite frequencies > 0 rad/s")
    return omegas


def check_excitation(offset, amplitude, limit, unit):
    """ValueError if ``offset ± amplitude`` exceeds the plant's input limit ``± limit`` (in ``unit``)."""
    if abs(offset) + amplitude > limit:
        raise ValueError(f"offset ± amplitude = {offset:g} ± {amplitude:g} {unit} exceeds the plant's limit ±{limit:g} {unit}")


def check_steady_windows(steady_windows):
    """``steady_windows`` as an int: 0 (none), or at least 3 (two windows' scatter is too uncertain to weight by)."""
    steady_windows = check_whole("steady_windows", steady_windows, 0)
    if steady_windows in (1, 2):
        raise ValueError(f"steady_windows must be 0 (the noise read off the last window's spectrum) or at least 3 "
                         f"(the scatter of fewer windows is too uncertain to weight a fit by), got {steady_windows}")
    return int(steady_windows)


def _sweep(plant, excited, omegas, offset, amplitude, constant, progress, settle_tolerance, max_settle, min_periods,
           min_duration, settle_time=None, steady_windows=0, repeats=3):
    from tqdm.auto import tqdm

    Ts = plant.Ts
    nyquist = math.pi / Ts
    omegas = excitation_frequencies(omegas)
    if np.any(omegas >= nyquist / 4):
        raise ValueError(f"omegas must lie below a quarter of the Nyquist frequency (π/Ts/4 = {nyquist / 4:g} rad/s), "
                         f"got up to {omegas.max():g} rad/s")
    check_number("amplitude", amplitude)
    check_number("max_settle", max_settle, unit="s")
    check_number("min_duration", min_duration, unit="s")
    if not 0 < settle_tolerance < 1:
        raise ValueError(f"settle_tolerance must lie strictly between 0 and 1, got {settle_tolerance!r}")
    check_whole("min_periods", min_periods, 1)
    limit = plant.u_max if excited == "u" else plant.z_max
    unit = "V" if excited == "u" else "A"
    check_excitation(offset, amplitude, limit, unit)
    if settle_time is not None:
        settle_time = check_number("settle_time", settle_time, inclusive=True, unit="s")
    steady_windows = check_steady_windows(steady_windows)

    used, responses, spreads, phase_spreads, settles, noises = [], [], [], [], [], []
    total = 1
    state = {"y": plant.reset(), "phase": 0.0}  # the sine continues where the previous one ended

    def run(omega_used, n):
        """Apply n samples of the sine; return (input, output) with y[k] measured at the start of sample k."""
        k = np.arange(n)
        excitation = offset + amplitude * np.sin(state["phase"] + omega_used * Ts * k)
        state["phase"] = (state["phase"] + omega_used * Ts * n) % (2 * math.pi)
        other = np.full(n, constant)
        u, z = (excitation, other) if excited == "u" else (other, excitation)
        y_next = plant.simulate(u, z)
        y = np.concatenate([[state["y"]], y_next[:-1]])
        state["y"] = y_next[-1]
        return excitation, y

    bar_format = "{l_bar}{bar}| {n_fmt}/{total_fmt} frequencies"  # no timings: notebook outputs stay stable
    for omega in tqdm(omegas, desc="frequency response", bar_format=bar_format, disable=not progress):
        periods = max(int(min_periods), math.ceil(min_duration * omega / (2 * math.pi)))
        omega_used, n_window = snap_frequency(float(omega), Ts, periods)
        spent = 0
        if settle_time is not None:  # a fixed wait, then one window
            wait = math.ceil(settle_time / Ts)
            run(omega_used, wait)
            spent += wait
        estimates, changes = [], []
        while True:
            x, y = run(omega_used, n_window)  # the same sample instants for input and output
            spent += n_window
            output = goertzel(y, omega_used, Ts)  # the last window's is also the noise's reference
            estimates.append(output / goertzel(x, omega_used, Ts))
            if settle_time is not None:
                break
            if len(estimates) >= 2:
                changes.append(abs(estimates[-1] - estimates[-2]))
                if changes[-1] <= settle_tolerance * abs(estimates[-1]):
                    break
                if len(changes) > 2 and changes[-1] > 0.7 * changes[-2] and changes[-2] > 0.7 * changes[-3]:
                    break  # the estimates no longer converge: what is left is noise, not a transient
                if spent * Ts >= max_settle:
                    break
        if steady_windows:  # settled: windows in steady state, whose mean is the response and scatter its noise
            steady = []
            for _ in range(steady_windows):
                x, y = run(omega_used, n_window)
                spent += n_window
                steady.append(goertzel(y, omega_used, Ts) / goertzel(x, omega_used, Ts))
            last = np.array(steady)
            final = complex(last.mean())
            # the standard deviation of the mean, relative (the complex sample variance over the windows)
            scatter = math.sqrt(float(np.sum(np.abs(last - final) ** 2)) / (steady_windows - 1) / steady_windows)
            noise = scatter / abs(final) if final != 0 else 0.0
        else:
            final = estimates[-1]
            if len(estimates) >= 3:
                d1, d2 = estimates[-2] - estimates[-3], estimates[-1] - estimates[-2]
                if abs(d2) < 0.7 * abs(d1) and d2 != d1:  # still converging geometrically: Aitken's extrapolation
                    final = estimates[-1] - d2 * d2 / (d2 - d1)
            # the spread: the scatter of the last windows, leaving out the first (it carries the switch's transient)
            last = np.array(estimates[1:][-repeats:])
            if last.size < 2 and len(estimates) >= 2:  # two windows: their difference
                last = np.array(estimates[-2:])
            noise = _line_noise(y, omega_used, n_window, Ts) / abs(output) if final != 0 else 0.0
        used.append(omega_used)
        responses.append(final)
        noises.append(noise)
        spreads.append(float(np.std(np.abs(last)) / abs(final)) if last.size > 1 and final != 0 else 0.0)
        phase_spreads.append(float(np.degrees(np.std(np.angle(last / final)))) if last.size > 1 and final != 0 else 0.0)
        settles.append(spent * Ts)
        total += spent
    metadata = {"offset": offset, "amplitude": amplitude, "settle_tolerance": settle_tolerance,
                "max_settle": max_settle, "settle_time": settle_time, "min_periods": int(min_periods),
                "min_duration": min_duration, **({"steady_windows": steady_windows} if steady_windows else {}),
                **plant.metadata()}
    measured = FrequencyResponse(np.array(used), np.array(responses), total * Ts, np.array(omegas, dtype=float),
                                 excited, metadata, np.array(spreads), np.array(phase_spreads), np.array(settles),
                                 np.array(noises))
    _remember(plant, measured)
    return measured


#: The last few sweeps of G this process measured on the virtual rig, by all that decides one
#: (:func:`remembered_sweep`): a self-check that verifies a notebook's sweep by measuring it again finds the sweep the
#: notebook just measured instead of spending its rig time twice. Copies, so that what a notebook does to its own
#: sweep afterwards changes nothing here; a grader's process has only the sweeps it measured itself.
_MEASURED = {}
_MEASURED_KEPT = 4
_MEASURED_LOCK = threading.Lock()  # a grader judges in threads of its own


def _measured_key(lab, seed, measurement, requested, settings):
    return (lab, int(seed), int(measurement), np.asarray(requested, dtype=float).tobytes(),
            tuple(sorted(settings.items())))


def _remember(plant, measured):
    from .plant import VirtualLab

    settings = replay_settings(measured.metadata)
    if type(plant) is not VirtualLab or measured.input != "u" or settings is None:  # a subclass may act otherwise
        return
    key = _measured_key(plant.lab, plant.seed, plant.measurement, measured.requested, settings)
    with _MEASURED_LOCK:
        _MEASURED.pop(key, None)
        _MEASURED[key] = copy.deepcopy(measured)  # the newest last: the oldest goes first
        while len(_MEASURED) > _MEASURED_KEPT:
            del _MEASURED[next(iter(_MEASURED))]


def remembered_sweep(lab, seed, measurement, requested, settings):
    """A sweep of G this process measured on ``VirtualLab(lab, seed=seed, measurement=measurement)`` at the
    frequencies ``requested`` with the keyword arguments ``settings`` (:func:`replay_settings`' form), if it is one
    of the last few; else None.

    Measuring it again would give the same samples bit for bit (the virtual rig is deterministic from its reset),
    so a replay may take this one: a copy, as the measurement returned it.

    Examples
    --------
    >>> from flexlab import VirtualLab
    >>> sweep = measure_frequency_response(VirtualLab(seed=7), [2.0, 5.0], progress=False)
    >>> again = remembered_sweep(VirtualLab().lab, 7, 0, sweep.requested, replay_settings(sweep.metadata))
    >>> bool(np.array_equal(again.response, sweep.response)), again is sweep
    (True, False)
    """
    key = _measured_key(lab, seed, measurement, requested, settings)
    with _MEASURED_LOCK:
        measured = _MEASURED.get(key)
    return copy.deepcopy(measured) if measured is not None else None


#: The DFT lines on either side of the excitation's that estimate the noise (Pintelon & Schoukens' non-excited
#: lines): close enough that the noise's spectrum is the same there. A sweep takes those its window has above DC,
#: a multisine (flexlab.multisine) those its period leaves unexcited.
NOISE_LINES = (-3, -2, -1, 1, 2, 3)


def _line_noise(y, omega, n, Ts):
    """The standard deviation of the complex amplitude the window ``y`` gives at ``omega``, from its other lines.

    Over ``n`` samples the lines ``omega + m 2π/(n Ts)`` are orthogonal to the sine at ``omega`` and to the
    offset, so what the Goertzel sum finds there is noise (and transient), which adds to the excited line with
    the same variance where its spectrum is smooth.
    """
    spacing = 2 * math.pi / (n * Ts)
    periods = round(omega / spacing)
    lines = [omega + m * spacing for m in NOISE_LINES if periods + m >= 1 and omega + m * spacing < math.pi / Ts]
    return float(np.sqrt(np.mean([abs(goertzel(y, w, Ts)) ** 2 for w in lines])))


def measure_frequency_response(plant, omegas=None, offset=6.0, amplitude=1.5, progress=True, *, settle_tolerance=1e-3,
                               max_settle=30.0, min_periods=1, min_duration=3.0, settle_time=None, steady_windows=0):
    """Measure ``G(jω)`` (from u to y) on ``plant`` with the lab's procedure.

    Parameters
    ----------
    plant : Plant
        The simulator, the virtual rig, or a real rig.
    omegas : array_like, optional
        Frequencies in rad/s; :data:`DEFAULT_OMEGAS` by default (about 12 minutes of the virtual rig's time;
        about twice that with four steady windows).
    offset, amplitude : float, optional
        The drive voltage is ``offset + amplitude sin(ω t)``, V.
    progress : bool, optional
        Show a progress bar (notebook-aware).
    settle_tolerance : float, optional
        Relative change of two successive window estimates below which the plant counts as stationary.
    max_settle : float, optional
        Longest time spent at one frequency, s.
    min_periods : int, optional
        Each window holds at least this many periods ...
    min_duration : float, optional
        ... and lasts at least this long, s.
    settle_time : float, optional
        Instead of settling adaptively: wait this long, s, then measure one window.
    steady_windows : int, optional
        Once settled, measure this many more windows (0, or at least 3): the response is their mean and its noise
        their scatter (repeated periods in steady state, as Pintelon & Schoukens measure a noise model), which a
        fit weights by (:func:`flexlab.identification.point_uncertainty`). Costs that many windows of rig time at
        every frequency; 0 (the lab's procedure): the last window's estimate, extrapolated where it still
        converges, its noise read off the window's spectrum beside the excitation.

    Returns
    -------
    FrequencyResponse
        With the measurement's spread per frequency (:attr:`~FrequencyResponse.spread`).

    Raises
    ------
    ValueError
        For frequencies that are not positive, too close to Nyquist, an excitation beyond the plant's
        voltage limit, or settings out of range.

    Examples
    --------
    >>> from flexlab import LinearPlant
    >>> fr = measure_frequency_response(LinearPlant(), [1.0, 10.0], progress=False)
    >>> len(fr), fr.input
    (2, 'u')
    """
    return _sweep(plant, "u", omegas, offset, amplitude, 0.0, progress, settle_tolerance, max_settle, min_periods,
                  min_duration, settle_time, steady_windows)


def measure_disturbance_response(plant, omegas=None, amplitude=0.2, drive=6.0, progress=True, *, settle_tolerance=1e-3,
                                 max_settle=30.0, min_periods=1, min_duration=3.0, settle_time=None,
                                 steady_windows=0):
    """Measure ``Gz(jω)`` (from the load current z to y), the drive held at ``drive`` volts.

    Parameters are those of :func:`measure_frequency_response`, except
    ``amplitude`` (A, of the load current, which oscillates around zero) and
    ``drive`` (V, the constant drive voltage that keeps the shaft turning).

    Returns
    -------
    FrequencyResponse
    """
    return _sweep(plant, "z", omegas, 0.0, amplitude, drive, progress, settle_tolerance, max_settle, min_periods,
                  min_duration, settle_time, steady_windows)


def replay_settings(metadata):
    """The keyword arguments that repeat a measurement from its metadata, or None if they are missing.

    ``measure_frequency_response(plant, fr.requested, progress=False, **replay_settings(fr.metadata))``
    gives the same samples, so a grader can re-measure a student's sweep.
    """
    numbers = ("offset", "amplitude", "settle_tolerance", "max_settle", "min_duration")
    if not isinstance(metadata, dict) or not all(k in metadata for k in numbers + ("min_periods", "settle_time")):
        return None
    values = {k: metadata[k] for k in numbers}
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values.values()):
        return None
    periods, wait = metadata["min_periods"], metadata["settle_time"]
    if isinstance(periods, bool) or not isinstance(periods, int):
        return None
    if wait is not None and not (isinstance(wait, (int, float)) and not isinstance(wait, bool) and math.isfinite(wait)):
        return None
    steady = metadata.get("steady_windows", 0)  # absent: a sweep without them (or made before they existed)
    if isinstance(steady, bool) or not isinstance(steady, int):
        return None
    try:
        steady = check_steady_windows(steady)
    except ValueError:
        return None  # no sweep has these (measure_frequency_response refuses them)
    return {**values, "min_periods": periods, "settle_time": wait, **({"steady_windows": steady} if steady else {})}
