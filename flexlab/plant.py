"""Plants: one interface for the simulator, the virtual lab rig and any real rig.

A plant has a sample time ``Ts``, ``reset() -> y`` (initial state, first
measurement) and ``step(u, z) -> y`` (hold u and z for one sample period,
return the measurement at its end). ``simulate(u, z)`` is the batch form of
``step`` over whole arrays; a plant may compute it faster, but it must give the
same samples as stepping.

Both plants here are exact in the sense of sampled-data systems: within a
sample the inputs are held (zero-order hold) and the linear dynamics are
integrated exactly. They share one engine, :class:`ModalRecursion`: the
continuous system is diagonalised, each mode advances by a scalar recursion run
by ``scipy.signal.lfilter``, and physical quantities are formed from the modes
with real arithmetic in a fixed order. Every per-sample operation is the same
whether a call covers one sample or thousands, so ``step`` and ``simulate``
agree bit for bit, and the batch path runs at compiled speed.
"""

from __future__ import annotations

import abc
import math

import numpy as np
from scipy.signal import lfilter

from .model import state_space
from .params import LabParams, ShaftParams, check_number, check_whole

__all__ = ["Plant", "ModalRecursion", "LinearPlant", "VirtualLab"]


class Plant(abc.ABC):
    """The plant interface shared by the simulator, the virtual rig and a real rig.

    Attributes
    ----------
    Ts : float
        Sample time in s.
    u_max, z_max : float
        Input limits (V, A) that experiments check their profiles against.
    name : str
        Shown in recordings' metadata.
    """

    Ts: float
    u_max: float = math.inf
    z_max: float = math.inf
    name: str = "plant"

    @abc.abstractmethod
    def reset(self):
        """Restore the initial state (at rest) for a new measurement; return its first sample y[0].

        A rig's noise goes on: a new measurement is not a replay of the last (:class:`VirtualLab` draws each its
        own ripple, as hardware would).
        """

    @abc.abstractmethod
    def step(self, u, z):
        """Hold ``u`` (V) and ``z`` (A) for one sample period; return the measurement at its end."""

    def simulate(self, u, z):
        """Apply the sequences ``u`` and ``z`` from the current state.

        Returns
        -------
        numpy.ndarray
            ``y[k]`` measured at the end of sample ``k``, as ``step`` would give.
        """
        u, z = _as_input_arrays(u, z)
        return np.array([self.step(a, b) for a, b in zip(u, z)])

    def metadata(self):
        """What a recording should note about this plant."""
        return {"plant": self.name, "Ts": self.Ts}

    def stepper(self, count):
        """A fast ``step(u, z) -> y`` for the next ``count`` samples, or None (a real rig: use :meth:`step`).

        A plant that offers one guarantees the same samples as :meth:`step`, bit for bit; a
        closed-loop runner calls it once per sample and then ``stepper.close()``, which leaves the
        plant in the state that stepping would have left it in.
        """
        return None


