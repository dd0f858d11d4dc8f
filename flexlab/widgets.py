"""Interactive explorers: ipywidgets sliders whose figures follow the model.

Each explorer is an ``ipywidgets.VBox`` (so a notebook shows it by naming it)
with the sliders, a text readout and the figure rendered as a PNG into an
``Image`` widget. Rendering to PNG instead of into an ``Output`` widget keeps
the figure in the saved widget state and lets tests drive the callbacks
without a browser or a kernel: set ``explorer.slider.value`` (or call
``explorer.update(...)``) and read ``explorer.readout.value``,
``explorer.image.value`` and the figure's lines.

The figures are built and laid out once; a slider update only changes the
data of the lines and marks that move (:class:`LiveFigure`): they are drawn
over a saved picture of everything else, and the whole figure is drawn again
only when an axis has to change its limits. An update costs a fraction of a
plain redraw of the same figure (``benchmarks/tuner_benchmark.py``).
"""

from __future__ import annotations

import io
import numbers
from dataclasses import replace

import ipywidgets as widgets
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .model import antiresonance_frequency, poles, resonance_frequency, transfer_functions, zeros
from .params import ShaftParams
from .plots import DEFAULT_OMEGA

__all__ = ["InertiaExplorer", "PITuner", "FeedbackForm", "LiveFigure"]


