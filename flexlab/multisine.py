"""Frequency response from a periodic multisine: every frequency at once, in a third of the sweep's rig time.

The sweep of task 8 measures one frequency after another and waits at each for the transient to decay. An
**odd random-phase multisine** (Pintelon and Schoukens, *System Identification: A Frequency Domain Approach*,
ch. 2 and 3) excites all of them together: a sum of sines at odd multiples ``k`` of one base frequency
``ω0 = 2π/T``, each with its own random phase, repeated period after period on the sweep's offset (which keeps
the shaft turning one way round, away from stiction). One period lets the transient decay; the DFT of each of
the ``P`` periods after it at the excited lines gives ``Y/U``, averaged over the periods.

* **Noise, from the lines between.** The even lines and the odd lines left out carry no excitation: what the
  averaged output shows there is noise (on the even lines also the even part of a nonlinear distortion), which
  gives each point's noise as the sweep's neighbouring lines do (:attr:`flexlab.FrequencyResponse.noise`). A
  fit weights by it (:func:`flexlab.identification.fit_frequency_response`).
* **Coherence.** The share of the output's power at each line that the input explains
  (``scipy.signal.coherence`` over the periods): near 1 where the noise is small beside the response.
* **Whole periods.** The period is a whole number of samples, so each line is a DFT bin: no leakage.

:func:`measure_multisine_response` returns a :class:`~flexlab.FrequencyResponse` like the sweep's.
"""

from __future__ import annotations

import math

import numpy as np

from .params import check_number, check_whole

__all__ = ["MULTISINE_PERIOD", "odd_multisine", "measure_multisine_response"]

#: The multisine's period, s: its odd lines lie 2 ω0 = 0.2 rad/s apart, the sweep's spacing at the resonance.
MULTISINE_PERIOD = 20 * math.pi


def odd_multisine(omegas=None, period=MULTISINE_PERIOD, Ts=1e-3, amplitude=3.0, seed=0):
    """One period of an odd random-phase multisine at the odd lines nearest ``omegas``.

    Parameters
    ----------
    omegas : array_like, optional
        The frequencies to excite, rad/s (default: the sweep's, :data:`flexlab.DEFAULT_OMEGAS`); each is moved to
        the nearest odd multiple of ``2π/T`` (``T`` the period in whole samples), and those that meet are one.
    period : float
        s, the period asked for (rounded to whole samples).
    Ts : float
        s, the sample time.
    amplitude : float
        V, the largest deviation from zero over the period.
    seed : int
        Of the random phases.

    Returns
    -------
    signal : numpy.ndarray
        One period, zero mean, its peak ``amplitude``.
    lines : numpy.ndarray of int
        The excited DFT lines ``k`` (odd): the frequencies ``k 2π/(N Ts)``.

    Examples
    --------
    >>> signal, lines = odd_multisine([1.0, 1.05, 5.0], period=10 * math.pi)
    >>> signal.size, lines.tolist(), round(float(abs(signal).max()), 6)
    (31416, [5, 25], 3.0)
    """
    from .frequency import excitation_frequencies

    Ts = check_number("Ts", Ts, unit="s")
    period = check_number("period", period, unit="s")
    amplitude = check_number("amplitude", amplitude, unit="V")
    check_whole("seed", seed)
    omegas = excitation_frequencies(omegas)
    n = int(round(period / Ts))
    if n < 8:
        raise ValueError(f"period must hold at least 8 samples of Ts = {Ts:g} s, got {period:g} s")
    base = 2 * math.pi / (n * Ts)
    lines = np.unique(np.maximum(1, 2 * np.round((omegas / base - 1) / 2) + 1).astype(int))
    if lines[-1] >= n // 2:
        raise ValueError(f"omegas must lie below the Nyquist frequency π/Ts = {math.pi / Ts:g} rad/s, "
                         f"got up to {omegas.max():g} rad/s")
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[lines] = np.exp(2j * math.pi * np.random.default_rng(seed).random(lines.size))
    signal = np.fft.irfft(spectrum, n)
    return amplitude * signal / np.max(np.abs(signal)), lines


