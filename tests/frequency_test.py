"""Tests of flexlab.frequency: the lab's frequency-response measurement, on the simulator and the rig."""

import math

import control
import numpy as np
import pytest

from flexlab import (DEFAULT_OMEGAS, LinearPlant, VirtualLab, antiresonance_frequency, measure_disturbance_response,
                     sweep_frequencies,
                     measure_frequency_response, resonance_frequency, settling_time, snap_frequency, state_space)


@pytest.fixture(scope="module")
def simulator_sweep():
    return measure_frequency_response(LinearPlant(), progress=False)


@pytest.fixture(scope="module")
def rig_sweep():
    return measure_frequency_response(VirtualLab(), progress=False)


def zoh_model(omega, column=0):
    Gd = control.sample_system(state_space()[0, column], 1e-3, method="zoh")
    return Gd(np.exp(1j * omega * 1e-3))


def test_the_simulator_measures_the_zoh_model(simulator_sweep):
    fr = simulator_sweep
    H = zoh_model(fr.omega)
    dip = np.abs(fr.omega - 4.99) < 0.3
    magnitude_error = np.abs(np.abs(fr.response) / np.abs(H) - 1)
    phase_error = np.abs(np.degrees(np.angle(fr.response / H)))
    assert magnitude_error[~dip].max() < 0.005
    assert phase_error[~dip].max() < 0.5
    assert np.abs(fr.response - H)[dip].max() < 1e-3


def test_zoh_explains_the_difference_to_the_continuous_model(simulator_sweep):
    fr = simulator_sweep
    G = state_space()[0, 0]
    continuous = G(1j * fr.omega)
    extra_phase = np.degrees(np.angle(fr.response / continuous))
    high = fr.omega > 20
    # the hold delays by half a sample: -ω Ts / 2
    np.testing.assert_allclose(extra_phase[high], -np.degrees(fr.omega[high] * 1e-3 / 2), atol=0.25)


def test_default_sweep_covers_the_lab(simulator_sweep):
    fr = simulator_sweep
    assert fr.omega.min() < 0.55 and fr.omega.max() > 45
    dense = (fr.omega > 4) & (fr.omega < 8)
    assert dense.sum() >= 15
    assert 12 * 60 < fr.lab_time < 18 * 60  # about a quarter of an hour
    np.testing.assert_allclose(fr.omega, DEFAULT_OMEGAS, rtol=2e-3)  # snapped, but close to the request
    assert fr.to_frd().omega.size == len(fr)


def test_each_frequency_is_whole_periods_in_whole_samples():
    for omega in (0.5, 4.99, 7.03, 49.0):
        used, n = snap_frequency(omega, 1e-3, 3)
        assert used * n * 1e-3 == pytest.approx(3 * 2 * math.pi, rel=1e-12)
        assert abs(used - omega) / omega < 1e-3


def test_the_rig_shows_its_own_resonances(rig_sweep):
    rig_model = VirtualLab().linear_model()[0, 0]
    assert rig_sweep.antiresonance() == pytest.approx(antiresonance_frequency(rig_model), rel=0.03)
    assert rig_sweep.resonance() == pytest.approx(resonance_frequency(rig_model), rel=0.03)
    # and they are not the nominal model's
    assert antiresonance_frequency(rig_model) > 5.05 and resonance_frequency(rig_model) > 7.05


def test_the_rig_agrees_with_the_model_at_low_frequency(rig_sweep):
    H = zoh_model(rig_sweep.omega)
    low = rig_sweep.omega < 2
    np.testing.assert_allclose(np.abs(rig_sweep.response[low]) / np.abs(H[low]), 1.0, atol=0.08)


def test_settling_budget_comes_from_the_slowest_pole():
    model = state_space()
    sigma = -max(p.real for p in model.poles())
    assert settling_time(model, 0.01) == pytest.approx(math.log(100) / sigma)
    with pytest.raises(ValueError, match="asymptotically stable"):
        settling_time(control.tf([1], [1, 0]))
    with pytest.raises(ValueError, match="tolerance must lie strictly between 0 and 1"):
        settling_time(model, 1.5)


def test_disturbance_response_on_the_simulator():
    omegas = [1.0, 3.0, 10.0]
    fr = measure_disturbance_response(LinearPlant(), omegas, progress=False)
    assert fr.input == "z"
    np.testing.assert_allclose(fr.response, zoh_model(fr.omega, column=1), rtol=5e-3)


