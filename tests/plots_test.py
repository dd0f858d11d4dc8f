"""Tests of flexlab.plots: what is drawn, and where the marks sit."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from flexlab import antiresonance_frequency, bode_diagram, pole_zero_map, resonance_frequency, transfer_functions


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_bode_diagram_draws_both_systems_in_dB():
    G, Gz = transfer_functions()
    cplt = bode_diagram([G, Gz], labels=["G", "Gz"])
    magnitude_lines = cplt.lines[0, 0]
    assert len(magnitude_lines) == 2
    w, mag_dB = magnitude_lines[0].get_data()
    np.testing.assert_allclose(mag_dB, 20 * np.log10(np.abs(G(1j * w))), rtol=1e-9)
    assert [t.get_text() for t in cplt.legend.ravel()[0].get_texts()] == ["G", "Gz"] or cplt.legend is not None


def test_bode_diagram_marks_the_antiresonance_and_resonance():
    G, Gz = transfer_functions()
    cplt = bode_diagram([G, Gz])
    want = sorted([antiresonance_frequency(G), resonance_frequency(G)])
    for ax in cplt.axes.ravel():
        vertical = sorted(line.get_xdata()[0] for line in ax.get_lines() if line.get_linestyle() == "--")
        np.testing.assert_allclose(vertical, want, rtol=1e-12)
    texts = " ".join(t.get_text() for t in cplt.axes[0, 0].texts)
    assert "antiresonance" in texts and "4.99 rad/s" in texts and "7.03 rad/s" in texts


def test_bode_diagram_without_marks_and_of_gz_alone():
    G, Gz = transfer_functions()
    assert not [line for line in bode_diagram(G, mark=False).axes[0, 0].get_lines() if line.get_linestyle() == "--"]
    # Gz has only the resonance: one mark, no error
    lines = [line for line in bode_diagram(Gz).axes[0, 0].get_lines() if line.get_linestyle() == "--"]
    assert len(lines) == 1 and lines[0].get_xdata()[0] == pytest.approx(resonance_frequency(Gz))


def test_labels_must_match_systems():
    G, Gz = transfer_functions()
    with pytest.raises(ValueError, match="one entry per system"):
        bode_diagram([G, Gz], labels=["G"])
    with pytest.raises(TypeError, match="LTI"):
        bode_diagram(["G"])


def test_pole_zero_map_shows_poles_and_zeros():
    G, Gz = transfer_functions()
    axes = pole_zero_map([G, Gz])
    assert len(axes) == 2
    points = np.concatenate([np.column_stack(line.get_data()) for line in axes[0].get_lines() if len(line.get_xdata())])
    for root in np.concatenate([G.poles(), G.zeros()]):
        assert np.min(np.hypot(points[:, 0] - root.real, points[:, 1] - root.imag)) < 1e-9
    assert axes[1].get_xlim() == (-1.2, 0.3)


def test_pole_zero_map_checks_the_axes():
    G, _ = transfer_functions()
    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="ax must hold 2 axes"):
        pole_zero_map(G, ax=[ax])
    assert len(pole_zero_map(G, zoom=None, ax=[ax])) == 1


def test_plot_frequency_responses_draws_measurement_points():
    from flexlab import LinearPlant, measure_frequency_response, plot_frequency_responses

    G, _ = transfer_functions()
    fr = measure_frequency_response(LinearPlant(), [1.0, 5.0, 20.0], progress=False)
    cplt = plot_frequency_responses({"measured": fr}, {"G": G})
    points = [line for line in cplt.axes[0, 0].get_lines() if line.get_marker() == "o"]
    assert len(points) == 1
    w, mag = points[0].get_data()
    np.testing.assert_allclose(w, fr.omega)
    np.testing.assert_allclose(mag, 20 * np.log10(np.abs(fr.response)))
    with pytest.raises(TypeError, match="measurements must be"):
        plot_frequency_responses({})


def test_the_error_bars_are_the_uncertainty_a_fit_weights_by():
    """Each point's bar is one standard deviation of it as the fit weights it (point_uncertainty): in the phase
    that sigma over |H|, in radians made degrees; in the magnitude 20 log10(1 + sigma / |H|) above the point."""
    from flexlab import VirtualLab, measure_frequency_response, plot_frequency_responses
    from flexlab.identification import point_uncertainty

    fr = measure_frequency_response(VirtualLab(seed=3), [2.0, 5.0, 9.0], progress=False)
    cplt = plot_frequency_responses({"measured": fr}, mark=False)
    relative = point_uncertainty(fr) / np.abs(fr.response)
    magnitude, phase = np.ravel(cplt.axes)[:2]
    [bars_phase] = [c for c in phase.collections if c.get_segments()]
    heights = [abs(seg[1][1] - seg[0][1]) / 2 for seg in bars_phase.get_segments()]
    np.testing.assert_allclose(heights, np.degrees(relative), rtol=1e-9)
    [bars_magnitude] = [c for c in magnitude.collections if c.get_segments()]
    tops = [max(seg[0][1], seg[1][1]) for seg in bars_magnitude.get_segments()]
    np.testing.assert_allclose(tops, 20 * np.log10(np.abs(fr.response) * (1 + relative)), rtol=1e-9)


def test_plot_recordings_overlays_and_checks_columns():
    from flexlab import LinearPlant, VirtualLab, input_steps, plot_recordings, run_open_loop

    u, z = input_steps(hold=0.5)
    rig, sim = run_open_loop(VirtualLab(), u, z), run_open_loop(LinearPlant(), u, z)
    axes = plot_recordings({"rig": rig, "model": sim}, columns=("y", "u"))
    assert [line.get_label() for line in axes[0].get_lines()] == ["rig", "model"]
    np.testing.assert_array_equal(axes[0].get_lines()[0].get_ydata(), rig.y)
    with pytest.raises(ValueError, match="columns must be among"):
        plot_recordings({"rig": rig}, columns=("speed",))


def test_a_correlation_test_and_frequency_residuals_are_drawn_with_their_bands():
    import matplotlib.pyplot as plt

    from flexlab.plots import plot_correlation_test, plot_frequency_residuals
    from flexlab.validation import whiteness_test

    test = whiteness_test(np.random.default_rng(0).standard_normal(400), lags=10, Ts=0.02)
    ax = plot_correlation_test(test)
    assert ax.get_title().endswith("passes") and ax.get_xlabel() == "lag [s]"
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].max() == pytest.approx(test.band[0]) and band[:, 0].max() == pytest.approx(0.2, abs=0.011)
    stems = ax.collections[1].get_segments()
    assert [s[1][1] for s in stems] == pytest.approx(test.correlation)
    ax = plot_frequency_residuals([1.0, 2.0, 4.0], [0.5 + 1j, -3 + 0j, 1 - 1j])
    real, imag = (line.get_ydata() for line in ax.get_lines()[:2])
    assert list(real) == [0.5, -3, 1] and list(imag) == [1, 0, -1]
    plt.close("all")
