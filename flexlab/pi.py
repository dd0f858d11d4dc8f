"""The PI speed controller: continuous design, digital (Tustin) implementation, margins and the design check.

``Gr(s) = Kp (1 + Ki/s)``, designed in continuous time on ``L = G Gr``, and run
by the control unit as its trapezoidal (Tustin) equivalent

    Gr(z) = Kp (1 + Ki Ts (z + 1) / (2 (z - 1))),

with the command clamped to ±18 V and, by default, conditional integration as
anti-windup (the integrator holds while the clamped command pushes further into
the bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import control

from .model import antiresonance_frequency, transfer_functions
from .params import ShaftParams, check_number
from .profiles import reference_steps

__all__ = ["U_MAX", "PI", "DiscretePI", "LoopMargins", "loop_margins", "design_pi", "DesignSpec", "Criterion",
           "DesignReport", "check_design", "simulate_pi_loop", "closed_loop_recording", "FAST_DESIGN_SHARE",
           "check_on_rig"]

#: Bound of the control action, V.
U_MAX = 18.0


class PI:
    """A PI controller ``Gr(s) = Kp (1 + Ki/s)``.

    Parameters
    ----------
    Kp : float
        Proportional gain, V/(rad/s) (> 0).
    Ki : float
        Integral gain, 1/s (>= 0; 0 gives a P controller).

    Raises
    ------
    ValueError, TypeError
        For negative, zero (Kp), NaN, infinite or non-numeric gains.

    Examples
    --------
    >>> pi = PI(0.12, 1.5)
    >>> value = complex(pi.tf()(1j * 3.0))     # Kp (1 - j Ki / ω) at 3 rad/s
    >>> round(value.real, 6), round(value.imag, 6)
    (0.12, -0.06)
    """

    def __init__(self, Kp, Ki):
        self.Kp = check_number("Kp", Kp, unit="V s/rad")
        self.Ki = check_number("Ki", Ki, inclusive=True, unit="1/s")

    def __repr__(self):
        return f"PI(Kp={self.Kp:.6g}, Ki={self.Ki:.6g})"

    def tf(self):
        """``Gr(s) = Kp (s + Ki) / s`` as a ``control.TransferFunction``."""
        if self.Ki == 0:
            return control.tf([self.Kp], [1.0], inputs="e", outputs="u", name="Gr")
        return control.tf([self.Kp, self.Kp * self.Ki], [1.0, 0.0], inputs="e", outputs="u", name="Gr")

    def tf_discrete(self, Ts=1e-3):
        """The Tustin form ``Kp (1 + Ki Ts (z + 1) / (2 (z - 1)))`` as a discrete ``control.TransferFunction``.

        For ``Ki = 0`` it is the static gain ``Kp``: no pole at ``z = 1`` is left over (a Tustin
        transformation of ``Kp (s + 0) / s`` would leave ``(z - 1) / (z - 1)``).
        """
        Ts = check_number("Ts", Ts, unit="s")
        if self.Ki == 0:
            return control.tf([self.Kp], [1.0], Ts, inputs="e", outputs="u", name="Gr_d")
        half = 0.5 * self.Ki * Ts
        return control.tf([self.Kp * (1 + half), self.Kp * (half - 1)], [1.0, -1.0], Ts, inputs="e", outputs="u",
                          name="Gr_d")

    def discrete(self, Ts=1e-3, u_max=U_MAX, anti_windup=True):
        """The digital controller: Tustin form at ``Ts``, clamped to ±``u_max``.

        Parameters
        ----------
        Ts : float, optional
            Sample time in s (> 0).
        u_max : float, optional
            Clamp of the command, V (> 0; ``math.inf`` for none).
        anti_windup : bool, optional
            Hold the integrator while the clamp is active in the direction of the error.

        Returns
        -------
        DiscretePI
        """
        return DiscretePI(self.Kp, self.Ki, Ts, u_max, anti_windup)


class DiscretePI:
    """The Tustin PI with the controller interface: ``reset()``, ``step(r, y) -> u``.

    ``I[n] = I[n-1] + Ki Ts (e[n] + e[n-1]) / 2`` and ``u[n] = Kp (e[n] + I[n])``
    with ``e = r - y``, then clamped. :attr:`unclamped` holds the last command
    before the clamp, :attr:`saturated` counts the clamped samples.

    Parameters
    ----------
    Kp, Ki : float
    Ts : float
    u_max : float
    anti_windup : bool
    """

    def __init__(self, Kp, Ki, Ts=1e-3, u_max=U_MAX, anti_windup=True):
        self.Kp = check_number("Kp", Kp, unit="V s/rad")
        self.Ki = check_number("Ki", Ki, inclusive=True, unit="1/s")
        self.Ts = check_number("Ts", Ts, unit="s")
        self.u_max = u_max if u_max == math.inf else check_number("u_max", u_max, unit="V")
        self.anti_windup = bool(anti_windup)
        self.reset()

    def __repr__(self):
        return (f"DiscretePI(Kp={self.Kp:.6g}, Ki={self.Ki:.6g}, Ts={self.Ts:g}, u_max={self.u_max:g}, "
                f"anti_windup={self.anti_windup})")

    def reset(self):
        """Zero the integrator and the stored error."""
        self.integral = 0.0
        self._e_previous = 0.0
        self.unclamped = 0.0
        self.saturated = 0

    def step(self, r, y):
        """The command for reference ``r`` and measurement ``y`` (rad/s), V."""
        e = r - y
        integral = self.integral + 0.5 * self.Ki * self.Ts * (e + self._e_previous)
        u = self.Kp * (e + integral)
        self.unclamped = u
        if abs(u) > self.u_max:
            self.saturated += 1
            if self.anti_windup and e * u > 0:
                integral = self.integral  # conditional integration: do not wind further into the bound
            u = math.copysign(self.u_max, u)
        self.integral = integral
        self._e_previous = e
        return u

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "step" in cls.__dict__ and "fast_loop" not in cls.__dict__:
            cls.fast_loop = None  # a subclass's own step runs as written, never this class's arithmetic

    def fast_loop(self, plant_step, r, z, y, progress=None):
        """The closed loop around ``plant_step(u, z) -> next y``, :meth:`step`'s arithmetic written out per sample.

        The same operations in the same order as calling :meth:`step`, so the same samples bit for bit; a
        method call per sample would cost as much as the plant. :func:`flexlab.experiment.run_closed_loop`
        takes this loop where a controller offers one, as it takes a plant's
        :meth:`~flexlab.plant.Plant.stepper`.

        Parameters
        ----------
        plant_step : callable
        r, z : list of float
            Reference and load per sample.
        y : list of float
            ``y[0]`` is the first speed; the others are filled in.
        progress : callable, optional
            Told the number of samples done, every 1000 samples and at the end.

        Returns
        -------
        u : list of float
            The commands.
        bad : int or None
            The sample whose command was not finite (the loop stopped there), or None.
        """
        N = len(r)
        u = [0.0] * N
        Kp, u_max, anti_windup = self.Kp, self.u_max, self.anti_windup
        half = 0.5 * self.Ki * self.Ts
        integral, e_previous, saturated, unclamped = self.integral, self._e_previous, self.saturated, self.unclamped
        copysign, isfinite = math.copysign, math.isfinite
        try:
            for n in range(N):
                e = r[n] - y[n]
                held = integral + half * (e + e_previous)
                command = Kp * (e + held)
                unclamped = command
                if abs(command) > u_max:
                    saturated += 1
                    if anti_windup and e * command > 0:
                        held = integral
                    command = copysign(u_max, command)
                integral, e_previous = held, e
                u[n] = command
                if not isfinite(command):
                    return u, n
                if n + 1 < N:
                    y[n + 1] = plant_step(command, z[n])
                if progress is not None and n % 1000 == 999:
                    progress(1000)
        finally:
            self.integral, self._e_previous, self.saturated, self.unclamped = integral, e_previous, saturated, unclamped
        if progress is not None:
            progress(N % 1000)
        return u, None


def _gr(controller):
    if isinstance(controller, (PI, DiscretePI)):
        return PI(controller.Kp, controller.Ki).tf()
    if isinstance(controller, control.LTI):
        return controller
    raise TypeError(f"controller must be a PI, a DiscretePI or a python-control LTI system, got {type(controller).__name__}")


@dataclass
class LoopMargins:
    """Margins of ``L = G Gr``.

    Attributes
    ----------
    crossovers : numpy.ndarray
        Every gain crossover frequency (|L| = 1), ascending, rad/s.
    phase_margins : numpy.ndarray
        At each crossover, the angular distance of ``L(jωc)`` from -180°, degrees.
    gain_margin : float
        Smallest ``1/|L|`` at a phase crossover (∠L = -180°); ``inf`` if there is none.
    phase_crossovers : numpy.ndarray
        Frequencies where ∠L = -180°, rad/s.
    """

    crossovers: np.ndarray
    phase_margins: np.ndarray
    gain_margin: float
    phase_crossovers: np.ndarray

    @property
    def first_crossover(self):
        """Where |L| first falls through 0 dB, rad/s (NaN if it never does)."""
        return float(self.crossovers[0]) if self.crossovers.size else math.nan


def loop_margins(G, controller):
    """Every gain crossover of ``L = G Gr``, the phase margin at each, and the gain margin.

    The lightly damped resonance can lift |L| above 0 dB again after the first
    crossover; all crossovers are reported.

    Parameters
    ----------
    G : control.LTI
        The plant (SISO).
    controller : PI, DiscretePI or control.LTI
        The controller ``Gr``.

    Returns
    -------
    LoopMargins

    Examples
    --------
    >>> G, _ = transfer_functions()
    >>> m = loop_margins(G, PI(0.12, 1.5))
    >>> np.round(m.crossovers, 2), np.round(m.phase_margins, 0)
    (array([1.76, 6.5 , 7.96]), array([ 64., 133.,  91.]))
    """
    L = G * _gr(controller)
    gm, _, _, wpc, wgc, _ = control.stability_margins(L, returnall=True)
    wgc = np.sort(np.asarray(wgc, dtype=float))
    wgc = wgc[np.isfinite(wgc) & (wgc > 0)]
    phases = np.degrees(np.angle(L(1j * wgc))) if wgc.size else np.array([])
    margins = 180.0 - np.abs(phases)  # distance from -180 (= +180) on the circle
    gm = np.asarray(gm, dtype=float)
    gm = gm[np.isfinite(gm) & (gm > 0)]
    wpc = np.sort(np.asarray(wpc, dtype=float))
    return LoopMargins(wgc, margins, float(gm.min()) if gm.size else math.inf, wpc[np.isfinite(wpc) & (wpc > 0)])


def design_pi(G, wc, pm):
    """The manual's procedure: pick the crossover, tune Ki for the phase margin there, then Kp for |L| = 1.

    With ``Gr(jω) = Kp (1 - j Ki/ω)`` the controller's phase is ``-atan(Ki/ω)``,
    so ``Ki = wc tan(180° + ∠G(j wc) - pm)`` gives the phase margin ``pm`` at
    ``wc``, and ``Kp = 1 / |G(j wc) (1 - j Ki / wc)|`` puts the crossover there.

    Parameters
    ----------
    G : control.LTI
        The plant.
    wc : float
        Desired gain crossover, rad/s (> 0).
    pm : float
        Desired phase margin, degrees (0 < pm < 180).

    Returns
    -------
    PI

    Raises
    ------
    ValueError
        If the phase margin cannot be reached at ``wc`` with a PI (the plant's
        own phase there leaves too little room, or too much for a PI to remove).

    Examples
    --------
    >>> G, _ = transfer_functions()
    >>> design_pi(G, wc=2.0, pm=55)
    PI(Kp=0.124121, Ki=2.14382)
    """
    wc = check_number("wc", wc, unit="rad/s")
    pm = check_number("pm", pm, unit="degrees")
    if pm >= 180:
        raise ValueError(f"pm must be below 180 degrees, got {pm!r}")
    response = complex(G(1j * wc))
    plant_phase = math.degrees(math.atan2(response.imag, response.real))
    room = 180.0 + plant_phase - pm  # phase the PI may take away, degrees
    if not 0 <= room < 90:
        raise ValueError(
            f"a PI cannot give pm = {pm:g}° at wc = {wc:g} rad/s: the plant's phase there is {plant_phase:.1f}°, "
            f"so the PI would have to add {-room:.1f}° (it can only take 0 to 90° away)")
    Ki = wc * math.tan(math.radians(room))
    Kp = 1.0 / abs(response * complex(1.0, -Ki / wc))
    return PI(Kp, Ki)


@dataclass(frozen=True)
class DesignSpec:
    """The task-7 design specification, in one place so an instructor can change it.

    Parameters
    ----------
    min_phase_margin : float
        Phase margin required at every gain crossover, degrees (default 45).
    u_max : float
        Bound on the unclamped command on the reference profile, V (default 18).
    max_crossover : float or None
        Upper limit of the first gain crossover, rad/s; None: the antiresonance of G.
    Ts : float
        Sample time of the digital controller, s.
    reference_levels : tuple of float
        Speeds of the reference profile, rad/s.
    reference_hold : float
        Hold time per reference level, s.
    max_overshoot : float
        On the rig (task 10): the largest overshoot of a reference step, % of the step (default 40).
    max_settling_time : float
        On the rig: the longest time a reference step takes to settle within 2 %, s (default 3.5).
    max_load_error : float
        On the rig: the largest speed error a load step of the closed-loop disturbance profile may
        cause, rad/s (default 8).
    max_clamped_share : float
        On the rig: the share of the samples the command may spend at the clamp ±``u_max``
        (default 0.005).
    """

    min_phase_margin: float = 45.0
    u_max: float = U_MAX
    max_crossover: float | None = None
    Ts: float = 1e-3
    reference_levels: tuple = (0.0, 50.0, 100.0, 50.0, 0.0, -50.0, -100.0, -50.0, 0.0)
    reference_hold: float = 4.0
    max_overshoot: float = 40.0
    max_settling_time: float = 3.5
    max_load_error: float = 8.0
    max_clamped_share: float = 0.005

    def __post_init__(self):
        check_number("DesignSpec.min_phase_margin", self.min_phase_margin, inclusive=True, unit="degrees")
        check_number("DesignSpec.u_max", self.u_max, unit="V")
        check_number("DesignSpec.max_overshoot", self.max_overshoot, inclusive=True, unit="%")
        check_number("DesignSpec.max_settling_time", self.max_settling_time, unit="s")
        check_number("DesignSpec.max_load_error", self.max_load_error, unit="rad/s")
        check_number("DesignSpec.max_clamped_share", self.max_clamped_share, inclusive=True)
        check_number("DesignSpec.Ts", self.Ts, unit="s")
        check_number("DesignSpec.reference_hold", self.reference_hold, unit="s")
        if self.max_crossover is not None:
            check_number("DesignSpec.max_crossover", self.max_crossover, unit="rad/s")

    def reference(self):
        """The reference profile ``(r, z)``."""
        return reference_steps(Ts=self.Ts, levels=self.reference_levels, hold=self.reference_hold)


#: The decimals each figure of the design report is printed with, and so the precision at which a criterion is
#: met: a criterion is judged on the figure as printed (a phase margin of 44.99998° is the 45.0° the report prints,
#: and meets 45°; one of 44.94° prints as 44.9° and fails), so the report never prints a failing figure as a
#: passing one, nor a passing one beyond its limit. The tuner and the loop diagram print the margin alike.
FIGURE_DECIMALS = {"crossover": 3, "phase margin": 1, "command": 2}
#: Half a unit of each figure's last printed digit: how far a figure may lie beyond its limit and still meet it.
FIGURE_PRECISION = {name: 0.5 * 10.0**-decimals for name, decimals in FIGURE_DECIMALS.items()}


def printed(value, figure):
    """``value`` as text, with the decimals the design report prints ``figure`` with (:data:`FIGURE_DECIMALS`): what
    every readout of a judged figure shows (the report, the tuner, the loop diagram).

    Examples
    --------
    >>> printed(44.99998, "phase margin"), printed(2.99631, "crossover")
    ('45.0', '2.996')
    """
    return f"{value:.{FIGURE_DECIMALS[figure]}f}"


def as_printed(value, figure):
    """``value`` as the design report prints it (:func:`printed`), the figure a criterion is judged on.

    Examples
    --------
    >>> as_printed(44.99998, "phase margin"), as_printed(44.94, "phase margin")
    (45.0, 44.9)
    """
    return float(printed(value, figure))


@dataclass
class Criterion:
    """One criterion of the design check: its name, verdict, figure, limit and the reason in words."""

    name: str
    passed: bool
    value: float
    limit: float
    reason: str


@dataclass(repr=False)
class DesignReport:
    """The outcome of :func:`check_design`.

    Attributes
    ----------
    passed : bool
        All criteria met.
    criteria : list of Criterion
    margins : LoopMargins
    antiresonance : float
        rad/s.
    closed_loop_radius : float
        Largest |pole| of the discrete closed loop (< 1: stable).
    peak_command : float
        Largest |u| before the clamp on the reference profile, V.
    notes : list of str
        Things worth saying that are not criteria (e.g. extra crossovers from the resonance).
    grade : str
        What the grader gives the design (task 7): "full" (it meets the specification, with its first
        crossover within :data:`FAST_DESIGN_SHARE` of the fastest the specification allows), "half"
        (it meets it, but is slower, or has no integral action) or "fail".
    verdict : str
        The same in a sentence, as the self-check and the grader say it.
    recording : Recording
        The simulated reference profile.
    """

    controller: object
    passed: bool
    criteria: list
    margins: LoopMargins
    antiresonance: float
    closed_loop_radius: float
    peak_command: float
    notes: list = field(default_factory=list)
    grade: str = ""
    verdict: str = ""
    _recording: object = field(default=None, repr=False)
    _simulate: object = field(default=None, repr=False)

    @property
    def share(self):
        """The share of task 7's points this design earns: 1 (full), 0.5 (slow, or P only) or 0."""
        return {"full": 1.0, "half": 0.5}.get(self.grade, 0.0)

    def _headline(self):
        points = {"full": "full points", "half": "half points"}.get(self.grade, "no points")
        return f"{'PASSED' if self.passed else 'FAILED'} ({points})" if self.grade else (
            "PASSED" if self.passed else "FAILED")

    @property
    def recording(self):
        """The simulated reference profile (clamped digital PI), made on first use."""
        if self._recording is None and self._simulate is not None:
            self._recording = self._simulate()
        return self._recording

    def __repr__(self):
        return str(self)

    def __str__(self):
        lines = [f"design check of {self.controller!r}: {self._headline()}"]
        for c in self.criteria:
            lines.append(f"  [{'pass' if c.passed else 'FAIL'}] {c.name}: {c.reason}")
        if self.verdict:
            lines.append(f"  verdict: {self.verdict}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        import html

        rows = "".join(
            f"<tr><td style='text-align:left'>{html.escape(c.name)}</td>"
            f"<td style='color:{'green' if c.passed else 'crimson'};font-weight:bold'>{'pass' if c.passed else 'FAIL'}</td>"
            f"<td style='text-align:left'>{html.escape(c.reason)}</td></tr>"
            for c in self.criteria
        )
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in self.notes)
        colour = {"full": "green", "half": "darkorange"}.get(self.grade, "green" if self.passed else "crimson")
        return (f"<p><b>Design check of {html.escape(repr(self.controller))}: "
                f"<span style='color:{colour}'>{html.escape(self._headline())}</span></b></p>"
                f"<table><tr><th>criterion</th><th>verdict</th><th>figures</th></tr>{rows}</table>"
                + (f"<p>{html.escape(self.verdict)}</p>" if self.verdict else "")
                + (f"<ul>{notes}</ul>" if notes else ""))


