"""Tests of flexlab.pi: the PI, its Tustin form, margins, the hint procedure and the design check."""

import math

import control
import numpy as np
import pytest

from flexlab import (PI, DesignSpec, DiscretePI, LinearPlant, ShaftParams, check_design, design_pi, loop_margins,
                     reference_steps, run_closed_loop, simulate_pi_loop, transfer_functions)

G, GZ = transfer_functions()
RNG = np.random.default_rng(7)


def test_continuous_pi():
    pi = PI(0.5, 2.0)
    for w in (0.3, 3.0, 30.0):
        assert pi.tf()(1j * w) == pytest.approx(0.5 * (1 + 2.0 / (1j * w)), rel=1e-12)
    assert PI(0.5, 0.0).tf().dcgain() == pytest.approx(0.5)


def test_unsaturated_discrete_pi_equals_pythons_controls_tustin():
    pi = PI(0.3, 2.5)
    e = RNG.normal(size=2000) * 20
    discrete = pi.discrete(1e-3, u_max=math.inf)
    discrete.reset()
    ours = np.array([discrete.step(ek, 0.0) for ek in e])
    Cd = control.sample_system(pi.tf(), 1e-3, method="tustin")
    theirs = np.asarray(control.forced_response(Cd, U=e).outputs).reshape(-1)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * np.abs(theirs).max())
    # the manual's form Kp (1 + Ki T (z+1) / (2 (z-1))) at a few points on the unit circle
    for theta in (0.01, 0.5, 2.0):
        zz = np.exp(1j * theta)
        assert Cd(zz) == pytest.approx(0.3 * (1 + 2.5 * 1e-3 * (zz + 1) / (2 * (zz - 1))), rel=1e-9)


def test_clamp_and_anti_windup():
    # 500 rad/s is out of reach (18 V give at most 409 rad/s): the command stays saturated for 5 s
    r = np.concatenate([np.full(5000, 500.0), np.zeros(5000)])
    results = {}
    for anti_windup in (True, False):
        controller = PI(0.3, 3.0).discrete(1e-3, anti_windup=anti_windup)
        y, u, raw = simulate_pi_loop(controller, r)
        assert np.abs(u).max() <= 18.0
        results[anti_windup] = (y, raw)
    (y_aw, raw_aw), (y_wu, raw_wu) = results[True], results[False]
    # with anti-windup the integrator holds: the command before the clamp stops growing ...
    assert abs(raw_aw[4999]) < abs(raw_aw[:5000]).max()
    # ... without it the integrator runs away: the command keeps growing to the end of the step
    assert raw_wu[4999] == pytest.approx(np.abs(raw_wu[:5000]).max()) and raw_wu[4999] > 5 * np.abs(raw_aw).max()
    # and once the reference drops, the wound-up integrator drives the shaft far below zero
    assert y_wu[5000:].min() < 3 * y_aw[5000:].min() < 0


def test_clamp_counts_saturated_samples():
    controller = DiscretePI(1.0, 0.0)
    assert controller.step(100.0, 0.0) == 18.0 and controller.unclamped == 100.0
    assert controller.step(-100.0, 0.0) == -18.0
    assert controller.saturated == 2
    controller.reset()
    assert controller.saturated == 0 and controller.integral == 0.0


@pytest.mark.parametrize("Kp, Ki, message", [
    (-1, 1, "Kp must be a finite real number > 0"), (0, 1, "Kp must be"), (math.nan, 1, "Kp must be"),
    (1, math.nan, "Ki must be a finite real number >= 0"), (1, -2, "Ki must be"), ("1", 1, "Kp must be"),
])
def test_bad_gains(Kp, Ki, message):
    with pytest.raises((ValueError, TypeError), match=message):
        PI(Kp, Ki)


@pytest.mark.parametrize("Ts", [0, -1e-3, math.nan])
def test_bad_sample_time(Ts):
    with pytest.raises(ValueError, match="Ts must be a finite real number > 0"):
        PI(1, 1).discrete(Ts)


def test_margins_find_every_crossover():
    pi = design_pi(G, wc=3.0, pm=60)
    m = loop_margins(G, pi)
    L = G * pi.tf()
    # a dense grid as a second opinion: sign changes of log|L|
    w = np.geomspace(0.01, 1000, 400_001)
    crossings = w[1:][np.diff(np.sign(np.log(np.abs(L(1j * w))))) != 0]
    np.testing.assert_allclose(m.crossovers, crossings, rtol=1e-4)
    assert m.crossovers.size == 3  # the resonance lifts |L| over 0 dB twice more
    for wc, pm in zip(m.crossovers, m.phase_margins):
        assert abs(L(1j * wc)) == pytest.approx(1.0, rel=1e-6)
        distance = abs(((np.degrees(np.angle(L(1j * wc))) + 180) + 180) % 360 - 180)  # from -180 on the circle
        assert pm == pytest.approx(distance, abs=1e-6)
    assert m.phase_margins[0] == pytest.approx(60.0, abs=1e-6)
    assert m.gain_margin == math.inf


