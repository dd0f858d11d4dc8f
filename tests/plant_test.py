"""Tests of flexlab.plant: the plant interface, the simulator and the virtual rig."""

import math
from dataclasses import replace

import control
import numpy as np
import pytest
from scipy.linalg import expm

from flexlab import LabParams, LinearPlant, Plant, ShaftParams, VirtualLab, state_space, transfer_functions
from flexlab.identification import breakaway_ramp

RNG = np.random.default_rng(20261213)


#: A rig whose motor-1 brushes take a drop (the shipped rig takes none): the current then stops and starts.
BRUSHES = replace(LabParams(), brush_drop=0.4)
#: A rig whose drive motor cogs (the shipped rig does not): a torque locked to flywheel 1's angle.
COGGING = replace(LabParams(), cogging_torque=3e-4)
PLANT_IDS = ["simulator", "virtual rig", "rig with brush drop", "rig with cogging"]


def plants():
    return [LinearPlant(), VirtualLab(seed=3), VirtualLab(BRUSHES, seed=3), VirtualLab(COGGING, seed=3)]


def again(plant):
    """The plant ready to measure once more what it measured last: the simulator reset; the rig made anew at that
    measurement (a reset of the rig begins another measurement, with a ripple of its own)."""
    if isinstance(plant, VirtualLab):
        return VirtualLab(plant.lab, seed=plant.seed, measurement=plant.measurement)
    plant.reset()
    return plant


# ---------------------------------------------------------------- the interface, for every plant

@pytest.mark.parametrize("plant", plants(), ids=PLANT_IDS)
def test_interface(plant):
    assert isinstance(plant, Plant)
    assert plant.Ts == 1e-3
    assert plant.reset() == 0.0
    y = plant.step(6.0, 0.0)
    assert isinstance(y, float) and math.isfinite(y)
    assert "plant" in plant.metadata() and plant.metadata()["Ts"] == plant.Ts