def simulate_pi_loop(controller, r, z=None, params=None, Ts=None):
    """Closed loop of the simulator (the linear model, exact ZOH) and a discrete PI, as a fast scalar loop.

    Gives the same samples as ``run_closed_loop(LinearPlant(params, Ts), controller, r, z)``
    (to round-off) at a fraction of the time, which the design check and the
    tuner need. The unclamped commands are returned too.

    Parameters
    ----------
    controller : DiscretePI
    r, z : array_like
        Reference (rad/s) and load current (A); ``z`` zero if None.
    params : ShaftParams, optional
    Ts : float, optional
        Default: the controller's.

    Returns
    -------
    y, u, unclamped : numpy.ndarray
    """
    if not isinstance(controller, DiscretePI):
        raise TypeError(f"controller must be a DiscretePI, got {type(controller).__name__}")
    Ts = controller.Ts if Ts is None else Ts
    r = np.asarray(r, dtype=float)
    z = np.zeros_like(r) if z is None else np.asarray(z, dtype=float)
    from .model import state_space

    sampled = control.sample_system(state_space(params or ShaftParams()), Ts, method="zoh")
    Ad, Bd = np.asarray(sampled.A), np.asarray(sampled.B)
    a = Ad.tolist()
    b = Bd.tolist()
    x0 = x1 = x2 = x3 = 0.0
    n = r.size
    y = np.empty(n)
    u = np.empty(n)
    raw = np.empty(n)
    controller.reset()
    (a00, a01, a02, a03), (a10, a11, a12, a13), (a20, a21, a22, a23), (a30, a31, a32, a33) = a
    (b00, b01), (b10, b11), (b20, b21), (b30, b31) = b
    step = controller.step
    for k, (rk, zk) in enumerate(zip(r.tolist(), z.tolist())):
        y[k] = x0
        uk = step(rk, x0)
        u[k] = uk
        raw[k] = controller.unclamped
        x0, x1, x2, x3 = (a00 * x0 + a01 * x1 + a02 * x2 + a03 * x3 + b00 * uk + b01 * zk,
                          a10 * x0 + a11 * x1 + a12 * x2 + a13 * x3 + b10 * uk + b11 * zk,
                          a20 * x0 + a21 * x1 + a22 * x2 + a23 * x3 + b20 * uk + b21 * zk,
                          a30 * x0 + a31 * x1 + a32 * x2 + a33 * x3 + b30 * uk + b31 * zk)
    return y, u, raw


