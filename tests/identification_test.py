"""Tests of flexlab.identification: the models of the measurements, the fits' recovery of the rig, their intervals."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flexlab import (LabParams, ShaftParams, VirtualLab, measure_frequency_response, record_profile, run_open_loop,
                     sweep_frequencies, transfer_functions)
from flexlab.identification import (BREAKAWAY_SAMPLES, FREQUENCY_FIT, IDENTIFIABLE, STEP_FIT, _with_datasheet, breakaway_ramp,
                                    breakaway_voltage, coulomb_from_steps, fit_frequency_response, fit_rig,
                                    fit_step_responses,
                                    measured_response, prediction_errors, simulated_speed, start_from_response,
                                    stiction_from_ramp)
from flexlab.params import DATASHEET_TOLERANCE

TRUE = LabParams()
OMEGAS = sweep_frequencies(16)


def test_the_model_is_what_a_sweep_of_the_frictionless_rig_measures():
    """Without friction and ripple, the sweep and the model differ by the encoder's quantisation only."""
    smooth = replace(TRUE, Mc=0.0, Ms=0.0, dead_zone=0.0)  # (the dead zone would only move the operating speed)
    swept = measure_frequency_response(VirtualLab(smooth), OMEGAS, progress=False)
    ratio = swept.response / measured_response(smooth, swept.omega)
    assert np.abs(np.abs(ratio) - 1).max() < 1e-3 and np.degrees(np.abs(np.angle(ratio))).max() < 0.1
    # and it is not the continuous model: that is off by the sample's delay in phase
    continuous = VirtualLab(smooth).linear_model()[0, 0](1j * swept.omega)
    assert np.degrees(np.abs(np.angle(swept.response / continuous))).max() > 1.0


def measurements(seed, omegas=None, hold=8.0, steady_windows=0):
    rig = VirtualLab(TRUE, seed=seed)
    sweep = measure_frequency_response(rig, omegas, progress=False, steady_windows=steady_windows)
    steps = [record_profile("input_steps", rig, hold=hold), record_profile("disturbance_steps", rig, hold=hold)]
    return sweep, steps, run_open_loop(rig, *breakaway_ramp())


@pytest.fixture(scope="module")
def default():
    """The default recordings (task 8's whole sweep, task 9's profiles at their 8 s) and their fit."""
    sweep, steps, ramp = measurements(3)
    return sweep, steps, ramp, fit_rig(sweep, steps, ramp=ramp)


def test_the_fit_recovers_the_rigs_constants(default):
    *_, fit = default
    assert fit.names == FREQUENCY_FIT + ("Ms",) + STEP_FIT
    for name in fit.names:  # inertias and spring within 2 %, the friction constants within 10 %
        tolerance = 0.02 if name in ("J1", "J2", "f") else 0.10
        assert fit.values[name] == pytest.approx(getattr(TRUE, name), rel=tolerance), name
        # within 4 standard errors of the noise (one full-size run: the calibration over 30 runs is below; the
        # rig's data sheet is exact here); T1 lies 3.2 off
        assert abs(fit.values[name] - getattr(TRUE, name)) <= 4 * fit.noise_errors[name], name
        assert getattr(fit.lab, name) == fit.values[name]
    assert fit.lab.R == TRUE.R and fit.lab.Kt == TRUE.Kt  # the motor's data are given, not fitted
    assert 0.01 < fit.rms["frequency"] < 2  # the points' uncertainty explains the residual
    assert fit.rms["steps"] < 0.2  # rad/s: the encoder's quantum and the ripple


def test_the_fitted_model_lies_closer_to_the_rig_than_the_nominal_one(default):
    sweep, steps, _, fit = default
    fitted, nominal = prediction_errors(fit.lab, sweep, steps), prediction_errors(ShaftParams(), sweep, steps)
    assert set(fitted) == {"frequency", "input_steps", "disturbance_steps"}
    for name in fitted:
        assert fitted[name] * 3 < nominal[name], (name, fitted[name], nominal[name])
    # a second opinion on the frequency error: python-control's frequency response of the nominal G
    import control

    G = transfer_functions()[0]
    response = control.frequency_response(G, sweep.omega)
    direct = np.sqrt(np.mean(np.abs(np.asarray(response.complex).ravel() - sweep.response) ** 2))
    assert nominal["frequency"] == pytest.approx(direct, rel=1e-9)


def test_the_intervals_hold_the_true_values_and_agree_with_repeated_measurements():
    """50 seeded runs of the whole fit (a shorter sweep and profiles, to keep it quick), the sweeps with steady
    windows (whose noise the calibration below holds right): the 95 % intervals hold the true constants 88 to 99 %
    of the time over all of them, and each estimate's scatter over its stated standard error lies where that of
    exactly right intervals would (:func:`exact_ratio_bounds`). Measured: coverage 0.95, ratios 0.79 to 1.06 (Mc
    0.96). The stiction's standard error is a third of the ramp's resolution (three times the reading's RMS error,
    or a bound of 3 samples), not a scatter (the ramp reads much the same breakaway in every run): its 95 %
    interval holds the true Ms every time. Mc's interval takes the viscous frictions' from the sweep (Mc
    trades against Kv1 + Kv2): with the lab procedure's sweep, whose noise read off the spectrum is right to a
    factor of two (below), it is 1.3 times too narrow (84 %), where the sweep's own are too wide (0.35 to 0.85)."""
    estimates, errors, inside = {}, {}, {}
    for seed in range(50):
        fit = fit_rig(*measurements(seed, sweep_frequencies(12), hold=4.0, steady_windows=4)[:2],
                      ramp=measurements(seed, sweep_frequencies(2), hold=1.0)[2])
        for name in fit.names:
            low, high = fit.interval(name, datasheet=False)
            inside.setdefault(name, []).append(low <= getattr(TRUE, name) <= high)
            estimates.setdefault(name, []).append(fit.values[name])
            errors.setdefault(name, []).append(fit.noise_errors[name])
    assert all(inside.pop("Ms")), "the stiction's resolution holds it"
    coverage = np.mean([np.mean(held) for held in inside.values()])
    assert 0.88 <= coverage <= 0.99, coverage
    low, high = exact_ratio_bounds(50, len(inside))
    ratios = {name: np.std(estimates[name]) / np.median(errors[name]) for name in inside}
    assert all(low <= ratio <= high for ratio in ratios.values()), (ratios, low, high)