def test_gain_margin_of_a_loop_with_phase_crossover():
    L_plant = control.tf([1.0], [1.0, 3.0, 3.0, 1.0])  # (s+1)^-3: ∠ = -180° at √3 rad/s, |.| = 1/8
    m = loop_margins(L_plant, PI(1.0, 0.0))
    assert m.gain_margin == pytest.approx(8.0, rel=1e-6)
    assert m.phase_crossovers[0] == pytest.approx(math.sqrt(3), rel=1e-6)


def test_design_pi_is_the_manuals_hint_procedure():
    pi = design_pi(G, wc=3.0, pm=60)
    assert pi.Kp == pytest.approx(0.256, abs=5e-4) and pi.Ki == pytest.approx(2.12, abs=5e-3)
    m = loop_margins(G, pi)
    assert m.first_crossover == pytest.approx(3.0, rel=1e-6)
    assert m.phase_margins[0] == pytest.approx(60.0, abs=1e-6)


def test_design_pi_refuses_the_impossible():
    with pytest.raises(ValueError, match="a PI cannot give pm = 100"):
        design_pi(G, wc=3.0, pm=100)
    with pytest.raises(ValueError, match="pm must be below 180"):
        design_pi(G, wc=3.0, pm=200)


def test_the_reference_design_passes():
    report = check_design(design_pi(G, wc=3.0, pm=60))
    assert report.passed and all(c.passed for c in report.criteria)
    assert 14.0 < report.peak_command < 16.0  # "peaks near 15 V"
    assert any("resonance lifts |L|" in note for note in report.notes)
    assert "PASSED" in str(report) and "PASSED" in report._repr_html_()


def test_an_aggressive_design_fails_with_its_reasons():
    report = check_design(PI(1, 5))
    assert not report.passed
    failed = {c.name for c in report.criteria if not c.passed}
    assert "command within ±18 V before the clamp" in failed
    assert "phase margin >= 45° at every crossover" in failed
    reasons = " ".join(c.reason for c in report.criteria if not c.passed)
    assert "42.8° at 4.613 rad/s" in reasons and "beyond ±18 V" in reasons  # each crossover as the report judges it


def test_saturation_alone_does_not_pass():
    # inside the bound only thanks to the clamp: the command before the clamp is judged
    report = check_design(PI(0.5, 2.0))
    u_check = [c for c in report.criteria if c.name.startswith("command")][0]
    assert not u_check.passed and u_check.value > 18
    assert np.abs(report.recording.u).max() <= 18.0


def test_a_violently_unstable_design_is_reported_without_nan():
    report = check_design(PI(50, 100))
    assert not report.passed
    stability = [c for c in report.criteria if c.name == "discrete closed loop stable"][0]
    assert not stability.passed and stability.value > 1
    for c in report.criteria:
        assert math.isfinite(c.value)
    assert np.all(np.isfinite(report.recording.y))
    assert any("unstable" in n for n in report.notes)


def test_the_spec_can_be_changed():
    pi = design_pi(G, wc=3.0, pm=60)
    assert not check_design(pi, spec=DesignSpec(min_phase_margin=65)).passed
    assert not check_design(pi, spec=DesignSpec(max_crossover=2.5)).passed
    assert not check_design(pi, spec=DesignSpec(u_max=12)).passed
    with pytest.raises(ValueError, match="DesignSpec.u_max"):
        DesignSpec(u_max=-1)


def test_fast_loop_equals_the_closed_loop_runner():
    controller = design_pi(G, 3.0, 60).discrete()
    r, z = reference_steps(hold=1.0)
    z = z + np.where((np.arange(r.size) > 2000) & (np.arange(r.size) < 4000), 0.2, 0.0)
    y, u, _ = simulate_pi_loop(controller, r, z)
    rec = run_closed_loop(LinearPlant(), controller, r, z)
    np.testing.assert_allclose(y, rec.y, rtol=0, atol=1e-9 * np.abs(rec.y).max())
    np.testing.assert_allclose(u, rec.u, rtol=0, atol=1e-9 * np.abs(rec.u).max())


def test_check_design_of_another_inertia():
    report = check_design(design_pi(G, 3.0, 60), ShaftParams(J=804e-6))
    # with twice the inertia the antiresonance falls to 3.53 rad/s: the 3 rad/s crossover design is now marginal
    assert report.antiresonance == pytest.approx(3.5267, abs=1e-3)


def test_check_design_refuses_other_things():
    with pytest.raises(TypeError, match="controller must be a PI"):
        check_design(control.tf([1], [1]))
    with pytest.raises(TypeError, match="spec must be a DesignSpec"):
        check_design(PI(1, 1), spec={"u_max": 18})


@pytest.mark.parametrize("Kp, Ki, grade", [(0.2563, 2.115, "full"), (0.01, 0.1, "half"), (0.3, 0.0, "half"),
                                           (1.0, 5.0, "fail")])