def test_progress_bar_is_shown_and_can_be_turned_off(capsys):
    measure_frequency_response(LinearPlant(), [2.0], progress=True)
    assert "1/1 frequencies" in capsys.readouterr().err
    measure_frequency_response(LinearPlant(), [2.0], progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("kwargs, message", [
    ({"omegas": [0.0]}, "finite frequencies > 0"),
    ({"omegas": [np.nan]}, "finite frequencies > 0"),
    ({"omegas": []}, "non-empty"),
    ({"omegas": [1000.0]}, "below a quarter of the Nyquist"),
    ({"offset": 20.0, "amplitude": 5.0}, "exceeds the plant's limit ±24 V"),
    ({"amplitude": -1.0}, "amplitude must be a finite real number > 0"),
])
def test_bad_sweeps(kwargs, message):
    with pytest.raises(ValueError, match=message):
        measure_frequency_response(LinearPlant(), **{"progress": False, **kwargs})


def test_sweep_frequencies_subsets_keep_the_ends():
    assert np.array_equal(sweep_frequencies(), DEFAULT_OMEGAS)
    subset = sweep_frequencies(16)
    assert subset.size == 16 and subset[0] == DEFAULT_OMEGAS[0] and subset[-1] == DEFAULT_OMEGAS[-1]
    assert np.all(np.diff(subset) > 0)
    for bad in (1, 41, 2.5, True):
        with pytest.raises(ValueError, match="count must be a whole number"):
            sweep_frequencies(bad)


def test_extrema_refuse_a_monotone_response():
    fr = measure_frequency_response(LinearPlant(), [0.5, 1.0, 2.0], progress=False)
    with pytest.raises(ValueError, match="no local minimum: no antiresonance"):
        fr.antiresonance()


def test_the_default_sweep_on_the_simulator_is_exact_to_the_zoh_model_within_a_quarter_hour():
    from flexlab import DEFAULT_OMEGAS, LinearPlant, state_space

    fr = measure_frequency_response(LinearPlant(), progress=False)
    sampled = control.sample_system(state_space()[0, 0], 1e-3, method="zoh")
    exact = sampled(np.exp(1j * fr.omega * 1e-3))
    assert fr.omega.size == DEFAULT_OMEGAS.size
    assert np.abs(np.abs(fr.response) / np.abs(exact) - 1).max() < 5e-4  # 0.05 %
    assert np.degrees(np.abs(np.angle(fr.response / exact))).max() < 0.05
    notch = np.abs(exact) < 0.5
    assert notch.any() and np.abs(fr.response - exact)[notch].max() < 1e-4
    assert fr.lab_time <= 15.5 * 60  # the manual's quarter of an hour
    assert np.all(fr.spread < 2e-3)  # noise-free: the windows differ only by what is left of the transients


def test_the_rig_sweep_reports_its_spread_and_can_be_repeated_from_its_metadata():
    from flexlab import VirtualLab
    from flexlab.frequency import replay_settings

    omegas = [1.0, 5.0, 7.0, 30.0]
    fr = measure_frequency_response(VirtualLab(seed=2), omegas, progress=False)
    assert fr.spread.shape == fr.omega.shape and np.all(fr.spread >= 0) and np.any(fr.spread > 0)
    assert np.all(fr.settle_times >= 3.0)
    again = measure_frequency_response(VirtualLab(seed=2), fr.requested, progress=False,
                                       **replay_settings(fr.metadata))
    assert np.array_equal(again.response, fr.response)
    fixed = measure_frequency_response(VirtualLab(seed=2), omegas, progress=False, settle_time=10.0)
    assert fixed.metadata["settle_time"] == 10.0 and np.all(fixed.spread == 0)


# --- steady windows (issue 31.1): repeated windows in steady state, their scatter the noise -----------------------

def test_steady_windows_give_their_mean_and_its_scatter_and_replay_from_the_metadata():
    from flexlab import VirtualLab
    from flexlab.frequency import goertzel, replay_settings

    omegas = [1.0, 6.0, 30.0]
    plain = measure_frequency_response(VirtualLab(seed=4), omegas, progress=False)
    steady = measure_frequency_response(VirtualLab(seed=4), omegas, progress=False, steady_windows=4)
    assert steady.metadata["steady_windows"] == 4 and "steady_windows" not in plain.metadata
    # at the first frequency the same settling, then four windows more; at the next ones (which begin where the
    # longer first one left the shaft) whole windows, at least the two a settling takes and the four steady ones
    periods = np.maximum(1, np.ceil(3.0 * np.asarray(omegas) / (2 * np.pi)))
    window = 2 * np.pi * periods / steady.omega
    assert steady.settle_times[0] == pytest.approx(plain.settle_times[0] + 4 * window[0], abs=4e-3)
    windows = steady.settle_times / window
    assert np.allclose(windows, np.round(windows), atol=2e-3) and np.all(windows >= 6)
    assert steady.lab_time == pytest.approx(steady.settle_times.sum(), abs=0.02)
    again = measure_frequency_response(VirtualLab(seed=4), steady.requested, progress=False,
                                       **replay_settings(steady.metadata))
    assert np.array_equal(again.response, steady.response) and np.array_equal(again.noise, steady.noise)
    # the windows, measured by hand after the sweep's own settling: their mean and the standard error of it
    rig = VirtualLab(seed=4)
    settled = measure_frequency_response(rig, [6.0], progress=False)  # the same start, then the windows
    n = round(settled.settle_times[0] / 1e-3)
    omega = steady.omega[1]
    rig = VirtualLab(seed=4)
    k = np.arange(n + 4 * round(window[1] / 1e-3))
    u = 6.0 + 1.5 * np.sin(omega * 1e-3 * k)
    y = np.concatenate([[rig.reset()], rig.simulate(u, np.zeros(k.size))[:-1]])
    m = round(window[1] / 1e-3)
    windows = [goertzel(y[n + j * m:n + (j + 1) * m], omega, 1e-3) / goertzel(u[n + j * m:n + (j + 1) * m], omega, 1e-3)
               for j in range(4)]
    single = measure_frequency_response(VirtualLab(seed=4), [6.0], progress=False, steady_windows=4)
    assert single.response[0] == pytest.approx(np.mean(windows), rel=1e-12)
    scatter = np.sqrt(np.sum(np.abs(np.array(windows) - np.mean(windows)) ** 2) / 3 / 4)
    assert single.noise[0] == pytest.approx(scatter / abs(np.mean(windows)), rel=1e-9)


@pytest.mark.parametrize("value, said", [(1, "at least 3"), (2, "at least 3"), (-1, "steady_windows"),
                                         (2.5, "steady_windows"), (True, "steady_windows")])
def test_bad_steady_windows_are_named(value, said):
    from flexlab import VirtualLab

    with pytest.raises(ValueError, match=said):
        measure_frequency_response(VirtualLab(), [5.0], progress=False, steady_windows=value)