def _true_breakaway(lab):
    """The voltage at which a flywheel at rest breaks loose, from the rig's torque balance (independent of the
    estimator): beyond the dead zone and the brushes' drop, the current whose torque is the stiction."""
    return lab.dead_zone + lab.brush_drop + lab.Ms * lab.R / lab.Kt


def test_the_breakaway_voltage_gives_the_stiction():
    ramp = run_open_loop(VirtualLab(TRUE, seed=5), *breakaway_ramp())
    voltage, resolution = breakaway_voltage(ramp, TRUE)
    sample = 0.05 * TRUE.Ts  # the ramp's rise over a sample, V
    assert BREAKAWAY_SAMPLES * sample <= resolution <= 2 * BREAKAWAY_SAMPLES * sample
    assert abs(voltage - _true_breakaway(TRUE)) <= 1.5 * sample  # the first count alone comes 70 samples late
    moved = np.flatnonzero(ramp.y != 0)[0]
    assert ramp.u[moved] - _true_breakaway(TRUE) > 50 * sample
    Ms, torque_resolution = stiction_from_ramp(ramp, TRUE)  # the breakaway's torque balance, read backwards
    assert TRUE.dead_zone + Ms * TRUE.R / TRUE.Kt == pytest.approx(voltage, rel=1e-12)
    assert torque_resolution == pytest.approx(resolution * TRUE.Kt / TRUE.R)
    brushes = replace(TRUE, brush_drop=0.3)  # a rig whose brushes take a drop: it adds to the breakaway voltage
    voltage, _ = breakaway_voltage(run_open_loop(VirtualLab(brushes, seed=5), *breakaway_ramp(top=1.0)), brushes)
    assert abs(voltage - _true_breakaway(brushes)) <= 1.5 * sample
    assert stiction_from_ramp(run_open_loop(VirtualLab(brushes, seed=5), *breakaway_ramp(top=1.0)), brushes)[0] == \
        pytest.approx(brushes.Ms, rel=1e-3)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_breakaway_is_timed_within_its_resolution_on_every_rig_of_the_kit(seed):
    """Read off the first motion, the breakaway voltage lies within BREAKAWAY_SAMPLES samples of the ramp of the
    truth on the shipped rig, its variants and the calibration's conditions (measured: within 1.5): a fifth of
    the least a variant moves the stiction by (0.5 %), and twice its resolution (the judge's bar) below that: a ramp
    tells the rigs of the kit apart."""
    from flexlab.params import VARIANT_SPREAD

    rigs = [TRUE] + [TRUE.variant(k) for k in range(8)] + [replace(TRUE, **changes) for changes, _ in
                                                            (CONDITIONS["friction doubled"],
                                                             CONDITIONS["a stiffer shaft"],
                                                             CONDITIONS["J1 30 % above J2"])]
    sample = 0.05 * TRUE.Ts
    least = VARIANT_SPREAD[0] * TRUE.Ms * TRUE.R / TRUE.Kt  # V: the least a variant moves the stiction's voltage
    for rig in rigs:
        voltage, resolution = breakaway_voltage(run_open_loop(VirtualLab(rig, seed=seed), *breakaway_ramp()), rig)
        assert abs(voltage - _true_breakaway(rig)) <= resolution, rig
        assert resolution <= 2 * BREAKAWAY_SAMPLES * sample and 2 * resolution < least, (rig, resolution)


def test_on_a_rig_that_cogs_the_ramp_reads_the_stiction_of_its_resting_angle():
    """What the README says of a rig whose motor cogs (the shipped one does not, and the fits do not model it):
    the breakaway's torque is the stiction less the cogging at the angle the measurement began at,
    Ms - A sin(phase), which the ramp reads to about two of its resolutions (its first-motion model leaves out the
    cogging's change over the first counts; measured: within 2.2 over six resting angles) and up to A away from Ms."""
    cogging = replace(TRUE, cogging_torque=2e-4)
    read = []
    for measurement in range(6):
        rig = VirtualLab(cogging, seed=5, measurement=measurement)
        at_rest = cogging.Ms - cogging.cogging_torque * math.sin(rig.cogging_phase)
        Ms, resolution = stiction_from_ramp(run_open_loop(rig, *breakaway_ramp()), replace(cogging, cogging_torque=0.0))
        assert abs(Ms - at_rest) <= 3 * resolution, (measurement, Ms, at_rest, resolution)
        read.append(Ms)
    assert max(abs(np.array(read) - cogging.Ms)) > 0.5 * cogging.cogging_torque  # not the stiction itself


@pytest.mark.parametrize("share, widened", [(1.1, 5), (1.3, 2), (1.0, 5)])
def test_a_shaft_that_creeps_off_under_the_ripple_widens_the_resolution(share, widened):
    """A stiction barely above the Coulomb friction (Ms = 1.1 Mc: the torque's jump at the breakaway a tenth of
    the shipped rig's) lets the ripple move the first counts: the reading lies up to 10 samples off, and the
    resolution, from ramps simulated on the rig found (a parametric bootstrap), widens to hold it; at 1.3 Mc, up to
    4 samples. A fixed bound of 3 samples missed both (measured over four seeds)."""
    sample = 0.05 * TRUE.Ts
    rig = replace(TRUE, Ms=share * TRUE.Mc)
    for seed in range(2):
        voltage, resolution = breakaway_voltage(run_open_loop(VirtualLab(rig, seed=seed), *breakaway_ramp()), rig)
        assert abs(voltage - _true_breakaway(rig)) <= resolution
        assert resolution >= widened * sample