@pytest.mark.parametrize("plant", plants(), ids=PLANT_IDS)
def test_stepping_and_batch_give_the_same_samples(plant):
    n = 9000
    u = np.repeat(RNG.uniform(-12, 12, n // 300), 300)  # steps through zero speed
    z = np.repeat(RNG.uniform(-0.4, 0.4, n // 500), 500)
    plant.reset()
    stepped = np.array([plant.step(a, b) for a, b in zip(u, z)])
    stepped_plant, plant = plant, again(plant)
    batch = plant.simulate(u, z)
    batch_plant, plant = plant, again(plant)
    pieces = np.concatenate([plant.simulate(u[k:k + 613], z[k:k + 613]) for k in range(0, n, 613)])
    assert np.array_equal(stepped, batch)
    assert np.array_equal(pieces, batch)
    if isinstance(plant, VirtualLab):  # and the rig's state, not only what the encoder rounds it to
        for ran in (batch_plant, plant):
            assert np.array_equal(ran._state, stepped_plant._state) and np.array_equal(ran._q, stepped_plant._q)
            assert ran._theta == stepped_plant._theta


@pytest.mark.parametrize("plant", plants(), ids=PLANT_IDS)
def test_reset_restores_the_initial_state(plant):
    u, z = np.full(2000, 5.0), np.zeros(2000)
    plant.reset()
    first = plant.simulate(u, z)
    plant.reset()
    second = plant.simulate(u, z)
    if isinstance(plant, VirtualLab):  # from rest again, with another ripple: only the ripple differs
        assert not np.array_equal(second, first) and np.abs(second - first).max() < 0.02 * np.abs(first).max()
        assert np.array_equal(again(plant).simulate(u, z), second)
    else:
        assert np.array_equal(second, first)


def test_each_measurement_on_the_rig_has_a_ripple_of_its_own():
    """As on hardware: a sweep, the steps and a ramp measured one after another are independent measurements. The
    first is the seed's own (measured on a fresh rig, as before); each reset after the rig ran begins the next,
    which the metadata name and VirtualLab(seed, measurement=k) measures again; a reset before the rig ran
    begins nothing."""
    from flexlab import record_profile

    rig = VirtualLab(seed=3)
    rig.reset()
    rig.reset()  # nothing ran: still the first measurement
    first, second, third = (record_profile("input_steps", rig, hold=2.0) for _ in range(3))
    assert "measurement" not in first.metadata and second.metadata["measurement"] == 1
    assert third.metadata["measurement"] == 2 and rig.measurement == 2
    assert np.array_equal(record_profile("input_steps", VirtualLab(seed=3), hold=2.0).y, first.y)
    for k, recording in ((1, second), (2, third)):
        assert np.array_equal(record_profile("input_steps", VirtualLab(seed=3, measurement=k), hold=2.0).y,
                              recording.y)
    # independent ripples: two measurements differ as much as two rigs of other seeds do
    other = record_profile("input_steps", VirtualLab(seed=4), hold=2.0)
    between_seeds = np.sqrt(np.mean((other.y - first.y) ** 2))
    for a, b in ((first, second), (first, third), (second, third)):
        assert 0.7 <= np.sqrt(np.mean((a.y - b.y) ** 2)) / between_seeds <= 1.4
    with pytest.raises(ValueError, match="measurement must be a whole number >= 0"):
        VirtualLab(measurement=-1)


@pytest.mark.parametrize("plant", plants(), ids=PLANT_IDS)
@pytest.mark.parametrize("u, z, message", [
    (math.nan, 0.0, "u must be finite"), (1.0, math.inf, "z must be finite"), ("1", 0.0, "u must be a real number"),
])
def test_bad_samples_are_refused(plant, u, z, message):
    plant.reset()
    with pytest.raises((ValueError, TypeError), match=message):
        plant.step(u, z)


@pytest.mark.parametrize("plant", plants(), ids=PLANT_IDS)
def test_bad_sequences_are_refused(plant):
    with pytest.raises(ValueError, match="same length"):
        plant.simulate([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="finite"):
        plant.simulate([1.0, math.nan], [0.0, 0.0])


# ---------------------------------------------------------------- the simulator

def exact_zoh(params, Ts):
    sys = state_space(params)
    n, m = sys.B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = sys.A, sys.B
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:], np.asarray(sys.C)


@pytest.mark.parametrize("params, Ts", [(ShaftParams(), 1e-3), (ShaftParams(J=804e-6), 5e-3)])
def test_simulator_is_the_exact_zoh_discretisation(params, Ts):
    Ad, Bd, C = exact_zoh(params, Ts)
    n = 4000
    w = np.vstack([np.repeat(RNG.uniform(-10, 10, n // 100), 100), np.repeat(RNG.uniform(-1, 1, n // 200), 200)])
    x = np.zeros(4)
    want = np.empty(n)
    for k in range(n):
        x = Ad @ x + Bd @ w[:, k]
        want[k] = (C @ x)[0]
    got = LinearPlant(params, Ts).simulate(w[0], w[1])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    # python-control's discretisation as a second opinion on the matrices
    sysd = control.sample_system(state_space(params), Ts, method="zoh")
    np.testing.assert_allclose(sysd.A, Ad, atol=1e-12)


def test_simulator_reaches_the_dc_gain():
    G, Gz = transfer_functions()
    y = LinearPlant().simulate(np.full(60000, 6.0), np.full(60000, 0.2))  # the resonance decays as exp(-0.27 t)
    assert y[-1] == pytest.approx(6.0 * G.dcgain() + 0.2 * Gz.dcgain(), rel=1e-6)


def test_simulator_refuses_bad_construction():
    with pytest.raises(ValueError, match="Ts must be a finite real number > 0"):
        LinearPlant(Ts=0)
    with pytest.raises(TypeError, match="params must be a ShaftParams"):
        LinearPlant(params=LabParams())


# ---------------------------------------------------------------- the virtual rig

def test_same_seed_same_recording_other_seed_another():
    u, z = np.full(3000, 4.0), np.zeros(3000)
    a = VirtualLab(seed=7).simulate(u, z)
    b = VirtualLab(seed=7).simulate(u, z)
    c = VirtualLab(seed=8).simulate(u, z)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a - c).max() < 0.02 * np.abs(a).max()  # only the ripple differs


def test_stiction_holds_the_shaft_where_the_model_would_turn():
    u, z = np.full(5000, 0.1), np.zeros(5000)
    model = LinearPlant().simulate(u, z)
    rig = VirtualLab().simulate(u, z)
    assert model[-1] > 2.0  # the model turns at 0.1 V ...
    assert np.all(rig == 0.0)  # ... the rig does not move a single count


def test_breakaway_voltage_is_the_dead_zone_and_ms_r_over_kt():
    lab = LabParams()
    breakaway = lab.dead_zone + lab.Ms * lab.R / lab.Kt  # 0.05 + 0.142 V
    below = VirtualLab(replace(lab, torque_noise=0.0)).simulate(np.full(3000, 0.97 * breakaway), np.zeros(3000))
    above = VirtualLab(replace(lab, torque_noise=0.0)).simulate(np.full(3000, 1.05 * breakaway), np.zeros(3000))
    assert np.all(below == 0.0)
    assert np.abs(above).max() > 0.0


def _regime_after(lab, u, seed=0):
    rig = VirtualLab(lab, seed=seed)
    rig.simulate(u, np.zeros_like(u))
    return rig.regime


def test_the_ripple_does_not_shake_a_stuck_flywheel_loose():
    # the ripple is the commutator's, as it turns: at rest it is not there, so fifty times the shipped ripple
    # neither moves the shaft at 99 % of the breakaway voltage nor moves the breakaway of a ramp by a sample
    lab = LabParams()
    breakaway = lab.dead_zone + lab.Ms * lab.R / lab.Kt
    loud = replace(lab, torque_noise=50 * lab.torque_noise)
    for seed in range(5):
        assert np.all(VirtualLab(loud, seed=seed).simulate(np.full(3000, 0.99 * breakaway), np.zeros(3000)) == 0.0)
    u, z = breakaway_ramp()
    quiet = VirtualLab(replace(lab, torque_noise=0.0))
    breaks = next(k for k, v in enumerate(u, start=1) if quiet.step(v, 0.0) is not None and quiet.regime[0])
    for seed in range(5):
        assert _regime_after(loud, u[:breaks - 1], seed)[0] == 0  # still stuck one sample before ...
        assert _regime_after(loud, u[:breaks], seed)[0] == 1  # ... and turning at the same sample
    # ... and while it turns the ripple is there: the speed differs from the quiet rig's
    assert not np.array_equal(VirtualLab(loud).simulate(np.full(3000, 6.0), np.zeros(3000)),
                              VirtualLab(replace(lab, torque_noise=0.0)).simulate(np.full(3000, 6.0), np.zeros(3000)))



def test_steady_state_at_6V_within_5_percent_of_the_model():
    u, z = np.full(20000, 6.0), np.zeros(20000)
    model = LinearPlant().simulate(u, z)[-1000:].mean()
    rig = VirtualLab().simulate(u, z)[-1000:].mean()
    lab = LabParams()
    # the rig's own torque balance, the module's dead zone taken off the command:
    # Kt/R (u - dead_zone - Ku w) = (Kv1 + Kv2) w + 2 Mc
    expected = (lab.Kt / lab.R * (6.0 - lab.dead_zone) - 2 * lab.Mc) / (lab.Kv1 + lab.Kv2 + lab.Kt * lab.Ku / lab.R)
    assert rig == pytest.approx(expected, rel=2e-3)
    assert 0.95 * model < rig < model  # slower than the model, by less than 5 %


def test_without_friction_and_quantisation_the_rig_is_the_model():
    p = ShaftParams()
    ideal = LabParams(J1=p.J, J2=p.J, f=p.f, d=0.0, Kv1=p.Kv, Kv2=p.Kv, Mc=0.0, Ms=0.0, R=p.R, L=1e-6,
                      Kt=p.Kt, Ku=p.Ku, T1=p.T1, encoder_counts=2**24, torque_noise=0.0)
    u = np.repeat([3.0, -6.0, 2.0], 4000)
    z = np.repeat([0.0, 0.3, -0.2], 4000)
    rig = VirtualLab(ideal).simulate(u, z)
    model = LinearPlant(p).simulate(u, z)
    # the digital differencing + low-pass lag the continuous filter by about half a sample
    assert np.abs(rig - model).max() < 0.01 * np.abs(model).max()


def test_the_rig_turns_both_ways_through_zero():
    u = np.repeat([6.0, -6.0], 6000)
    y = VirtualLab().simulate(u, np.zeros_like(u))
    assert y[5900] > 100 and y[-1] < -100


def test_load_steps_turn_the_unpowered_shaft_backwards():
    z = np.repeat([0.0, 0.3, 0.0], 5000)
    y = VirtualLab().simulate(np.zeros_like(z), z)
    assert y[9000] < -10  # the load motor drives the shaft against its positive direction
    assert abs(y[-1]) < abs(y[9000]) / 5  # and it coasts to a stop


def test_encoder_quantisation_shows_in_the_measurement():
    lab = replace(LabParams(), T1=1e-9)  # no low-pass: the raw differenced speed
    y = VirtualLab(lab).simulate(np.full(3000, 3.0), np.zeros(3000))
    step = 2 * math.pi / lab.encoder_counts / lab.Ts  # one count per sample, rad/s
    levels = np.unique(np.round(y / step, 6))
    np.testing.assert_allclose(levels, np.round(levels), atol=1e-6)


def test_inputs_beyond_the_limits_are_clipped_and_counted():
    rig = VirtualLab(replace(LabParams(), torque_noise=0.0))
    a = rig.simulate([30.0] * 100, [0.0] * 100)
    assert rig.clipped == {"u": 100, "z": 0}
    assert rig.metadata()["clipped_u"] == 100
    rig.reset()
    b = rig.simulate([24.0] * 100, [0.0] * 100)
    assert np.array_equal(a, b) and rig.clipped == {"u": 0, "z": 0}
    rig.step(0.0, -2.0)
    assert rig.clipped["z"] == 1


@pytest.mark.parametrize("kwargs, error, message", [
    ({"seed": -1}, ValueError, "seed must be a whole number"),
    ({"seed": 1.5}, ValueError, "seed must be a whole number"),
    ({"lab": ShaftParams()}, TypeError, "lab must be a LabParams"),
])
def test_rig_refuses_bad_construction(kwargs, error, message):
    with pytest.raises(error, match=message):
        VirtualLab(**kwargs)


class _StepOnly:
    """A plant that offers only the interface (as a real rig might): no fast path at all."""

    def __init__(self, plant):
        self.plant, self.Ts, self.u_max, self.z_max, self.name = plant, plant.Ts, plant.u_max, plant.z_max, plant.name

    def reset(self):
        return self.plant.reset()

    def step(self, u, z):
        return self.plant.step(u, z)

    def metadata(self):
        return self.plant.metadata()


MAKERS = [LinearPlant, VirtualLab, lambda: VirtualLab(BRUSHES), lambda: VirtualLab(COGGING)]
MAKER_IDS = ["simulator", "rig", "rig with brush drop", "rig with cogging"]


@pytest.mark.parametrize("make", MAKERS, ids=MAKER_IDS)
def test_the_fast_stepper_gives_the_samples_of_step_bit_for_bit(make):
    rng = np.random.default_rng(11)
    n = 12_000
    # drive levels through zero speed, stiction (small voltages), and beyond the limits (clipping)
    u = np.concatenate([np.repeat(rng.uniform(-12, 12, 20), 400), np.repeat([0.0, 0.1, 0.5, 0.0, -0.3], 400),
                        np.repeat(rng.uniform(-30, 30, 8), 250)])[:n] + rng.normal(0, 0.2, n)
    z = np.concatenate([np.repeat(rng.uniform(-1.5, 1.5, 12), 1000)])[:n]
    stepped, fast = make(), make()
    expected = np.array([stepped.step(a, b) for a, b in zip(u, z)])
    stepper = fast.stepper(n)
    got = np.array([stepper.step(a, b) for a, b in zip(u, z)])
    stepper.close()
    assert np.array_equal(got, expected)
    # the plant is left as stepping would leave it: both continue identically
    assert np.array_equal(fast.simulate(u[:2000], z[:2000]), stepped.simulate(u[:2000], z[:2000]))
    if isinstance(fast, VirtualLab):
        assert fast.clipped == stepped.clipped and fast.clipped["u"] > 0
        assert fast.regime == stepped.regime


@pytest.mark.parametrize("make", MAKERS, ids=MAKER_IDS)
def test_the_closed_loop_fast_path_equals_the_generic_one(make):
    from flexlab import closed_loop_disturbance, design_pi, reference_steps, run_closed_loop, transfer_functions

    pi = design_pi(transfer_functions()[0], 3.0, 60.0)
    r, z = reference_steps(hold=2.0)
    r2, z2 = closed_loop_disturbance(hold=1.0)
    r, z = np.concatenate([r, r2, np.full(2000, 500.0)]), np.concatenate([z, z2, np.zeros(2000)])  # and saturation
    generic_pi, fast_pi, duck_pi = pi.discrete(), pi.discrete(), pi.discrete()
    generic = run_closed_loop(make(), generic_pi, r, z, fast=False)
    fast = run_closed_loop(make(), fast_pi, r, z)
    duck = run_closed_loop(_StepOnly(make()), duck_pi, r, z)  # a rig with nothing but step(): the generic path
    assert np.array_equal(duck.y, generic.y)
    assert np.array_equal(fast.y, generic.y) and np.array_equal(fast.u, generic.u)
    assert (fast_pi.integral, fast_pi.saturated, fast_pi.unclamped) == (
        generic_pi.integral, generic_pi.saturated, generic_pi.unclamped) and fast_pi.saturated > 0


def test_the_dead_zone_drives_nothing_within_it_and_that_much_less_beyond():
    """The module's dead zone as an independent derivation sees it: a rig with dead zone d given u acts as one
    without given u - d (beyond it) and 0 (within it), sample for sample, stepping and batch alike."""
    lab = replace(LabParams(), dead_zone=0.3)
    bare = replace(lab, dead_zone=0.0)
    u = np.concatenate([np.full(2000, 0.25), np.full(3000, 6.0), np.full(2000, -0.29), np.full(3000, -4.0)])
    expected = np.where(u > 0.3, u - 0.3, np.where(u < -0.3, u + 0.3, 0.0))
    z = np.zeros(u.size)
    with_zone = VirtualLab(lab, seed=2).simulate(u, z)
    assert np.array_equal(with_zone, VirtualLab(bare, seed=2).simulate(expected, z))
    rig = VirtualLab(lab, seed=2)
    stepper = rig.stepper(u.size)
    stepped = np.array([stepper.step(a, b) for a, b in zip(u, z)])
    stepper.close()
    assert np.array_equal(stepped, with_zone)
    assert np.all(with_zone[:2000] == 0.0)  # 0.25 V, within the dead zone: the shaft stays put
    with pytest.raises(ValueError, match="dead_zone"):
        LabParams(dead_zone=-0.1)


# ---------------------------------------------------------------- motor 1's brushes

def test_the_brushes_add_their_drop_to_the_breakaway_voltage():
    """From rest the current flows only beyond the brushes' drop: the breakaway voltage is the dead zone, the drop
    and the stiction's voltage Ms R / Kt (0.05 + 0.4 + 0.142 V)."""
    quiet = replace(BRUSHES, torque_noise=0.0)
    breakaway = quiet.dead_zone + quiet.brush_drop + quiet.Ms * quiet.R / quiet.Kt
    below = VirtualLab(quiet).simulate(np.full(3000, 0.98 * breakaway), np.zeros(3000))
    above = VirtualLab(quiet).simulate(np.full(3000, 1.02 * breakaway), np.zeros(3000))
    assert np.all(below == 0.0) and np.abs(above).max() > 0.0
    rig = VirtualLab(quiet)
    rig.simulate(np.full(100, quiet.dead_zone + 0.9 * quiet.brush_drop), np.zeros(100))
    assert rig.regime == (0, 0, 0) and rig._state[0] == 0.0  # within the drop: no current at all


def test_the_brushes_take_their_drop_off_the_steady_speed():
    """The torque balance at 6 V with the drop: Kt/R (u - dead_zone - brush_drop - Ku w) = (Kv1 + Kv2) w + 2 Mc."""
    lab = BRUSHES
    rig = VirtualLab(lab).simulate(np.full(20000, 6.0), np.zeros(20000))[-1000:].mean()
    expected = ((lab.Kt / lab.R * (6.0 - lab.dead_zone - lab.brush_drop) - 2 * lab.Mc)
                / (lab.Kv1 + lab.Kv2 + lab.Kt * lab.Ku / lab.R))
    assert rig == pytest.approx(expected, rel=2e-3)


def test_below_the_drop_over_the_back_emf_the_motor_does_not_brake():
    """With the drive off, the back-emf drives a braking current down to the speed brush_drop / Ku (10 rad/s here);
    below it none flows, and the shaft coasts on its friction alone."""
    lab = replace(BRUSHES, torque_noise=0.0)
    rig = VirtualLab(lab)
    rig.simulate(np.full(5000, 6.0), np.zeros(5000))
    assert rig.regime[2] == 1 and rig._state[0] > 0  # turning, driven
    rig.simulate(np.zeros(30), np.zeros(30))
    assert rig.regime[2] == -1 and rig._state[0] < 0  # the back-emf brakes
    for _ in range(200):  # a tenth of a second at a time, until the back-emf falls below the drop
        rig.simulate(np.zeros(100), np.zeros(100))
        if rig._state[1] < lab.brush_drop / lab.Ku:
            break
    rig.simulate(np.zeros(10), np.zeros(10))
    assert 0 < rig._state[1] < lab.brush_drop / lab.Ku and rig.regime[2] == 0 and rig._state[0] == 0.0  # no current
    # a drop beyond the supply: the motor never conducts, and the rig never moves
    never = VirtualLab(replace(lab, brush_drop=30.0)).simulate(np.full(3000, 24.0), np.zeros(3000))
    assert np.all(never == 0.0)
    with pytest.raises(ValueError, match="brush_drop"):
        LabParams(brush_drop=-0.1)


# ---------------------------------------------------------------- motor 1's cogging

def test_the_cogging_moves_the_breakaway_voltage_with_the_angle_the_rig_rests_at():
    """At rest the cogging torque at the resting angle adds to the drive's: the shaft breaks away at
    u_b = dead_zone + (Ms - A sin(phase)) R / Kt, a voltage of its own for each measurement's resting angle."""
    lab = replace(COGGING, cogging_torque=2e-4, torque_noise=0.0)
    thresholds = []
    for measurement in range(6):
        phase = VirtualLab(lab, measurement=measurement).cogging_phase
        breakaway = lab.dead_zone + (lab.Ms - lab.cogging_torque * math.sin(phase)) * lab.R / lab.Kt
        below = VirtualLab(lab, measurement=measurement).simulate(np.full(3000, 0.99 * breakaway), np.zeros(3000))
        above = VirtualLab(lab, measurement=measurement).simulate(np.full(3000, 1.01 * breakaway), np.zeros(3000))
        assert np.all(below == 0.0) and np.abs(above).max() > 0.0, measurement
        thresholds.append(breakaway)
    # the resting angles differ: the breakaway moves by most of its range 2 A R / Kt (0.041 V)
    assert max(thresholds) - min(thresholds) > 0.5 * 2 * lab.cogging_torque * lab.R / lab.Kt


def test_the_cogging_shows_as_a_line_at_the_detents_frequency_of_the_linear_response():
    """Turning at a steady low speed w, the cogging is a torque at N w on flywheel 1: the measured speed has a line
    there of amplitude A |G(jNw)| |H(jNw)|, G the rig's linear response from a torque on flywheel 1 to its speed
    and H the speed low-pass (a second derivation: the linear dynamics, not the engine)."""
    lab = replace(COGGING, torque_noise=0.0, encoder_counts=2**24)  # the cogging alone, finely measured
    y = VirtualLab(lab).simulate(np.full(40000, 1.0), np.zeros(40000))[-8000:]  # once the shaft's ringing has died
    speed = y.mean()
    omega = lab.cogging_periods * speed
    t = np.arange(y.size) * lab.Ts
    basis = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)])
    coefficients = np.linalg.lstsq(basis, y, rcond=None)[0]
    A, B = VirtualLab(lab).linear_dynamics()
    torque_to_speed = control.ss(A, B[:, 2:3], np.eye(4)[1:2], 0.0)
    alpha = math.exp(-lab.Ts / lab.T1)
    low_pass = abs((1 - alpha) / (1 - alpha * np.exp(-1j * omega * lab.Ts)))
    expected = lab.cogging_torque * abs(torque_to_speed(1j * omega)) * low_pass
    assert 5.0 < speed < 30.0 and expected > 5e-4
    assert math.hypot(*coefficients[1:]) == pytest.approx(expected, rel=0.02)
    # and without the cogging the same run has no such line
    plain = VirtualLab(replace(lab, cogging_torque=0.0)).simulate(np.full(40000, 1.0), np.zeros(40000))[-8000:]
    assert math.hypot(*np.linalg.lstsq(basis, plain, rcond=None)[0][1:]) < 0.02 * expected


def test_each_measurement_rests_at_an_angle_of_its_own_and_replays_it():
    rig = VirtualLab(COGGING, seed=3)
    first = rig.cogging_phase
    rig.simulate(np.full(100, 6.0), np.zeros(100))
    rig.reset()
    assert rig.measurement == 1 and rig.cogging_phase != first
    assert rig.cogging_phase == VirtualLab(COGGING, seed=3, measurement=1).cogging_phase
    assert VirtualLab(COGGING, seed=3).cogging_phase == first and VirtualLab(COGGING, seed=4).cogging_phase != first
    assert 0.0 <= first < 2 * math.pi and VirtualLab(seed=3).cogging_phase == 0.0  # no cogging: no phase


def test_a_variant_of_a_cogging_rig_still_rests():
    """A variant moves the stiction by up to 1.5 %: never to or below the cogging torque (the rig would not rest)."""
    cogging = replace(LabParams(), cogging_torque=0.995 * LabParams().Ms)
    for seed in range(40):
        variant = cogging.variant(seed)
        assert variant.Ms > variant.cogging_torque == cogging.cogging_torque, seed
    moved = [cogging.variant(seed).Ms / cogging.Ms - 1 for seed in range(40)]
    assert min(moved) < -0.004 and max(moved) > 0.004  # the stiction still moves where it may


@pytest.mark.parametrize("changes, named", [
    ({"cogging_torque": -1e-4}, "cogging_torque"), ({"cogging_torque": 1.4e-3}, "cogging_torque"),
    ({"cogging_periods": 0}, "cogging_periods"), ({"cogging_periods": 1.5}, "cogging_periods"),
    ({"cogging_periods": True}, "cogging_periods")])
def test_cogging_constants_out_of_range_are_refused_by_name(changes, named):
    with pytest.raises((TypeError, ValueError), match=named):
        replace(LabParams(), **changes)