def closed_loop_recording(controller, r, z=None, params=None, metadata=None):
    """The simulator's closed loop with a discrete PI (:func:`simulate_pi_loop`) as a :class:`Recording`.

    Parameters
    ----------
    controller : DiscretePI
    r, z : array_like
        Reference (rad/s) and load current (A).
    params : ShaftParams, optional
    metadata : dict, optional

    Returns
    -------
    Recording
        With ``metadata["peak_unclamped"]`` (V) and ``metadata["saturated"]`` (samples).
    """
    from .recording import Recording

    r = np.asarray(r, dtype=float)
    z = np.zeros_like(r) if z is None else np.asarray(z, dtype=float)
    y, u, raw = simulate_pi_loop(controller, r, z, params)
    meta = {"plant": "simulator", "mode": "closed loop", "Ts": controller.Ts, "Kp": controller.Kp,
            "Ki": controller.Ki, "anti_windup": controller.anti_windup, "peak_unclamped": float(np.abs(raw).max()),
            "saturated": controller.saturated, **(metadata or {})}
    return Recording(t=np.arange(r.size) * controller.Ts, r=r, u=u, z=z, y=y, metadata=meta)


def check_design(controller, params=None, spec=None, grade=True):
    """Check a PI design against the specification; a report with every figure and a verdict per criterion.

    Criteria:

    1. the first gain crossover of ``L = G Gr`` lies below the antiresonance;
    2. the phase margin (angular distance of ``L(jωc)`` from -180°) is at least
       ``spec.min_phase_margin`` at every gain crossover;
    3. the discrete closed loop (ZOH plant, Tustin PI at ``spec.Ts``) is stable;
    4. on the reference profile, simulated with the clamped discrete PI, the command
       *before* the clamp stays within ±``spec.u_max``: a design that keeps inside
       the bound only by saturating fails.

    Parameters
    ----------
    controller : PI or DiscretePI
    params : ShaftParams, optional
        The plant model; nominal by default.
    spec : DesignSpec, optional
    grade : bool, optional
        Also grade the design as task 7 does (its crossover against the fastest the specification allows: a
        search of about a second, once per set of constants). False leaves ``grade`` and ``verdict`` empty, for
        a check of the criteria alone.

    Returns
    -------
    DesignReport

    Examples
    --------
    >>> G, _ = transfer_functions()
    >>> check_design(PI(0.12, 1.5)).passed
    True
    >>> check_design(PI(1, 5)).passed
    False
    """
    if not isinstance(controller, (PI, DiscretePI)):
        raise TypeError(f"controller must be a PI or a DiscretePI, got {type(controller).__name__}")
    spec = DesignSpec() if spec is None else spec
    if not isinstance(spec, DesignSpec):
        raise TypeError(f"spec must be a DesignSpec, got {type(spec).__name__}")
    params = ShaftParams() if params is None else params
    report = _check_specification(controller, params, spec)
    if grade:
        report.grade, report.verdict = _grade(report, params, spec)
    return report