def test_a_ramp_that_cannot_time_the_breakaway_is_named():
    too_slow = breakaway_ramp(top=_true_breakaway(TRUE) + 0.003)  # beyond it, but stopped before the first count
    with pytest.raises(ValueError, match="never moved.*below the breakaway voltage or too little beyond it.*ramp "
                                         "higher"):
        breakaway_voltage(run_open_loop(VirtualLab(TRUE), *too_slow), TRUE)
    with pytest.raises(ValueError, match="starts at rest"):
        breakaway_voltage(record_profile("input_steps", VirtualLab(TRUE), hold=1.0), TRUE)
    with pytest.raises(ValueError, match="rate"):
        breakaway_ramp(rate=0)
    with pytest.raises(ValueError, match="too few to time the breakaway"):  # two counts past the breakaway
        breakaway_voltage(run_open_loop(VirtualLab(TRUE), *breakaway_ramp(top=_true_breakaway(TRUE) + 0.005)), TRUE)
    ramp = run_open_loop(VirtualLab(TRUE), *breakaway_ramp())
    with pytest.raises(ValueError, match="Ts = 1 ms, the constants given have Ts = 2 ms"):  # what the fit checks too
        breakaway_voltage(ramp, replace(TRUE, Ts=2e-3))
    with pytest.raises(ValueError, match=r"not whole encoder counts .* \(encoder_counts = 1000"):
        breakaway_voltage(ramp, replace(TRUE, encoder_counts=1000))
    with pytest.raises(ValueError, match="more than one in a sample"):  # read as a finer encoder than it has
        breakaway_voltage(ramp, replace(TRUE, encoder_counts=4000))
    with pytest.raises(ValueError, match="cannot be trusted.*ramp higher"):  # three counts, the simulated ramps fewer
        breakaway_voltage(run_open_loop(VirtualLab(TRUE, seed=1), *breakaway_ramp(top=_true_breakaway(TRUE) + 0.006)),
                          TRUE)
    with pytest.raises(ValueError, match="more than one in a sample.*ramp slower"):
        breakaway_voltage(run_open_loop(VirtualLab(TRUE), *breakaway_ramp(rate=200.0, top=20.0)), TRUE)


def test_the_step_fit_alone_finds_the_coulomb_friction():
    rig = VirtualLab(TRUE, seed=2)
    steps = [record_profile("input_steps", rig, hold=4.0)]
    fit = fit_step_responses(steps, replace(TRUE, Mc=2e-3, Ms=2.5e-3))  # the rest known, Mc a guess
    assert fit.values["Mc"] == pytest.approx(TRUE.Mc, rel=0.02) and fit.names == STEP_FIT
    low, high = fit.interval("Mc")
    assert low <= TRUE.Mc <= high
    # the simulation it compares with is the rig's own equations: without ripple, it is the rig (to the encoder's
    # quantum), sample for sample as the recording holds them
    smooth = replace(TRUE, torque_noise=0.0)
    assert np.abs(simulated_speed(smooth, steps[0]) - run_open_loop(VirtualLab(smooth), steps[0].u, steps[0].z).y).max() < 0.2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_steady_speeds_start_the_step_fit_where_it_ends_and_it_needs_fewer_simulations(seed, monkeypatch):
    """coulomb_from_steps, from the frequency fit's constants and the guess, lands within 0.5 % of the rig's Mc
    (the speed filter's lag and the ripple); fit_rig starts the step fit there and ends where the step fit from
    the guess ends (within a tenth of Mc's standard error from the noise), with fewer simulations of the recordings."""
    import flexlab.identification as identification

    rig = VirtualLab(TRUE, seed=seed)
    sweep = measure_frequency_response(rig, sweep_frequencies(12), progress=False)
    steps = [record_profile("input_steps", rig, hold=8.0), record_profile("disturbance_steps", rig, hold=8.0)]
    frequency = fit_frequency_response(sweep)
    assert frequency.lab.Mc == pytest.approx(1e-3)  # the guess, 25 % off: the sweep cannot see Coulomb friction
    assert coulomb_from_steps(steps, frequency.lab) == pytest.approx(TRUE.Mc, rel=5e-3)
    simulations = []
    real = identification.simulated_speed
    monkeypatch.setattr(identification, "simulated_speed", lambda *a: simulations.append(1) or real(*a))
    from_guess = fit_step_responses(steps, frequency.lab, datasheet=None)
    guessed, simulations[:] = len(simulations), []
    started = fit_rig(sweep, steps, datasheet=None, carry=False)
    assert started.values["Mc"] == pytest.approx(from_guess.values["Mc"], abs=0.1 * from_guess.noise_errors["Mc"])
    assert len(simulations) < guessed
    # no turning stretch (a recording at rest throughout) says nothing
    still = record_profile("input_steps", rig, hold=8.0, levels=(0.0, 0.0))
    assert coulomb_from_steps([still], frequency.lab) is None


def test_the_rigs_own_constants_predict_its_recordings_best():
    """Fresh input steps (a seed no fit saw): the rig's true constants predict them better than any with the speed
    filter's time constant a few percent off either way. A simulation one sample out of step with the recording
    (as simulated_speed once was: the speed after each sample against the one before it) preferred T1 5.5 % too
    long, which lags the prediction by the missing millisecond, and beat the truth by 26 %."""
    fresh = record_profile("input_steps", VirtualLab(TRUE, seed=41), hold=4.0)

    def error(lab):
        return prediction_errors(lab, recordings=[fresh])["input_steps"]

    truth = error(TRUE)
    for factor in (0.97, 0.99, 1.01, 1.03, 1.055):
        assert truth < error(replace(TRUE, T1=factor * TRUE.T1)), factor
    late = np.concatenate([[0.0], simulated_speed(TRUE, fresh)[:-1]])  # one sample late
    assert truth * 1.1 < np.sqrt(np.mean((late - fresh.y) ** 2))


def test_bad_input_is_named():
    swept = measure_frequency_response(VirtualLab(TRUE), sweep_frequencies(4), progress=False)
    with pytest.raises(ValueError, match="names must be fields of LabParams"):
        fit_frequency_response(swept, names=("J1", "mass"))
    with pytest.raises(ValueError, match="too few for"):
        fit_frequency_response(measure_frequency_response(VirtualLab(TRUE), [1.0, 5.0], progress=False))
    with pytest.raises(ValueError, match="measured from the voltage u"):
        fit_frequency_response(replace(swept, input="z"))
    with pytest.raises(ValueError, match="at least one recording"):
        fit_step_responses([], TRUE)
    with pytest.raises(TypeError, match="model must be a LabParams or a ShaftParams"):
        prediction_errors({"J1": 1.0}, swept)


def test_a_design_on_the_fitted_model_has_on_the_rig_the_margins_it_was_designed_for(default):
    """Task 7's procedure on the fitted model: on the rig's own linear dynamics the loop crosses over where it was
    designed to, with the phase margin asked for; the nominal model's design lands beside its targets."""
    from flexlab import design_pi, loop_margins

    *_, fit = default
    G_rig = VirtualLab(TRUE).linear_model()[0, 0]
    for wc, pm in ((3.0, 60.0), (4.0, 45.0)):
        fitted = loop_margins(G_rig, design_pi(VirtualLab(fit.lab).linear_model()[0, 0], wc, pm))
        nominal = loop_margins(G_rig, design_pi(transfer_functions()[0], wc, pm))
        assert fitted.crossovers[0] == pytest.approx(wc, rel=1e-3) and abs(fitted.phase_margins[0] - pm) < 0.1
        assert abs(nominal.phase_margins[0] - pm) > 5 * abs(fitted.phase_margins[0] - pm)


