"""Tests of flexlab.experiment: the open- and closed-loop runners, on every plant."""

import math

import numpy as np
import pytest

from flexlab import (LabParams, LinearPlant, VirtualLab, reference_steps, run_closed_loop, run_open_loop,
                     transfer_functions)


class ProportionalController:
    """A minimal controller with the documented interface, for the runner tests."""

    def __init__(self, gain):
        self.gain = gain
        self.calls = []

    def reset(self):
        self.calls = []

    def step(self, r, y):
        self.calls.append((r, y))
        return self.gain * (r - y)


@pytest.mark.parametrize("plant", [LinearPlant(), VirtualLab()], ids=["simulator", "virtual rig"])
def test_open_loop_timing_convention(plant):
    u = np.repeat([0.0, 6.0], [1, 999])
    rec = run_open_loop(plant, u, np.zeros(1000))
    assert rec.y[0] == 0.0 and len(rec) == 1000
    if isinstance(plant, VirtualLab):  # the same measurement again (a reset would begin another, with its own ripple)
        plant = VirtualLab(plant.lab, seed=plant.seed, measurement=plant.measurement)
    plant.reset()
    np.testing.assert_array_equal(rec.y[1:], plant.simulate(u[:-1], np.zeros(999)))
    assert np.all(np.isnan(rec.r)) and rec.metadata["mode"] == "open loop"
    np.testing.assert_allclose(rec.t, np.arange(1000) * plant.Ts)


def test_open_loop_matches_the_model_response():
    G, _ = transfer_functions()
    n = 5000
    t = np.arange(n) * 1e-3
    rec = run_open_loop(LinearPlant(), np.full(n, 2.0), np.zeros(n))
    want = 2.0 * np.asarray(__import__("control").step_response(G, t).outputs).reshape(-1)
    np.testing.assert_allclose(rec.y, want, atol=1e-6 * np.abs(want).max())


@pytest.mark.parametrize("u, z, message", [
    ([1.0, 2.0], [0.0], "same length"),
    ([1.0, math.nan], [0.0, 0.0], "u must be finite, got nan at sample 1"),
    ([30.0, 0.0], [0.0, 0.0], r"u exceeds the plant's limit of ±24 V at 1 samples"),
    ([0.0, 0.0], [0.0, 1.5], r"z exceeds the plant's limit of ±1 A"),
    ([[1.0]], [[0.0]], "one-dimensional"),
    ([], [], "non-empty"),
])
def test_open_loop_refuses_bad_inputs(u, z, message):
    with pytest.raises(ValueError, match=message):
        run_open_loop(VirtualLab(), u, z)


def test_open_loop_clip_is_reported():
    rec = run_open_loop(VirtualLab(), [30.0] * 10, [0.0] * 9 + [-2.0], clip=True)
    assert rec.u.max() == 24.0 and rec.z.min() == -1.0
    assert rec.metadata["clipped_u"] == 10 and rec.metadata["clipped_z"] == 1


def linear_offset(gain, r):
    """Proportional control of the model: y -> K G(0) r / (1 + K G(0))."""
    loop_gain = gain * transfer_functions()[0].dcgain()
    return r * loop_gain / (1 + loop_gain)


def rig_offset(gain, r):
    """The rig's torque balance with u = K (r - w), the module's dead zone taken off it:
    Kt/R (u - dead_zone - Ku w) = (Kv1 + Kv2) w + 2 Mc."""
    p = LabParams()
    return (p.Kt / p.R * (gain * r - p.dead_zone) - 2 * p.Mc) / (p.Kt / p.R * (gain + p.Ku) + p.Kv1 + p.Kv2)


@pytest.mark.parametrize("plant, steady_state", [(LinearPlant(), linear_offset), (VirtualLab(), rig_offset)],
                         ids=["simulator", "virtual rig"])
