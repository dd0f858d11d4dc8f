"""Tests of flexlab.widgets: the callbacks, driven without a browser."""

import numpy as np
import pytest

from flexlab import InertiaExplorer, ShaftParams

from derivations import antiresonance, resonance

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png(explorer):
    return bytes(explorer.image.value)


def magnitude_line(explorer):
    return explorer._bode_axes[0][0].get_lines()[0]


def test_starts_at_the_given_inertia():
    explorer = InertiaExplorer(ShaftParams(J=804e-6))
    assert explorer.slider.value == pytest.approx(804)
    assert explorer.antiresonance == pytest.approx(antiresonance(ShaftParams(J=804e-6)), rel=1e-9)
    assert png(explorer).startswith(PNG_SIGNATURE)


def test_moving_the_slider_follows_the_physics():
    explorer = InertiaExplorer()
    before_png = png(explorer)
    explorer.slider.value = 804  # the callback runs as in the browser
    params = ShaftParams(J=804e-6)
    assert explorer.antiresonance == pytest.approx(antiresonance(params), rel=1e-9)
    assert explorer.resonance == pytest.approx(resonance(params), rel=1e-9)
    # the figure was redrawn from the new model ...
    w, mag_dB = magnitude_line(explorer).get_data()
    np.testing.assert_allclose(mag_dB, 20 * np.log10(np.abs(explorer.G(1j * w))), rtol=1e-9)
    assert png(explorer) != before_png and png(explorer).startswith(PNG_SIGNATURE)
    # ... and the readout says so
    assert "J = 804·10⁻⁶ kg m²" in explorer.readout.value
    assert f"antiresonance ≈ {antiresonance(params):.1f} rad/s" in explorer.readout.value


def test_redraw_does_not_pile_up_lines():
    explorer = InertiaExplorer()
    count = len(explorer._bode_axes[0][0].get_lines())
    for value in (500, 700, 402):
        explorer.slider.value = value
    assert len(explorer._bode_axes[0][0].get_lines()) == count


def test_default_range_reaches_the_given_inertia():
    explorer = InertiaExplorer(ShaftParams(J=5e-3))
    assert explorer.slider.min <= 2500 and explorer.slider.max >= 10_000
    assert explorer.slider.value == pytest.approx(5000)


def test_update_validates_J():
    explorer = InertiaExplorer()
    with pytest.raises(ValueError, match="ShaftParams.J"):
        explorer.update(-1.0)
    assert explorer.slider.value == pytest.approx(402)