#: The share of the fastest crossover the specification allows that a design needs for full points.
FAST_DESIGN_SHARE = 0.8


def _grade(report, params, spec):
    """(grade, verdict): what the grader gives a checked design, and why, in one sentence."""
    if not report.passed:
        failed = [c.name for c in report.criteria if not c.passed]
        return "fail", f"the design fails: {'; '.join(failed)}."
    if report.controller.Ki == 0:
        return "half", ("with Ki = 0 this is a P controller: it meets the specification's limits, but without "
                        "integral action the speed settles short of every reference. The task asks for a PI.")
    crossover = report.margins.first_crossover
    G, _ = transfer_functions(params)
    try:
        fastest = loop_margins(G, fastest_design(params, spec)).first_crossover
    except ValueError:  # the search's grid found no design for this specification, though this one meets it
        return "full", (f"the design meets every criterion of the specification, with its first crossover at "
                        f"{crossover:.3g} rad/s (no faster design was found to compare it with).")
    if crossover >= FAST_DESIGN_SHARE * fastest:
        return "full", (f"the design meets every criterion of the specification, with its first crossover at "
                        f"{crossover:.3g} rad/s, close to the fastest the limits allow.")
    return "half", (f"the design meets the specification, but its first crossover ({crossover:.3g} rad/s) is slow: "
                    "the limits allow a clearly faster loop, and the task asks for the crossover as high as possible.")