class LiveFigure:
    """A figure laid out once and redrawn in place.

    The artists registered with :meth:`animate` are the ones an update changes; everything else is
    drawn once into a background that each :meth:`render` restores before drawing them over it. A
    change of any axis' limits (or of the artists' visibility pattern) draws the whole figure again.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        With its final size and dpi, and a layout engine for the first draw (it is then frozen).

    Examples
    --------
    >>> figure = Figure(figsize=(3, 2), dpi=50, layout="constrained")
    >>> ax = figure.add_subplot()
    >>> live = LiveFigure(figure)
    >>> line, = ax.plot([0, 1], [0, 1])
    >>> live.animate(line)
    >>> live.render()[:8] == b"\\x89PNG\\r\\n\\x1a\\n"
    True
    """

    def __init__(self, figure):
        self.figure = figure
        self.canvas = FigureCanvasAgg(figure)
        self.artists = []
        self._background = None
        self._state = None

    def animate(self, *artists):
        """Register artists that updates change (drawn over the background, not into it)."""
        for artist in artists:
            artist.set_animated(True)
            self.artists.append(artist)

    def _layout_state(self):
        return tuple((ax.get_xlim(), ax.get_ylim()) for ax in self.figure.axes)

    def render(self):
        """Draw what changed; return the figure as PNG bytes (fast zlib level: the image is shown, not stored)."""
        from PIL import Image

        state = self._layout_state()
        if self._background is None or state != self._state:
            self.canvas.draw()  # the first time also runs the layout engine, which is then frozen
            if self.figure.get_layout_engine() is not None:
                self.figure.set_layout_engine(None)
            self._background = self.canvas.copy_from_bbox(self.figure.bbox)
            self._state = state
        else:
            self.canvas.restore_region(self._background)
        for artist in self.artists:
            if artist.get_visible():
                artist.axes.draw_artist(artist)
        width, height = self.canvas.get_width_height()
        image = Image.frombuffer("RGBA", (width, height), self.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
        buffer = io.BytesIO()
        image.convert("RGB").save(buffer, format="png", compress_level=1)
        return buffer.getvalue()


def _limits(low, high, step, floor=None, current=None):
    """Limits that cover [low, high], rounded outwards to multiples of ``step``.

    The ``current`` limits are kept while they cover the data and the data fill at least half of them,
    so that most slider moves redraw only the lines (new limits redraw the whole figure).
    """
    if floor is not None:
        low = max(low, floor)
    if current is not None:
        lo, hi = current
        if lo <= low and high <= hi and (high - low) >= 0.5 * (hi - lo):
            return current
    low, high = np.floor(low / step) * step, np.ceil(high / step) * step
    return (float(low), float(high)) if high > low else (float(low) - step, float(high) + step)


def _phase_degrees(response, reference=None):
    """Unwrapped phase in degrees, shifted by whole turns to start within 180° of ``reference`` (continuity)."""
    phase = np.degrees(np.unwrap(np.angle(response)))
    if reference is not None:
        phase -= 360.0 * np.round((phase[0] - reference) / 360.0)
    return phase


def _response(system, omega):
    num, den = np.asarray(system.num[0][0], float), np.asarray(system.den[0][0], float)
    s = 1j * omega
    return np.polyval(num, s) / np.polyval(den, s)


class _MarkPool:
    """Vertical marks that come and go (crossovers): a fixed pool of lines per axes, shown as needed."""

    def __init__(self, live, axes, size, **style):
        self.lines = [[ax.axvline(1.0, **style) for _ in range(size)] for ax in axes]
        for group in self.lines:
            for line in group:
                line.set_visible(False)
                live.animate(line)

    def show(self, positions):
        for group in self.lines:
            for k, line in enumerate(group):
                if k < len(positions):
                    line.set_xdata([positions[k]] * 2)
                    line.set_visible(True)
                else:
                    line.set_visible(False)


class InertiaExplorer(widgets.VBox):
    """A J slider: the Bode diagram of G and Gz and the pole-zero map follow the inertia.

    Parameters
    ----------
    params : ShaftParams, optional
        Constants other than J, and the starting J; nominal by default.
    J_min, J_max : float, optional
        Slider range in kg m²; by default 100e-6 to 1600e-6, widened where
        needed to reach from half to twice ``params.J``.
    dpi : int, optional
        Resolution of the rendered figure.

    Attributes
    ----------
    slider : ipywidgets.FloatSlider
        J in units of 1e-6 kg m².
    readout : ipywidgets.HTML
        Frequencies, poles and zeros for the current J.
    image : ipywidgets.Image
        The figure as PNG.
    figure : matplotlib.figure.Figure
    G, Gz : control.TransferFunction
        The transfer functions for the current J.
    antiresonance, resonance : float
        Their frequencies in rad/s.

    Examples
    --------
    >>> explorer = InertiaExplorer()
    >>> explorer.slider.value = 600          # J = 600e-6 kg m²
    >>> round(explorer.antiresonance, 2)
    4.08
    """

    def __init__(self, params=None, J_min=None, J_max=None, dpi=72):
        self.params = ShaftParams() if params is None else params
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams or None, got {type(self.params).__name__}")
        J_min = min(100e-6, self.params.J / 2) if J_min is None else J_min
        J_max = max(1600e-6, self.params.J * 2) if J_max is None else J_max
        if not 0 < J_min < J_max:
            raise ValueError(f"J_min and J_max must satisfy 0 < J_min < J_max, got {J_min!r}, {J_max!r}")
        if not J_min <= self.params.J <= J_max:
            raise ValueError(f"params.J = {self.params.J!r} must lie within [J_min, J_max] = [{J_min!r}, {J_max!r}]")
        self.dpi = dpi
        self.omega = DEFAULT_OMEGA
        self.slider = widgets.FloatSlider(
            value=self.params.J * 1e6, min=J_min * 1e6, max=J_max * 1e6, step=2.0,
            description="J [10⁻⁶ kg m²]", readout_format=".0f", continuous_update=False,
            style={"description_width": "initial"}, layout=widgets.Layout(width="520px"),
        )
        self.readout = widgets.HTML()
        self.image = widgets.Image(format="png")
        self._build()
        self.slider.observe(self._on_slider, names="value")
        super().__init__([self.slider, self.readout, self.image])
        self.update(self.params.J)

    def _build(self):
        self.figure = Figure(figsize=(9, 4.6), dpi=self.dpi, layout="constrained")
        self.live = LiveFigure(self.figure)
        grid = self.figure.add_gridspec(2, 2, width_ratios=(1.7, 1))
        magnitude = self.figure.add_subplot(grid[0, 0])
        phase = self.figure.add_subplot(grid[1, 0], sharex=magnitude)
        self._bode_axes = [[magnitude], [phase]]
        self._pz_axes = self.figure.add_subplot(grid[:, 1])
        nan = np.full(self.omega.size, np.nan)
        self._lines = {}
        for name, label in (("G", "G: u → y"), ("Gz", "Gz: z → y")):
            self._lines[name] = (magnitude.semilogx(self.omega, nan, label=label)[0],
                                 phase.semilogx(self.omega, nan, label=label)[0])
            self.live.animate(*self._lines[name])
        magnitude.set_ylabel("Magnitude [dB]")
        phase.set_ylabel("Phase [deg]")
        phase.set_xlabel("Frequency [rad/s]")
        phase.set_xlim(self.omega[0], self.omega[-1])
        magnitude.legend(loc="lower left", fontsize=8)
        for ax in (magnitude, phase):
            ax.grid(True, which="both", linewidth=0.3)
        self._marks = {feature: [ax.axvline(1.0, color="0.4", linestyle="--", linewidth=0.8) for ax in (magnitude, phase)]
                       for feature in ("antiresonance", "resonance")}
        self._labels = {feature: magnitude.text(1.0, 0.04, "", transform=magnitude.get_xaxis_transform(), fontsize=8,
                                                color="0.4", va="bottom", ha="right" if feature == "antiresonance" else "left")
                        for feature in self._marks}
        for artists in self._marks.values():
            self.live.animate(*artists)
        self.live.animate(*self._labels.values())
        pz = self._pz_axes
        self._pz = {"G poles": pz.plot([], [], "x", markersize=9, label="G, Gz: poles")[0],
                    "G zeros": pz.plot([], [], "o", markerfacecolor="none", markersize=9, label="G: zeros")[0],
                    "Gz poles": pz.plot([], [], "+", markersize=6, label="Gz: poles")[0]}
        self.live.animate(*self._pz.values())
        pz.axhline(0, color="0.6", linewidth=0.5)
        pz.axvline(0, color="0.6", linewidth=0.5)
        pz.set_xlim(-1.2, 0.3)
        pz.set_ylim(-9, 9)
        pz.set_xlabel("Re s [1/s]")
        pz.set_ylabel("Im s [rad/s]")
        pz.set_title("pole-zero map (pole at -1/T1 off the chart)", fontsize=10)
        pz.legend(loc="upper left", fontsize=8)
        pz.grid(True, linewidth=0.4)

    def _on_slider(self, change):
        self.update(change["new"] / 1e6)  # divided, not times 1e-6: 402 gives exactly 402e-6, the notebook's J

    def update(self, J):
        """Recompute the model for inertia ``J`` (kg m²) and redraw what changed.

        Raises
        ------
        ValueError, TypeError
            If ``J`` is not a positive finite number (from :class:`ShaftParams`).
        """
        params = replace(self.params, J=J)
        self.G, self.Gz = transfer_functions(params)
        self.antiresonance = antiresonance_frequency(self.G)
        self.resonance = resonance_frequency(self.G)
        (magnitude,), (phase,) = self._bode_axes
        lows, highs = [], []
        for name, system, start in (("G", self.G, 0.0), ("Gz", self.Gz, -180.0)):
            response = _response(system, self.omega)
            mag_line, phase_line = self._lines[name]
            dB = 20 * np.log10(np.abs(response))
            mag_line.set_ydata(dB)
            phase_line.set_ydata(_phase_degrees(response, start))
            lows.append(dB.min())
            highs.append(dB.max())
        magnitude.set_ylim(*_limits(min(lows), max(highs), 20.0, floor=-200.0, current=magnitude.get_ylim()))
        phase.set_ylim(-540, 180)
        phase.set_yticks(np.arange(-540, 181, 90))
        for feature, w in (("antiresonance", self.antiresonance), ("resonance", self.resonance)):
            for line in self._marks[feature]:
                line.set_xdata([w, w])
            label = self._labels[feature]
            label.set_x(w)
            label.set_text(f" {feature} \n ≈ {w:.1f} rad/s ")
        p, zG = poles(self.G), zeros(self.G)
        self._pz["G poles"].set_data(p.real, p.imag)
        self._pz["G zeros"].set_data(zG.real, zG.imag)
        pGz = poles(self.Gz)
        self._pz["Gz poles"].set_data(pGz.real, pGz.imag)
        # no pole or zero in numbers (tasks 4 and 6 ask for them), and the features to one decimal only: their
        # imaginary parts to 3 figures are graded answers; the map shows where the poles and zeros lie
        self.readout.value = (
            f"<b>J = {params.J * 1e6:.0f}·10⁻⁶ kg m²</b>: antiresonance ≈ {self.antiresonance:.1f} rad/s, "
            f"resonance ≈ {self.resonance:.1f} rad/s; the poles (×) and zeros (○) of G and Gz are on the map"
        )
        self.image.value = self.live.render()
        return self


class PITuner(widgets.VBox):
    """Sliders for Kp, Ki and J: the Bode diagram of L, the margins, a reference step and the spec verdict.

    The figure shows ``L = G Gr`` with every gain crossover and the
    antiresonance marked, and the simulated closed-loop response to a
    reference step (discrete PI at Ts, clamped) with the command and the ±18 V
    band. The readout gives the margins and the verdict of
    :func:`~flexlab.pi.check_design` for the current values.

    Parameters
    ----------
    Kp, Ki : float, optional
        Starting gains (default Kp = 0.1 V s/rad, Ki = 1 1/s: a slow, safe start). The sliders span Kp 0.01 to
        2 V s/rad and Ki 0 to 10 1/s; a gain beyond is started at the range's end, and a note says so.
    params : ShaftParams, optional
        Constants other than J, and the starting J.
    spec : DesignSpec, optional
    step : float, optional
        Size of the reference step shown, rad/s.
    dpi : int, optional

    Attributes
    ----------
    kp_slider, ki_slider, j_slider : ipywidgets.FloatSlider
    readout : ipywidgets.HTML
    image : ipywidgets.Image
    report : DesignReport
        The check of the current values.
    margins : LoopMargins

    Examples
    --------
    >>> tuner = PITuner()
    >>> tuner.report.passed
    True
    >>> tuner.kp_slider.value = 1.0
    >>> tuner.report.passed
    False
    """

    CROSSOVER_MARKS = 8

    #: The sliders' ranges of the gains: (lowest, highest, unit).
    RANGES = {"Kp": (0.01, 2.0, "V s/rad"), "Ki": (0.0, 10.0, "1/s")}

    def __init__(self, Kp=0.1, Ki=1.0, params=None, spec=None, step=50.0, dpi=72):
        from .pi import DesignSpec
        from .profiles import staircase

        self.params = ShaftParams() if params is None else params
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams or None, got {type(self.params).__name__}")
        gains = {}
        for (label, (low, high, unit)), value in zip(self.RANGES.items(), (Kp, Ki)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or value != value:
                raise ValueError(f"{label} must be a number from {low:g} to {high:g} {unit}, got {value!r}")
            gains[label] = min(max(float(value), low), high)
            if gains[label] != value:  # a slider would clamp it silently and show another design's verdict
                print(f"note: {label} = {value:g} {unit} lies beyond the tuner's range ({low:g} to {high:g}); "
                      f"the tuner starts at {gains[label]:g}")
        Kp, Ki = gains["Kp"], gains["Ki"]
        self.spec = DesignSpec() if spec is None else spec
        self.step_size = step
        self.dpi = dpi
        self.omega = DEFAULT_OMEGA
        self._models = {}  # J -> (G, its response on omega): moving Kp or Ki does not change them
        self._reference = staircase([0.0, self.step_size], [0.5, 4.5], self.spec.Ts)
        common = dict(continuous_update=False, style={"description_width": "initial"}, layout=widgets.Layout(width="520px"))
        (kp_low, kp_high, _), (ki_low, ki_high, _) = self.RANGES.values()
        self.kp_slider = widgets.FloatSlider(value=Kp, min=kp_low, max=kp_high, step=0.001, readout_format=".3f",
                                             description="Kp [V s/rad]", **common)
        self.ki_slider = widgets.FloatSlider(value=Ki, min=ki_low, max=ki_high, step=0.01, readout_format=".2f",
                                             description="Ki [1/s]", **common)
        self.j_slider = widgets.FloatSlider(value=self.params.J * 1e6, min=min(100.0, self.params.J * 5e5),
                                            max=max(1600.0, self.params.J * 2e6), step=2.0, readout_format=".0f",
                                            description="J [10⁻⁶ kg m²]", **common)
        self.readout = widgets.HTML()
        self.image = widgets.Image(format="png")
        self._build()
        for slider in (self.kp_slider, self.ki_slider, self.j_slider):
            slider.observe(self._on_slider, names="value")
        super().__init__([self.kp_slider, self.ki_slider, self.j_slider, self.readout, self.image])
        self.update()

    def _build(self):
        self.figure = Figure(figsize=(9.5, 5.2), dpi=self.dpi, layout="constrained")
        self.live = LiveFigure(self.figure)
        grid = self.figure.add_gridspec(3, 2, width_ratios=(1.2, 1), height_ratios=(1.3, 1, 0.8))
        magnitude = self.figure.add_subplot(grid[0, 0])
        phase = self.figure.add_subplot(grid[1:, 0], sharex=magnitude)
        self._bode_axes = [[magnitude], [phase]]
        self._y_axes = self.figure.add_subplot(grid[:2, 1])
        self._u_axes = self.figure.add_subplot(grid[2, 1], sharex=self._y_axes)
        nan = np.full(self.omega.size, np.nan)
        self._magnitude = magnitude.semilogx(self.omega, nan, label="L = G Gr")[0]
        self._phase = phase.semilogx(self.omega, nan)[0]
        self.live.animate(self._magnitude, self._phase)
        magnitude.axhline(0.0, color="0.2", linewidth=0.6)
        phase.axhline(-180.0, color="0.2", linewidth=0.6)
        magnitude.set_ylabel("Magnitude [dB]")
        phase.set_ylabel("Phase [deg]")
        phase.set_xlabel("Frequency [rad/s]")
        phase.set_xlim(self.omega[0], self.omega[-1])
        for ax in (magnitude, phase):
            ax.grid(True, which="both", linewidth=0.3)
        magnitude.set_title("L = G Gr: crossovers (dotted), antiresonance (dashed)", fontsize=9)
        self._crossovers = _MarkPool(self.live, (magnitude, phase), self.CROSSOVER_MARKS, color="crimson",
                                     linestyle=":", linewidth=1.0)
        self._antiresonance = [ax.axvline(1.0, color="0.4", linestyle="--", linewidth=0.8) for ax in (magnitude, phase)]
        self.live.animate(*self._antiresonance)
        t = np.arange(self._reference.size) * self.spec.Ts
        self._y_axes.plot(t, self._reference, "k--", linewidth=0.8, label="reference")
        self._speed = self._y_axes.plot(t, np.full(t.size, np.nan), label="speed y")[0]
        self._y_axes.set_ylabel("speed [rad/s]")
        self._y_axes.set_title("closed-loop reference step (simulator)", fontsize=9)
        self._y_axes.legend(fontsize=8, loc="lower right")
        self._u_axes.axhspan(-self.spec.u_max, self.spec.u_max, color="green", alpha=0.08)
        self._command = self._u_axes.plot(t, np.full(t.size, np.nan), color="crimson", linewidth=1.0,
                                          label="command before the clamp")[0]
        self.live.animate(self._speed, self._command)
        self._u_axes.set_ylabel("u [V]")
        self._u_axes.set_xlabel("time t [s]")
        self._y_axes.set_xlim(t[0], t[-1])
        for ax in (self._y_axes, self._u_axes):
            ax.grid(True, linewidth=0.4)

    def _on_slider(self, change):
        self.update()

    def _model(self, J):
        if J not in self._models:
            G, _ = transfer_functions(replace(self.params, J=J))
            self._models[J] = (G, _response(G, self.omega))
        return self._models[J]

    def update(self):
        """Recompute margins, step response and verdict for the sliders' values and redraw what changed."""
        from .pi import PI, check_design, printed, simulate_pi_loop

        # divided, not times 1e-6: the slider's 402 is then exactly the notebook's 402e-6, so the design check's
        # fastest design (computed once per set of constants) is the one check(7) already computed
        params = replace(self.params, J=self.j_slider.value / 1e6)
        pi = PI(self.kp_slider.value, self.ki_slider.value)
        G, G_response = self._model(params.J)
        self.report = check_design(pi, params, self.spec)
        self.margins = self.report.margins
        L = G_response * pi.Kp * (1 + pi.Ki / (1j * self.omega))
        dB = 20 * np.log10(np.abs(L))
        self._magnitude.set_ydata(dB)
        self._phase.set_ydata(_phase_degrees(L, -90.0))
        (magnitude,), (phase,) = self._bode_axes
        magnitude.set_ylim(*_limits(dB.min(), dB.max(), 20.0, floor=-200.0, current=magnitude.get_ylim()))
        phase.set_ylim(-270, 90)
        phase.set_yticks(np.arange(-270, 91, 45))
        w_ar = self.report.antiresonance  # computed by the check already
        for line in self._antiresonance:
            line.set_xdata([w_ar, w_ar])
        self._crossovers.show(list(self.margins.crossovers[: self.CROSSOVER_MARKS]))
        # a single reference step, simulated with the clamped discrete PI
        y, _, raw = simulate_pi_loop(pi.discrete(self.spec.Ts, u_max=self.spec.u_max), self._reference, params=params)
        self._speed.set_ydata(y)
        self._command.set_ydata(raw)
        finite = np.isfinite(y)
        peak = float(np.abs(y[finite]).max()) if finite.any() else self.step_size
        self._y_axes.set_ylim(*_limits(min(0.0, float(y[finite].min()) if finite.any() else 0.0),
                                       max(1.2 * self.step_size, min(peak, 10 * self.step_size)), 20.0,
                                       current=self._y_axes.get_ylim()))
        limit = max(1.3 * self.spec.u_max, min(4 * self.spec.u_max, float(np.abs(raw).max()) * 1.1))
        self._u_axes.set_ylim(*_limits(-limit, limit, 10.0, current=self._u_axes.get_ylim()))
        m = self.margins
        crossings = ", ".join(f"{printed(w, 'crossover')} rad/s (PM {printed(p, 'phase margin')}°)"
                              for w, p in zip(m.crossovers, m.phase_margins))
        gm = "∞" if not np.isfinite(m.gain_margin) else f"{20 * np.log10(m.gain_margin):.1f} dB"
        self.readout.value = (f"<b>Kp = {pi.Kp:.3f}, Ki = {pi.Ki:.2f}, J = {params.J * 1e6:.0f}·10⁻⁶ kg m²</b>: "
                              f"gain crossovers {crossings or 'none'}; gain margin {gm}; "
                              f"antiresonance {printed(w_ar, 'crossover')} rad/s<br>" + self.report._repr_html_())
        self.image.value = self.live.render()
        return self


class FeedbackForm(widgets.VBox):
    """The lab's feedback form: a few ratings and comments, saved to a JSON file.

    Parameters
    ----------
    path : str or Path
        Where :meth:`save` writes the answers (replaced atomically).

    Attributes
    ----------
    ratings : dict of str -> ipywidgets.IntSlider
        1 (poor) to 5 (excellent).
    hours : ipywidgets.FloatText
        Time spent on the lab, h.
    comments : ipywidgets.Textarea
    save_button : ipywidgets.Button
    status : ipywidgets.HTML
        What happened at the last save.
    """

    QUESTIONS = {
        "preparation": "How well did the preparation tasks (1-7) prepare you for the lab?",
        "clarity": "How clear were the notebooks and their questions?",
        "model_vs_rig": "How much did comparing model and rig teach you?",
        "overall": "Overall, how would you rate the experiment?",
    }

    def __init__(self, path="flexlab-feedback.json"):
        from pathlib import Path

        self.path = Path(path)
        style = {"description_width": "initial"}
        self.ratings = {key: widgets.IntSlider(value=3, min=1, max=5, description=text, style=style,
                                               layout=widgets.Layout(width="640px"))
                        for key, text in self.QUESTIONS.items()}
        self.hours = widgets.FloatText(value=0.0, description="Hours spent on the lab:", style=style)
        self.comments = widgets.Textarea(placeholder="What should we keep, what should we change?",
                                         layout=widgets.Layout(width="640px", height="90px"))
        self.save_button = widgets.Button(description="Save feedback", button_style="primary")
        self.status = widgets.HTML()
        self.save_button.on_click(lambda _: self.save())
        super().__init__([*self.ratings.values(), self.hours, widgets.HTML("Comments:"), self.comments,
                          self.save_button, self.status])

    def values(self):
        """The form's current answers as a dict."""
        return {"ratings": {k: int(s.value) for k, s in self.ratings.items()}, "hours": float(self.hours.value),
                "comments": self.comments.value}

    def save(self):
        """Write the answers to :attr:`path`; report in :attr:`status`; return the path.

        Raises
        ------
        ValueError
            If the hours are negative or not finite (also shown in :attr:`status`).
        """
        import json
        import math

        from .atomicfile import write_atomic

        data = self.values()
        if not math.isfinite(data["hours"]) or data["hours"] < 0:
            self.status.value = "<span style='color:crimson'>Hours must be a number >= 0.</span>"
            raise ValueError(f"hours must be a finite number >= 0, got {data['hours']!r}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(self.path, json.dumps(data, indent=2))
        self.status.value = f"Saved to {self.path.name}. Thank you!"
        return self.path
