"""Validation of a fitted model on data it was not fitted to, as the textbooks do it.

A fit is judged by what it predicts, not by how well it matches the data it was fitted to (Ljung, *System
Identification: Theory for the User*, ch. 16). Measured afresh (each measurement of the virtual rig has a
ripple of its own), the model's residuals should hold nothing the model could have explained:

* **In frequency** (:func:`frequency_residuals`): each point of a fresh sweep, its residual in units of the
  point's own uncertainty (:func:`flexlab.identification.point_uncertainty`). Where the model is right these
  are standard normal, independent from point to point: about 95 % within ±2, no pattern along the frequency.
* **In time**, on a fresh step recording (:func:`residual_tests`):

  - **independence** (:func:`independence_test`): the residual's cross-correlation with the past inputs. A
    residual that still follows the input is dynamics the model missed. Each lag's mean product
    ``ε(t) u(t-τ)`` against its standard error with Newey and West's weights, valid whether or not the residual
    is coloured, and though its size depends on the operating point (it is nil at standstill), where the
    textbook band of independent processes would reject a right model; the band holds all lags together at the
    test's level;
  - **whiteness** (:func:`whiteness_test`): the residual's autocorrelation. An output-error fit (the rig's
    equations simulated from the input alone, as here) models no noise; what the rig's own constants leave on
    its recordings is mostly the encoder's quantisation, which at the test's spacing (every 20th sample, the
    speed filter's time constant) is white, so a right model passes and a residual with a pattern in time is
    dynamics, a delay or friction the model misses (a prediction one sample late fails it by far). It is also
    the test of a model that claims a noise model; for the frequency residuals, which are noise divided by its
    own size, it is the test of the weights.

Each test returns a :class:`CorrelationTest`: the correlation at each lag with its band at the test's level
(for the plot, :func:`flexlab.plots.plot_correlation_test`) and the decision over all lags together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import check_whole

__all__ = ["CorrelationTest", "whiteness_test", "independence_test", "residual_tests", "frequency_residuals"]


@dataclass(frozen=True)
class CorrelationTest:
    """A residual's correlation test: each lag's correlation with its band, and the test over all lags.

    Attributes
    ----------
    what : str
        What is tested, in words.
    lags : numpy.ndarray
        The lags, in samples of the series tested.
    Ts : float
        s, the series' sample time (the lags in seconds are ``lags * Ts``).
    correlation : numpy.ndarray
        The normalised correlation at each lag (between -1 and 1).
    band : numpy.ndarray
        Each lag's half-width at ``level``, where a residual that passes lies.
    statistic, threshold : float
        The test over all lags together and its bound at ``level``: for whiteness Ljung and Box's statistic and
        its χ² quantile, for independence the largest ratio of a lag's correlation to its standard error and the
        normal quantile that all lags together stay within (Šidák).
    level : float
        The test's confidence level.
    """

    what: str
    lags: np.ndarray
    Ts: float
    correlation: np.ndarray
    band: np.ndarray
    statistic: float
    threshold: float
    level: float

    @property
    def passed(self):
        """Whether the statistic lies within its bound."""
        return bool(self.statistic <= self.threshold)

    @property
    def outside(self):
        """How many lags lie outside their band."""
        return int(np.sum(np.abs(self.correlation) > self.band))

    def __str__(self):
        verdict = "passes" if self.passed else "fails"
        return (f"{self.what}: {verdict} ({self.statistic:.4g} against {self.threshold:.4g} at {self.level:.0%}; "
                f"{self.outside} of {self.lags.size} lags outside the band)")


def _series(name, values, least):
    values = np.asarray(values, dtype=float).reshape(-1)
    if values.size < least or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be a finite series of at least {least} samples (four times lags), got "
                         f"{values.size}"
                         + ("" if np.all(np.isfinite(values)) else " with NaN or inf"))
    return values - values.mean()


def _check_test(lags, level):
    check_whole("lags", lags, 1)
    if not 0 < level < 1:
        raise ValueError(f"level must lie strictly between 0 and 1, got {level!r}")


def whiteness_test(residual, lags=25, level=0.99, Ts=1.0):
    """Whether ``residual`` is white: its autocorrelation at lags 1 to ``lags`` against the band ``z/√N``.

    The statistic ``N (N + 2) Σ r(k)² / (N - k)`` is χ² with ``lags`` degrees of freedom for a white residual
    (Ljung and Box).

    Parameters
    ----------
    residual : array_like
        At least ``4 lags`` finite samples.
    lags : int
        The lags tested, 1 to ``lags``.
    level : float
        The confidence level of the band and the test.
    Ts : float
        s, the series' sample time (for the lags in seconds).

    Returns
    -------
    CorrelationTest

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> whiteness_test(rng.standard_normal(2000)).passed, whiteness_test(np.cumsum(rng.standard_normal(2000))).passed
    (True, False)
    """
    from scipy.stats import chi2, norm

    _check_test(lags, level)
    e = _series("residual", residual, 4 * lags)
    n = e.size
    full = np.correlate(e, e, "full")[n - 1:n + lags]
    r = full[1:] / full[0] if full[0] > 0 else np.zeros(lags)
    band = np.full(lags, norm.ppf(0.5 + level / 2) / math.sqrt(n))
    return CorrelationTest("whiteness of the residual", np.arange(1, lags + 1), float(Ts), r, band,
                           float(n * (n + 2) * np.sum(r**2 / (n - np.arange(1, lags + 1)))),
                           float(chi2.ppf(level, lags)), level)


def independence_test(residual, inputs, lags=25, level=0.99, Ts=1.0, window=None):
    """Whether ``residual`` is independent of the past ``inputs``: their cross-correlation at lags 0 to ``lags``.

    Each lag's mean product ``m(τ) = mean ε(t) u(t-τ)`` is set against its standard error, from the products'
    covariance with Newey and West's Bartlett weights over ``window`` lags (default ``2 lags``; computed as
    overlapping batch means, which have those weights): valid for a
    coloured residual whose size changes with the input. The largest of these ratios is the statistic, against
    the bound that all ``lags + 1`` of them together stay within at ``level`` (Šidák): a residual passes when
    no lag lies outside its band.

    Parameters
    ----------
    residual, inputs : array_like
        As long as each other, at least ``4 lags`` finite samples.
    lags : int
        The lags tested, 0 to ``lags`` (the residual against the inputs that long before).
    level : float
        The confidence level of all lags together.
    Ts : float
        s, the series' sample time.
    window : int, optional
        Lags over which the products may be correlated (at most a quarter of the series); default ``2 lags``.

    Returns
    -------
    CorrelationTest

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> u = np.repeat(rng.standard_normal(100), 20)
    >>> noise = np.convolve(rng.standard_normal(2000), np.ones(5) / 5, "same")
    >>> independence_test(noise, u).passed, independence_test(noise + 0.3 * np.roll(u, 3), u).passed
    (True, False)
    """
    from scipy.stats import norm

    _check_test(lags, level)
    e = _series("residual", residual, 4 * lags)
    u = _series("inputs", inputs, 4 * lags)
    if u.size != e.size:
        raise ValueError(f"inputs must be as long as residual ({e.size} samples), got {u.size}")
    window = 2 * lags if window is None else window
    window = check_whole("window", window)
    n = e.size
    past = np.column_stack([np.concatenate([np.zeros(tau), u[:n - tau]]) for tau in range(lags + 1)])
    products = e[:, None] * past
    mean = products.mean(axis=0)
    # Bartlett's weights as overlapping batch means: the covariance of the sums over window + 1 neighbours, over
    # window + 1, is sum over |k| <= window of (1 - |k| / (window + 1)) times the lag-k covariance
    window = min(window, n // 4)
    sums = np.cumsum(np.vstack([np.zeros(lags + 1), products - mean]), axis=0)
    batches = sums[window + 1:] - sums[:-(window + 1)]
    covariance = batches.T @ batches / (batches.shape[0] * (window + 1))
    scale = math.sqrt(np.mean(e**2) * np.mean(u**2))
    spread = np.sqrt(np.abs(np.diag(covariance)) / n)
    if scale == 0 or not np.all(spread > 0):
        raise ValueError("residual and inputs must vary: one of them is constant")
    # the lags of a slow input are nearly one and the same test: each lag against the band of all together
    # (Šidák), so that the largest alone decides and the band drawn is the decision
    z = norm.ppf(1 - (1 - level ** (1 / (lags + 1))) / 2)
    return CorrelationTest("independence of the residual from the past inputs", np.arange(lags + 1), float(Ts),
                           mean / scale, z * spread / scale, float(np.max(np.abs(mean) / spread)), float(z), level)


def residual_tests(model, recording, every=20, lags=25, level=0.99, correlation_time=4.0):
    """Both tests of a model's output-error residual on a recording (fresh data, ideally): (independence, whiteness).

    Parameters
    ----------
    model : LabParams
        The constants (the rig's equations simulated on the recording's inputs:
        :func:`flexlab.identification.simulated_speed`).
    recording : Recording
        Open loop, from rest.
    every : int
        Test every ``every``-th sample (the speed filter makes neighbours alike).
    lags : int
        Lags of both tests, in those samples.
    level : float
        The confidence level of both tests.
    correlation_time : float
        s, how far apart the residual's samples may still be correlated (the independence test's window: the
        ripple rings in the shaft's slow modes), as :func:`flexlab.identification.fit_step_responses` takes it.

    Returns
    -------
    tuple of CorrelationTest
        The residual's independence from the drive voltage u, and its whiteness.
    """
    from .identification import simulated_speed

    every = check_whole("every", every, 1)
    residual = (np.asarray(recording.y, dtype=float) - simulated_speed(model, recording))[::every]
    inputs = np.asarray(recording.u, dtype=float)[::every]
    Ts = recording.Ts * every
    window = max(2 * lags, math.ceil(correlation_time / Ts))
    return (independence_test(residual, inputs, lags, level, Ts, window), whiteness_test(residual, lags, level, Ts))


def frequency_residuals(model, response, tolerance=None):
    """Each point's residual in units of its uncertainty: ``(measured - model) / σ``, real and imaginary parts.

    Parameters
    ----------
    model : LabParams
        The constants (the response as the rig's measurement chain sees it:
        :func:`flexlab.identification.measured_response`).
    response : FrequencyResponse
        A sweep or a multisine measurement, with its noise.
    tolerance : float, optional
        As in :func:`flexlab.identification.point_uncertainty`.

    Returns
    -------
    numpy.ndarray of complex
        Where the model is right, real and imaginary parts standard normal: about 95 % of them within ±2.

    Raises
    ------
    ValueError
        For a response that does not carry its own noise (one made by hand): its residuals would have no unit.
    """
    from .identification import measured_response, point_uncertainty

    noise = getattr(response, "noise", None)
    if noise is None or np.size(noise) != np.size(response.response):
        raise ValueError("response must carry its noise, one per point (as measure_frequency_response and "
                         "measure_multisine_response measure it)")
    measured = np.asarray(response.response, dtype=complex)
    return (measured - measured_response(model, np.asarray(response.omega, dtype=float))) / point_uncertainty(
        response, tolerance)