def _check_specification(controller, params, spec):
    """The criteria of :func:`check_design`, without the grade."""
    G, _ = transfer_functions(params)
    pi = PI(controller.Kp, controller.Ki)
    margins = loop_margins(G, pi)
    w_ar = antiresonance_frequency(G)
    limit = w_ar if spec.max_crossover is None else spec.max_crossover
    limit_name = "the antiresonance" if spec.max_crossover is None else "the specified maximum"
    criteria, notes = [], []

    first = margins.first_crossover
    # below as printed: the same three decimals either side (equal there is not above)
    shown_first, shown_limit = as_printed(first, "crossover"), as_printed(limit, "crossover")
    below = bool(math.isfinite(first) and shown_first <= shown_limit)
    relation = ("<" if shown_first < shown_limit else "=") if below else ">"
    criteria.append(Criterion(
        "crossover below the antiresonance", below, first, limit,
        (f"first gain crossover {printed(first, 'crossover')} rad/s {relation} {limit_name} "
         f"{printed(limit, 'crossover')} rad/s"
         if math.isfinite(first) else "|L| never crosses 0 dB")))

    pms = margins.phase_margins
    worst = float(pms.min()) if pms.size else math.nan
    ok = bool(pms.size) and all(as_printed(m, "phase margin") >= spec.min_phase_margin for m in pms)
    listing = ", ".join(f"{printed(m, 'phase margin')}° at {printed(w, 'crossover')} rad/s"
                        for w, m in zip(margins.crossovers, pms)) or "no crossover"
    criteria.append(Criterion(f"phase margin >= {spec.min_phase_margin:g}° at every crossover", ok, worst,
                              spec.min_phase_margin, listing))
    if margins.crossovers.size > 1:
        notes.append(f"the resonance lifts |L| above 0 dB again: {margins.crossovers.size} gain crossovers "
                     f"({', '.join(printed(w, 'crossover') for w in margins.crossovers)} rad/s); the margin is checked "
                     "at each")

    radius = _closed_loop_radius(params, pi, spec.Ts)
    criteria.append(Criterion("discrete closed loop stable", bool(radius < 1.0), radius, 1.0,
                              f"largest closed-loop pole magnitude {radius:.6f} {'<' if radius < 1 else '>='} 1 "
                              f"at Ts = {spec.Ts * 1e3:g} ms"))

    r, z = spec.reference()

    def simulate():
        clamped = pi.discrete(spec.Ts, u_max=spec.u_max, anti_windup=True)
        return closed_loop_recording(clamped, r, z, params, metadata={"profile": "reference_steps"})

    # while the clamp never acts, the clamped loop is the linear one, whose exact solution is fast: the
    # scalar simulation (which knows the clamp) is needed only for a design that reaches the bound
    peak = float(np.abs(_command_response(params, spec.Ts)(pi.Kp, pi.Ki, r)).max())
    recording = None
    if not peak <= spec.u_max:  # (also for inf or NaN, from an unstable loop)
        recording = simulate()
        peak = recording.metadata["peak_unclamped"]
    within = bool(math.isfinite(peak) and as_printed(peak, "command") <= spec.u_max)
    criteria.append(Criterion(f"command within ±{spec.u_max:g} V before the clamp", within, peak,
                              spec.u_max, f"peak |u| = {printed(peak, 'command')} V on the reference profile "
                              f"({'within' if within else 'beyond'} ±{spec.u_max:g} V)"))
    saturated = recording.metadata["saturated"] if recording is not None else 0
    if saturated:
        notes.append(f"the clamp was active on {saturated} samples ({saturated * spec.Ts:.2f} s)")
    if radius >= 1.0:
        notes.append("the closed loop is unstable: the simulated response is bounded only by the clamp")

    report = DesignReport(pi, all(c.passed for c in criteria), criteria, margins, w_ar, radius, peak, notes)
    report._simulate, report._recording = simulate, recording
    return report


