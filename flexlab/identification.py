"""Identification: fit the rig's constants to its measurements (the extension beyond the manual, task 12).

Three measurements, fitted in turn (each stage starts from the one before and keeps its constants):

1. **Task 8's frequency response** gives the linear dynamics: J1, J2, f, d, Kv1, Kv2 and T1
   (:func:`fit_frequency_response`, weighted least squares on the complex response). The sweep turns
   the shaft one way round (its offset), so Coulomb friction is a constant torque there and does not
   show; it shows in
2. **a slow voltage ramp from rest**: the voltage at which the shaft breaks loose gives the stiction
   ``Ms = Kt (u_b - dead_zone - brush_drop) / R`` (:func:`breakaway_ramp`, :func:`stiction_from_ramp`), and
3. **task 9's step recordings** give the Coulomb friction Mc (:func:`fit_step_responses`, output error
   on y, simulated with the rig's own equations: :func:`simulated_speed`).

:func:`fit_rig` does all three and returns one :class:`Fit`; :func:`prediction_errors` compares any
model with the measurements (the nominal model of tasks 1-6, or fitted constants).

The measured response is modelled as the rig measures it, not as the continuous model: the drive
voltage is held over each sample (ZOH), the encoder angle of flywheel 1 is differenced over a sample,
and the speed passes the first-order section ``y[k] = α y[k-1] + (1 - α) speed[k]`` with
``α = exp(-Ts/T1)`` (:class:`flexlab.VirtualLab`'s chain without its quantisation). On the virtual
rig without friction and ripple this model and a sweep agree to 0.05 % and 0.05°.

Torques and inertias scale together (a response from u alone cannot tell the inertias in kg m² without a
torque in N m), so the motor's constants (R, L, Kt, Ku: its data sheet) are taken as given, and their
tolerances (:data:`flexlab.params.DATASHEET_TOLERANCE`) are carried into the intervals: each estimate's
sensitivity to them, by linearisation at the fit, adds to its covariance (:attr:`Fit.errors`; the
measurement's part alone is :attr:`Fit.noise_errors`). What the measurements fix whatever the data sheet says,
ratios such as ``J1 / J2`` and ``f / J2`` and the damping per unit of motor gain, is
:meth:`Fit.identifiable` (:data:`IDENTIFIABLE`): known to the measurement's precision.

A fit never fails silently: it starts from the spring and inertias the measured antiresonance and resonance
give (:func:`start_from_response`), and refuses with a :class:`FitError` that names the reason when the data
cannot be fitted (a bad point, too few distinct frequencies, a sample time that does not match, a recording
that does not start at rest) or the result cannot be trusted (a constant at the edge of its range, constants
the data cannot tell apart, found by the singular values of the Jacobian, or a residual far above the points'
uncertainty: data that are not a sweep of this rig from u).

The intervals are as wide as the estimates scatter. A sweep's points count with the measurement's own noise
(:func:`point_uncertainty`): with steady windows (``measure_frequency_response(..., steady_windows=R)``) the
standard error of their mean, as in Pintelon and Schoukens' repeated periods; in the lab's procedure the
output's spectrum beside each excitation (:attr:`flexlab.FrequencyResponse.noise`: the DFT lines next to the
excited one hold only noise and what is left of the transient) and a quarter of the spread over the last windows
(what the extrapolated transient leaves). That reading gives intervals right only to within a factor of about two
(those lines lie a line spacing from the excitation, 2π over the window's length: about 2 rad/s for the default
windows where they hold several periods, the frequency itself where they hold one; and the noise's spectrum is
not flat over it: it falls steeply at the lowest frequencies, dips at the notch and peaks at the resonance), so
where the intervals matter take steady windows, as notebook 12 does. Steady windows' weights are inverses of
estimated variances, on average too large, which the weights take out; that is right for a constant many points
tell, too much for one that rests on few, whose variance takes it back by their effective number
(:func:`_few_points_correction`). The residual is tested against its χ² bound (for the lab's sweep, whose noise read off the spectrum is itself right only
to within a factor of about two, :data:`SPECTRUM_NOISE_FACTOR` times it), and where it lies above (the model does
not explain the sweep within its noise) the fit says so in :attr:`Fit.notes` and widens the intervals by it; below
it, the noise alone sets them. A sweep that waited a fixed time too short for the fitted model's slowest mode is
named too: its single window per frequency carries the transient, which no residual shows. A step recording's
samples are not independent (the ripple is filtered by the shaft's slow modes), so its intervals are Newey-West (HAC) estimates over the residual's correlation time. How well the
intervals hold, over 30 seeded runs in each of six conditions on a virtual rig whose data sheet is exact, both
ways (coverage, and scatter over stated error), is tests/identification_test.py's calibration, which says what
it measured.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from .params import DATASHEET_TOLERANCE

__all__ = ["FREQUENCY_FIT", "STEP_FIT", "IDENTIFIABLE", "BREAKAWAY_COUNTS", "BREAKAWAY_SAMPLES", "FitError", "measured_response", "simulated_speed",
           "breakaway_ramp", "breakaway_voltage", "stiction_from_ramp", "coulomb_from_steps", "Fit", "Estimate", "starting_point",
           "start_from_response", "point_uncertainty", "fit_frequency_response", "fit_step_responses", "fit_rig", "prediction_errors",
           "prediction_spread"]

#: The constants fitted to a frequency response by default.
FREQUENCY_FIT = ("J1", "J2", "f", "d", "Kv1", "Kv2", "T1")
#: The constants fitted to step recordings by default.
STEP_FIT = ("Mc",)
#: Where the step fit stops: a relative change of its constants this small (a hundredth of Mc's standard error,
#: about 6e-4): each of its steps simulates every recording, and scipy's 1e-8 took twice as many for digits
#: that mean nothing.
STEP_TOLERANCE = 1e-5
#: A weighted residual this many times its expected size (1 when the model explains the data) is a model that
#: does not fit: the wrong data, or a wrong minimum.
MISFIT = 3.0
#: The ripple's first seed of the simulations that tell a fit what the measurement's noise alone does (a step fit's
#: residual, a ramp's timing of the breakaway).
NOISE_SEED = 0
#: A step fit's RMS speed error this many times what the rig's encoder and ripple alone leave on the same inputs
#: (:func:`_noise_left`; a right model's is 0.97 to 1.03 times it, over 32 seeded fits in four conditions: holds of
#: 4 and 8 s, a variant, friction doubled, ripple ten times) is more than the measurement's noise: the fit says so,
#: and :data:`MISFIT` times the noise it refuses where the data sheet is taken as exact (:func:`_step_misfit`).
STEP_RESIDUAL_BOUND = 1.25
#: How far the noise a sweep reads off its spectrum beside the excitation (the lab's procedure, without steady
#: windows) may misjudge the points' noise as a whole: over seeded rigs where the model is right, its weighted
#: residual reaches 1.5 to 2.5 (the 99th percentiles over 40 to 100 sweeps in four conditions) where the χ² bound
#: for a known noise is 1.3 to 1.45. Such a residual is a misfit only beyond this factor times that bound.
SPECTRUM_NOISE_FACTOR = 2.0
#: The share of a point's spread over its last windows that counts as what the sweep's transient left in it.
TRANSIENT_SHARE = 0.25
#: Singular values of the scaled Jacobian below this share of the largest: directions the data cannot tell.
RANK_TOLERANCE = 1e-6
#: Combinations of the constants that the measurements from u to y fix whatever the motor's data sheet says
#: (a torque and an inertia scale together with the motor's gain Kt / R): the flywheels' ratio, the squares of the
#: undamped antiresonance and resonance, and flywheel 1's inertia and total damping (bearing and back-emf) in
#: volts of drive per unit of its acceleration and speed. Label with unit -> the combination of a LabParams.
IDENTIFIABLE = {
    "J1 / J2": lambda lab: lab.J1 / lab.J2,
    "f / J2 [1/s²]": lambda lab: lab.f / lab.J2,
    "f (1/J1 + 1/J2) [1/s²]": lambda lab: lab.f * (1 / lab.J1 + 1 / lab.J2),
    "J1 R / Kt [V s²/rad]": lambda lab: lab.J1 * lab.R / lab.Kt,
    "Kv1 R / Kt + Ku [V s/rad]": lambda lab: lab.Kv1 * lab.R / lab.Kt + lab.Ku,
}


class FitError(ValueError):
    """A fit refused, with the reason: data that cannot be fitted, or a fit that cannot be trusted."""


#: Encoder counts per revolution of the simulations a fit compares with: fine enough that the
#: quantisation (a step function of the constants) does not disturb the fit's derivatives.
FINE_ENCODER = 10**9


def measured_response(lab, omega, Ts=None):
    """The rig's response from u to y at ``omega`` (rad/s) as its measurement chain sees it.

    Parameters
    ----------
    lab : LabParams
    omega : array_like
        Frequencies, rad/s (below the Nyquist frequency).
    Ts : float, optional
        Sample time, s; default ``lab.Ts``.

    Returns
    -------
    numpy.ndarray of complex
        ``y/u`` at each frequency, as :func:`flexlab.measure_frequency_response` measures it.

    Examples
    --------
    >>> from flexlab import LabParams
    >>> response = measured_response(LabParams(), [1.0])
    >>> round(float(abs(response[0])), 2)
    10.57
    """
    from scipy.signal import cont2discrete

    from .plant import VirtualLab

    Ts = lab.Ts if Ts is None else Ts
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    A4, B4 = VirtualLab(lab).linear_dynamics()  # i1, w1, w2, phi: both flywheels turning, the current flowing
    A = np.zeros((5, 5))
    A[:4, :4] = A4
    A[4, 1] = 1.0  # the angle of flywheel 1, which the encoder reads
    B = np.zeros((5, 1))
    B[:4, 0] = B4[:, 0]
    C = np.zeros((1, 5))
    C[0, 4] = 1.0
    # what control.sample_system computes (it calls cont2discrete), without building two StateSpace objects: a fit
    # evaluates this hundreds of times
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, np.zeros((1, 1))), Ts, method="zoh")
    z = np.exp(1j * omega * Ts)
    angle = (Cd @ np.linalg.solve(z[:, None, None] * np.eye(5) - Ad, np.broadcast_to(Bd, (z.size, 5, 1))))[:, 0, 0]
    alpha = math.exp(-Ts / lab.T1)
    return (1 - 1 / z) / Ts * angle * (1 - alpha) / (1 - alpha / z)


def simulated_speed(lab, recording):
    """The speed ``y`` the rig's own equations give for a recording's inputs (no ripple, a fine encoder).

    Parameters
    ----------
    lab : LabParams
        The constants to simulate with.
    recording : Recording
        Its ``u`` and ``z`` are applied from rest, as when it was recorded.

    Returns
    -------
    numpy.ndarray
        Sample by sample as the recording holds its speed: ``y[n]`` measured before ``u[n]`` acts
        (:func:`flexlab.run_open_loop`).

    Examples
    --------
    A quiet rig with a fine encoder is its own equations exactly:

    >>> from dataclasses import replace
    >>> from flexlab import LabParams, VirtualLab, run_open_loop
    >>> quiet = replace(LabParams(), torque_noise=0.0, encoder_counts=FINE_ENCODER)
    >>> run = run_open_loop(VirtualLab(quiet), [6.0] * 1500 + [-3.0] * 1500, [0.0] * 3000)
    >>> bool(np.array_equal(simulated_speed(quiet, run), run.y))
    True
    """
    from .plant import VirtualLab

    quiet = replace(lab, torque_noise=0.0, encoder_counts=FINE_ENCODER)
    return _replayed(VirtualLab(quiet), recording)


def _replayed(plant, recording):
    """The speed ``plant`` measures for a recording's inputs, aligned with the recording's own (the inputs are
    within the rig's limits: the recording was made on one)."""
    from .experiment import run_open_loop

    return run_open_loop(plant, recording.u, recording.z, clip=True).y


def breakaway_ramp(Ts=1e-3, rate=0.05, top=0.5):
    """A slow voltage ramp from rest, ``(u, z)``: where the shaft breaks loose tells its stiction.

    Parameters
    ----------
    Ts : float
        Sample time, s.
    rate : float
        V/s. Slow, so that the shaft's first encoder counts, which time its breakaway
        (:func:`breakaway_voltage`), come one sample at a time.
    top : float
        The last voltage, V: beyond the breakaway voltage (about 0.19 V on the virtual rig, its dead zone and
        the stiction's Ms R / Kt) by what the ramp rises while the shaft turns through its first counts, a
        quarter of a second (12 mV at the default rate).

    Returns
    -------
    tuple of numpy.ndarray
    """
    from .params import check_number

    Ts, rate, top = (check_number(n, v) for n, v in (("Ts", Ts), ("rate", rate), ("top", top)))
    n = int(round(top / rate / Ts)) + 1
    return rate * Ts * np.arange(n), np.zeros(n)


#: How many encoder counts of the shaft's first motion the breakaway's instant is fitted to, at most: more than the
#: first (whose time is known only to its sample), while flywheel 1 moves alone (fewer where 20 counts of twist would
#: put half the stiction on the load flywheel) and its motion is the start of its first swing.
BREAKAWAY_COUNTS = 20
#: How far from the voltage at which the shaft broke loose the ramp's fit of its first motion puts it, at most, in
#: samples of the ramp's rise (a bound: the crossing of each count is known only to its sample). Over 48 ramps (the
#: shipped rig, 20 of its variants and three conditions of the calibration, two seeds each) it was 0.65 samples low
#: on average and 1.5 at most (0.07 mV at the default 0.05 V/s, 0.05 % of the stiction's voltage); the first count
#: alone comes some 70 samples late. Where ramps simulated on the rig found say the reading is less sure, the
#: resolution is what they say (:func:`breakaway_voltage`).
BREAKAWAY_SAMPLES = 3


def _count_times(recording, lab):
    """The times at which the encoder first reached each of its counts after rest, s, and the angle of a count:
    the speed filter of ``lab`` undone sample by sample (each count adds ``(1 - α) q / Ts`` to the filtered speed
    where it comes). A crossing lies within its sample: the middle is taken.

    Raises
    ------
    ValueError
        If the undone filter does not give whole counts (the recording's encoder is not ``lab``'s), or the first
        counts come more than one in a sample (the ramp is too fast for them to time the breakaway).
    """
    y = np.asarray(recording.y, dtype=float)
    alpha = math.exp(-lab.Ts / lab.T1)
    quantum = 2 * math.pi / lab.encoder_counts
    steps = (y - alpha * np.concatenate([[0.0], y[:-1]])) / ((1 - alpha) * quantum / lab.Ts)
    whole = np.rint(steps)
    if np.max(np.abs(steps - whole)) > 0.25:
        raise ValueError(f"recording: its speed is not whole encoder counts through the speed filter of the constants "
                         f"given (encoder_counts = {lab.encoder_counts}, T1 = {lab.T1:g} s): read it with the "
                         "constants of the rig that recorded it")
    counts = np.cumsum(whole)
    reached = int(min(max(counts.max(), 0), BREAKAWAY_COUNTS))
    first = np.array([int(np.argmax(counts >= k)) for k in range(1, reached + 1)], dtype=int)
    if first.size and np.any(np.abs(whole[first]) > 1):
        raise ValueError("recording: the shaft's first counts came more than one in a sample, too fast to time its "
                         "breakaway (or its encoder has fewer counts than the constants given): ramp slower "
                         "(breakaway_ramp(rate=...))")
    return np.asarray(recording.t, dtype=float)[first] - lab.Ts / 2, quantum


def _first_motion(lab, tau):
    """Flywheel 1's angle ``tau`` s after it broke loose, the load flywheel still stuck, per unit of a torque step
    and per unit of a torque ramp (N m/s): ``J1 θ'' + (Kv1 + Kt Ku / R) θ' + f θ = torque`` from rest."""
    damping = lab.Kv1 + lab.Kt * lab.Ku / lab.R
    p1, p2 = np.roots([lab.J1, damping, lab.f]).astype(complex)
    tau = np.maximum(np.asarray(tau, dtype=float), 0.0)
    e1, e2 = np.exp(p1 * tau), np.exp(p2 * tau)
    step = (1 + (p2 * e1 - p1 * e2) / (p1 - p2)) / lab.f
    ramp = (tau + (p2 / p1 * (e1 - 1) - p1 / p2 * (e2 - 1)) / (p1 - p2)) / lab.f
    return step.real, ramp.real


def _breakaway_instant(crossings, quantum, lab, rate, start):
    """(the instant flywheel 1 broke loose, s; the torque's jump there, N m): ``crossings`` fitted by
    :func:`_first_motion` with a jump >= 0 (the stiction at least the Coulomb friction) and the ramp's rise ``rate``
    (V/s), from an instant after ``start``."""
    from scipy.optimize import least_squares

    angles = quantum * np.arange(1, crossings.size + 1)
    drive = lab.Kt * rate / lab.R  # the torque's rise, N m/s

    def misfits(instants):  # for candidate instants: the best jump >= 0 (linear in it), and the misfit
        step, ramp = _first_motion(lab, crossings[None, :] - instants[:, None])
        jump = np.sum(step * (angles - drive * ramp), axis=1) / np.maximum(np.sum(step * step, axis=1), 1e-300)
        jump = np.maximum(jump, 0.0)
        return jump, np.sum((jump[:, None] * step + drive * ramp - angles) ** 2, axis=1)

    # a grid of instants over the half second before the first count (the misfit has more than one minimum), then
    # both refined together
    grid = np.arange(max(start, crossings[0] - 0.5), crossings[0], lab.Ts / 4)
    jumps, costs = misfits(grid)
    best = int(np.argmin(costs))

    def residual(x):
        step, ramp = _first_motion(lab, crossings - x[0])
        return (x[1] * step + drive * ramp - angles) / quantum

    scale = max(jumps[best], 1e-9 * lab.Kt)
    fit = least_squares(residual, [grid[best], jumps[best]], x_scale=[lab.Ts, scale],
                        bounds=([start, 0.0], [crossings[0], np.inf]))
    return float(fit.x[0]), float(fit.x[1])


def _stiction_at(lab, voltage):
    """The stiction whose torque balance breaks the shaft loose at ``voltage`` (V): beyond the motor module's dead
    zone and the brushes' drop, the current through the resistance, N m."""
    return lab.Kt * (voltage - lab.dead_zone - lab.brush_drop) / lab.R


def _timed_breakaway(recording, lab):
    """(u_b, the torque's jump at the breakaway, the ramp's rise in V/s): :func:`breakaway_voltage`'s reading,
    without its resolution."""
    u, y = np.asarray(recording.u, dtype=float), np.asarray(recording.y, dtype=float)
    rise = np.diff(u)
    if u.size < 2 or u[0] != 0 or not rise.mean() > 0 or not np.allclose(rise, rise.mean(), rtol=1e-6, atol=1e-12):
        raise ValueError("recording must be a ramp that starts at rest, u = 0, and rises steadily (breakaway_ramp)")
    if not math.isclose(recording.Ts, lab.Ts, rel_tol=1e-9):
        raise ValueError(f"recording was sampled at Ts = {recording.Ts * 1e3:g} ms, the constants given have Ts = "
                         f"{lab.Ts * 1e3:g} ms")
    ramp_higher = "ramp higher (breakaway_ramp(top=...)): beyond the breakaway by what it rises in a quarter of a second"
    moved = np.flatnonzero(y != 0.0)
    if moved.size == 0:
        raise ValueError(f"recording: the shaft never moved (the encoder counted nothing); the ramp stops at "
                         f"{u.max():.3g} V, below the breakaway voltage or too little beyond it to count: {ramp_higher}")
    if moved[0] == 0:
        raise ValueError("recording: the shaft moved from the first sample; a breakaway ramp starts at rest")
    t = np.asarray(recording.t, dtype=float)
    rate = float(rise.mean()) / lab.Ts
    crossings, quantum = _count_times(recording, lab)
    if crossings.size < 3:
        raise ValueError(f"recording: the shaft turned through {crossings.size} encoder counts after it broke "
                         f"loose, too few to time the breakaway (at least 3): {ramp_higher}")

    def voltage(instant):  # the drive held over each sample acts, on average, half a sample after the ramp's
        return float(u[0] + rate * (instant - t[0] - lab.Ts / 2))

    instant, jump = _breakaway_instant(crossings, quantum, lab, rate, t[0])
    # fewer counts where the twist of these would put half the stiction found on the load flywheel, which would then
    # break loose too
    before_the_load_moves = int(_stiction_at(lab, voltage(instant)) / (2 * lab.f * quantum))
    kept = max(3, before_the_load_moves)  # three at least: fewer cannot time it
    if kept < crossings.size:
        instant, jump = _breakaway_instant(crossings[:kept], quantum, lab, rate, t[0])
    return voltage(instant), jump, rate


#: How many ramps :func:`breakaway_voltage` simulates on the rig it found, to learn how surely its reading times the
#: breakaway there (the ripple moves the first counts most where the stiction is barely above the Coulomb friction).
BREAKAWAY_REPEATS = 5


def breakaway_voltage(recording, lab):
    """The voltage at which a ramp from rest moved the shaft: ``(u_b, resolution)``, V.

    The encoder's first counts (at most :data:`BREAKAWAY_COUNTS`, read off the speed with ``lab``'s filter undone)
    are fitted by flywheel 1's first motion from rest, its load flywheel still stuck (:func:`_first_motion`): at the
    breakaway instant ``t_b`` the torque on it jumps by the stiction less the Coulomb friction, then grows with the
    ramp, against the spring and its damping (its constants from ``lab``: a fit of the sweep). ``t_b`` and the jump
    are fitted; ``u_b`` is the ramp's voltage at ``t_b``. The first count alone comes about 70 ms (3.5 mV of the
    default ramp) after the breakaway.

    The resolution is :data:`BREAKAWAY_SAMPLES` samples of the ramp's rise, or, where that is more, three times the
    RMS error of the same reading of :data:`BREAKAWAY_REPEATS` ramps simulated on the rig found (``lab`` with this
    stiction and jump, its encoder and its ripple): a parametric bootstrap, which widens it where the shaft creeps
    off under the ripple (a stiction barely above the Coulomb friction, a loud ripple).

    Raises
    ------
    ValueError
        If the recording is no ramp from rest at ``lab``'s sample time, the shaft never moved or moved at once, its
        encoder is not ``lab``'s, or it turned through fewer than three counts or too fast to time them.
    """
    from .experiment import run_open_loop
    from .plant import VirtualLab

    voltage, jump, rate = _timed_breakaway(recording, lab)
    stiction = max(_stiction_at(lab, voltage), 0.0)
    found = replace(lab, Ms=stiction, Mc=max(stiction - jump, 0.0))
    errors = []
    for repeat in range(BREAKAWAY_REPEATS):
        again = run_open_loop(VirtualLab(found, seed=NOISE_SEED + repeat), recording.u, recording.z)
        try:
            errors.append(_timed_breakaway(again, found)[0] - voltage)
        except ValueError as exc:  # on the rig found, the same ramp may not time it: then neither does this one
            raise ValueError(f"recording: the ramp's reading of the breakaway cannot be trusted, the same ramp on the "
                             f"rig it found does not time it ({exc}): ramp higher (breakaway_ramp(top=...))") from None
    spread = math.sqrt(float(np.mean(np.square(errors))))
    return voltage, float(max(BREAKAWAY_SAMPLES * rate * lab.Ts, 3 * spread))


def stiction_from_ramp(ramp, lab):
    """The stiction a ramp from rest finds, with the constants of ``lab``: ``(Ms, resolution)``, N m.

    Beyond the motor module's dead zone and the brushes' drop, the voltage at breakaway (:func:`breakaway_voltage`,
    which times it with ``lab``'s flywheel 1, spring and speed filter) drives through the resistance the current
    whose torque is the stiction: ``Ms = Kt (u_b - dead_zone - brush_drop) / R``; the resolution is the voltage's,
    as a torque.

    Examples
    --------
    >>> from flexlab import LabParams, VirtualLab, run_open_loop
    >>> rig = LabParams()
    >>> Ms, resolution = stiction_from_ramp(run_open_loop(VirtualLab(rig), *breakaway_ramp()), rig)
    >>> round(Ms / rig.Ms, 3)
    1.0
    >>> bool(abs(Ms - rig.Ms) <= resolution)
    True
    """
    voltage, resolution = breakaway_voltage(ramp, lab)
    return _stiction_at(lab, voltage), lab.Kt * resolution / lab.R


def coulomb_from_steps(recordings, lab):
    """The Coulomb friction the steady speeds of step recordings say, given the other constants of ``lab``, N m.

    In steady motion a Coulomb torque ``Mc`` on each flywheel lowers the speed by ``2 Mc / D``, with
    ``D = Kt Ku / R + Kv1 + Kv2`` the rig's steady damping (the motor's back EMF through its resistance and both
    flywheels' viscous friction). The recordings are simulated once with ``lab``; each stretch of constant input
    whose speed at its end is clearly turning then says how far ``lab.Mc`` is off:
    ``Mc = lab.Mc - sign(w) (w_measured - w_simulated) D / 2``. The median of them is returned: a start for the
    output-error fit (:func:`fit_step_responses`), which from there needs about half the simulations of a guess.

    Parameters
    ----------
    recordings : sequence of Recording
        Open-loop steps of u or of z from rest (task 9's profiles).
    lab : LabParams
        The other constants (from :func:`fit_frequency_response`) and the friction simulated.

    Returns
    -------
    float or None
        None if no stretch turns steadily, or if what they say is not a positive torque.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from flexlab import LabParams, VirtualLab, record_profile
    >>> rig = LabParams()
    >>> steps = record_profile("input_steps", VirtualLab(rig), hold=8.0)
    >>> round(coulomb_from_steps([steps], replace(rig, Mc=1.5 * rig.Mc)) / rig.Mc, 2)
    1.0
    """
    from .experiment import plateaus

    damping = lab.Kt * lab.Ku / lab.R + lab.Kv1 + lab.Kv2
    values = []
    for recording in recordings:
        column = "u" if np.ptp(np.asarray(recording.u, dtype=float)) > 0 else "z"
        fastest = float(np.max(np.abs(recording.y))) if len(recording.y) else 0.0
        simulated = replace(recording, y=simulated_speed(lab, recording))
        for measured, model in zip(plateaus(recording, column), plateaus(simulated, column)):
            w = measured["y_end"]
            if abs(w) > 0.1 * fastest > 0 and np.sign(model["y_end"]) == np.sign(w):  # turning, not stuck
                values.append(lab.Mc - np.sign(w) * (w - model["y_end"]) * damping / 2)
    value = float(np.median(values)) if values else math.nan
    return value if math.isfinite(value) and value > 0 else None


class Estimate(NamedTuple):
    """A quantity a fit gives: its value, its standard error, and the part of it the measurement's noise makes."""

    value: float
    error: float
    noise_error: float


@dataclass
class Fit:
    """A fit of the rig's constants: the estimates, their standard errors and the residuals.

    Attributes
    ----------
    lab : LabParams
        The constants with the fitted ones replaced.
    names : tuple of str
        The fitted constants.
    values, errors : dict
        Name -> estimate, and -> its standard error, the data sheet's tolerances included.
    rms : dict
        Data set -> RMS of its residual: ``"frequency"`` weighted by the points' uncertainty (about
        1 or less when the model explains the sweep), ``"steps"`` in rad/s.
    covariance : numpy.ndarray
        Of the estimates, in the order of ``names`` (their units), the data sheet's tolerances included.
    notes : list of str
        What the fit has to say about itself (a residual above what the model's noise allows).
    noise_errors : dict
        Name -> the standard error from the measurement's noise alone: how much the estimate scatters over
        repeated measurements of one rig (the data sheet's error is the same in every one).
    noise_covariance : numpy.ndarray
        The covariance of that part.
    datasheet : dict
        The data-sheet constants taken as given -> their relative standard uncertainty (see
        :data:`flexlab.params.DATASHEET_TOLERANCE`); empty if they were taken as exact.
    sensitivity : numpy.ndarray
        ``d estimate / d ln constant``: rows in the order of ``names``, columns in that of ``datasheet``.
    """

    lab: object
    names: tuple
    values: dict
    errors: dict
    rms: dict
    covariance: np.ndarray = None
    notes: list = field(default_factory=list)
    noise_errors: dict = None
    noise_covariance: np.ndarray = None
    datasheet: dict = field(default_factory=dict)
    sensitivity: np.ndarray = None

    def __post_init__(self):
        if self.noise_errors is None:
            self.noise_errors = dict(self.errors)
        if self.noise_covariance is None:
            self.noise_covariance = self.covariance
        if self.sensitivity is None:
            self.sensitivity = np.zeros((len(self.names), len(self.datasheet)))

    def interval(self, name, level=0.95, datasheet=True):
        """The ``level`` confidence interval of one constant (normal approximation).

        Parameters
        ----------
        name : str
            One of :attr:`names`.
        level : float
            The confidence level.
        datasheet : bool
            With the data sheet's tolerances (default); False: the measurement's noise alone, where repeated
            measurements of this one rig put the estimate (the data sheet's error is the same in all of them).

        Returns
        -------
        tuple of float
            (low, high).
        """
        from scipy.stats import norm

        half = norm.ppf(0.5 + level / 2) * (self.errors if datasheet else self.noise_errors)[name]
        return self.values[name] - half, self.values[name] + half

    def combined(self, quantity):
        """A function of the constants, with its standard error (first order: the delta method).

        Parameters
        ----------
        quantity : callable
            LabParams -> float.

        Returns
        -------
        Estimate
            Its value at the fit, its standard error with the data sheet's tolerances, and without them. The
            noise of :func:`fit_rig`'s stages counts as independent (its covariance holds no terms between the
            sweep's constants and the steps'): exact for what the sweep alone fixes, as :data:`IDENTIFIABLE`.

        Examples
        --------
        >>> from flexlab import LabParams
        >>> fit = Fit(LabParams(J1=4e-4), ("J1",), {"J1": 4e-4}, {"J1": 4e-6}, {}, np.array([[1.6e-11]]))
        >>> estimate = fit.combined(lambda lab: lab.J1 / lab.J2)
        >>> round(estimate.error / estimate.value, 6)
        0.01
        """
        value = float(quantity(self.lab))

        def slope(up, down, h):
            return (quantity(up) - quantity(down)) / (2 * h)

        steps = {name: 1e-6 * (abs(self.values[name]) or 1.0) for name in self.names}
        by_constant = np.array([slope(replace(self.lab, **{name: self.values[name] + h}),
                                      replace(self.lab, **{name: self.values[name] - h}), h)
                                for name, h in steps.items()])
        # per relative change of a data-sheet constant, as the sensitivities are
        by_sheet = np.array([slope(_with_datasheet(self.lab, name, 1 + 1e-6), _with_datasheet(self.lab, name, 1 - 1e-6),
                                   1e-6) for name in self.datasheet])
        noise = float(by_constant @ self.noise_covariance @ by_constant) if self.noise_covariance is not None else 0.0
        sheet = by_constant @ self.sensitivity + by_sheet
        tolerance = np.array(list(self.datasheet.values()))
        return Estimate(value, math.sqrt(abs(noise) + float(np.sum((sheet * tolerance) ** 2))), math.sqrt(abs(noise)))

    def identifiable(self):
        """What the measurements fix whatever the data sheet says.

        Returns
        -------
        dict
            Each label of :data:`IDENTIFIABLE` -> its :class:`Estimate`.
        """
        return {label: self.combined(quantity) for label, quantity in IDENTIFIABLE.items()}


def _check_datasheet(datasheet, names):
    """The data-sheet tolerances as a dict, without the constants that are fitted; ValueError for unknown ones."""
    if datasheet is None or (isinstance(datasheet, dict) and not datasheet):
        return {}
    if not isinstance(datasheet, dict):
        raise ValueError(f"datasheet must be a dict of constant -> relative standard uncertainty (keys from "
                         f"{sorted(DATASHEET_TOLERANCE)}), or None to take the data sheet as exact; got "
                         f"{type(datasheet).__name__}")
    unknown = sorted(set(datasheet) - set(DATASHEET_TOLERANCE))
    if unknown:
        raise ValueError(f"datasheet may hold {', '.join(sorted(DATASHEET_TOLERANCE))} (Kt moves Ku with it), "
                         f"got {', '.join(map(str, unknown))}")
    for key, share in datasheet.items():
        if isinstance(share, bool) or not isinstance(share, numbers.Real) or not 0 <= share < 1:
            raise ValueError(f"datasheet[{key!r}] must be a relative uncertainty between 0 and 1, got {share!r}")
    return {key: float(share) for key, share in datasheet.items() if key not in names and share > 0}


def _with_datasheet(lab, name, factor):
    """``lab`` with one data-sheet constant times ``factor`` (Kt with Ku: one constant of the motor in SI units)."""
    changed = {name: getattr(lab, name) * factor}
    if name == "Kt":
        changed["Ku"] = lab.Ku * factor
    return replace(lab, **changed)


def _with_sheet_covariance(noise, sensitivity, datasheet):
    """The covariance of estimates with the data sheet's tolerances added to the noise's ``noise``."""
    tolerance = np.array(list(datasheet.values()))
    return noise + (sensitivity * tolerance**2) @ sensitivity.T if tolerance.size else noise


def starting_point():
    """Where a fit starts: the manual's nominal constants, guesses for what it lacks, the rig's motor data.

    J1 = J2 = J, f, Kv1 = Kv2 = Kv and T1 from :class:`flexlab.ShaftParams`; the spring's damping
    5e-5 N m s/rad, Coulomb friction 1e-3 N m and stiction 2e-3 N m (guesses the nominal model does
    not have); R, L, Kt, Ku, the sample time and the limits from :class:`flexlab.LabParams`.
    """
    from .params import LabParams, ShaftParams

    nominal = ShaftParams()
    return replace(LabParams(), J1=nominal.J, J2=nominal.J, f=nominal.f, Kv1=nominal.Kv, Kv2=nominal.Kv,
                   T1=nominal.T1, d=5e-5, Mc=1e-3, Ms=2e-3)


def _check_names(names):
    from .params import LabParams

    names = tuple(names)
    unknown = [n for n in names if n not in LabParams.__dataclass_fields__]
    if unknown or not names:
        raise ValueError(f"names must be fields of LabParams, got {unknown or 'none'}")
    return names


_BOUNDS = (1e-3, 1e3)  # each constant between a thousandth and a thousand times its start


def _solve(residual, names, start, smooth=False, tolerance=1e-8):
    """least_squares on the constants scaled by their starting values (so every unknown is about 1).

    Returns the solution, the constants and the residual's Jacobian at them (in the scaled unknowns).

    ``smooth``: the residual is a smooth function of the constants, so its Jacobian for the rank check is taken
    by central differences (a forward difference's own error would hide a direction the data cannot see).

    Raises
    ------
    FitError
        If a constant ends at its bound (a wrong minimum, or a constant the data push out of reach), or the
        data cannot tell some constants apart (a rank-deficient Jacobian, found by its singular values).
    """
    from scipy.optimize import least_squares

    solution = least_squares(residual, np.ones(len(names)), x_scale="jac", bounds=_BOUNDS, diff_step=1e-3,
                             xtol=tolerance, ftol=tolerance)
    pinned = [n for n, x in zip(names, solution.x) if not _BOUNDS[0] * 1.001 < x < _BOUNDS[1] / 1.001]
    if pinned:
        raise FitError(f"the fit ended with {', '.join(pinned)} at the edge of its range (a thousandth or a "
                       "thousand times its start): a wrong minimum, or data that do not hold it; start nearer "
                       "(lab=...) or check the data")
    if smooth:  # a smooth residual (no friction events): central differences, exact enough to see a null direction
        h = 1e-5
        steps = h * np.eye(len(names))
        jac = np.column_stack([(residual(solution.x + s) - residual(solution.x - s)) / (2 * h) for s in steps])
    else:
        jac = solution.jac
    _check_rank(jac, names)
    return solution, solution.x * start, jac


def _check_rank(jac, names):
    """FitError naming the constants the data cannot tell apart, if the Jacobian is rank deficient."""
    _, singular, directions = np.linalg.svd(jac, full_matrices=False)
    weak = singular < RANK_TOLERANCE * singular[0] if singular.size and singular[0] > 0 else np.ones(len(names), bool)
    if np.any(weak):
        direction = directions[int(np.flatnonzero(weak)[0])]
        involved = [n for n, share in zip(names, direction) if abs(share) > 0.1]
        if len(involved) == 1:
            raise FitError(f"the data do not determine {involved[0]} (it does not change the measurements there): "
                           "keep it at its known value, or check that the data are what the fit expects")
        raise FitError(f"the data cannot tell {' and '.join(involved)} apart (they change the measurements only "
                       "together): fit fewer constants, or keep one of them at its known value")


def fit_frequency_response(response, lab=None, names=FREQUENCY_FIT, tolerance=None, datasheet=DATASHEET_TOLERANCE):
    """Fit the rig's constants to a measured frequency response (weighted least squares on the complex response).

    Parameters
    ----------
    response : FrequencyResponse
        From :func:`flexlab.measure_frequency_response` on the rig (u to y).
    lab : LabParams, optional
        The starting point and the constants that are not fitted; default :func:`starting_point`.
    names : sequence of str
        The constants to fit (fields of :class:`flexlab.LabParams`).
    tolerance : float, optional
        Relative uncertainty of every point besides its measured spread; default the sweep's
        settling tolerance (``response.metadata["settle_tolerance"]``, else 1e-3): what an
        adaptive sweep may leave of the transient.
    datasheet : dict or None
        The data-sheet constants' relative standard uncertainties (keys of
        :data:`flexlab.params.DATASHEET_TOLERANCE`), carried into the intervals; None: taken as exact.

    Returns
    -------
    Fit

    Raises
    ------
    ValueError
        For a response from z, fewer points than constants, an unknown constant's name, or bad tolerances.
    FitError
        For data that cannot be fitted, or a fit that cannot be trusted (the reason named).
    """
    if getattr(response, "input", "u") != "u":
        raise ValueError("response must be measured from the voltage u (measure_frequency_response)")
    names = _check_names(names)
    sheet = _check_datasheet(datasheet, names)
    omega = np.asarray(response.omega, dtype=float)
    measured = np.asarray(response.response, dtype=complex)
    _check_sweep(omega, measured, len(names))
    lab = start_from_response(response) if lab is None else lab
    _check_sample_time(response, lab)
    start = np.array([float(getattr(lab, n)) for n in names])
    _check_point_noise(response, omega)
    sigma = point_uncertainty(response, tolerance)

    def residual(scale, base=lab):
        candidate = replace(base, **dict(zip(names, scale * start)))
        error = (measured_response(candidate, omega) - measured) / sigma
        return np.concatenate([error.real, error.imag])

    solution, values, jac = _solve(residual, names, start, smooth=True)
    dof = max(1, solution.fun.size - len(names))
    rms = math.sqrt(2 * solution.cost / dof)
    if rms > MISFIT:
        raise FitError(f"the model does not fit the response: its weighted residual is {rms:.3g} times the points' "
                       "uncertainty (about 1 or less when it fits). Is it a sweep of this rig from u, its frequencies "
                       "in rad/s and in their order? Else the fit found a wrong minimum: start nearer (lab=...)")
    from scipy.stats import chi2

    notes = []
    silent = _zero_noise_points(response)
    if silent.size:
        notes.append(f"response point{'s' if silent.size > 1 else ''} "
                     f"{', '.join(f'{k + 1} (omega = {omega[k]:g} rad/s)' for k in silent[:5])}"
                     f"{' and more' if silent.size > 5 else ''} measured no noise where the others did: weighted as "
                     "the least noisy of those, not as exact")
    bound = math.sqrt(chi2.ppf(0.999, dof) / dof)  # what a model that fits stays below, 999 times in 1000
    if _noise_read_off_the_spectrum(response, tolerance):
        bound *= SPECTRUM_NOISE_FACTOR  # that noise is itself only right to within this factor
    if rms > bound:
        notes.append(f"the residual is {rms:.2g} times the points' uncertainty, above the {bound:.2g} a model that "
                     "fits stays below: the model does not explain the sweep within its noise (a transient left by "
                     "a short fixed wait, or a rig the model does not describe); the intervals are widened by it")
    # the points' uncertainty sets the intervals; a residual above its bound widens them (the model misses), one
    # below it is the noise's chance and leaves them
    noise = np.linalg.inv(jac.T @ jac) * (rms**2 if rms > bound else 1.0) * np.outer(start, start)
    if tolerance is None:  # (a tolerance added to every point makes its weights no longer purely estimated)
        fewer = np.sqrt(_few_points_correction(jac, _weight_bias(response)))
        noise = noise * np.outer(fewer, fewer)
    # d estimates / d ln(sheet constant) = -(J'J)^-1 J' dr/d ln(constant), the latter by central differences
    h = 1e-4
    moved = [(residual(solution.x, _with_datasheet(lab, n, 1 + h)) - residual(solution.x, _with_datasheet(lab, n, 1 - h)))
             / (2 * h) for n in sheet]
    sensitivity = (-np.linalg.solve(jac.T @ jac, jac.T @ np.column_stack(moved)) * start[:, None] if moved
                   else np.zeros((len(names), 0)))
    fitted = replace(lab, **dict(zip(names, values)))
    notes += _fixed_wait_note(response, fitted, sigma / np.abs(measured))
    return _fit(fitted, names, values, {"frequency": rms}, noise, notes, sheet, sensitivity)


def _noise_read_off_the_spectrum(response, tolerance):
    """Whether every point of a sweep counts with the noise it read off its spectrum beside the excitation (the
    lab's procedure: no steady windows, no multisine, no tolerance added)."""
    metadata = getattr(response, "metadata", None) or {}
    return (tolerance is None and _has_point_noise(response) and not _steady_windows(response)
            and metadata.get("experiment") != "multisine")


def _fixed_wait_note(response, fitted, relative_noise):
    """A note where a sweep's fixed wait (``settle_time``) leaves more of each frequency's transient than its
    points' noise: the fitted model's slowest mode decays as exp(-t / tau), which no residual of a single window
    per frequency can show (the transient moves the point it is measured in)."""
    wait = (getattr(response, "metadata", None) or {}).get("settle_time")
    if isinstance(wait, bool) or not isinstance(wait, (int, float)) or not math.isfinite(wait):
        return []
    from .plant import VirtualLab

    tau = float(np.max(-1 / np.linalg.eigvals(VirtualLab(fitted).linear_dynamics()[0]).real))
    left, noise = math.exp(-wait / tau), float(np.median(relative_noise))
    if left <= noise:
        return []
    return [f"the sweep waited a fixed {wait:g} s at each frequency: the rig's slowest mode (tau = {tau:.2g} s, the "
            f"fitted model's) leaves about {100 * left:.2g} % of each change's transient, more than the points' noise "
            f"({100 * noise:.2g} %), so the points carry it and the intervals do not hold; measure with the adaptive "
            "wait (settle_time=None, the default)"]


def _fit(lab, names, values, rms, noise, notes, sheet, sensitivity):
    """A Fit from its noise covariance and its sensitivity to the data sheet."""
    covariance = _with_sheet_covariance(noise, sensitivity, sheet)
    return Fit(lab, tuple(names), dict(zip(names, values)), dict(zip(names, np.sqrt(np.abs(np.diag(covariance))))),
               rms, covariance, list(notes), dict(zip(names, np.sqrt(np.abs(np.diag(noise))))), noise, dict(sheet),
               sensitivity)


def _check_sweep(omega, measured, count):
    """FitError naming what makes a sweep unfit for ``count`` constants: a bad point, too few distinct frequencies."""
    for k, (w, h) in enumerate(zip(omega, measured)):
        if not (math.isfinite(w) and w > 0 and np.isfinite(h) and h != 0):
            raise FitError(f"response point {k + 1} (omega = {w:g} rad/s) is {h}: every point must be a finite, "
                           "non-zero response at a positive frequency (measure it again, or leave it out)")
    distinct = np.unique(np.round(omega, 9)).size
    if 2 * distinct <= count:
        raise FitError(f"response has {distinct} distinct frequencies ({omega.size} points): too few for {count} "
                       "constants (each frequency tells two numbers, a magnitude and a phase)")


def _check_point_noise(response, omega):
    """FitError naming a point whose noise or spread (the fit's weights) is not a finite number >= 0."""
    for attribute in ("noise", "spread"):
        values = getattr(response, attribute, None)
        if values is None or np.size(values) != omega.size:
            continue
        for k, value in enumerate(np.asarray(values, dtype=float).reshape(-1)):
            if not (math.isfinite(value) and value >= 0):
                raise FitError(f"response point {k + 1} (omega = {omega[k]:g} rad/s) has the {attribute} {value}: a "
                               f"fit weights each point by it, which must be a finite number >= 0 (measure it again, "
                               "or leave it out)")


def _check_sample_time(response, lab):
    """FitError if the sweep says it was sampled otherwise than the constants it is fitted with."""
    Ts = (getattr(response, "metadata", None) or {}).get("Ts")
    if isinstance(Ts, (int, float)) and not isinstance(Ts, bool) and not math.isclose(Ts, lab.Ts, rel_tol=1e-9):
        raise FitError(f"response was measured at Ts = {Ts * 1e3:g} ms (its metadata), the constants it is fitted "
                       f"with have Ts = {lab.Ts * 1e3:g} ms: fit it with lab=replace(starting_point(), Ts={Ts:g})")


def point_uncertainty(response, tolerance=None):
    """The standard deviation of each point's real and imaginary part, the weights of a fit.

    The measurement's own noise (:attr:`flexlab.FrequencyResponse.noise`, read off the output's spectrum beside
    the excitation) where it was measured, and for a sweep a share of its windows' spread (what its transient
    left); for a sweep with steady windows their scatter, enlarged by ``sqrt(nu / (nu - 2))`` for the
    ``nu = 2 (R - 1)`` degrees of freedom of ``R`` windows (the inverse of an estimated variance is on average that
    much too large); ``tolerance`` (relative) added if given; a response without it (made by hand, or of an older
    sweep) counts with its spread and the sweep's settling tolerance.

    Parameters
    ----------
    response : FrequencyResponse
    tolerance : float, optional
        Relative uncertainty added to every point.

    Returns
    -------
    numpy.ndarray
        rad/s per V, one per point.
    """
    measured = np.asarray(response.response, dtype=complex)
    noise, spread = getattr(response, "noise", None), getattr(response, "spread", None)
    spread = np.zeros(measured.size) if spread is None else np.asarray(spread, dtype=float)
    if _has_point_noise(response):
        # a complex noise of variance s² is s²/2 in each part; what the transient left, a quarter of the last
        # windows' spread (the extrapolation takes most of it away: calibrated over seeded rigs, see the tests).
        # A multisine leaves no transient in its measured periods: their spread is the noise, counted already;
        # so do a sweep's steady windows, whose scatter is itself an estimate (below)
        metadata = getattr(response, "metadata", None) or {}
        multisine = metadata.get("experiment") == "multisine"
        transient = 0.0 if multisine or _steady_windows(response) else TRANSIENT_SHARE
        relative = np.hypot(_without_zero_noise(noise) / math.sqrt(2), transient * spread)
        # the weight, the inverse of a variance estimated from the windows, is on average too large by
        # _weight_bias, which would make the fit's intervals too narrow by its root: the weights take it out
        relative = relative * math.sqrt(_weight_bias(response))
        if tolerance is not None:
            relative = np.hypot(relative, tolerance)
    else:
        if tolerance is None:
            tolerance = float((getattr(response, "metadata", None) or {}).get("settle_tolerance", 1e-3))
        relative = np.hypot(spread, tolerance)
    return np.maximum(relative, 1e-9) * np.abs(measured)  # a noise-free simulation: round-off


def _zero_noise_points(response):
    """The indices of the points whose measured noise is 0 where others' is not (a quiet rig's steady windows that
    came out bit for bit alike): a fit would weight them as exact, a billion times the others."""
    noise = np.asarray(getattr(response, "noise", None) if _has_point_noise(response) else [], dtype=float)
    return np.flatnonzero(noise == 0) if np.any(noise > 0) else np.array([], dtype=int)


def _without_zero_noise(noise):
    """The points' noise with a 0 among measured ones taken as the least of those (:func:`_zero_noise_points`)."""
    noise = np.asarray(noise, dtype=float)
    if np.any(noise > 0):
        noise = np.where(noise == 0, noise[noise > 0].min(), noise)
    return noise


def _has_point_noise(response):
    """Whether the response holds a measured noise for each of its points (:attr:`FrequencyResponse.noise`)."""
    noise = getattr(response, "noise", None)
    return noise is not None and np.size(noise) == np.size(response.response)


def _steady_windows(response):
    """The steady windows a sweep's metadata name (0: none, or not a count)."""
    steady = (getattr(response, "metadata", None) or {}).get("steady_windows", 0)
    return steady if isinstance(steady, int) else 0


def _weight_bias(response):
    """How much too large, on average, the inverse of each point's estimated noise variance is: ``nu / (nu - 2)``
    for a sweep's ``R >= 3`` steady windows (their scatter has ``nu = 2 (R - 1)`` real degrees of freedom), else 1
    (a noise read off the spectrum, or none)."""
    steady = _steady_windows(response)
    if steady < 3 or not _has_point_noise(response):
        return 1.0
    nu = 2 * (steady - 1)
    return nu / (nu - 2)


def _few_points_correction(jac, bias):
    """Per constant, the factor on the variance of a fit whose weights were divided by ``bias``
    (:func:`_weight_bias`): 1 where many points tell the constant, ``1 / bias`` where one point does.

    The weights' correction is right on average over many points, where the errors of their estimated variances
    average out; a constant told by one point is that point's value, whose own estimated variance is unbiased
    for it, so the correction only widens its interval (by ``sqrt(bias)``: 1.22 for four windows). In between,
    by the effective number of points that carry the constant, ``n = 1 / sum(p_i^2)``, where ``p_i`` is point
    i's share of the estimate's variance (its rows of ``(J'J)^-1 J'``, real and imaginary part together):
    ``(1 + (bias - 1) (1 - 1 / n)) / bias``. ``jac``: the weighted residual's Jacobian, the real parts' rows
    above the imaginary parts'.
    """
    if bias == 1.0:
        return np.ones(jac.shape[1])
    gain = np.linalg.solve(jac.T @ jac, jac.T) ** 2
    half = gain.shape[1] // 2
    per_point = gain[:, :half] + gain[:, half:]
    shares = per_point / per_point.sum(axis=1, keepdims=True)
    effective = 1 / np.sum(shares**2, axis=1)
    return (1 + (bias - 1) * (1 - 1 / effective)) / bias


def start_from_response(response):
    """Where a fit of ``response`` starts: :func:`starting_point`, its spring and inertias read off the response.

    The antiresonance and the resonance of the measured magnitude give ``f / J2 = w_ar²`` and
    ``f (1/J1 + 1/J2) = w_r²``; with the total inertia of the nominal model that fixes J1, J2 and f, so that a
    rig far from the nominal one (a stiffer shaft, heavier flywheels) does not start the fit in another valley.
    Where the response shows no notch and peak, the starting point as it is.
    """
    start = starting_point()
    try:
        w_ar, w_r = response.antiresonance(), response.resonance()
    except (AttributeError, ValueError, np.linalg.LinAlgError):
        return start
    if not (0 < w_ar < w_r and math.isfinite(w_r)):
        return start
    total = start.J1 + start.J2
    # f/J2 = w_ar², f/J1 = w_r² - w_ar²: J1/J2 = w_ar² / (w_r² - w_ar²)
    ratio = w_ar**2 / (w_r**2 - w_ar**2)
    J2 = total / (1 + ratio)
    J1 = total - J2
    return replace(start, J1=J1, J2=J2, f=J2 * w_ar**2)


def _newey_west(jac, residual, lags):
    """The HAC covariance of least-squares estimates from autocorrelated residuals (Bartlett weights)."""
    scores = jac * residual[:, None]
    middle = scores.T @ scores
    for lag in range(1, min(lags, residual.size - 1) + 1):
        shifted = scores[lag:].T @ scores[:-lag]
        middle += (1 - lag / (lags + 1)) * (shifted + shifted.T)
    bread = np.linalg.inv(jac.T @ jac)
    return bread @ middle @ bread


def fit_step_responses(recordings, lab, names=STEP_FIT, every=20, correlation_time=4.0, given=None,
                       datasheet=DATASHEET_TOLERANCE):
    """Fit constants to open-loop recordings by output error: the rig's equations simulated on their inputs.

    Parameters
    ----------
    recordings : sequence of Recording
        Open-loop runs from rest (task 9's input and load steps).
    lab : LabParams
        The other constants (from :func:`fit_frequency_response`) and the starting point. A fitted
        Mc above ``lab.Ms`` lifts Ms with it (stiction is never below Coulomb friction).
    names : sequence of str
        The constants to fit; default Coulomb friction.
    every : int
        Compare every ``every``-th sample (the speed filter makes neighbours alike).
    correlation_time : float
        s, how far apart residuals may still be correlated (the Newey-West lags).
    given : Fit, optional
        An earlier fit whose constants are held here: their uncertainty is carried into these
        intervals (through the recordings' sensitivity to them), as a fit in turn must.
    datasheet : dict or None
        As in :func:`fit_frequency_response` (``given``'s own, if given).

    Returns
    -------
    Fit
        With ``rms["steps"]`` the RMS speed error, rad/s.
    """
    names = _check_names(names)
    sheet = _check_datasheet(given.datasheet if given is not None else datasheet, names)
    recordings = list(recordings)
    if not recordings:
        raise ValueError("recordings must hold at least one recording")
    for k, recording in enumerate(recordings):
        _check_recording(k, recording, lab)
    every = int(every)
    start = np.array([float(getattr(lab, n)) for n in names])

    def candidate(values, base=lab):
        values = dict(values)
        if "Mc" in values and "Ms" not in values:
            values["Ms"] = max(base.Ms, values["Mc"])
        return replace(base, **values)

    def speeds_error(fitted):
        return np.concatenate([(simulated_speed(fitted, r) - r.y)[::every] for r in recordings])

    solution, values, jac = _solve(lambda scale: speeds_error(candidate(zip(names, scale * start))), names, start,
                                   tolerance=STEP_TOLERANCE)
    fitted = candidate(zip(names, values))
    jac = jac / start  # per unit of each constant
    lags = int(math.ceil(correlation_time / (every * lab.Ts)))
    noise = _newey_west(jac, solution.fun, lags)

    def response_to(moved):  # d(estimates)/d(what moved) = -(J'J)^-1 J' dr/d(it), forward differences
        columns = [(speeds_error(lab_moved) - solution.fun) / step for lab_moved, step in moved]
        return -np.linalg.solve(jac.T @ jac, jac.T @ np.column_stack(columns)) if columns else np.zeros((len(names), 0))

    fitted_values = dict(zip(names, values))
    sensitivity = response_to([(candidate(fitted_values, _with_datasheet(fitted, n, 1 + 1e-4)), 1e-4) for n in sheet])
    if given is not None and given.noise_covariance is not None:
        held = [n for n in given.names if n not in names]
        steps = [1e-4 * getattr(fitted, n) for n in held]
        to_held = response_to([(candidate({n: getattr(fitted, n) + step, **fitted_values}, fitted), step)
                               for n, step in zip(held, steps)])
        index = [given.names.index(n) for n in held]
        noise = noise + to_held @ given.noise_covariance[np.ix_(index, index)] @ to_held.T
        if sheet:  # the held constants moved with the data sheet too (the columns of the constants still given)
            columns = [list(given.datasheet).index(n) for n in sheet]
            sensitivity = sensitivity + to_held @ given.sensitivity[np.ix_(index, columns)]
    rms = math.sqrt(2 * solution.cost / solution.fun.size)
    return _fit(fitted, names, values, {"steps": rms}, noise, _step_misfit(rms, fitted, recordings, every, sheet, names),
                sheet, sensitivity)


def _noise_left(lab, recordings, every):
    """The RMS speed error the rig ``lab`` describes (its encoder, its ripple) leaves on ``recordings``' inputs where
    the model is right: the rig simulated with them, against its equations alone (:func:`simulated_speed`), every
    ``every``-th sample as the fit compares."""
    from .plant import VirtualLab

    left = [(_replayed(VirtualLab(lab, seed=NOISE_SEED), r) - simulated_speed(lab, r))[::every] for r in recordings]
    return math.sqrt(float(np.mean(np.concatenate(left) ** 2)))


#: The data sheet's constants a step recording sees beyond what the sweep fixed: a load step's torque is Kt z where a
#: drive's is Kt u / R (so R shows), and the dead zone shifts every steady speed of a drive step.
STEP_VISIBLE_DATASHEET = ("R", "dead_zone")


def _step_misfit(rms, fitted, recordings, every, sheet, names):
    """The step fit's notes on its residual against what the noise alone leaves (:data:`STEP_RESIDUAL_BOUND`).
    FitError beyond :data:`MISFIT` times the noise where the data sheet is taken as exact (``sheet`` gives no
    tolerance of :data:`STEP_VISIBLE_DATASHEET`): then only the data can be at fault. With those tolerances, the
    data sheet may be (R 5 % off leaves 9 times the noise), and it is said instead."""
    noise = _noise_left(fitted, recordings, every)
    if noise == 0:  # a rig without ripple or quantisation: nothing to weigh the residual against
        return ()
    ratio = rms / noise
    recordings_at_fault = ("they are not whole open-loop recordings of this rig, each from the start of its profile, "
                           "with the inputs that made them")
    said = (f"the steps' RMS error is {rms:.3g} rad/s, {ratio:.2g} times what the rig's encoder and ripple leave on the "
            f"same inputs ({noise:.2g} rad/s, simulated with the constants' encoder_counts = {fitted.encoder_counts} "
            f"and torque_noise = {fitted.torque_noise:g} N m)")
    uncertain = [n for n in STEP_VISIBLE_DATASHEET if sheet.get(n)]
    if ratio > MISFIT and not uncertain:
        raise FitError(f"the model does not fit the recordings: {said}. Either the constants held (from the sweep's "
                       f"fit, the data sheet as given) do not describe the rig that made them, or {recordings_at_fault}")
    if ratio > STEP_RESIDUAL_BOUND:
        cause = (f"the data sheet's {' or '.join(uncertain)} off within its tolerance (a load step's torque is Kt z, a "
                 "drive's Kt u / R: R 5 % off leaves 9 times the noise), a rig the model does not describe, or "
                 f"{recordings_at_fault}" if uncertain else "a rig the model does not describe")
        return (f"{said}, above the {STEP_RESIDUAL_BOUND:g} times a model that fits stays below: the model does not "
                f"explain the recordings within their noise ({cause}); {', '.join(names)} "
                f"{'is' if len(names) == 1 else 'are'} what fits them best",)
    return ()


def _check_recording(k, recording, lab):
    """FitError naming what makes a recording unfit for an output-error fit from rest."""
    y, u, z = (np.asarray(getattr(recording, c), dtype=float) for c in ("y", "u", "z"))
    where = f"recording {k + 1} ({recording.metadata.get('profile', 'no profile')})"
    for column, values in (("u", u), ("z", z), ("y", y)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise FitError(f"{where}: {column} is {values[bad[0]]} at sample {bad[0]} (t = {bad[0] * lab.Ts:g} s)")
    if not math.isclose(recording.Ts, lab.Ts, rel_tol=1e-9):
        raise FitError(f"{where} was sampled at Ts = {recording.Ts * 1e3:g} ms, the constants have Ts = "
                       f"{lab.Ts * 1e3:g} ms")
    if y.size and y[0] != 0.0:
        raise FitError(f"{where} does not start at rest (its first speed is {y[0]:.3g} rad/s): the fit simulates "
                       "from rest, as record_profile and run_open_loop record")


def fit_rig(response, recordings, ramp=None, lab=None, datasheet=DATASHEET_TOLERANCE, carry=True):
    """Fit the rig in turn: the frequency response, the breakaway (if a ramp is given), the step recordings.

    Parameters
    ----------
    response : FrequencyResponse
        Task 8's sweep.
    recordings : sequence of Recording
        Task 9's step recordings.
    ramp : Recording, optional
        A run of :func:`breakaway_ramp` from rest: gives Ms (else it stays at the starting guess,
        lifted to Mc if below it).
    lab : LabParams, optional
        The starting point; default :func:`starting_point`.
    datasheet : dict or None
        The data sheet's tolerances carried into the intervals (:func:`fit_frequency_response`).
    carry : bool
        Carry the uncertainty of the constants the steps take from the sweep (and the ramp) into the steps'
        intervals (default). False leaves those intervals the steps' own noise, a simulation per constant
        cheaper: for whoever needs the estimates only.

    Returns
    -------
    Fit
        All the fitted constants, with ``rms`` of both data sets.

    Examples
    --------
    >>> from flexlab import VirtualLab, measure_frequency_response, record_profile, run_open_loop, sweep_frequencies
    >>> rig = VirtualLab(seed=1)
    >>> sweep = measure_frequency_response(rig, sweep_frequencies(12), progress=False)
    >>> steps = record_profile("input_steps", rig, hold=4.0)
    >>> fit = fit_rig(sweep, [steps], ramp=run_open_loop(rig, *breakaway_ramp()))
    >>> round(float(fit.values["f"] / rig.lab.f), 2), round(float(fit.values["Mc"] / rig.lab.Mc), 2)
    (1.0, 1.0)
    """
    from scipy.linalg import block_diag

    frequency = fit_frequency_response(response, lab, datasheet=datasheet)
    held = frequency
    if ramp is not None:
        fitted = frequency.lab
        Ms, resolution = stiction_from_ramp(ramp, fitted)
        # the resolution is three times the reading's RMS error (or a bound of it, three samples where the error
        # reaches 1.5): a third of it is its standard error
        noise = block_diag(frequency.noise_covariance, (resolution / 3) ** 2)
        # Ms = Kt (u_b - dead zone - brush drop) / R: up with Kt, down with R and the dead zone, whatever the
        # inductance (the brushes' drop is taken as exact: no data sheet gives it here)
        by_sheet = [{"Kt": Ms, "R": -Ms, "dead_zone": -fitted.Kt * fitted.dead_zone / fitted.R}.get(n, 0.0)
                    for n in frequency.datasheet]
        held = _fit(replace(fitted, Ms=Ms, Mc=min(fitted.Mc, Ms)), frequency.names + ("Ms",),
                    [*frequency.values.values(), Ms], frequency.rms, noise, frequency.notes, frequency.datasheet,
                    np.vstack([frequency.sensitivity, by_sheet]))
    start = held.lab
    Mc = coulomb_from_steps(recordings, start) if lab is None else None  # a start from the data, not a guess
    if Mc is not None:
        start = replace(start, Mc=min(Mc, start.Ms)) if ramp is not None else replace(start, Mc=Mc,
                                                                                         Ms=max(start.Ms, Mc))
    steps = fit_step_responses(recordings, start, given=held) if carry else fit_step_responses(
        recordings, start, datasheet=held.datasheet or None)
    names = held.names + steps.names
    noise = block_diag(held.noise_covariance, steps.noise_covariance)  # the step fit's block holds what it took
    return _fit(steps.lab, names, [*held.values.values(), *steps.values.values()], {**frequency.rms, **steps.rms},
                noise, frequency.notes + steps.notes, held.datasheet, np.vstack([held.sensitivity, steps.sensitivity]))


def prediction_spread(fit, omega):
    """How far the response a fit predicts would scatter over repeated measurements of one rig, at ``omega``.

    The fit's constants scatter as its noise covariance says (:attr:`Fit.noise_covariance`: calibrated, issue
    31.1); to first order (the delta method) the predicted ``measured_response`` scatters with the standard
    deviation ``sqrt(j C j^H)`` at each frequency, ``j`` its derivatives by the constants. The yardstick of a
    prediction that is as good as the fit's: constants from an estimator that scatters more than this fit's lie
    further out, constants that are wrong much further.

    Parameters
    ----------
    fit : Fit
        Of (at least) the sweep's constants.
    omega : array_like
        Frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        The standard deviation of the predicted complex response at each frequency, rad/s per V.

    Examples
    --------
    >>> from flexlab import LabParams
    >>> lab = LabParams()
    >>> fit = Fit(lab, ("J1",), {"J1": lab.J1}, {"J1": 1e-3 * lab.J1}, {}, np.array([[(1e-3 * lab.J1) ** 2]]))
    >>> slope = (measured_response(replace(lab, J1=lab.J1 * (1 + 1e-6)), [8.0]) - measured_response(lab, [8.0])) / 1e-6
    >>> bool(np.isclose(prediction_spread(fit, [8.0])[0], 1e-3 * abs(slope[0]), rtol=1e-4))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    base = measured_response(fit.lab, omega)
    steps = {name: 1e-6 * (abs(fit.values[name]) or 1.0) for name in fit.names}
    jac = np.column_stack([(measured_response(replace(fit.lab, **{name: fit.values[name] + h}), omega) - base) / h
                           for name, h in steps.items()])
    covariance = np.asarray(fit.noise_covariance, dtype=float)
    variance = (np.einsum("ij,jk,ik->i", jac.real, covariance, jac.real)
                + np.einsum("ij,jk,ik->i", jac.imag, covariance, jac.imag))
    return np.sqrt(np.maximum(variance, 0.0))


def prediction_errors(model, response=None, recordings=()):
    """How far a model's predictions lie from the measurements: RMS errors by data set.

    Parameters
    ----------
    model : LabParams or ShaftParams
        Rig constants (simulated with the rig's equations and measurement chain) or the nominal
        model of tasks 1-6 (its transfer function G, and :class:`flexlab.LinearPlant`).
    response : FrequencyResponse, optional
    recordings : sequence of Recording

    Returns
    -------
    dict
        ``"frequency"``: RMS of ``|model - measured|`` over the sweep's points, rad/s per V; then
        each recording's RMS speed error, rad/s, under its profile's name (or ``"recording N"``).
    """
    from .params import LabParams, ShaftParams

    if not isinstance(model, (LabParams, ShaftParams)):
        raise TypeError(f"model must be a LabParams or a ShaftParams, got {type(model).__name__}")
    errors = {}
    if response is not None:
        omega = np.asarray(response.omega, dtype=float)
        if isinstance(model, LabParams):
            predicted = measured_response(model, omega)
        else:
            from .model import transfer_functions

            predicted = np.asarray(transfer_functions(model)[0](1j * omega), dtype=complex)
        errors["frequency"] = float(np.sqrt(np.mean(np.abs(predicted - np.asarray(response.response)) ** 2)))
    for k, recording in enumerate(recordings):
        if isinstance(model, LabParams):
            y = simulated_speed(model, recording)
        else:
            from .plant import LinearPlant

            y = _replayed(LinearPlant(model, Ts=recording.Ts), recording)
        name = recording.metadata.get("profile") or f"recording {k + 1}"
        errors[name] = float(np.sqrt(np.mean((y - recording.y) ** 2)))
    return errors