def test_check_design_gives_the_graders_verdict(Kp, Ki, grade):
    """check_design, the tuner, the self-check and the grader: one verdict (issue 19.4)."""
    from flexlab.course.verdicts.answers import grade_answers

    report = check_design(PI(Kp, Ki))
    assert report.grade == grade
    assert {"full": "full points", "half": "half points", "fail": "no points"}[grade] in str(report)
    [graded, _] = grade_answers(7, {"Kp": Kp, "Ki": Ki})
    assert graded.score == report.share * graded.answer.points
    assert graded.message.startswith(report.verdict)


def test_a_criterion_is_met_at_the_precision_the_report_prints():
    from flexlab import PI, check_design, design_pi, loop_margins, transfer_functions
    from flexlab.pi import FIGURE_PRECISION

    G, _ = transfer_functions()
    entered = PI(0.200817, 3.598705)  # the three steps for wc = 3 rad/s, pm = 45°, typed to seven figures
    assert 44.9999 < loop_margins(G, entered).phase_margins.min() < 45.0
    report = check_design(entered)
    margin = next(c for c in report.criteria if c.name.startswith("phase margin"))
    assert margin.passed and "45.0°" in margin.reason
    # a little less: it prints as 44.9° and fails; never a failing figure printed as a passing one
    exact = design_pi(G, 3.0, 45.0)
    below = next(PI(exact.Kp, exact.Ki * k) for k in np.linspace(1.0, 1.2, 400)
                 if loop_margins(G, PI(exact.Kp, exact.Ki * k)).phase_margins.min() < 45 - 1.2 * FIGURE_PRECISION[
                     "phase margin"])
    margin = next(c for c in check_design(below).criteria if c.name.startswith("phase margin"))
    assert not margin.passed and "45.0°" not in margin.reason.split(" at ")[0] and "44.9" in margin.reason


def test_the_crossover_criterion_is_judged_on_the_figures_it_prints():
    """A first crossover that prints as 3.000 rad/s is not below a maximum that prints as 2.999 rad/s, however
    little beyond it lies; one that prints as the maximum itself is not above it (issue 29.2: a report never
    prints a passing figure beyond its limit, nor a failing one as passing)."""
    from flexlab import DesignSpec, PI, check_design, design_pi, loop_margins, transfer_functions

    G, _ = transfer_functions()
    design = design_pi(G, 2.9997, 60.0)
    first = loop_margins(G, PI(design.Kp, design.Ki)).first_crossover
    assert f"{first:.3f}" == "3.000"
    beyond = next(c for c in check_design(design, spec=DesignSpec(max_crossover=2.99949)).criteria
                  if c.name.startswith("crossover"))
    assert not beyond.passed and "3.000 rad/s > the specified maximum 2.999 rad/s" in beyond.reason, beyond.reason
    at = next(c for c in check_design(design, spec=DesignSpec(max_crossover=2.9996)).criteria
              if c.name.startswith("crossover"))
    assert at.passed and "3.000 rad/s = the specified maximum 3.000 rad/s" in at.reason, at.reason


def test_a_check_without_the_grade_has_the_same_criteria_and_no_grade():
    from flexlab.pi import _fastest_design

    graded, plain = check_design(PI(0.12, 1.5)), check_design(PI(0.12, 1.5), grade=False)
    assert [(c.name, c.passed, c.value) for c in plain.criteria] == [(c.name, c.passed, c.value) for c in graded.criteria]
    assert graded.grade and plain.grade == "" and plain.verdict == "" and plain.share == 0.0
    _fastest_design.cache_clear()
    check_design(PI(0.12, 1.5), ShaftParams(J=500e-6), grade=False)
    assert _fastest_design.cache_info().misses == 0  # the search is what grade=False leaves out


@pytest.mark.parametrize("Kp, Ki", [(0.2563, 2.115), (0.3036, 3.906), (0.05, 0.0)])
def test_the_fast_command_is_the_digital_loops_command_on_the_reference(Kp, Ki):
    """check_design's (and fastest_design's) peak command, from the loop's modes one per real pole or conjugate pair,
    against python-control's simulation of the same digital loop from r to u (Tustin PI, ZOH plant)."""
    from flexlab.pi import _command_response, _sampled_plant

    params, Ts = ShaftParams(), DesignSpec().Ts
    r, _ = reference_steps()
    ours = _command_response(params, Ts)(Kp, Ki, r)
    Gr = control.ss(PI(Kp, Ki).tf_discrete(Ts))
    loop = control.feedback(Gr, _sampled_plant(params, Ts))  # r -> u: Gr / (1 + Gr G)
    theirs = control.forced_response(loop, T=np.arange(r.size) * Ts, U=r).outputs
    assert np.max(np.abs(ours - theirs)) <= 1e-9 * np.max(np.abs(theirs))
