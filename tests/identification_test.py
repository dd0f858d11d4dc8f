"""Tests of flexlab.identification: the measured-response model against the rig, and the fit's recovery."""

from dataclasses import replace

import numpy as np
import pytest

from flexlab import LabParams, VirtualLab, measure_frequency_response, sweep_frequencies
from flexlab.identification import FREQUENCY_FIT, fit_frequency_response, measured_response

TRUE = LabParams()
OMEGAS = sweep_frequencies(16)


def test_the_model_is_what_a_sweep_of_the_frictionless_rig_measures():
    """Without friction and ripple, the sweep and the model differ by the encoder's quantisation only."""
    smooth = replace(TRUE, Mc=0.0, Ms=0.0)
    swept = measure_frequency_response(VirtualLab(smooth), OMEGAS, progress=False)
    ratio = swept.response / measured_response(smooth, swept.omega)
    assert np.abs(np.abs(ratio) - 1).max() < 1e-3 and np.degrees(np.abs(np.angle(ratio))).max() < 0.1
    # and it is not the continuous model: that is off by the sample's delay in phase
    continuous = VirtualLab(smooth).linear_model()[0, 0](1j * swept.omega)
    assert np.degrees(np.abs(np.angle(swept.response / continuous))).max() > 1.0


def test_the_fit_recovers_the_rigs_constants_from_a_sweep():
    swept = measure_frequency_response(VirtualLab(TRUE, seed=3), OMEGAS, progress=False)
    fit = fit_frequency_response(swept)
    for name in ("J1", "J2", "f"):
        assert fit.values[name] == pytest.approx(getattr(TRUE, name), rel=0.02), name
        low, high = fit.interval(name)
        assert low <= getattr(TRUE, name) <= high, (name, low, high)
    for name in ("Kv1", "Kv2"):
        assert fit.values[name] == pytest.approx(getattr(TRUE, name), rel=0.10), name
    assert fit.lab.J1 == fit.values["J1"] and fit.names == FREQUENCY_FIT
    assert 0.2 < fit.rms < 5  # the weights are the measurement's own spread


def test_the_fitted_model_lies_closer_to_the_rig_than_the_nominal_one():
    swept = measure_frequency_response(VirtualLab(TRUE, seed=1), OMEGAS, progress=False)
    fit = fit_frequency_response(swept)
    from flexlab import transfer_functions

    nominal = transfer_functions()[0](1j * swept.omega)
    error_nominal = np.sqrt(np.mean(np.abs(nominal - swept.response) ** 2))
    error_fitted = np.sqrt(np.mean(np.abs(measured_response(fit.lab, swept.omega) - swept.response) ** 2))
    assert error_fitted < error_nominal / 3


def test_bad_input_is_named():
    swept = measure_frequency_response(VirtualLab(TRUE), sweep_frequencies(4), progress=False)
    with pytest.raises(ValueError, match="names must be fields of LabParams"):
        fit_frequency_response(swept, names=("J1", "mass"))
    with pytest.raises(ValueError, match="too few for"):
        fit_frequency_response(measure_frequency_response(VirtualLab(TRUE), [1.0, 5.0], progress=False))