def test_the_nominal_designs_margin_depends_on_how_heavy_the_rig_is():
    """What notebook 12 shows: the nominal design keeps its margin on this rig (J1 + J2 is the nominal 2 J), but a
    heavier rig lowers the crossover, where the PI lags more, and costs margin; a lighter one gives some. python-control's
    stability_margins is the second opinion on the margins."""
    import control

    from flexlab import design_pi, loop_margins

    wc, pm = 3.0, 60.0
    design = design_pi(transfer_functions()[0], wc, pm)
    found = {}
    for scale in (0.9, 1.0, 1.1):
        G_rig = VirtualLab(replace(TRUE, J1=scale * TRUE.J1, J2=scale * TRUE.J2)).linear_model()[0, 0]
        margins = loop_margins(G_rig, design)
        _, second_opinion, *_ = control.stability_margins(G_rig * design.tf())
        assert margins.phase_margins.min() == pytest.approx(second_opinion, abs=0.01)
        found[scale] = margins.phase_margins[0]
    assert TRUE.J1 + TRUE.J2 == pytest.approx(2 * ShaftParams().J, rel=0.005)
    assert abs(found[1.0] - pm) < 1.0
    assert found[1.1] < pm - 1.0 < pm + 1.0 < found[0.9]


@pytest.mark.parametrize("seed", [0, 4])
def test_on_a_heavier_rig_the_fitted_design_meets_the_specification_with_more_margin(seed):
    """Notebook 12's heavier rig (10 % more inertia on each flywheel), measured with a short sweep and fitted: the
    task-7 design on the fit has there the margin it was designed for, and on task 10's closed-loop criteria it
    beats the nominal design on each (overshoot, settling, load error), both meeting the specification."""
    from flexlab import check_on_rig, design_pi, loop_margins, run_closed_loop
    from flexlab.profiles import closed_loop_disturbance, reference_steps

    heavier = replace(TRUE, J1=1.1 * TRUE.J1, J2=1.1 * TRUE.J2)
    fit = fit_frequency_response(measure_frequency_response(VirtualLab(heavier, seed=seed), sweep_frequencies(12),
                                                            progress=False))
    wc, pm = 3.0, 60.0
    designs = {"nominal": design_pi(transfer_functions()[0], wc, pm),
               "fitted": design_pi(VirtualLab(fit.lab).linear_model()[0, 0], wc, pm)}
    G_heavier = VirtualLab(heavier).linear_model()[0, 0]
    margins, criteria = {}, {}
    for label, design in designs.items():
        margins[label] = loop_margins(G_heavier, design).phase_margins[0]
        r, z = reference_steps()
        reference = run_closed_loop(VirtualLab(heavier, seed=seed), design.discrete(), r, z)
        r, z = closed_loop_disturbance()
        disturbance = run_closed_loop(VirtualLab(heavier, seed=seed), design.discrete(), r, z)
        criteria[label] = check_on_rig(reference, "reference_steps") + check_on_rig(disturbance,
                                                                                    "closed_loop_disturbance")
        assert all(c.passed for c in criteria[label]), label
    assert abs(margins["fitted"] - pm) < 0.1 and margins["nominal"] < pm - 1.0
    for fitted, nominal in zip(criteria["fitted"][1:], criteria["nominal"][1:]):  # the clamp's share is 0 for both
        if "clamp" not in fitted.name:
            assert fitted.value < nominal.value, fitted.name


# ---------------------------------------------------------------------------- fits that cannot fail silently (31.2)

@pytest.fixture(scope="module")
def sweep16():
    return measure_frequency_response(VirtualLab(TRUE, seed=4), OMEGAS, progress=False)


def test_a_bad_point_is_named(sweep16):
    from flexlab.identification import FitError

    broken = sweep16.response.copy()
    broken[5] = np.nan
    with pytest.raises(FitError, match=r"response point 6 \(omega = [0-9.]+ rad/s\) is \(?nan"):
        fit_frequency_response(replace(sweep16, response=broken))


@pytest.mark.parametrize("attribute, value", [("noise", np.nan), ("noise", -1e-4), ("spread", np.inf)])
def test_a_point_whose_weight_is_not_a_number_is_named(sweep16, attribute, value):
    """The noise and the spread weight each point: one that is NaN, infinite or negative is named, not handed to
    least_squares (which said only that its "residuals are not finite in the initial point")."""
    from flexlab.identification import FitError

    broken = np.asarray(getattr(sweep16, attribute), dtype=float).copy()
    broken[3] = value
    with pytest.raises(FitError, match=rf"response point 4 \(omega = [0-9.]+ rad/s\) has the {attribute} "):
        fit_frequency_response(replace(sweep16, **{attribute: broken}))


def test_one_point_with_no_noise_among_measured_ones_is_weighted_as_the_least_noisy(sweep16):
    """A zero noise (a quiet rig's steady windows can come out bit for bit alike) would weight its point as exact,
    1e9 times the others, the floor of round-off: among measured noises it counts as the least of them, and the fit
    says so (every noise zero is a noise-free simulation's, weighted alike)."""
    from flexlab.identification import point_uncertainty

    broken = np.asarray(sweep16.noise, dtype=float).copy()
    broken[3] = 0.0
    silent = replace(sweep16, noise=broken)
    least = replace(sweep16, noise=np.where(broken == 0, broken[broken > 0].min(), broken))
    assert np.array_equal(point_uncertainty(silent), point_uncertainty(least))
    fit = fit_frequency_response(silent)
    assert fit.values == fit_frequency_response(least).values
    assert len(fit.notes) == 1 and fit.notes[0].startswith("response point 4 (omega = ")
    assert "weighted as the least noisy of those" in fit.notes[0]


def test_one_frequency_repeated_is_too_few_distinct_frequencies():
    from flexlab.identification import FitError

    once = measure_frequency_response(VirtualLab(TRUE), [6.0], progress=False)
    repeated = replace(once, omega=np.repeat(once.omega, 6), response=np.repeat(once.response, 6),
                       requested=np.repeat(once.requested, 6), spread=np.repeat(once.spread, 6))
    with pytest.raises(FitError, match="1 distinct frequencies \\(6 points\\): too few for 7 constants"):
        fit_frequency_response(repeated)