def measure_multisine_response(plant, omegas=None, offset=6.0, amplitude=3.0, periods=3, *, period=MULTISINE_PERIOD,
                               transient_periods=1, seed=0):
    """Measure ``G(jω)`` (from u to y) on ``plant`` with an odd random-phase multisine on ``offset``.

    Parameters
    ----------
    plant : Plant
        The simulator, the virtual rig, or a real rig.
    omegas : array_like, optional
        Frequencies, rad/s (default: the sweep's); measured at the nearest odd lines of the period.
    offset, amplitude : float
        The drive voltage is ``offset`` plus the multisine, whose peak is ``amplitude``, V.
    periods : int
        Periods measured (after the transient's): the more, the less noise (as ``1/sqrt(periods)``); the spread
        and the coherence need two at least (with one, they are not known: zeros and None).
    period : float
        s, the multisine's period (its lines lie ``4π/period`` apart).
    transient_periods : int
        Periods applied first and left out, for the transient to decay.
    seed : int
        Of the multisine's phases.

    Returns
    -------
    FrequencyResponse
        At the excited lines, with the noise read off the lines between (:attr:`~FrequencyResponse.noise`), the
        spread of ``|H|`` over the periods, the coherence (:attr:`~FrequencyResponse.coherence`) and in
        ``metadata`` the experiment's settings (``"experiment": "multisine"``, its ``"phase_seed"``) beside the
        plant's.

    Raises
    ------
    ValueError
        For settings out of range, or an excitation beyond the plant's voltage limit.

    Examples
    --------
    >>> from flexlab import LinearPlant
    >>> fr = measure_multisine_response(LinearPlant(), [1.0, 5.0], periods=2, period=10 * math.pi)
    >>> fr.omega.round(2).tolist(), round(fr.lab_time, 1), fr.coherence.round(6).tolist()
    ([1.0, 5.0], 94.2, [1.0, 1.0])
    """
    from scipy.signal import coherence

    from .frequency import DEFAULT_OMEGAS, NOISE_LINES, FrequencyResponse, check_excitation

    periods, transient_periods = check_whole("periods", periods, 1), check_whole("transient_periods", transient_periods)
    if isinstance(offset, bool) or not isinstance(offset, (int, float, np.floating)) or not math.isfinite(offset):
        raise ValueError(f"offset must be a finite voltage, V, got {offset!r}")
    Ts = plant.Ts
    signal, lines = odd_multisine(omegas, period, Ts, amplitude, seed)
    check_excitation(offset, amplitude, plant.u_max, "V")
    n = signal.size
    u = offset + np.tile(signal, periods + transient_periods)
    y = np.empty(u.size)
    y[0] = plant.reset()  # y[k] is measured at the start of sample k, as the sweep and run_open_loop measure
    y[1:] = plant.simulate(u[:-1], np.zeros(u.size - 1))
    inputs, outputs = (x[transient_periods * n:].reshape(periods, n) for x in (u, y))
    U, Y = np.fft.rfft(inputs, axis=1), np.fft.rfft(outputs, axis=1)
    each = Y[:, lines] / U[:, lines]  # one estimate per period
    mean_output = Y.mean(axis=0)
    response = mean_output[lines] / U[:, lines].mean(axis=0)
    excited = np.zeros(mean_output.size, dtype=bool)
    excited[0], excited[lines] = True, True
    noise = []
    for k in lines:
        between = [k + m for m in NOISE_LINES if 0 < k + m < mean_output.size and not excited[k + m]]
        noise.append(math.sqrt(np.mean(np.abs(mean_output[between]) ** 2)) / abs(mean_output[k]) if between else 0.0)
    spread = np.std(np.abs(each), axis=0) / np.abs(response) if periods > 1 else np.zeros(lines.size)
    phase_spread = np.degrees(np.std(np.angle(each / response), axis=0)) if periods > 1 else np.zeros(lines.size)
    share = None  # over one period the coherence is 1 whatever the noise: not known
    if periods > 1:
        with np.errstate(invalid="ignore", divide="ignore"):  # the lines not excited: no input power, 0/0
            _, share = coherence(inputs.ravel(), outputs.ravel(), fs=1 / Ts, window="boxcar", nperseg=n, noverlap=0,
                                 detrend=False)
        share = share[lines]
    requested = np.atleast_1d(np.asarray(DEFAULT_OMEGAS if omegas is None else omegas, dtype=float))
    metadata = {"experiment": "multisine", "offset": offset, "amplitude": amplitude, "period": n * Ts,
                "periods": int(periods), "transient_periods": int(transient_periods), "phase_seed": int(seed),
                **plant.metadata()}
    lab_time = u.size * Ts
    return FrequencyResponse(lines * 2 * math.pi / (n * Ts), response, lab_time,
                             requested, "u", metadata,
                             spread, phase_spread, np.full(lines.size, lab_time), np.array(noise), share)
