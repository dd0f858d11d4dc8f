"""Tests of flexlab.validation: the residual tests' size and power, and their verdicts on the rig's fresh data."""

from dataclasses import replace

import numpy as np
import pytest

from flexlab import LabParams, VirtualLab, measure_frequency_response, record_profile, sweep_frequencies
from flexlab.validation import frequency_residuals, independence_test, residual_tests, whiteness_test

TRUE = LabParams()


def test_the_whiteness_tests_correlations_are_the_residuals_own():
    rng = np.random.default_rng(0)
    e = rng.standard_normal(500)
    test = whiteness_test(e, lags=5)
    centred = e - e.mean()
    for k in range(1, 6):  # a second opinion: numpy's correlation coefficient of the series and its shift
        assert test.correlation[k - 1] == pytest.approx(np.sum(centred[k:] * centred[:-k]) / np.sum(centred**2))
        assert test.correlation[k - 1] == pytest.approx(np.corrcoef(e[k:], e[:-k])[0, 1], abs=0.01)
    assert test.band == pytest.approx(2.5758293 / np.sqrt(500))


@pytest.mark.parametrize("level, low, high", [(0.99, 0.0, 0.03), (0.9, 0.06, 0.15)])
def test_the_whiteness_test_rejects_white_noise_as_often_as_its_level_says(level, low, high):
    rejected = [not whiteness_test(np.random.default_rng(100 + k).standard_normal(1000), level=level).passed
                for k in range(400)]
    assert low <= np.mean(rejected) <= high, np.mean(rejected)


def test_the_whiteness_test_sees_coloured_noise():
    def coloured(seed):
        w = np.random.default_rng(seed).standard_normal(1000)
        e = np.zeros_like(w)
        for t in range(1, w.size):
            e[t] = 0.3 * e[t - 1] + w[t]
        return e

    assert np.mean([not whiteness_test(coloured(k)).passed for k in range(50)]) >= 0.95


def slow_input(rng, blocks=200, length=20):
    return np.repeat(rng.standard_normal(blocks), length)


def test_the_independence_test_keeps_its_level_for_a_coloured_residual_whose_size_follows_the_input():
    """The rig's case: the residual coloured (the ripple through the shaft) and nil where the shaft stands, its
    size depending on the input; independent of it all the same. The test rejects no more often than its
    level says, where the textbook band of independent processes (z / sqrt(N)) rejects most of them."""
    rejected, textbook = [], []
    for k in range(200):
        rng = np.random.default_rng(300 + k)
        u = slow_input(rng)
        e = np.convolve(rng.standard_normal(u.size), np.ones(8) / 8, "same") * (1 + np.abs(u))
        test = independence_test(e, u)
        rejected.append(not test.passed)
        textbook.append(np.any(np.abs(test.correlation) > 2.5758 / np.sqrt(u.size)))
    assert np.mean(rejected) <= 0.03, np.mean(rejected)
    assert np.mean(textbook) > 0.5, np.mean(textbook)


def test_the_independence_test_finds_the_input_left_in_the_residual_at_its_lag():
    found = []
    for k in range(50):
        rng = np.random.default_rng(700 + k)
        u = slow_input(rng)
        e = np.convolve(rng.standard_normal(u.size), np.ones(5) / 5, "same") + 0.3 * np.roll(u, 30)
        test = independence_test(e, u, lags=40)
        found.append(not test.passed and 25 <= test.lags[np.argmax(np.abs(test.correlation))] <= 35)
    assert np.mean(found) >= 0.9


def test_a_right_model_passes_on_fresh_data_and_a_wrong_friction_fails():
    """The rig's fresh input steps (a seed no fit saw): the true constants leave a residual independent of u and
    white (three seeds: what is left is the encoder's quantisation, white at the tests' 20 ms spacing), Coulomb
    friction 10 % too high fails both. Measured: whiteness 20 to 34 against its bound 44, the wrong friction's
    77 000."""
    for seed in (11, 12, 13):
        fresh = record_profile("input_steps", VirtualLab(TRUE, seed=seed), hold=8.0)
        independence, whiteness = residual_tests(TRUE, fresh)
        assert independence.passed, (seed, str(independence))
        assert whiteness.passed, (seed, str(whiteness))
        assert independence.Ts == pytest.approx(0.02) and independence.lags[-1] == 25
        high = replace(TRUE, Mc=1.1 * TRUE.Mc, Ms=max(TRUE.Ms, 1.1 * TRUE.Mc))
        assert not any(test.passed for test in residual_tests(high, fresh)), seed
    assert "independence of the residual from the past inputs: passes" in str(independence)


def test_frequency_residuals_are_standard_normal_for_the_right_model():
    fresh = measure_frequency_response(VirtualLab(TRUE, seed=21), sweep_frequencies(16), progress=False)
    parts = np.concatenate([frequency_residuals(TRUE, fresh).real, frequency_residuals(TRUE, fresh).imag])
    assert 0.85 <= np.mean(np.abs(parts) <= 2) and 0.4 <= np.mean(parts**2) <= 1.8
    wrong = frequency_residuals(replace(TRUE, J1=1.001 * TRUE.J1), fresh)
    assert np.mean(np.abs(wrong) ** 2) > 10  # a tenth of a percent on J1 stands far out of the noise


@pytest.mark.parametrize("call, said", [
    (lambda: whiteness_test(np.ones(10), lags=5), "residual must be a finite series of at least 20 samples"),
    (lambda: whiteness_test([np.nan] * 200), "NaN or inf"),
    (lambda: whiteness_test(np.zeros(200), lags=0), "lags must be a whole number >= 1"),
    (lambda: whiteness_test(np.zeros(200), level=1.0), "level must lie strictly between 0 and 1"),
    (lambda: independence_test(np.zeros(200), np.zeros(100)), "inputs must be as long as residual"),
    (lambda: independence_test(np.random.default_rng(0).standard_normal(200), np.zeros(200)), "must vary"),
    (lambda: independence_test(np.zeros(200), np.zeros(200), window=-1), "window must be"),
    (lambda: residual_tests(TRUE, record_profile("input_steps", VirtualLab(TRUE), hold=1.0), every=0), "every"),
    (lambda: frequency_residuals(TRUE, replace(measure_frequency_response(VirtualLab(TRUE), [1.0, 5.0], progress=False),
                                               noise=None)), "response must carry its noise"),
])
def test_bad_input_is_named(call, said):
    with pytest.raises(ValueError, match=said):
        call()
