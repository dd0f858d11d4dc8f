"""Tests of flexlab.goertzel against closed-form sinusoids, numpy's FFT and the direct DFT sum."""

import math

import numpy as np
import pytest

from flexlab import goertzel, snap_frequency

RNG = np.random.default_rng(42)
TS = 1e-3


def random_whole_period_sinusoids(count=40):
    for _ in range(count):
        periods = int(RNG.integers(1, 30))
        omega, n = snap_frequency(RNG.uniform(0.3, 3000.0), TS, periods)
        yield omega, n, RNG.uniform(0.01, 100.0), RNG.uniform(-math.pi, math.pi), RNG.normal() * 10


@pytest.mark.parametrize("method", ["blocks", "recurrence"])
def test_recovers_amplitude_and_phase(method):
    tolerance = 1e-9 if method == "blocks" else 1e-7  # the recurrence's round-off grows with N / θ
    for omega, n, amplitude, phase, offset in random_whole_period_sinusoids():
        x = offset + amplitude * np.cos(omega * TS * np.arange(n) + phase)
        a = goertzel(x, omega, TS, method=method)
        assert abs(a) == pytest.approx(amplitude, rel=tolerance, abs=tolerance * abs(offset))
        assert np.angle(a * np.exp(-1j * phase)) == pytest.approx(0.0, abs=tolerance * (1 + abs(offset) / amplitude))


@pytest.mark.parametrize("method", ["blocks", "recurrence"])
def test_equals_the_fft_at_bin_frequencies(method):
    n = 6000
    x = RNG.normal(size=n)
    spectrum = np.fft.rfft(x)
    for k in (1, 7, 100, 2999):
        omega = 2 * math.pi * k / (n * TS)
        assert goertzel(x, omega, TS, method=method) == pytest.approx(2 / n * spectrum[k], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("n", [1, 5, 2048, 2049, 100_003])
def test_equals_the_direct_sum_at_any_frequency(n):
    x = RNG.normal(size=n)
    for omega in (0.123, 17.5, 3141.0):
        direct = 2 / n * np.sum(x * np.exp(-1j * omega * TS * np.arange(n)))
        assert goertzel(x, omega, TS) == pytest.approx(direct, rel=1e-10, abs=1e-13)
        assert goertzel(x, omega, TS, method="recurrence") == pytest.approx(direct, rel=1e-7, abs=1e-10)


@pytest.mark.parametrize("x, omega, message", [
    ([1.0, 2.0], math.pi / TS, "below the Nyquist frequency"),
    ([1.0, 2.0], 4000.0, "below the Nyquist frequency"),
    ([1.0, 2.0], 0.0, "omega must be a finite real number > 0"),
    ([1.0, 2.0], -1.0, "omega must be a finite real number > 0"),
    ([], 1.0, "non-empty"),
    ([[1.0, 2.0]], 1.0, "one-dimensional"),
    ([1.0, np.nan], 1.0, "NaN or inf at sample 1"),
    ([1.0, np.inf], 1.0, "NaN or inf"),
    (["a"], 1.0, "real numbers"),
])
def test_bad_input(x, omega, message):
    with pytest.raises(ValueError, match=message):
        goertzel(x, omega, TS)


def test_bad_method():
    with pytest.raises(ValueError, match="method must be 'blocks' or 'recurrence'"):
        goertzel([1.0, 2.0], 1.0, TS, method="fft")
