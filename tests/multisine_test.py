"""Tests of flexlab.multisine: the odd random-phase multisine and the frequency response measured with it."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flexlab import LabParams, LinearPlant, VirtualLab, measure_frequency_response
from flexlab.identification import FINE_ENCODER, fit_frequency_response, measured_response
from flexlab.multisine import MULTISINE_PERIOD, measure_multisine_response, odd_multisine

TRUE = LabParams()


def test_the_multisine_excites_only_odd_lines_near_the_frequencies_asked():
    omegas = [0.5, 1.0, 1.02, 4.9, 30.0]
    signal, lines = odd_multisine(omegas, seed=3)
    n = round(MULTISINE_PERIOD / 1e-3)
    assert signal.size == n and np.max(np.abs(signal)) == pytest.approx(3.0) and abs(signal.mean()) < 1e-12
    assert np.all(lines % 2 == 1) and lines.size == 4  # 1.0 and 1.02 meet on one line
    base = 2 * math.pi / (n * 1e-3)
    for w in omegas:  # each frequency asked lies within one line spacing (2 base) of an excited line
        assert np.min(np.abs(lines * base - w)) <= base
    spectrum = np.abs(np.fft.rfft(signal))
    excited = np.zeros(spectrum.size, bool)
    excited[lines] = True
    assert np.all(spectrum[~excited] < 1e-9 * spectrum[excited].min())  # nothing between: no leakage
    assert np.allclose(spectrum[excited], spectrum[excited][0])  # equal amplitudes, random phases
    again, _ = odd_multisine(omegas, seed=3)
    other, _ = odd_multisine(omegas, seed=4)
    assert np.array_equal(signal, again) and not np.allclose(signal, other)


def test_on_a_noise_free_rig_it_measures_the_models_response_exactly():
    """Whole periods in whole samples, the transient left in the first period: the periodic steady state is the
    model of the measurement chain (identification.measured_response) to round-off (1e-8 measured)."""
    quiet = replace(TRUE, torque_noise=0.0, encoder_counts=FINE_ENCODER)
    measured = measure_multisine_response(VirtualLab(quiet, seed=0))
    exact = measured_response(quiet, measured.omega)
    assert np.max(np.abs(measured.response - exact) / np.abs(exact)) < 1e-6
    assert measured.metadata["experiment"] == "multisine" and measured.input == "u"
    assert measured.lab_time == pytest.approx(4 * round(MULTISINE_PERIOD / 1e-3) * 1e-3)
    # python-control's own frequency response of the continuous model as a second opinion, at low frequency
    import control

    from flexlab import transfer_functions

    low = measured.omega < 2.0
    G = transfer_functions(quiet.nominal())[0]
    continuous = np.asarray(control.frequency_response(G, measured.omega[low]).complex).ravel()
    assert np.allclose(np.abs(measured.response[low]), np.abs(continuous), rtol=0.05)


def test_its_noise_is_what_the_points_scatter_by_and_the_coherence_agrees():
    """On the rig with its ripple (and 100 and 1000 times it): each point's distance from the exact response,
    in units of its stated noise, has a mean square near 1 (measured 1.2 to 1.4: the lines between hold a
    little less than the excited ones); and the coherence over P periods is 1 - (P - 1) noise², as its
    estimator's bias says for P segments (measured 0.71 to 0.76 of it)."""
    for ripple in (1.0, 100.0, 1000.0):
        rig = replace(TRUE, torque_noise=ripple * TRUE.torque_noise)
        squares, ratios = [], []
        for seed in (1, 2):
            measured = measure_multisine_response(VirtualLab(rig, seed=seed))
            exact = measured_response(rig, measured.omega)
            squares.extend((np.abs(measured.response - exact) / (measured.noise * np.abs(measured.response))) ** 2)
            ratios.extend((1 - measured.coherence) / (2 * measured.noise**2))
        assert 0.6 <= np.mean(squares) <= 1.8, (ripple, np.mean(squares))
        assert 0.5 <= np.median(ratios) <= 1.5, (ripple, np.median(ratios))
    assert np.min(measured.coherence) < 0.99  # at a thousand times the ripple the notch shows it


def test_it_measures_the_sweeps_response_in_a_third_of_the_rig_time_and_fits_as_well():
    swept = measure_frequency_response(VirtualLab(TRUE, seed=5), progress=False)  # task 8's whole sweep
    multisine = measure_multisine_response(VirtualLab(TRUE, seed=6))
    assert multisine.lab_time < 0.4 * swept.lab_time and multisine.omega.size >= 0.9 * swept.omega.size
    # the same response where both measured (within the noise of both, points within one line spacing)
    for w, h, noise in zip(swept.omega, swept.response, swept.noise):
        k = int(np.argmin(np.abs(multisine.omega - w)))
        if abs(multisine.omega[k] - w) < 1e-3:
            both = math.hypot(noise * abs(h), multisine.noise[k] * abs(multisine.response[k]))
            assert abs(multisine.response[k] - h) < 5 * both + 1e-3 * abs(h), w
    fit = fit_frequency_response(multisine, datasheet=None)
    for name in ("J1", "J2", "f", "d"):
        assert abs(fit.values[name] - getattr(TRUE, name)) <= 4 * fit.errors[name], name
    assert fit.rms["frequency"] < 2


@pytest.mark.parametrize("options, said", [
    ({"periods": 0}, "periods must be a whole number >= 1"), ({"transient_periods": -1}, "transient_periods"),
    ({"amplitude": 20.0}, r"offset ± amplitude = 6 ± 20 V exceeds"), ({"omegas": [1.0, 4000.0]}, "Nyquist"),
    ({"period": 0.004}, "period must hold at least 8 samples"), ({"omegas": [0.0]}, "omegas must be"),
    ({"amplitude": -1.0}, "amplitude"), ({"offset": float("nan")}, "offset must be a finite voltage"),
    ({"offset": True}, "offset must be"), ({"seed": -1}, "seed must be a whole number"), ({"seed": 1.5}, "seed"),
])
def test_bad_settings_are_named(options, said):
    with pytest.raises(ValueError, match=said):
        measure_multisine_response(LinearPlant(), **options)


def test_one_period_says_its_spread_and_coherence_are_not_known_and_the_metadata_keep_both_seeds():
    one = measure_multisine_response(VirtualLab(TRUE, seed=9), [1.0, 5.0], periods=1, period=10 * math.pi, seed=4)
    assert one.coherence is None and not np.any(one.spread)
    assert one.metadata["phase_seed"] == 4 and one.metadata["seed"] == 9  # the multisine's and the ripple's