def test_data_that_are_not_a_sweep_of_this_rig_from_u_are_refused_as_a_misfit(sweep16):
    from flexlab import measure_disturbance_response
    from flexlab.identification import FitError

    reversed_frequencies = replace(sweep16, omega=sweep16.omega[::-1].copy())
    disturbance = measure_disturbance_response(VirtualLab(TRUE), OMEGAS, progress=False)
    relabelled = replace(disturbance, input="u")
    for data in (reversed_frequencies, relabelled):
        with pytest.raises(FitError, match="does not fit the response|edge of its range|do not determine|cannot tell"):
            fit_frequency_response(data)  # refused, saying why: never a fit of data that are not what it expects


def test_a_sample_time_that_does_not_match_is_named():
    from flexlab.identification import FitError, starting_point

    slow = replace(TRUE, Ts=2e-3)
    swept = measure_frequency_response(VirtualLab(slow), sweep_frequencies(12), progress=False)
    with pytest.raises(FitError, match="measured at Ts = 2 ms \\(its metadata\\), the constants it is fitted with "
                                       "have Ts = 1 ms"):
        fit_frequency_response(swept)
    fit = fit_frequency_response(swept, lab=replace(starting_point(), Ts=2e-3))  # as the message says
    assert fit.values["J1"] == pytest.approx(TRUE.J1, rel=0.01)


def test_a_recording_that_does_not_start_at_rest_is_named():
    from flexlab import Recording
    from flexlab.identification import FitError

    steps = record_profile("input_steps", VirtualLab(TRUE), hold=4.0)
    late = Recording(steps.t[:-6000], steps.r[6000:], steps.u[6000:], steps.z[6000:], steps.y[6000:],
                     dict(steps.metadata))  # from 6 s: the shaft turns since the first step, at 4 s
    with pytest.raises(FitError, match="does not start at rest"):
        fit_step_responses([late], TRUE)


def test_a_recording_cut_where_the_shaft_stood_still_is_refused_by_its_residual():
    """Cut at a sample where the shaft happened to be at rest (so it passes the check of the first speed) while
    the load current was on: the simulation from rest misses it by 4.7 times what the encoder and the ripple
    leave (0.20 against 0.043 rad/s), which the residual test names. Before, it was fitted without a word."""
    from flexlab import Recording
    from flexlab.identification import FitError

    steps = record_profile("disturbance_steps", VirtualLab(TRUE, seed=5), hold=4.0)
    on = np.flatnonzero(np.abs(steps.z) > 0)[0]
    k = int(np.flatnonzero((steps.y == 0) & (np.arange(steps.y.size) > on + 50))[0])
    assert steps.z[k] != 0  # the case in question: the load current on, the shaft still
    late = Recording(steps.t[:-k], steps.r[k:], steps.u[k:], steps.z[k:], steps.y[k:], dict(steps.metadata))
    with pytest.raises(FitError, match=r"RMS error is 0\.2\d* rad/s, 4\.\d times what the rig's encoder and "
                                       r"ripple leave .* not whole open-loop recordings"):
        fit_step_responses([late], replace(TRUE, Mc=1.1 * TRUE.Mc), datasheet=None)
    # with the data sheet's tolerances (the default) the data sheet could be at fault: said, both causes named
    [note] = fit_step_responses([late], replace(TRUE, Mc=1.1 * TRUE.Mc)).notes
    assert "data sheet's R or dead_zone" in note and "not whole open-loop recordings" in note


@pytest.mark.parametrize("seed", [0, 1])
def test_a_right_models_step_residual_is_what_the_noise_leaves(seed):
    """The bound's yardstick, checked against the rig itself: the residual of a fit of the right model is within
    a few percent of the noise a simulation of the rig leaves on the same inputs (measured 0.97 to 1.03), and no
    note; a dead zone 10 % off what the data sheet says (0.055 against 0.05 V) leaves 1.5 times it, said in a note;
    30 % off, 3.2 times, refused where the data sheet is taken as exact."""
    from flexlab.identification import STEP_RESIDUAL_BOUND, FitError, _noise_left

    def recorded(lab):
        rig = VirtualLab(lab, seed=seed)
        return [record_profile(p, rig, hold=4.0) for p in ("input_steps", "disturbance_steps")]

    steps = recorded(TRUE)
    fit = fit_step_responses(steps, replace(TRUE, Mc=1.1 * TRUE.Mc), datasheet=None)
    assert fit.rms["steps"] == pytest.approx(_noise_left(fit.lab, steps, 20), rel=0.06) and not fit.notes
    off = fit_step_responses(recorded(replace(TRUE, dead_zone=0.055)), replace(TRUE, Mc=1.1 * TRUE.Mc), datasheet=None)
    assert len(off.notes) == 1 and f"above the {STEP_RESIDUAL_BOUND:g} times a model that fits" in off.notes[0]
    with pytest.raises(FitError, match=r"3\.\d times what the rig.s encoder .* the data sheet as given"):
        fit_step_responses(recorded(replace(TRUE, dead_zone=0.065)), replace(TRUE, Mc=1.1 * TRUE.Mc), datasheet=None)


def test_a_resistance_off_its_data_sheet_shows_in_the_load_steps_and_is_said():
    """What the sweep cannot tell, a load step does: its torque is Kt z, a drive's Kt u / R, so on a rig whose R is
    5 % off the data sheet's the steps' residual is 9 times the noise while the sweep's shows nothing. With the data
    sheet's tolerances (the default) that is said in a note naming R, not refused: the tolerance allows it. Taken as
    exact (datasheet=None), the data are at fault, and refused."""
    from flexlab.identification import FitError

    rig = VirtualLab(replace(TRUE, R=1.05 * TRUE.R), seed=2)
    sweep = measure_frequency_response(rig, sweep_frequencies(12), progress=False)
    steps = [record_profile(p, rig, hold=4.0) for p in ("input_steps", "disturbance_steps")]
    assert not fit_frequency_response(sweep).notes  # the sweep alone: no sign of it
    fit = fit_rig(sweep, steps, carry=False)
    assert len(fit.notes) == 1 and "data sheet's R or dead_zone off within its tolerance" in fit.notes[0], fit.notes
    assert fit.rms["steps"] > 5 * 0.041
    with pytest.raises(FitError, match="the model does not fit the recordings"):
        fit_rig(sweep, steps, datasheet=None, carry=False)


def test_constants_the_data_cannot_tell_apart_are_named(sweep16):
    from flexlab.identification import FitError

    with pytest.raises(FitError, match="the data cannot tell .*Kt.* apart"):
        fit_frequency_response(sweep16, names=FREQUENCY_FIT + ("Kt",))  # torques and inertias scale together


