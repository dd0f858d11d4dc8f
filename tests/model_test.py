"""Tests of flexlab.model against the closed-form derivation in tests/derivations.py."""

from dataclasses import replace

import control
import numpy as np
import pytest

from flexlab import (
    J_INCREASED,
    ShaftParams,
    antiresonance_frequency,
    clean_transfer_function,
    magnitude_slope,
    poles,
    relative_degree,
    resonance_frequency,
    state_space,
    transfer_functions,
    zeros,
)

from derivations import antiresonance, closed_form, dc_gains, resonance

NOMINAL = ShaftParams()
OTHER = ShaftParams(J=J_INCREASED, R=3.1, Kt=0.05, Ku=0.045, Kv=3e-5, f=0.02, T1=0.01)


def monic(num, den):
    return np.asarray(num) / den[0], np.asarray(den) / den[0]


def coefficients(tf):
    return np.asarray(tf.num[0][0], dtype=float), np.asarray(tf.den[0][0], dtype=float)


# ---------------------------------------------------------------- state space

def test_state_space_labels_and_shape():
    sys = state_space()
    assert sys.state_labels == ["w_m1", "w1", "w2", "phi"]
    assert sys.input_labels == ["u", "z"]
    assert sys.output_labels == ["y"]
    assert sys.A.shape == (4, 4) and sys.B.shape == (4, 2)


def test_state_space_entries_follow_the_equations():
    p = NOMINAL
    A, B = state_space(p).A, state_space(p).B
    # row w1: -(Kv + Kt Ku/R)/J w1 - f/J phi + Kt/(R J) u
    assert A[1, 1] == pytest.approx(-(p.Kv + p.Kt * p.Ku / p.R) / p.J, rel=1e-15)
    assert A[1, 3] == pytest.approx(-p.f / p.J, rel=1e-15)
    assert B[1, 0] == pytest.approx(p.Kt / (p.R * p.J), rel=1e-15)
    # row w2: the load torque opposes motion
    assert B[2, 1] == pytest.approx(-p.Kt / p.J, rel=1e-15)
    assert A[2, 3] == pytest.approx(p.f / p.J, rel=1e-15)


def test_state_space_refuses_other_params():
    with pytest.raises(TypeError, match="params must be a ShaftParams"):
        state_space({"J": 1e-3})


# ---------------------------------------------------------------- transfer functions

@pytest.mark.parametrize("p", [NOMINAL, OTHER], ids=["nominal", "other"])
def test_transfer_functions_match_the_closed_form(p):
    G, Gz = transfer_functions(p)
    num_G, num_Gz, den = closed_form(p)
    for tf, num in ((G, num_G), (Gz, num_Gz)):
        got_num, got_den = coefficients(tf)
        want_num, want_den = monic(num, den)
        np.testing.assert_allclose(got_den, want_den, rtol=1e-10)
        np.testing.assert_allclose(got_num, want_num, rtol=1e-10)


def test_transfer_functions_are_clean():
    G, Gz = transfer_functions()
    for tf in (G, Gz):
        num, den = coefficients(tf)
        largest = max(np.abs(num).max(), np.abs(den).max())
        assert np.all(np.abs(num) >= 1e-9 * largest), num
        assert np.all(np.abs(den) >= 1e-9 * largest), den
    assert coefficients(G)[0].size == 3  # s², s, 1: no fake s³ term
    assert coefficients(Gz)[0].size == 1
    assert zeros(Gz).size == 0 and Gz.zeros().size == 0


def test_naive_conversion_is_what_we_avoid():
    # the reason for clean_transfer_function: without slycot, tf() keeps a round-off s³ term
    naive = control.tf(state_space()[0, 0])
    clean, _ = transfer_functions()
    np.testing.assert_allclose(naive(2j), clean(2j), rtol=1e-9)  # same system ...
    assert coefficients(clean)[0].size <= coefficients(naive)[0].size  # ... without the debris


def test_dc_gains_match_the_torque_balance():
    G, Gz = transfer_functions(OTHER)
    want_G, want_Gz = dc_gains(OTHER)
    assert G.dcgain() == pytest.approx(want_G, rel=1e-12)
    assert Gz.dcgain() == pytest.approx(want_Gz, rel=1e-12)