def _as_input_arrays(u, z):
    u = np.asarray(u, dtype=float).reshape(-1)
    z = np.asarray(z, dtype=float).reshape(-1)
    if u.shape != z.shape:
        raise ValueError(f"u and z must have the same length, got {u.size} and {z.size}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(z))):
        raise ValueError("u and z must be finite (no NaN or inf)")
    return u, z


def _check_sample(u, z):
    for name, value in (("u", u), ("z", z)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name} must be a real number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    return float(u), float(z)


class ModalRecursion:
    """Exact zero-order-hold discretisation of ``dx/dt = A x + B w`` in modal coordinates.

    Mode ``j`` obeys ``q[k+1] = λj q[k] + (Bq w[k])j`` with ``λj = exp(μj Ts)``;
    the recursion runs in ``lfilter``, whose internal state is carried between
    calls, so splitting a sequence into calls changes no bit of the result.

    Parameters
    ----------
    A : (n, n) array
        Continuous system matrix; must be diagonalisable (distinct eigenvalues).
    B : (n, m) array
        Input matrix.
    Ts : float
        Sample time.
    integral_rows : sequence of int, optional
        States whose integral over each sample is wanted (e.g. a speed, to
        advance an angle exactly); see :meth:`advance`.
    """

    def __init__(self, A, B, Ts, integral_rows=()):
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        mu, V = np.linalg.eig(A)
        if np.linalg.cond(V) > 1e10:
            raise ValueError("A is not diagonalisable to working precision")
        Vinv = np.linalg.inv(V)
        small = np.abs(mu * Ts) < 1e-12
        safe_mu = np.where(small, 1.0, mu)
        gamma = np.where(small, Ts, np.expm1(mu * Ts) / safe_mu)  # ∫0^Ts e^{μ t} dt
        eta = np.where(small, Ts**2 / 2, (gamma - Ts) / safe_mu)  # ∫0^Ts (e^{μ t} - 1)/μ dt
        self.n, self.m = B.shape
        self.Ts = Ts
        self.lam = np.exp(mu * Ts)
        self.V = V
        self.Vinv = Vinv
        self.Bq = gamma[:, None] * (Vinv @ B)  # complex (n, m)
        # physical state i = Σ_j (Vr q_r - Vi q_i): real coefficients
        self._Vr, self._Vi = V.real.copy(), V.imag.copy()
        # integral over a sample of state i: Σ_j Re(c_ij q_j[k]) + Σ_m e_im w_m[k]
        self.integral_rows = tuple(integral_rows)
        self._Cr = {i: (V[i] * gamma).real for i in self.integral_rows}
        self._Ci = {i: (V[i] * gamma).imag for i in self.integral_rows}
        self._E = {i: ((V[i] * eta) @ (Vinv @ B)).real for i in self.integral_rows}

    def initial(self, x0):
        """Filter states for the physical state ``x0``: (q, zi) per mode."""
        q = self.Vinv @ np.asarray(x0, dtype=float)
        return q, self.lam * q

    def advance(self, zi, w):
        """Advance from filter state ``zi`` under inputs ``w`` (shape (m, N)).

        Returns
        -------
        q : (n, N) complex array
            Modal states after each sample.
        zf : (n,) complex array
            Filter state to continue from.
        """
        g = np.zeros((self.n, w.shape[1]), dtype=complex)
        for k in range(self.m):  # fixed order of summation
            g += self.Bq[:, k : k + 1] * w[k]
        q = np.empty_like(g)
        zf = np.empty(self.n, dtype=complex)
        for j in range(self.n):
            q[j], zj = lfilter([1.0], [1.0, -self.lam[j]], g[j], zi=zi[j : j + 1])
            zf[j] = zj[0]
        return q, zf

    def physical(self, q):
        """All physical states from modal states ``q`` (shape (n, N)), in real arithmetic.

        The same element-wise operations in the same order for any N, so the
        result does not depend on how a sequence is split into calls.
        """
        qr, qi = q.real, q.imag
        Vr, Vi = self._Vr, self._Vi
        out = Vr[:, :1] * qr[0] - Vi[:, :1] * qi[0]
        for j in range(1, self.n):
            out = out + (Vr[:, j : j + 1] * qr[j] - Vi[:, j : j + 1] * qi[j])
        return out

    def integral(self, q_start, w, row):
        """Integral of state ``row`` over each sample, from the modal states at the samples' starts."""
        qr, qi = q_start.real, q_start.imag
        cr, ci, e = self._Cr[row], self._Ci[row], self._E[row]
        out = cr[0] * qr[0] - ci[0] * qi[0]
        for j in range(1, self.n):
            out = out + (cr[j] * qr[j] - ci[j] * qi[j])
        for k in range(self.m):
            out = out + e[k] * w[k]
        return out


class LinearPlant(Plant):
    """The simulator: the nominal linear model (eq. 1.11), discretised exactly at ``Ts``.

    Parameters
    ----------
    params : ShaftParams, optional
        Model constants; nominal by default.
    Ts : float, optional
        Sample time in s (> 0), default 1e-3.

    Examples
    --------
    >>> plant = LinearPlant()
    >>> plant.reset()
    0.0
    >>> y = plant.simulate([6.0] * 20000, [0.0] * 20000)   # 20 s at 6 V
    >>> round(float(y[-1]), 1)                              # 6 V times the DC gain 22.73
    136.4
    """

    name = "simulator"
    u_max = 24.0
    z_max = 1.0

    def __init__(self, params=None, Ts=1e-3):
        self.params = ShaftParams() if params is None else params
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams or None, got {type(self.params).__name__}")
        self.Ts = check_number("Ts", Ts, unit="s")
        self.continuous = state_space(self.params)
        self._modes = ModalRecursion(self.continuous.A, self.continuous.B, self.Ts)
        self.reset()

    def reset(self):
        self._q, self._zi = self._modes.initial(np.zeros(4))
        return 0.0

    def step(self, u, z):
        u, z = _check_sample(u, z)
        return float(self._run(np.array([[u], [z]]))[0])

    def simulate(self, u, z):
        u, z = _as_input_arrays(u, z)
        return self._run(np.vstack([u, z]))

    def _run(self, w):
        q, self._zi = self._modes.advance(self._zi, w)
        if q.shape[1]:
            self._q = q[:, -1]
        return self._modes.physical(q)[0]  # y = w_m1

    def metadata(self):
        return {"plant": self.name, "Ts": self.Ts, "J": self.params.J}

    def stepper(self, count):
        return _LinearStepper(self)


def _amplified(u, dead_zone):
    """The voltage the motor module puts out for the commands ``u``: nothing within its dead zone, and the
    command less the dead zone beyond it (the bridge's dead time eats that much of every pulse)."""
    return np.where(u > dead_zone, u - dead_zone, np.where(u < -dead_zone, u + dead_zone, 0.0))


# rig state layout: [i1, w1, w2, phi]
_I1, _W1, _W2, _PHI = range(4)
_REGIME_OF = {_W1: 0, _W2: 1, _I1: 2}  # the entry of a regime (flywheel 1, flywheel 2, current) a state's sign is


#: Seeds of the virtual rig's ripple: below 2**32 (one word of a random generator's seed).
RIPPLE_SEEDS = 2**32
_COGGING_STREAM = 0x636F67  # the third word of the seed of each measurement's resting angle
_COGGING_PASSES = 8  # passes of the batch engine's fixed point before a chunk is halved


class VirtualLab(Plant):
    """The virtual lab rig: the flexible shaft as hardware would show it.

    Departures from the nominal model (constants in :class:`LabParams`): unequal
    flywheels, spring damping, viscous plus Coulomb friction with stiction on
    both bearings, the inductance of motor 1, the motor module's dead zone (a
    command within ``dead_zone`` of zero drives nothing, one beyond it that much
    less), the supply limit on ``u`` and the
    load-current limit on ``z`` (inputs beyond them are clipped, as the motor
    module would, and counted in :attr:`clipped`), torque ripple while flywheel 1 turns (seeded), motor 1's
    cogging where the constants give it one (a torque locked to flywheel 1's angle, felt at rest too; each
    measurement rests at an angle of its own, :attr:`cogging_phase`), and the
    measurement chain of the kit: a quantised encoder angle, differenced over
    ``Ts``, then a first-order low-pass with time constant ``T1``.

    Friction is modelled per bearing in three regimes: turning forwards,
    turning backwards (Coulomb torque ``Mc`` against the motion), or stuck.
    A stuck flywheel breaks away once the torque on it exceeds ``Ms``; a turning
    one sticks when its speed reaches zero. Motor 1's brushes, where they take a
    drop (``brush_drop``), give its current three regimes alike: flowing either
    way, that much voltage less, or none while the voltage beyond the back-emf
    stays within the drop (it stops where it reaches zero). Between such events
    the rig is linear and is integrated exactly.

    Parameters
    ----------
    lab : LabParams, optional
        Rig constants; by default those of ``data/lab_params.toml``, or, where the environment names a variant
        (:data:`flexlab.params.RIG_VARIANT_ENV`: the grader sets it in each submission's kernel), that variant.
    seed : int, optional
        Seed of the torque ripple, 0 to 2**32 - 1; the same seed gives the same recordings.
    measurement : int, optional
        Which of the rig's measurements comes first. Each reset after the rig has run begins the next one, with
        a ripple of its own (independent of the others, as on hardware): a sweep, the steps and a ramp measured
        one after another are independent measurements. The metadata name it (``"measurement"``, where it is not
        the first), and ``VirtualLab(seed=seed, measurement=k)`` measures it again.

    Examples
    --------
    >>> rig = VirtualLab()
    >>> rig.reset()
    0.0
    >>> y = rig.simulate([0.1] * 3000, [0.0] * 3000)     # below the breakaway voltage
    >>> float(abs(y).max())
    0.0
    """

    name = "virtual rig"
    CHUNK = 4096  # samples simulated ahead per pass; an event discards at most this much

    def __init__(self, lab=None, seed=0, measurement=0):
        from .params import rig_constants, rig_variant_seed

        #: The variant of the kit this rig is (:meth:`LabParams.variant`), or None: the constants given, or shipped.
        self.variant = rig_variant_seed() if lab is None else None
        self.lab = rig_constants(self.variant) if lab is None else lab
        if not isinstance(self.lab, LabParams):
            raise TypeError(f"lab must be a LabParams or None, got {type(self.lab).__name__}")
        # a seed of one 32-bit word: (seed, measurement) then never makes the stream another seed alone makes
        self.seed = check_whole("seed", seed, below=RIPPLE_SEEDS)
        #: The measurement under way (its ripple's stream): the next reset after the rig ran begins another.
        self.measurement = check_whole("measurement", measurement)
        self._ran = False
        self.Ts = self.lab.Ts
        self.u_max = self.lab.u_max
        self.z_max = self.lab.z_max
        self._quantum = 2 * math.pi / self.lab.encoder_counts
        self._alpha = math.exp(-self.Ts / self.lab.T1)
        self._regimes = {}
        self.reset()

    # ------------------------------------------------------------------ model
    def _matrices(self, regime):
        """Continuous (A, B) on the free states of a regime (flywheel 1, flywheel 2, motor 1's current); inputs
        [u, z, ripple, 1]."""
        p = self.lab
        s1, s2, conducting = regime
        A = np.array([
            [-p.R / p.L, -p.Ku / p.L, 0.0, 0.0],
            [p.Kt / p.J1, -(p.d + p.Kv1) / p.J1, p.d / p.J1, -p.f / p.J1],
            [0.0, p.d / p.J2, -(p.d + p.Kv2) / p.J2, p.f / p.J2],
            [0.0, 1.0, -1.0, 0.0],
        ])
        B = np.array([
            [1 / p.L, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1 / p.J1, -p.Mc * s1 / p.J1],
            [0.0, -p.Kt / p.J2, 0.0, -p.Mc * s2 / p.J2],
            [0.0, 0.0, 0.0, 0.0],
        ])
        if p.brush_drop:  # the brushes take their drop off the voltage the current flows with
            B[_I1, 3] = -p.brush_drop * conducting / p.L
        free = ([_I1] if conducting else []) + ([_W1] if s1 else []) + ([_W2] if s2 else []) + [_PHI]
        return A[np.ix_(free, free)], B[free], free

    def _regime(self, regime):
        if regime not in self._regimes:
            A, B, free = self._matrices(regime)
            rows = [free.index(_W1)] if _W1 in free else []
            self._regimes[regime] = (ModalRecursion(A, B, self.Ts, integral_rows=rows), free)
        return self._regimes[regime]

    def _torques(self, x, w, theta):
        """Torques on each flywheel except its own friction (arrays or scalars), as a stuck flywheel feels them.

        Without the ripple: it is the commutator's as it turns (its brushes sliding from segment to segment), so a
        flywheel at rest does not feel it, and it does not shake a stuck flywheel loose before the stiction's torque.
        With the cogging at flywheel 1's angle ``theta``: it is the magnets', felt at rest too.
        """
        p = self.lab
        i1, w1, w2, phi = x
        spring = p.f * phi + p.d * (w1 - w2)
        t1 = p.Kt * i1 - spring - p.Kv1 * w1
        if p.cogging_torque:
            t1 = t1 + self._cogging(theta)
        t2 = spring - p.Kv2 * w2 - p.Kt * w[1]
        return t1, t2

    def _cogging(self, theta):
        """Motor 1's cogging torque at flywheel 1's angles ``theta`` (since the measurement began), N m."""
        p = self.lab
        return p.cogging_torque * np.sin(p.cogging_periods * theta + self.cogging_phase)

    @staticmethod
    def _full_state(modes, free, q):
        """Physical [i1, w1, w2, phi] after each sample, from modal states (stuck speeds are exactly 0)."""
        x = np.zeros((4, q.shape[1]))
        x[free] = modes.physical(q)
        return x

    def linear_dynamics(self):
        """The continuous ``(A, B)`` of ``i1, w1, w2, phi`` with both flywheels turning and the current flowing.

        Inputs ``u`` (beyond the dead zone), ``z``, the ripple torque and a constant 1 (whose column holds the
        Coulomb torques and the brushes' drop of that regime).
        """
        A, B, _ = self._matrices((1, 1, 1))
        return A, B

    def linear_model(self):
        """The rig without Coulomb friction, stiction, the dead zone, quantisation and ripple, as a state-space system.

        States ``i1, w1, w2, phi, w_m1`` (the speed low-pass taken as continuous),
        inputs ``u, z``, output ``y``: the rig's own linear dynamics, whose
        antiresonance and resonance a frequency-response measurement finds.

        Returns
        -------
        control.StateSpace
        """
        import control

        A4, B4 = self.linear_dynamics()
        T1 = self.lab.T1
        A = np.zeros((5, 5))
        A[:4, :4] = A4
        A[4, _W1], A[4, 4] = 1 / T1, -1 / T1
        B = np.zeros((5, 2))
        B[:4, :] = B4[:, :2]
        C = np.array([[0.0, 0.0, 0.0, 0.0, 1.0]])
        return control.ss(A, B, C, np.zeros((1, 2)), states=["i1", "w1", "w2", "phi", "w_m1"],
                          inputs=["u", "z"], outputs=["y"], name="virtual_rig_linear")

    # ------------------------------------------------------------------ interface
    def reset(self):
        if self._ran:  # a new measurement, with a ripple of its own
            self.measurement += 1
        self._ran = False
        # the first measurement's stream is the seed's own, as before measurements were told apart
        self._rng = np.random.default_rng(self.seed if self.measurement == 0 else [self.seed, self.measurement])
        #: The phase of the cogging torque this measurement began at (the angle the rig happened to rest at), rad:
        #: drawn from a stream of its own, so that a rig without cogging keeps its recordings.
        self.cogging_phase = (float(np.random.default_rng([self.seed, self.measurement, _COGGING_STREAM])
                                    .uniform(0.0, 2 * math.pi)) if self.lab.cogging_torque else 0.0)
        self._state = np.zeros(4)  # physical state at the current sample
        # at rest: both flywheels stuck, and motor 1's current off where the brushes need a voltage to conduct
        self._set_regime((0, 0, 0 if self.lab.brush_drop else 1), self._state)
        self._theta = 0.0  # angle of flywheel 1, rad
        self._count = 0.0  # encoder count at the last sample
        self._y = 0.0  # filtered speed measurement
        self._lp_zi = np.array([self._alpha * 0.0])
        self.clipped = {"u": 0, "z": 0}
        return 0.0

    def _set_regime(self, regime, x):
        self.regime = regime
        modes, free = self._regime(regime)
        self._q, self._zi = modes.initial(np.asarray(x)[free])

    def step(self, u, z):
        u, z = _check_sample(u, z)
        return float(self._run(np.array([u]), np.array([z]))[0])

    def simulate(self, u, z):
        u, z = _as_input_arrays(u, z)
        return self._run(u, z)

    def metadata(self):
        variant = {} if self.variant is None else {"variant": self.variant}  # said only of a variant
        measurement = {"measurement": self.measurement} if self.measurement else {}  # the first: the seed alone
        return {"plant": self.name, "Ts": self.Ts, "seed": self.seed, **measurement, **variant,
                "clipped_u": self.clipped["u"], "clipped_z": self.clipped["z"]}

    def stepper(self, count):
        return _RigStepper(self, count)

    # ------------------------------------------------------------------ engine
    def _run(self, u, z, noise=None):
        p = self.lab
        n = u.size
        self._ran = self._ran or n > 0
        self.clipped["u"] += int(np.count_nonzero(np.abs(u) > p.u_max))
        self.clipped["z"] += int(np.count_nonzero(np.abs(z) > p.z_max))
        w_all = np.vstack([
            _amplified(np.clip(u, -p.u_max, p.u_max), p.dead_zone),
            np.clip(z, -p.z_max, p.z_max),
            (self._rng.standard_normal(n) if noise is None else noise) * p.torque_noise,
            np.ones(n),
        ])
        theta_inc = np.zeros(n)
        theta = self._theta  # flywheel 1's angle at the start of sample pos (the cogging's)
        span = self.CHUNK
        pos = 0
        while pos < n:
            self._decide(w_all[:, pos], theta)
            modes, free = self._regime(self.regime)
            end = min(n, pos + span)
            if p.cogging_torque and _W1 in free:
                w, q, zf, span = self._cogged(modes, free, w_all[:, pos:end].copy(), theta)
                end = pos + w.shape[1]
            else:
                w = w_all[:, pos:end]
                q, zf = modes.advance(self._zi, w)
            x = self._full_state(modes, free, q)  # after each sample
            # first event: a turning flywheel whose speed reached zero, or a stuck one that breaks away
            event = end - pos  # number of samples accepted
            crossing = None
            for state, sign in self._crossings():
                hits = np.flatnonzero(sign * x[state] <= 0.0)
                if hits.size and hits[0] + 1 <= event:
                    event, crossing = hits[0] + 1, True
            stuck = [k for k, s in enumerate(self.regime[:2]) if s == 0]
            if stuck and end - pos > 1:
                # the breakaway test of sample pos+k+1 uses its own inputs
                t = self._torques(x[:, :-1], w_all[:, pos + 1 : end], theta)  # (a stuck flywheel 1: theta holds)
                for k in stuck:
                    hits = np.flatnonzero(np.abs(t[k]) > p.Ms)
                    if hits.size and hits[0] + 1 < event:
                        event, crossing = hits[0] + 1, False
            if self.regime[2] == 0 and end - pos > 1:  # the current starts once the drive beyond the back-emf
                # exceeds the brushes' drop (sample pos+k+1's drive, from its own input and the speed before it)
                hits = np.flatnonzero(np.abs(w_all[0, pos + 1 : end] - p.Ku * x[_W1, :-1]) > p.brush_drop)
                if hits.size and hits[0] + 1 < event:
                    event, crossing = hits[0] + 1, False
            # accept samples pos .. pos+event-1
            q_start = np.concatenate([self._q[:, None], q[:, : event - 1]], axis=1)
            if _W1 in free:
                theta_inc[pos : pos + event] = modes.integral(q_start, w[:, :event], free.index(_W1))
                if p.cogging_torque:  # the same sums, in the same order, as the encoder's (_measure)
                    theta = float(np.cumsum(np.concatenate([[theta], theta_inc[pos : pos + event]]))[-1])
            self._q = q[:, event - 1]
            state = x[:, event - 1].copy()
            if event == end - pos and crossing is None:
                self._zi = zf
                self._state = state
            else:
                if crossing:  # what reached zero within the last sample stops there
                    regime = list(self.regime)
                    for target, sign in self._crossings():
                        if sign * state[target] <= 0.0:
                            state[target], regime[_REGIME_OF[target]] = 0.0, 0
                    self.regime = tuple(regime)
                self._state = state
                self._set_regime(self.regime, state)
            pos += event
        return self._measure(theta_inc)

    def _cogged(self, modes, free, w, theta):
        """Advance a chunk in which flywheel 1 turns under its cogging torque, held over each sample at the angle
        the sample begins at: ``(w, q, zf, span)``, the inputs with that torque, the modal states, the filter state,
        and the length of chunk to try next.

        The angles are a fixed point: the chunk is advanced with the angles of the last pass, until a pass gives
        back the very angles it was advanced with, bit for bit (the samples are then those of stepping). Each
        sample's angle depends only on the samples before it, so each pass fixes one more at least, and most
        chunks settle in a few; one that has not in :data:`_COGGING_PASSES` is halved (one sample is exact at once).
        """
        row = free.index(_W1)
        ripple = w[2].copy()
        starts = theta + float(self._state[_W1]) * self.Ts * np.arange(w.shape[1])  # the first guess: the speed held
        while True:
            count = w.shape[1]
            for passes in range(1, _COGGING_PASSES + 1):
                w[2] = ripple[:count] + self._cogging(starts)
                q, zf = modes.advance(self._zi, w)
                q_start = np.concatenate([self._q[:, None], q[:, :-1]], axis=1)
                angles = np.cumsum(np.concatenate([[theta], modes.integral(q_start, w, row)[:-1]]))
                if count == 1 or np.array_equal(angles, starts):  # (one sample's angle is its start's, exactly)
                    quick = passes <= _COGGING_PASSES // 2
                    return w, q, zf, (min(self.CHUNK, 2 * count) if quick else count)
                starts = angles
            w, starts = w[:, : count // 2], starts[: count // 2]  # the last pass's angles: the next first guess

    def _crossings(self):
        """(state, sign) of what stops where it reaches zero: a turning flywheel's speed, and motor 1's current
        where the brushes take a drop (without one the current flows both ways, with no event)."""
        s1, s2, conducting = self.regime
        return [(state, sign) for state, sign in ((_W1, s1), (_W2, s2), (_I1, conducting if self.lab.brush_drop else 0))
                if sign]

    def _decide(self, w, theta):
        """Regime for the coming sample: stuck flywheels break away if the torque exceeds Ms (with flywheel 1's
        cogging at its angle ``theta``); motor 1's current starts to flow once the voltage beyond the back-emf
        exceeds the brushes' drop."""
        regime = list(self.regime)
        t = self._torques(self._state, w, theta)
        changed = False
        for k in (0, 1):
            if regime[k] == 0 and abs(t[k]) > self.lab.Ms:
                regime[k] = 1 if t[k] > 0 else -1
                changed = True
        if regime[2] == 0:
            drive = w[0] - self.lab.Ku * self._state[_W1]
            if abs(drive) > self.lab.brush_drop:
                regime[2] = 1 if drive > 0 else -1
                changed = True
        if changed:
            self._set_regime(tuple(regime), self._state)

    def _measure(self, theta_inc):
        """Encoder, differencing and low-pass for the samples just simulated."""
        theta = np.cumsum(np.concatenate([[self._theta], theta_inc]))[1:]
        self._theta = float(theta[-1])
        counts = np.floor(theta / self._quantum)
        speed = np.diff(np.concatenate([[self._count], counts])) * (self._quantum / self.Ts)
        self._count = float(counts[-1])
        y, self._lp_zi = lfilter([1.0 - self._alpha], [1.0, -self._alpha], speed, zi=self._lp_zi)
        self._y = float(y[-1])
        return y


# ---------------------------------------------------------------------------- scalar stepping
#
# The same arithmetic as one sample of the batch engine, on Python floats and complex numbers: every
# product and sum is the one numpy and lfilter form, in the same order (lfilter's first-order section is
# q = zi + g, zi' = lam q), so the samples equal those of stepping, bit for bit, at a fraction of numpy's
# per-call cost. Two exact shortcuts: a real mode (real eigenvalue, real eigenvector) keeps only its real
# part, whose arithmetic never involves the imaginary one; the second mode of a pair that is the exact
# conjugate of the first is its conjugate (IEEE arithmetic is symmetric under conjugation), and its terms
# in every sum equal the first's. Events that change the rig's friction regime go to the batch engine.

class _Plan:
    """The modes of a ModalRecursion, sorted into real modes, conjugate pairs and general complex modes."""

    def __init__(self, modes, zi, q, rows, integral_row=None):
        lam, Bq, Vr, Vi = modes.lam, modes.Bq, modes._Vr, modes._Vi
        n = lam.size
        cr = modes._Cr[integral_row] if integral_row is not None else np.zeros(n)
        ci = modes._Ci[integral_row] if integral_row is not None else np.zeros(n)
        self.kinds = []
        j = 0
        while j < n:
            real = lam[j].imag == 0 and not np.any(Vi[:, j]) and ci[j] == 0
            pair = (j + 1 < n and lam[j + 1] == np.conj(lam[j]) and np.array_equal(Bq[j + 1], np.conj(Bq[j]))
                    and np.array_equal(Vr[:, j + 1], Vr[:, j]) and np.array_equal(Vi[:, j + 1], -Vi[:, j])
                    and cr[j + 1] == cr[j] and ci[j + 1] == -ci[j] and zi[j + 1] == np.conj(zi[j])
                    and q[j + 1] == np.conj(q[j]))
            if real:
                self.kinds.append(("real", j))
                j += 1
            elif pair:
                self.kinds.append(("pair", j))
                j += 2
            else:
                self.kinds.append(("complex", j))
                j += 1
        self.lam = [complex(v) if kind != "real" else float(v.real) for (kind, _), v in
                    zip(self.kinds, [lam[j] for _, j in self.kinds])]
        self.b = [[complex(v) if kind != "real" else float(v.real) for v in Bq[j]] for kind, j in self.kinds]
        # per output row: its coefficients for each entry (real modes only need Vr)
        self.rows = [[(float(Vr[i, j]), float(Vi[i, j])) for _, j in self.kinds] for i in rows]
        self.integral = [(float(cr[j]), float(ci[j])) for _, j in self.kinds]
        self.e = modes._E[integral_row].tolist() if integral_row is not None else None
        self.zi = [complex(zi[j]) if kind != "real" else float(zi[j].real) for kind, j in self.kinds]
        self.q = [complex(q[j]) if kind != "real" else float(q[j].real) for kind, j in self.kinds]
        self.double = [kind == "pair" for kind, _ in self.kinds]
        self.complex = [kind != "real" for kind, _ in self.kinds]
        self.n = n

    def full(self, values, previous):
        """The full modal vector (numpy) of the entries in ``values`` (real modes keep ``previous``'s imaginary part)."""
        out = np.array(previous, dtype=complex)
        for (kind, j), v in zip(self.kinds, values):
            if kind == "real":
                out[j] = complex(v, out[j].imag)
            else:
                out[j] = v
                if kind == "pair":
                    out[j + 1] = v.conjugate()
        return out


def _compile(plan, inputs, integral=False, layout=None):
    """Straight-line code for one sample of ``plan``: ``core(*inputs, zi, start) -> (q, zi, outputs, increment)``.

    The same products and sums as the batch engine, in its order (see the comment above); written
    out per mode so that one sample costs a few microseconds. ``start`` are the modal states at the
    sample's start (for the integral of the speed over it). ``layout``: where each output row goes in a
    list of ``len(layout)`` values (``None`` for those that stay 0.0).
    """
    names = {}

    def const(value):
        key = f"c{len(names)}"
        names[key] = value
        return key

    lines = [f"def core({', '.join(inputs)}, zi, start):"]
    for j, kind in enumerate(plan.complex):
        zero = "0j" if kind else "0.0"
        g = zero
        for k, w in enumerate(inputs):
            g = f"({g} + {const(plan.b[j][k])} * {w})"
        lines.append(f"    q{j} = zi[{j}] + {g}")
    outputs = []
    for i, row in enumerate(plan.rows):
        if layout is not None and i not in layout:
            continue  # a state no sample needs (it is formed from q when it is)
        value = None
        for j, ((vr, vi), kind, twice) in enumerate(zip(row, plan.complex, plan.double)):
            term = f"({const(vr)} * q{j}.real - {const(vi)} * q{j}.imag)" if kind else f"{const(vr)} * q{j}"
            lines.append(f"    t = {term}")
            lines.append("    o = t" if value is None else "    o = o + t")
            value = "o"
            if twice:
                lines.append("    o = o + t")
        lines.append(f"    out{i} = o")
        outputs.append(f"out{i}")
    if integral:
        first = True
        for j, ((cr, ci), kind, twice) in enumerate(zip(plan.integral, plan.complex, plan.double)):
            term = (f"({const(cr)} * start[{j}].real - {const(ci)} * start[{j}].imag)" if kind
                    else f"{const(cr)} * start[{j}]")
            lines.append(f"    t = {term}")
            lines.append("    a = t" if first else "    a = a + t")
            first = False
            if twice:
                lines.append("    a = a + t")
        for k, w in enumerate(inputs):
            lines.append(f"    a = a + {const(plan.e[k])} * {w}")
    else:
        lines.append("    a = 0.0")
    modes = range(len(plan.complex))
    if layout is not None:
        outputs = [f"out{layout[i]}" if layout[i] is not None else "0.0" for i in range(len(layout))]
    lines.append(f"    return [{', '.join(f'q{j}' for j in modes)}], "
                 f"[{', '.join(f'{const(plan.lam[j])} * q{j}' for j in modes)}], [{', '.join(outputs)}], a")
    namespace = dict(names)
    exec("\n".join(lines), namespace)  # code made here from numbers, not from input
    return namespace["core"]


def _rows_from_modes(plan, q):
    """Every output row of ``plan`` from the entries ``q``, in the batch engine's order of sums."""
    values = []
    for row in plan.rows:
        value = None
        for qj, (vr, vi), is_complex, twice in zip(q, row, plan.complex, plan.double):
            term = vr * qj.real - vi * qj.imag if is_complex else vr * qj
            value = term if value is None else value + term
            if twice:
                value = value + term
        values.append(value)
    return values


class _LinearStepper:
    """``step(u, z) -> y`` of a :class:`LinearPlant`, one sample at a time in scalar arithmetic."""

    def __init__(self, plant):
        plan = _Plan(plant._modes, plant._zi, plant._q, rows=[0])
        core = _compile(plan, ("u", "z"))
        last = [list(plan.q)]

        state = [list(plan.zi)]

        def step(u, z):
            q, state[0], (y,), _ = core(float(u), float(z), state[0], None)
            last[0] = q
            return y

        def close():
            plant._zi = plan.full(state[0], plant._zi)
            plant._q = plan.full(last[0], plant._q)

        self.step, self.close = step, close


class _RigStepper:
    """``step(u, z) -> y`` of a :class:`VirtualLab`, in scalar arithmetic while the regime holds.

    The torque ripple of the next ``count`` samples is drawn at once (the same numbers, in the same
    order, as ``count`` calls of ``step`` draw); a sample at which a flywheel sticks or breaks away, or motor 1's
    current through its brushes stops or starts, goes to the batch engine with its ripple value.
    """

    def __init__(self, rig, count):
        p = rig.lab
        rig._ran = rig._ran or count > 0
        noise = rig._rng.standard_normal(max(int(count), 0)).tolist()
        u_max, z_max, torque_noise, Ms, dead, brushes, Ku = p.u_max, p.z_max, p.torque_noise, p.Ms, p.dead_zone, \
            p.brush_drop, p.Ku
        f, d, Kt, Kv1, Kv2 = p.f, p.d, p.Kt, p.Kv1, p.Kv2
        cogging, periods, phase, sin = p.cogging_torque, p.cogging_periods, rig.cogging_phase, math.sin
        quantum, per_count, alpha = rig._quantum, rig._quantum / rig.Ts, rig._alpha
        gain = 1.0 - alpha
        clipped = rig.clipped
        floor = math.floor
        compiled = {}
        k = 0
        regime = plan = core = free = zi = q = x = None
        theta = count_ = lp = y_last = 0.0

        def load():
            nonlocal regime, plan, core, free, zi, q, x, theta, count_, lp, y_last
            regime = rig.regime
            modes, free = rig._regime(regime)
            row = free.index(_W1) if _W1 in free else None
            plan = _Plan(modes, rig._zi, rig._q, rows=range(len(free)), integral_row=row)
            key = (regime, tuple(plan.complex), tuple(plan.double))
            if key not in compiled:
                # turning flywheels need only their speeds each sample (to see them stop), a current through the
                # brushes its own value; a stuck flywheel needs the whole state (for its breakaway torque)
                needed = (_W1, _W2, _I1) if brushes else (_W1, _W2)
                speeds = [free.index(i) if i in free and (i in needed or 0 in regime[:2]) else None for i in range(4)]
                compiled[key] = _compile(plan, ("uc", "zc", "ripple", "one"), integral=row is not None, layout=speeds)
            core = compiled[key]
            zi, q, x = list(plan.zi), list(plan.q), rig._state.tolist()  # x: the full state, when it is known
            theta, count_, lp, y_last = rig._theta, rig._count, float(rig._lp_zi[0]), rig._y

        def store():
            rig._zi = plan.full(zi, rig._zi)
            rig._q = plan.full(q, rig._q)
            if x is not None:
                rig._state = np.array(x, dtype=float)
            rig._theta, rig._count, rig._y = theta, count_, y_last
            rig._lp_zi = np.array([lp])

        def full_state():
            """The physical state after the last sample, from its modal state (the same rows as the engine's)."""
            nonlocal x
            if x is None:
                x = [0.0, 0.0, 0.0, 0.0]
                for target, value in zip(free, _rows_from_modes(plan, q)):
                    x[target] = value
            return x

        def batch(u, z, standard):
            full_state()
            store()
            y = float(rig._run(np.array([u]), np.array([z]), noise=np.array([standard]))[0])
            load()
            return y

        def step(u, z):
            nonlocal k, q, zi, x, theta, count_, lp, y_last
            u, z = float(u), float(z)
            try:
                standard = noise[k]
            except IndexError:
                raise RuntimeError(f"the stepper was made for {len(noise)} samples") from None
            k += 1
            s1, s2, conducting = regime
            # np.clip's result, without its call
            uc = u if -u_max <= u <= u_max else (u_max if u > u_max else -u_max)
            zc = z if -z_max <= z <= z_max else (z_max if z > z_max else -z_max)
            ripple = standard * torque_noise
            cog = cogging * sin(periods * theta + phase) if cogging else 0.0  # at the angle the sample begins at
            if cogging and s1:  # (on a stuck flywheel 1 it is in the breakaway's torque alone, as in the engine's)
                ripple = ripple + cog
            if s1 == 0 or s2 == 0:  # a stuck flywheel breaks away if the torque on it exceeds Ms
                i1, w1, w2, phi = full_state()
                spring = f * phi + d * (w1 - w2)
                if (s1 == 0 and abs(Kt * i1 - spring - Kv1 * w1 + cog) > Ms) or (
                        s2 == 0 and abs(spring - Kv2 * w2 - Kt * zc) > Ms):
                    return batch(u, z, standard)
            # the amplifier's dead zone: the same subtraction as the batch engine's (_amplified)
            ud = uc - dead if uc > dead else (uc + dead if uc < -dead else 0.0)
            if not conducting and abs(ud - Ku * full_state()[1]) > brushes:
                return batch(u, z, standard)  # the current starts to flow through the brushes
            new_q, new_zi, new_x, increment = core(ud, zc, ripple, 1.0, zi, q)
            if (s1 and s1 * new_x[1] <= 0.0) or (s2 and s2 * new_x[2] <= 0.0):  # w1, w2
                return batch(u, z, standard)  # a flywheel comes to rest within this sample
            if brushes and conducting and conducting * new_x[0] <= 0.0:
                return batch(u, z, standard)  # the current through the brushes stops within this sample
            if uc != u:
                clipped["u"] += 1
            if zc != z:
                clipped["z"] += 1
            q, zi = new_q, new_zi
            x = new_x if 0 in regime[:2] else None  # complete only where every row was formed
            theta = theta + increment
            counts = float(floor(theta / quantum))
            y = lp + gain * ((counts - count_) * per_count)
            count_, lp, y_last = counts, alpha * y, y
            return y

        def close():
            full_state()
            store()

        load()
        self.step, self.close = step, close