@lru_cache(maxsize=32)
def _sampled_plant(params, Ts):
    """The plant from u to y, discretised with a zero-order hold (what the digital PI sees)."""
    from .model import state_space

    return control.sample_system(state_space(params)[0, 0], Ts, method="zoh")


def _closed_loop_radius(params, pi, Ts):
    """Largest pole magnitude of the digital loop, from a minimal realisation (plant states + PI state)."""
    loop = control.feedback(_sampled_plant(params, Ts) * control.ss(pi.tf_discrete(Ts)), 1)
    return float(np.abs(np.linalg.eigvals(np.atleast_2d(loop.A))).max())


@lru_cache(maxsize=32)
def _command_response(params, Ts):
    """A function (Kp, Ki, r) -> the unclamped command of the digital loop on the reference r.

    Exact for the linear loop, so exact for the clamped one as long as the clamp never acts, which is
    all that deciding ``peak <= u_max`` needs. The PI is ``xc[k+1] = xc[k] + e[k]``,
    ``u = Kp Ki Ts xc + Kp (1 + Ki Ts / 2) e`` (the Tustin form); the closed loop from r to u is run
    in modal coordinates, one first-order ``lfilter`` per real pole and per conjugate pair (whose two terms are
    conjugate): a polynomial form would lose digits to the poles clustered near z = 1.
    """
    from scipy.signal import lfilter

    plant = _sampled_plant(params, Ts)
    Ap, Bp, Cp = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    n = Ap.shape[0]

    def command(Kp, Ki, r):
        gain, direct = Kp * Ki * Ts, Kp * (1 + 0.5 * Ki * Ts)
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = Ap - direct * Bp @ Cp
        A[:n, n] = gain * Bp[:, 0]
        A[n, :n] = -Cp[0]
        A[n, n] = 1.0
        B = np.concatenate([direct * Bp[:, 0], [1.0]])
        C = np.concatenate([-direct * Cp[0], [gain]])
        lam, V = np.linalg.eig(A)
        gains = np.linalg.solve(V, B) * (C @ V)  # b c of each mode: u[k] += b c q[k], q[k+1] = lam q[k] + r[k]
        u = direct * r
        with np.errstate(over="ignore", invalid="ignore"):  # an unstable loop grows without bound: inf, not a warning
            for j in np.flatnonzero((lam.imag >= 0) & (gains != 0)):  # a real A's complex modes come in conjugate
                if lam[j].imag == 0:  # pairs, whose terms are conjugate: one of each, twice its real part
                    u = u + gains[j].real * lfilter([0.0, 1.0], [1.0, -lam[j].real], r)
                else:
                    u = u + 2 * (gains[j] * lfilter([0.0, 1.0], [1.0, -lam[j]], r)).real
        return u

    return command