def test_frequency_response_agrees_with_the_state_space():
    sys = state_space(OTHER)
    G, Gz = transfer_functions(OTHER)
    w = np.logspace(-2, 3, 50)
    np.testing.assert_allclose(G(1j * w), sys[0, 0](1j * w), rtol=1e-9)
    np.testing.assert_allclose(Gz(1j * w), sys[0, 1](1j * w), rtol=1e-9)


def test_labels_of_the_transfer_functions():
    G, Gz = transfer_functions()
    assert (G.name, G.input_labels, G.output_labels) == ("G", ["u"], ["y"])
    assert (Gz.name, Gz.input_labels, Gz.output_labels) == ("Gz", ["z"], ["y"])


def test_clean_transfer_function_of_a_system_without_path():
    sys = control.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [0.0]], [[0.0, 1.0]], [[0.0]])
    tf = clean_transfer_function(sys)
    assert np.all(coefficients(tf)[0] == 0)


def test_clean_transfer_function_with_direct_feedthrough():
    sys = control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.5]])
    tf = clean_transfer_function(sys)  # 0.5 + 2/(s+1) = (0.5 s + 2.5)/(s + 1)
    np.testing.assert_allclose(coefficients(tf)[0], [0.5, 2.5])
    np.testing.assert_allclose(coefficients(tf)[1], [1.0, 1.0])


def test_clean_transfer_function_refuses_mimo():
    with pytest.raises(ValueError, match="single-input single-output"):
        clean_transfer_function(state_space())


# ---------------------------------------------------------------- poles, zeros, degree

def test_poles_and_zeros_match_the_design_figures():
    G, Gz = transfer_functions()
    # the design's printed figures, to their printed precision
    want_poles = [-0.550, -0.2723 - 7.0306j, -0.2723 + 7.0306j, -50.0]
    np.testing.assert_allclose(poles(G), want_poles, atol=6e-5)
    np.testing.assert_allclose(poles(Gz), want_poles, atol=6e-5)
    np.testing.assert_allclose(zeros(G), [-0.02488 - 4.98748j, -0.02488 + 4.98748j], atol=6e-6)


@pytest.mark.parametrize("p", [NOMINAL, OTHER], ids=["nominal", "other"])
def test_poles_and_zeros_match_the_closed_form_to_1e_6(p):
    G, Gz = transfer_functions(p)
    num_G, _, den = closed_form(p)
    want_poles = np.sort_complex(np.roots(den))
    want_zeros = np.sort_complex(np.roots(num_G))  # the zeros of J s² + Kv s + f
    got_poles = np.sort_complex(poles(G))
    np.testing.assert_allclose(got_poles, want_poles, rtol=1e-6)
    np.testing.assert_allclose(np.sort_complex(poles(Gz)), want_poles, rtol=1e-6)
    np.testing.assert_allclose(np.sort_complex(zeros(G)), want_zeros, rtol=1e-6)
    # and numpy's eigenvalues of A as a second opinion on the poles
    np.testing.assert_allclose(got_poles, np.sort_complex(np.linalg.eigvals(state_space(p).A)), rtol=1e-9)


def test_zeros_of_the_state_space_are_the_zeros_of_G():
    np.testing.assert_allclose(zeros(state_space()[0, 0]), zeros(transfer_functions()[0]), rtol=1e-9)


def test_poles_are_sorted_slowest_first():
    p = poles(transfer_functions()[0])
    assert np.all(np.diff(np.abs(p)) >= -1e-12)
    assert p[1].imag < 0 < p[2].imag


def test_relative_degrees():
    G, Gz = transfer_functions()
    assert relative_degree(G) == 2
    assert relative_degree(Gz) == 4
    assert relative_degree(state_space()[0, 1]) == 4


def test_relative_degree_of_zero_system():
    with pytest.raises(ValueError, match="identically zero"):
        relative_degree(control.tf([0], [1, 1]))


@pytest.mark.parametrize("func", [zeros, relative_degree, antiresonance_frequency, magnitude_slope])
def test_siso_helpers_refuse_bad_systems(func):
    args = ([1.0],) if func is magnitude_slope else ()
    with pytest.raises(TypeError, match="python-control LTI"):
        func("G", *args)
    with pytest.raises(ValueError, match="single-input single-output"):
        func(state_space(), *args)