def test_closed_loop_feeds_back_the_measurement(plant, steady_state):
    controller = ProportionalController(0.05)
    r = np.full(12000, 50.0)  # the lightly damped resonance needs about 10 s to settle
    rec = run_closed_loop(plant, controller, r, np.zeros(12000), metadata={"profile": "test"})
    assert [c[1] for c in controller.calls] == rec.y.tolist()  # u[n] saw y[n]
    np.testing.assert_allclose(rec.u, 0.05 * (r - rec.y))
    assert rec.y[-2000:].mean() == pytest.approx(steady_state(0.05, 50.0), rel=0.01)
    assert rec.metadata["mode"] == "closed loop" and rec.metadata["profile"] == "test"


def test_closed_loop_refuses_bad_controllers_and_signals():
    with pytest.raises(TypeError, match="controller must have a reset"):
        run_closed_loop(LinearPlant(), object(), [0.0], [0.0])
    with pytest.raises(ValueError, match="z exceeds"):
        run_closed_loop(LinearPlant(), ProportionalController(1), [0.0], [3.0])

    class Broken(ProportionalController):
        def step(self, r, y):
            return math.nan

    with pytest.raises(ValueError, match=r"commanded u = nan at sample 0"):
        run_closed_loop(LinearPlant(), Broken(1), [1.0, 1.0], [0.0, 0.0])


def test_step_characteristics_agree_with_control_step_info():
    import control

    from flexlab import PI, closed_loop_recording, reference_steps, step_characteristics

    rec = closed_loop_recording(PI(0.2563, 2.115).discrete(), *reference_steps(levels=(0.0, 50.0, 0.0), hold=6.0))
    steps = step_characteristics(rec)
    assert [(s["from"], s["to"]) for s in steps] == [(0.0, 50.0), (50.0, 0.0)]
    # the loop is linear and unsaturated: the overshoot is that of the closed loop's own step response
    G = transfer_functions()[0]
    Gd = control.sample_system(G, 1e-3, "zoh") * control.sample_system(PI(0.2563, 2.115).tf(), 1e-3, "tustin")
    info = control.step_info(control.feedback(Gd, 1), timepts=np.arange(6000) * 1e-3)
    assert steps[0]["overshoot"] == pytest.approx(info["Overshoot"], rel=0.02)
    assert steps[1]["overshoot"] == pytest.approx(steps[0]["overshoot"], rel=1e-4)  # linear, unclamped: the same
    with pytest.raises(ValueError, match="no reference"):
        step_characteristics(run_open_loop(LinearPlant(), [1.0] * 10, [0.0] * 10))


def test_plateaus_peak_error():
    from flexlab import plateaus

    rec = run_closed_loop(LinearPlant(), ProportionalController(0.05), np.repeat([0.0, 50.0], 2000), np.zeros(4000))
    stretches = plateaus(rec, "r")
    assert stretches[1]["peak_error"] == pytest.approx(50.0)  # at the step itself
    assert math.isnan(plateaus(run_open_loop(LinearPlant(), [1.0] * 10, [0.0] * 10))[0]["peak_error"])


def test_record_profile_with_the_plant_first_says_the_order():
    from flexlab import VirtualLab, record_profile

    with pytest.raises(TypeError, match="the name comes first"):
        record_profile(VirtualLab(), "input_steps")


def test_a_subclass_with_its_own_step_runs_its_own_step_not_the_tustin_fast_loop():
    from flexlab import DiscretePI

    class Halved(DiscretePI):  # a student's variant: the same gains, its own law
        def step(self, r, y):
            return 0.5 * super().step(r, y)

    r, z = reference_steps()
    fast = run_closed_loop(LinearPlant(), Halved(0.2, 2.0), r, z)
    stepped = run_closed_loop(LinearPlant(), Halved(0.2, 2.0), r, z, fast=False)
    tustin = run_closed_loop(LinearPlant(), DiscretePI(0.2, 2.0), r, z)
    np.testing.assert_array_equal(fast.u, stepped.u)
    assert not np.array_equal(fast.u, tustin.u)