@pytest.mark.parametrize("seed", range(6))
def test_a_stiffer_shaft_is_fitted_from_a_start_read_off_its_response(seed):
    stiff = replace(TRUE, f=1.6 * TRUE.f)  # the resonance at 9 rad/s, well off the nominal model's
    swept = measure_frequency_response(VirtualLab(stiff, seed=seed), OMEGAS, progress=False)
    fit = fit_frequency_response(swept)
    for name in ("J1", "J2", "f", "T1"):
        assert fit.values[name] == pytest.approx(getattr(stiff, name), rel=0.01), name


# ---------------------------------------------------------------------------- calibrated intervals (31.1)

#: The conditions the frequency fit's intervals are calibrated in: rig constants and sweep settings.
CONDITIONS = {
    "default": ({}, {}),
    "6 frequencies": ({}, {"omegas": sweep_frequencies(6)}),
    "short windows": ({}, {"min_duration": 1.0}),
    "J1 30 % above J2": ({"J1": 1.3 * TRUE.J1}, {}),
    "friction doubled": ({"Mc": 2 * TRUE.Mc, "Ms": 2 * TRUE.Ms, "Kv1": 2 * TRUE.Kv1, "Kv2": 2 * TRUE.Kv2}, {}),
    "a stiffer shaft": ({"f": 1.6 * TRUE.f}, {}),
}
#: Seeded runs per condition.
CALIBRATION_RUNS = 30
#: The conditions make test calibrates; FLEXLAB_FULL_CALIBRATION=1 (the CI's full run) takes every one.
FULL_CALIBRATION = bool(__import__("os").environ.get("FLEXLAB_FULL_CALIBRATION"))
CALIBRATED = list(CONDITIONS) if FULL_CALIBRATION else ["default", "short windows"]


def _calibration(condition, steady_windows):
    """(coverage of the 95 % intervals over every constant, {constant: scatter / median stated error}) over 30
    seeded runs of ``condition``."""
    changes, settings = CONDITIONS[condition]
    rig = replace(TRUE, **changes)
    settings = dict(settings)
    omegas = settings.pop("omegas", OMEGAS)
    estimates, errors, inside = {}, {}, []
    for seed in range(CALIBRATION_RUNS):
        fit = fit_frequency_response(measure_frequency_response(VirtualLab(rig, seed=500 + seed), omegas,
                                                                progress=False, steady_windows=steady_windows,
                                                                **settings))
        for name in fit.names:
            low, high = fit.interval(name, datasheet=False)  # the data sheet is exact on the virtual rig
            inside.append(low <= getattr(rig, name) <= high)
            estimates.setdefault(name, []).append(fit.values[name])
            errors.setdefault(name, []).append(fit.noise_errors[name])
    return np.mean(inside), {name: np.std(estimates[name]) / np.median(errors[name]) for name in estimates}


def exact_ratio_bounds(runs, constants, level=0.01):
    """Where scatter / standard error lies for every one of ``constants`` estimates over ``runs`` runs, with
    probability 1 - ``level`` (Sidak), when the stated errors are exactly right: the sample standard deviation
    (numpy's, over n) is sigma sqrt(chi2(n - 1) / n). Over 30 runs this is about 0.59 to 1.41 for seven constants;
    the issue's 0.7 to 1.4 would fail exactly right intervals in some condition 44 % of the time (one of 42)."""
    from scipy import stats

    share = 1 - (1 - level) ** (1 / constants)
    return tuple(math.sqrt(stats.chi2.ppf(q, runs - 1) / runs) for q in (share / 2, 1 - share / 2))


def test_the_ratio_bounds_are_those_of_exact_intervals():
    """A second opinion: exactly right intervals, simulated, stay within the bounds 99 % of the time."""
    low, high = exact_ratio_bounds(30, 7)
    ratios = np.std(np.random.default_rng(1).standard_normal((4000, 7, 30)), axis=2)
    inside = np.mean((ratios.min(axis=1) >= low) & (ratios.max(axis=1) <= high))
    assert 0.985 <= inside <= 0.995 and 0.55 < low < 0.65 and 1.3 < high < 1.45


@pytest.mark.parametrize("condition", CALIBRATED)
def test_with_steady_windows_the_intervals_are_as_wide_as_the_estimates_scatter(condition):
    """Two-sided: over 30 seeded runs per condition, sweeps with four steady windows (their mean the response,
    their scatter its noise), the 95 % intervals hold the true constants 88 to 99 % of the time (over all
    seven), and each estimate's scatter over its stated standard error lies where that of exactly right
    intervals would lie (:func:`exact_ratio_bounds`: 30 runs tell a ratio to about 13 %, not to the issue's
    0.7 to 1.4). Measured: coverage 0.91 to 0.98; ratios 0.70 to 1.35, their median 0.93 (before the weights'
    correction was taken back where few points tell a constant, and with the residual widening the intervals
    whenever it exceeded 1 rather than its χ² bound: 0.61 to 1.30, median 0.89). Still a little wide rather than
    narrow with six frequencies and short windows (J1, d and the viscous frictions 0.70 to 0.80); each point's
    stated noise is right (over 40 seeds, 0.91 to 1.06 of the scatter of the means)."""
    coverage, ratios = _calibration(condition, steady_windows=4)
    low, high = exact_ratio_bounds(CALIBRATION_RUNS, len(ratios))
    assert 0.88 <= coverage <= 0.99, coverage
    assert all(low <= ratio <= high for ratio in ratios.values()), (ratios, low, high)


def test_the_weights_correction_is_undone_for_a_constant_one_point_tells():
    """Per constant, the variance factor of a fit whose estimated weights were divided by nu / (nu - 2): derived
    by hand for a Jacobian in which the first constant rests on one point alone (its estimate is that point's
    value, and that point's estimated variance is unbiased for it: factor 1 / bias) and the second on N points
    equally (n = N: (1 + (bias - 1)(1 - 1 / N)) / bias, towards 1 as N grows)."""
    from flexlab.identification import _few_points_correction

    N, bias = 10, 6 / 4  # four windows: nu = 6
    real = np.zeros((N + 1, 2))
    real[0, 0], real[1:, 1] = 1.0, 1.0
    jac = np.vstack([real, np.zeros((N + 1, 2))])  # the imaginary parts' rows below: they tell nothing here
    first, second = _few_points_correction(jac, bias)
    assert first == pytest.approx(1 / bias) and second == pytest.approx((1 + (bias - 1) * (1 - 1 / N)) / bias)
    assert _few_points_correction(jac, 1.0).tolist() == [1.0, 1.0]  # a noise read off the spectrum: none