def test_poles_refuse_non_systems():
    with pytest.raises(TypeError, match="LTI"):
        poles([1, 2])


# ---------------------------------------------------------------- antiresonance, resonance

@pytest.mark.parametrize("p", [NOMINAL, OTHER], ids=["nominal", "other"])
def test_antiresonance_is_the_damped_frequency_of_the_zero_pair(p):
    G, _ = transfer_functions(p)
    assert antiresonance_frequency(G) == pytest.approx(antiresonance(p), rel=1e-9)


def test_resonance_is_the_damped_frequency_of_the_pole_pair():
    G, _ = transfer_functions()
    assert resonance_frequency(G) == pytest.approx(resonance(), rel=1e-9)
    assert resonance_frequency(G) == pytest.approx(7.0306, abs=1e-4)


def test_the_frequencies_sit_at_the_notch_and_the_peak():
    G, _ = transfer_functions()
    w = np.linspace(3.0, 9.0, 600_001)
    magnitude = np.abs(G(1j * w))
    low, high = w < 6, w > 6
    notch = w[low][np.argmin(magnitude[low])]
    peak = w[high][np.argmax(magnitude[high])]
    assert antiresonance_frequency(G) == pytest.approx(notch, rel=1e-4)
    assert resonance_frequency(G) == pytest.approx(peak, rel=5e-3)  # the zero pair pulls the peak up a little


def test_doubling_J_lowers_both_frequencies_by_sqrt2():
    G1, _ = transfer_functions()
    G2, _ = transfer_functions(replace(NOMINAL, J=2 * NOMINAL.J))
    assert antiresonance_frequency(G1) / antiresonance_frequency(G2) == pytest.approx(np.sqrt(2), rel=1e-3)
    assert resonance_frequency(G1) / resonance_frequency(G2) == pytest.approx(np.sqrt(2), rel=3e-3)


def test_no_pair_no_frequency():
    G, Gz = transfer_functions()
    with pytest.raises(ValueError, match="no complex zero pair"):
        antiresonance_frequency(Gz)
    with pytest.raises(ValueError, match="no complex pole pair"):
        resonance_frequency(control.tf([1], [1, 3, 2]))


# ---------------------------------------------------------------- slopes

def test_magnitude_slope_counts_the_excess_of_poles():
    G, Gz = transfer_functions()
    np.testing.assert_allclose(magnitude_slope(G, [1e-3, 1e4]), [0, -40], atol=0.1)
    np.testing.assert_allclose(magnitude_slope(Gz, [1e-3, 1e4]), [0, -80], atol=0.1)
    integrator = control.tf([1], [1, 0])
    np.testing.assert_allclose(magnitude_slope(integrator, [0.1, 10]), [-20, -20], atol=1e-6)


@pytest.mark.parametrize("bad", [[0.0], [-1.0], [np.nan], []])
def test_magnitude_slope_refuses_bad_frequencies(bad):
    with pytest.raises(ValueError, match="omega must hold finite frequencies > 0"):
        magnitude_slope(transfer_functions()[0], bad)


@pytest.mark.parametrize("J", [402e-6, 804e-6])
def test_clean_transfer_function_reads_any_realisation(J):
    """Companion forms (tf2ss) and badly conditioned similarity transforms give the clean G and Gz (issue 19.1)."""
    params = ShaftParams(J=J)
    rng = np.random.default_rng(7)
    omega = 1j * np.geomspace(0.05, 500, 60)
    for T, degree in zip(transfer_functions(params), (2, 4)):
        base = control.tf2ss(T)
        n = base.nstates
        forms = [base, control.ss(T)] + [
            control.similarity_transform(base, rng.normal(size=(n, n)) * 10 ** rng.uniform(-3, 3, size=(n, 1)))
            for _ in range(25)]
        for realisation in forms:
            clean = clean_transfer_function(realisation)
            assert relative_degree(clean) == degree
            np.testing.assert_allclose(clean(omega), T(omega), rtol=1e-4)