def check_on_rig(recording, profile, spec=None):
    """The task-10 criteria of a closed-loop recording made on the rig: how the design performs there.

    Parameters
    ----------
    recording : Recording
        A closed-loop run of the reference profile or of the closed-loop disturbance profile.
    profile : {"reference_steps", "closed_loop_disturbance"}
    spec : DesignSpec, optional

    Returns
    -------
    list of Criterion
        For both profiles, the command's time at the clamp (``spec.max_clamped_share``); for the
        reference steps, the largest overshoot and settling time of a step (``spec.max_overshoot``,
        ``spec.max_settling_time``); for the load steps, the largest speed error
        (``spec.max_load_error``).

    Raises
    ------
    ValueError
        For another profile, or an open-loop recording.

    Examples
    --------
    >>> r, z = reference_steps()
    >>> run = closed_loop_recording(PI(0.12, 1.5).discrete(), r, z)
    >>> [c.passed for c in check_on_rig(run, "reference_steps")]
    [True, True, True]
    """
    from .experiment import plateaus, step_characteristics

    spec = DesignSpec() if spec is None else spec
    if profile not in ("reference_steps", "closed_loop_disturbance"):
        raise ValueError(f"profile must be 'reference_steps' or 'closed_loop_disturbance', got {profile!r}")
    clamped = float(np.mean(np.abs(recording.u) >= spec.u_max * (1 - 1e-9)))
    criteria = [Criterion(f"command at the ±{spec.u_max:g} V clamp at most {100 * spec.max_clamped_share:g} % of the "
                          "time", clamped <= spec.max_clamped_share, clamped, spec.max_clamped_share,
                          f"the command was at the clamp {100 * clamped:.1f} % of the time")]
    if profile == "reference_steps":
        steps = step_characteristics(recording)
        overshoot = max((s["overshoot"] for s in steps), default=math.nan)
        settling = max((s["settling_time"] for s in steps), default=math.nan)
        criteria.append(Criterion(f"overshoot at most {spec.max_overshoot:g} %", bool(overshoot <= spec.max_overshoot),
                                  overshoot, spec.max_overshoot, f"largest overshoot {overshoot:.0f} %"))
        shown = "a step never settles" if not math.isfinite(settling) else f"the slowest step settles in {settling:.2f} s"
        criteria.append(Criterion(f"settling (2 %) within {spec.max_settling_time:g} s",
                                  bool(settling <= spec.max_settling_time), settling, spec.max_settling_time, shown))
    else:
        errors = [p["peak_error"] for p in plateaus(recording, "z") if p["level"] != 0]
        error = max(errors, default=math.nan)
        criteria.append(Criterion(f"speed error of a load step at most {spec.max_load_error:g} rad/s",
                                  bool(error <= spec.max_load_error), error, spec.max_load_error,
                                  f"largest error during a load step {error:.1f} rad/s"))
    return criteria