@pytest.fixture(scope="module")
def steady_sweep():
    return measure_frequency_response(VirtualLab(TRUE, seed=21), OMEGAS, progress=False, steady_windows=4)


def test_a_residual_below_its_bound_leaves_the_intervals_as_the_noise_says(steady_sweep):
    """The points' noise sets the intervals; the residual widens them only above its χ² bound (a model that fits
    lies below it 999 times in 1000, and a residual above 1 that stays below is the noise's chance). Checked by
    stating every point's noise 20 % lower than measured, which the residual still allows: the estimates stay,
    every standard error shrinks by exactly that factor (the intervals scale with the weights), and no note."""
    from dataclasses import replace as changed

    from scipy.stats import chi2

    fit = fit_frequency_response(steady_sweep)
    lower = fit_frequency_response(changed(steady_sweep, noise=0.8 * np.asarray(steady_sweep.noise)))
    dof = 2 * steady_sweep.omega.size - len(fit.names)
    assert 1 < lower.rms["frequency"] < math.sqrt(chi2.ppf(0.999, dof) / dof), lower.rms  # the case in question
    assert not lower.notes
    for name in fit.names:
        assert lower.values[name] == pytest.approx(fit.values[name], rel=1e-6), name
        assert lower.noise_errors[name] == pytest.approx(0.8 * fit.noise_errors[name], rel=1e-3), name


def test_the_lab_procedures_sweep_gives_intervals_within_a_factor_of_two():
    """The lab's own sweep (no steady windows): its noise is read off the last window's spectrum beside the
    excitation, which at the lowest frequencies (the lines lie at two to four times the frequency, where the noise
    is weaker) and next to the notch and the peak (where the noise's spectrum follows the response and what is left
    of the transient leaks into the lines) misjudges a point's noise by up to a factor of five either way; over
    the fit these partly cancel. Measured (30 runs): coverage 0.97, ratios 0.56 to 1.10."""
    coverage, ratios = _calibration("default", steady_windows=0)
    assert 0.86 <= coverage <= 0.999, coverage
    assert all(0.4 <= ratio <= 1.8 for ratio in ratios.values()), ratios


def test_a_fixed_wait_too_short_for_the_transient_is_named():
    """A fixed 10 s wait leaves exp(-10 / 2.0) = 0.6 % of each transient (the slowest mode's time constant, from
    the rig's poles: an independent derivation below), ten times the points' noise; 20 s leave 0.005 %, below it."""
    tau = float(np.max(-1 / np.linalg.eigvals(VirtualLab(TRUE).linear_model().A).real))
    assert tau == pytest.approx(1.97, abs=0.01)
    swept = measure_frequency_response(VirtualLab(TRUE, seed=3), OMEGAS, progress=False, settle_time=10.0)
    notes = fit_frequency_response(swept).notes
    assert len(notes) == 1 and "waited a fixed 10 s" in notes[0] and f"{100 * math.exp(-10 / tau):.2g} %" in notes[0]
    for settle_time in (20.0, None):
        assert not fit_frequency_response(measure_frequency_response(VirtualLab(TRUE, seed=3), OMEGAS, progress=False,
                                                                     settle_time=settle_time)).notes


def test_the_lab_procedures_sweep_of_a_right_model_is_not_called_a_misfit():
    """Its noise, read off the spectrum, is right only to within a factor of about two, so the residual of a right
    model goes beyond the χ² bound of a known noise in about one sweep in ten (two of 30 seeded sweeps did, at 1.3
    and 1.55 against 1.3: these two, and two below it): no note says the model misses unless it goes beyond
    SPECTRUM_NOISE_FACTOR times that."""
    fits = [fit_frequency_response(measure_frequency_response(VirtualLab(TRUE, seed=500 + seed), None, progress=False))
            for seed in (13, 14, 15, 16)]
    assert max(fit.rms["frequency"] for fit in fits) > 1.5  # the case in question
    assert not any(fit.notes for fit in fits), [fit.notes for fit in fits if fit.notes]


# --- the data sheet (issue 31.3): what the measurements cannot tell, carried into the intervals -------------------

def test_the_data_sheets_tolerances_widen_the_intervals_as_the_torque_scale_says(sweep16):
    """A response from u cannot tell a torque from an inertia, only their ratio to the motor's gain Kt / R: the
    inertias and the spring scale with it (an independent derivation of the sensitivity, by the equations' own
    symmetry), so their relative error with the data sheet is the gain's, hypot(5 %, 5 %), and Ms = Kt u_b / R
    the same; the measurement's part alone is what the calibration below tests."""
    fit = fit_frequency_response(sweep16)
    assert fit.datasheet == DATASHEET_TOLERANCE
    gain = np.hypot(DATASHEET_TOLERANCE["R"], DATASHEET_TOLERANCE["Kt"])
    for name in ("J1", "J2", "f"):
        assert fit.errors[name] / fit.values[name] == pytest.approx(gain, rel=0.03), name
        assert fit.noise_errors[name] < fit.errors[name] / 100  # the measurement's precision is far better
        column = dict(zip(fit.datasheet, fit.sensitivity[fit.names.index(name)] / fit.values[name]))
        assert column["R"] == pytest.approx(-1, rel=0.03) and column["Kt"] == pytest.approx(1, rel=0.03)
    low, high = fit.interval("J1")
    assert high - low == pytest.approx(2 * 1.959964 * fit.errors["J1"])
    # Kv1 is a small share of flywheel 1's damping beside the back-emf's Kt Ku / R: the data sheet swamps it
    assert fit.errors["Kv1"] > 0.5 * fit.values["Kv1"]
    exact = fit_frequency_response(sweep16, datasheet=None)
    assert exact.datasheet == {} and exact.errors == exact.noise_errors
    assert exact.values == pytest.approx(fit.values) and exact.noise_errors == pytest.approx(fit.noise_errors)