@pytest.mark.parametrize("kwargs, message", [
    ({"J_min": 1e-3, "J_max": 1e-4}, "0 < J_min < J_max"),
    ({"params": ShaftParams(J=5e-3), "J_max": 1e-3}, "must lie within"),
    ({"params": {"J": 1}}, "params must be a ShaftParams"),
])
def test_bad_construction(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        InertiaExplorer(**kwargs)


# ---------------------------------------------------------------- the PI tuner

def test_tuner_readout_follows_the_kp_slider():
    from flexlab import PI, PITuner, check_design, design_pi, loop_margins, transfer_functions

    G, _ = transfer_functions()
    reference = design_pi(G, 3.0, 60)
    tuner = PITuner(reference.Kp, reference.Ki)
    assert tuner.report.passed and "PASSED" in tuner.readout.value
    before = png(tuner)
    tuner.kp_slider.value = 1.0
    assert not tuner.report.passed and "FAILED" in tuner.readout.value
    want = loop_margins(G, PI(1.0, tuner.ki_slider.value))
    np.testing.assert_allclose(tuner.margins.crossovers, want.crossovers)
    assert f"{want.crossovers[0]:.3f} rad/s (PM {want.phase_margins[0]:.1f}°)" in tuner.readout.value  # as judged
    assert f"antiresonance {tuner.report.antiresonance:.3f} rad/s" in tuner.readout.value  # and its limit alike
    assert png(tuner) != before
    assert tuner.report.peak_command == pytest.approx(check_design(PI(1.0, tuner.ki_slider.value)).peak_command)


def test_the_tuner_prints_a_failing_margin_as_the_report_does():
    """A margin of 44.6° fails 45°: the tuner's readout says 44.6°, as the report does, never the 45° a whole
    degree would round it to (issue 29.2)."""
    from flexlab import DesignSpec, PITuner, design_pi, loop_margins, transfer_functions

    G, _ = transfer_functions()
    design = design_pi(G, 3.0, 44.6)
    tuner = PITuner(design.Kp, design.Ki, spec=DesignSpec(min_phase_margin=45.0))
    margin = loop_margins(G, design).phase_margins[0]
    assert 44.55 < margin < 44.65 and not tuner.report.passed
    assert "(PM 44.6°)" in tuner.readout.value and "(PM 45°)" not in tuner.readout.value


def test_tuner_ki_and_j_sliders():
    from flexlab import PITuner

    tuner = PITuner()
    tuner.ki_slider.value = 0.0
    assert "Ki = 0.00" in tuner.readout.value
    tuner.j_slider.value = 804
    assert tuner.report.antiresonance == pytest.approx(antiresonance(ShaftParams(J=804e-6)), rel=1e-9)
    # the step response panel shows the clamp band and the command
    assert any(p.get_height() == pytest.approx(36.0) for p in tuner._u_axes.patches)


def test_tuner_refuses_bad_params():
    from flexlab import PITuner

    with pytest.raises(TypeError, match="params must be a ShaftParams"):
        PITuner(params="nominal")
    for Kp, Ki in ((float("nan"), 1.0), ("0.1", 1.0), (0.1, None)):
        with pytest.raises(ValueError, match="must be a number from"):
            PITuner(Kp, Ki)
    import numpy as np

    assert PITuner(np.float64(0.2), np.int64(2)).kp_slider.value == pytest.approx(0.2)


def test_tuner_says_when_a_gain_lies_beyond_its_sliders(capsys):
    """A slider would clamp -0.2 or 12 silently and show another design's verdict: the tuner says so."""
    from flexlab import PITuner

    tuner = PITuner(-0.2, 12.0)
    said = capsys.readouterr().out
    assert "Kp = -0.2 V s/rad lies beyond the tuner's range (0.01 to 2)" in said and "starts at 10" in said
    assert (tuner.kp_slider.value, tuner.ki_slider.value) == (0.01, 10.0)


# ---------------------------------------------------------------- the feedback form

def test_feedback_form_saves_what_was_entered(tmp_path):
    import json

    from flexlab import FeedbackForm

    form = FeedbackForm(tmp_path / "fb.json")
    form.ratings["overall"].value = 5
    form.hours.value = 3.5
    form.comments.value = "more rig time"
    form.save_button.click()  # the button's callback, as in the browser
    saved = json.loads((tmp_path / "fb.json").read_text())
    assert saved == {"ratings": {"preparation": 3, "clarity": 3, "model_vs_rig": 3, "overall": 5}, "hours": 3.5,
                     "comments": "more rig time"}
    assert "Saved" in form.status.value
    form.hours.value = -1
    with pytest.raises(ValueError, match="hours must be"):
        form.save()
    assert "Hours must be" in form.status.value
    assert json.loads((tmp_path / "fb.json").read_text())["hours"] == 3.5  # the earlier save is kept


def test_tuner_says_what_the_grader_gives():
    """One verdict everywhere (issue 19.4): a slow design that passes the limits gets half points, and says so."""
    from flexlab import PITuner
    from flexlab.course.verdicts.answers import grade_answers

    tuner = PITuner(Kp=0.01, Ki=0.1)
    assert tuner.report.passed and tuner.report.grade == "half"
    assert "half points" in tuner.readout.value and "slow" in tuner.readout.value
    [graded, _] = grade_answers(7, {"Kp": 0.01, "Ki": 0.1})
    assert graded.score == 0.5 * graded.answer.points and graded.message.startswith(tuner.report.verdict)
    tuner.kp_slider.value = 1.0
    assert tuner.report.grade == "fail" and "no points" in tuner.readout.value