def fastest_design(params=None, spec=None, resolution=0.01):
    """The PI whose first gain crossover is the highest the specification allows.

    The manual asks for the crossover "as high as possible" within the limits. For a crossover
    ``wc`` the hint procedure leaves one free choice, ``Ki`` (and ``Kp`` follows from
    ``|L(j wc)| = 1``); the largest ``Ki`` that keeps ``spec.min_phase_margin`` at ``wc`` bounds it.
    For each ``wc`` the ``Ki`` in that range with the smallest peak command on the reference profile
    is taken, and ``wc`` is raised by bisection until no such design meets every criterion of
    :func:`check_design`. The grader uses this to judge how fast a student's design is.

    Parameters
    ----------
    params : ShaftParams, optional
    spec : DesignSpec, optional
    resolution : float, optional
        Width of the final bisection interval of ``wc``, rad/s.

    Returns
    -------
    PI
        A design that passes :func:`check_design`, with its first crossover within
        ``resolution`` of the highest one found.

    Raises
    ------
    ValueError
        If no crossover at all meets the specification.

    Examples
    --------
    >>> design = fastest_design()  # its figures are task 7's answer: not shown here
    >>> check_design(design).passed and design_pi(transfer_functions()[0], 3.0, 60.0).Kp < design.Kp
    True
    """
    spec = DesignSpec() if spec is None else spec
    params = ShaftParams() if params is None else params
    return _fastest_design(params, spec, float(resolution))


@lru_cache(maxsize=16)
def _fastest_design(params, spec, resolution):
    G, _ = transfer_functions(params)
    limit = antiresonance_frequency(G) if spec.max_crossover is None else spec.max_crossover
    r, _ = spec.reference()
    command = _command_response(params, spec.Ts)

    def best_at(wc):
        """The design at crossover wc with the smallest peak command that passes the check, or None."""
        response = complex(G(1j * wc))
        room = 180.0 + math.degrees(math.atan2(response.imag, response.real)) - spec.min_phase_margin
        if not 0 < room < 90:
            return None
        ki_max = wc * math.tan(math.radians(room))
        ranked = []
        for Ki in np.linspace(0.0, ki_max, 21):
            Kp = 1.0 / abs(response * complex(1.0, -Ki / wc))
            peak = float(np.abs(command(Kp, Ki, r)).max())
            if peak <= spec.u_max:
                ranked.append((peak, Kp, Ki))
        for _, Kp, Ki in sorted(ranked)[:3]:  # the whole check on the most promising few
            candidate = PI(Kp, Ki)
            if _check_specification(candidate, params, spec).passed:
                return candidate
        return None

    low, high, best = None, limit * (1 - 1e-6), None
    for wc in np.linspace(high, 0.05 * limit, 20):  # from the top down to the first crossover that can be met
        best = best_at(wc)
        if best is not None:
            low = wc
            break
        high = wc
    if best is None:
        raise ValueError("no PI design meets the specification at any crossover below the limit")
    while high - low > resolution:
        middle = 0.5 * (low + high)
        found = best_at(middle)
        if found is None:
            high = middle
        else:
            low, best = middle, found
    return best