def test_the_sensitivities_predict_a_refit_with_another_data_sheet(sweep16):
    """The linearisation checked by doing it: fitted again with R, Kt (and Ku) or L moved, each estimate moves as
    its sensitivity says (within 10 % of the move, or a tenth of its noise error)."""
    fit = fit_frequency_response(sweep16)
    for name, factor in (("R", 1.05), ("Kt", 0.95), ("L", 1.2)):
        moved = _with_datasheet(start_from_response(sweep16), name, factor)
        again = fit_frequency_response(sweep16, lab=moved)
        assert again.lab.R == moved.R and again.lab.Ku == moved.Ku
        for k, constant in enumerate(fit.names):
            if constant == "Kv1" and name == "Kt":
                continue  # Kv1 = (its damping) - Kt Ku / R: a difference, not linear over 5 % (its error says so)
            shift = again.values[constant] - fit.values[constant]
            predicted = fit.sensitivity[k, list(fit.datasheet).index(name)] * math.log(factor)
            assert abs(shift - predicted) <= max(0.1 * abs(shift), 0.1 * fit.noise_errors[constant]), (name, constant)


def test_what_the_measurements_fix_is_known_to_their_precision(sweep16):
    """The combinations of IDENTIFIABLE do not move with the data sheet: their intervals hold the truth, are
    narrower than any constant's with the data sheet by two orders of magnitude, and a refit with R 5 % off
    leaves them within a few of their errors (J1 and f move by 5 %)."""
    fit = fit_frequency_response(sweep16)
    combined = fit.identifiable()
    assert set(combined) == set(IDENTIFIABLE)
    again = fit_frequency_response(sweep16, lab=replace(start_from_response(sweep16), R=1.05 * TRUE.R)).identifiable()
    for label, estimate in combined.items():
        truth = IDENTIFIABLE[label](TRUE)
        assert abs(estimate.value - truth) <= 4 * estimate.error, label
        assert estimate.error / estimate.value < 0.05 * fit.errors["J1"] / fit.values["J1"], label
        assert estimate.noise_error <= estimate.error
        assert abs(again[label].value - estimate.value) <= 3 * estimate.error, label
    # the delta method against a sample: constants drawn from the fit's noise covariance, the ratio's scatter
    rng = np.random.default_rng(4)
    draws = rng.multivariate_normal([fit.values[n] for n in fit.names], fit.noise_covariance, 4000)
    ratio = draws[:, 0] / draws[:, 1]
    assert np.std(ratio) == pytest.approx(combined["J1 / J2"].noise_error, rel=0.05)


def test_the_stiction_and_friction_carry_the_data_sheet_through_the_stages():
    sweep, steps, ramp = measurements(6, sweep_frequencies(12), hold=4.0)
    fit = fit_rig(sweep, steps[:1], ramp=ramp)
    Ms = dict(zip(fit.datasheet, fit.sensitivity[fit.names.index("Ms")]))
    assert Ms["Kt"] == pytest.approx(fit.values["Ms"]) and Ms["R"] == pytest.approx(-fit.values["Ms"])
    # Ms = Kt (u_b - dead zone) / R: the dead zone's share is its own voltage's torque
    zone = TRUE.Kt * TRUE.dead_zone / TRUE.R
    assert Ms["dead_zone"] == pytest.approx(-zone)
    assert fit.errors["Ms"] ** 2 == pytest.approx(fit.noise_errors["Ms"] ** 2 + (0.05**2 + 0.05**2) * fit.values["Ms"] ** 2
                                                  + (0.5 * zone) ** 2)
    # Mc is a torque: it moves with the motor's gain as the inertias do, nearly one for one
    Mc = dict(zip(fit.datasheet, fit.sensitivity[fit.names.index("Mc")] / fit.values["Mc"]))
    assert Mc["R"] == pytest.approx(-1, abs=0.2) and fit.errors["Mc"] > 3 * fit.noise_errors["Mc"]
    assert np.allclose(fit.covariance, fit.covariance.T) and np.all(np.linalg.eigvalsh(fit.covariance) > -1e-30)


def test_the_data_sheet_widens_the_intervals_and_moves_nothing_else():
    """Task 12's judge fits without the data sheet (its columns cost a simulation each): what it reads, the
    values and their noise errors, are those of the fit with it, bit for bit."""
    sweep, steps, ramp = measurements(6, sweep_frequencies(12), hold=4.0)
    for given in (ramp, None):
        sheet, none = fit_rig(sweep, steps, ramp=given), fit_rig(sweep, steps, ramp=given, datasheet=None)
        assert none.datasheet == {} and sheet.datasheet and none.names == sheet.names
        assert none.values == sheet.values and none.noise_errors == sheet.noise_errors
        assert all(sheet.errors[n] > none.errors[n] for n in ("J1", "J2", "f", "Mc"))


@pytest.mark.parametrize("datasheet, said", [
    ({"R": 0.05, "J1": 0.01}, "datasheet may hold Kt, L, R"), ({"R": 1.5}, r"datasheet\['R'\] must be"),
    ({"R": float("nan")}, r"datasheet\['R'\]"), ([0.05], "datasheet must be a dict"),
])
def test_bad_data_sheet_tolerances_are_named(sweep16, datasheet, said):
    with pytest.raises(ValueError, match=said):
        fit_frequency_response(sweep16, datasheet=datasheet)


def test_the_prediction_spread_is_what_the_constants_scatter_makes_of_the_response():
    """A second opinion by Monte Carlo: 2000 sets of constants drawn from the fit's noise covariance, their
    responses' standard deviation at each frequency against the delta method's (2000 draws tell it to 1.6 %)."""
    from flexlab.identification import prediction_spread

    omegas = sweep_frequencies(12)
    fit = fit_frequency_response(measure_frequency_response(VirtualLab(TRUE, seed=4), omegas, progress=False),
                                 datasheet=None)
    draws = np.random.default_rng(0).multivariate_normal([fit.values[n] for n in fit.names], fit.noise_covariance,
                                                         2000)
    responses = np.array([measured_response(replace(fit.lab, **dict(zip(fit.names, d))), omegas) for d in draws])
    scatter = np.sqrt(np.mean(np.abs(responses - responses.mean(axis=0)) ** 2, axis=0))
    assert prediction_spread(fit, omegas) == pytest.approx(scatter, rel=0.06)


def test_a_fit_that_does_not_carry_the_sweeps_uncertainty_gives_the_same_estimates(default):
    """carry=False (the grader's, which needs the estimates only): the same constants, the sweep's intervals
    the same, and the steps' own noise alone in Mc's, which carrying the viscous frictions' can only widen."""
    sweep, steps, ramp, fit = default
    bare = fit_rig(sweep, steps, ramp=ramp, carry=False)
    assert bare.names == fit.names and bare.values == fit.values
    for name in FREQUENCY_FIT:
        assert bare.noise_errors[name] == fit.noise_errors[name], name
    assert 0 < bare.noise_errors["Mc"] < fit.noise_errors["Mc"]
