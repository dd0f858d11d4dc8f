"""Interactive explorers: ipywidgets sliders whose figures follow the model.

Each explorer is an ``ipywidgets.VBox`` (so a notebook shows it by naming it)
with the sliders, a text readout and the figure rendered as a PNG into an
``Image`` widget. Rendering to PNG instead of into an ``Output`` widget keeps
the figure in the saved widget state and lets tests drive the callbacks
without a browser or a kernel: set ``explorer.slider.value`` (or call
``explorer.update(...)``) and read ``explorer.readout.value``,
``explorer.image.value`` and the figure's lines.
"""

from __future__ import annotations

import io
from dataclasses import replace

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure

from .formatting import format_roots
from .model import antiresonance_frequency, poles, resonance_frequency, transfer_functions, zeros
from .params import ShaftParams
from .plots import bode_diagram, pole_zero_map

__all__ = ["InertiaExplorer", "PITuner", "FeedbackForm", "render_png"]


def render_png(figure, dpi=72):
    """Render a matplotlib figure to PNG bytes.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    dpi : int, optional

    Returns
    -------
    bytes
    """
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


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
    >>> explorer.slider.value = 804          # J = 804e-6 kg m²
    >>> round(explorer.antiresonance, 2)
    3.53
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
        self.slider = widgets.FloatSlider(
            value=self.params.J * 1e6, min=J_min * 1e6, max=J_max * 1e6, step=2.0,
            description="J [10⁻⁶ kg m²]", readout_format=".0f", continuous_update=False,
            style={"description_width": "initial"}, layout=widgets.Layout(width="520px"),
        )
        self.readout = widgets.HTML()
        self.image = widgets.Image(format="png")
        self.figure = Figure(figsize=(9, 4.6), layout="constrained")
        grid = self.figure.add_gridspec(2, 2, width_ratios=(1.7, 1))
        self._bode_axes = [[self.figure.add_subplot(grid[0, 0])], [self.figure.add_subplot(grid[1, 0])]]
        self._pz_axes = self.figure.add_subplot(grid[:, 1])
        self.slider.observe(self._on_slider, names="value")
        super().__init__([self.slider, self.readout, self.image])
        self.update(self.params.J)

    def _on_slider(self, change):
        self.update(change["new"] * 1e-6)

    def update(self, J):
        """Recompute the model for inertia ``J`` (kg m²) and redraw.

        Raises
        ------
        ValueError, TypeError
            If ``J`` is not a positive finite number (from :class:`ShaftParams`).
        """
        params = replace(self.params, J=J)
        self.G, self.Gz = transfer_functions(params)
        self.antiresonance = antiresonance_frequency(self.G)
        self.resonance = resonance_frequency(self.G)
        for row in self._bode_axes:
            row[0].clear()
        self._pz_axes.clear()
        bode_diagram([self.G, self.Gz], ax=self._bode_axes)
        pole_zero_map([self.G, self.Gz], zoom=None, ax=[self._pz_axes], title="pole-zero map (pole at -1/T1 off the chart)")
        self._pz_axes.set_xlim(-1.2, 0.3)
        self._pz_axes.set_ylim(-9, 9)
        self.readout.value = (
            f"<b>J = {params.J * 1e6:.0f}·10⁻⁶ kg m²</b>: antiresonance {self.antiresonance:.3f} rad/s, "
            f"resonance {self.resonance:.3f} rad/s<br>poles of G and Gz: {format_roots(poles(self.G), 4)}"
            f"<br>zeros of G: {format_roots(zeros(self.G), 4)}; zeros of Gz: {format_roots(zeros(self.Gz), 4)}"
        )
        self.image.value = render_png(self.figure, self.dpi)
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
        Starting gains (default: the pack's reference design).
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

    def __init__(self, Kp=0.2563, Ki=2.115, params=None, spec=None, step=50.0, dpi=72):
        from .pi import DesignSpec

        self.params = ShaftParams() if params is None else params
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams or None, got {type(self.params).__name__}")
        self.spec = DesignSpec() if spec is None else spec
        self.step_size = step
        self.dpi = dpi
        common = dict(continuous_update=False, style={"description_width": "initial"}, layout=widgets.Layout(width="520px"))
        self.kp_slider = widgets.FloatSlider(value=Kp, min=0.01, max=2.0, step=0.001, readout_format=".3f",
                                             description="Kp [V s/rad]", **common)
        self.ki_slider = widgets.FloatSlider(value=Ki, min=0.0, max=10.0, step=0.01, readout_format=".2f",
                                             description="Ki [1/s]", **common)
        self.j_slider = widgets.FloatSlider(value=self.params.J * 1e6, min=min(100.0, self.params.J * 5e5),
                                            max=max(1600.0, self.params.J * 2e6), step=2.0, readout_format=".0f",
                                            description="J [10⁻⁶ kg m²]", **common)
        self.readout = widgets.HTML()
        self.image = widgets.Image(format="png")
        self.figure = Figure(figsize=(9.5, 5.2), layout="constrained")
        grid = self.figure.add_gridspec(3, 2, width_ratios=(1.2, 1), height_ratios=(1.3, 1, 0.8))
        self._bode_axes = [[self.figure.add_subplot(grid[0, 0])], [self.figure.add_subplot(grid[1:, 0])]]
        self._y_axes = self.figure.add_subplot(grid[:2, 1])
        self._u_axes = self.figure.add_subplot(grid[2, 1], sharex=self._y_axes)
        for slider in (self.kp_slider, self.ki_slider, self.j_slider):
            slider.observe(self._on_slider, names="value")
        super().__init__([self.kp_slider, self.ki_slider, self.j_slider, self.readout, self.image])
        self.update()

    def _on_slider(self, change):
        self.update()

    def update(self):
        """Recompute margins, step response and verdict for the sliders' values and redraw."""
        from .pi import PI, check_design, simulate_pi_loop
        from .profiles import staircase

        params = replace(self.params, J=self.j_slider.value * 1e-6)
        pi = PI(self.kp_slider.value, self.ki_slider.value)
        G, _ = transfer_functions(params)
        self.report = check_design(pi, params, self.spec)
        self.margins = self.report.margins
        L = G * pi.tf()
        for row in self._bode_axes:
            row[0].clear()
        bode_diagram(L, labels=["L = G Gr"], ax=self._bode_axes, mark=False)
        w_ar = self.report.antiresonance  # computed by the check already
        for ax in (self._bode_axes[0][0], self._bode_axes[1][0]):
            ax.axvline(w_ar, color="0.4", linestyle="--", linewidth=0.8)
            for wc in self.margins.crossovers:
                ax.axvline(wc, color="crimson", linestyle=":", linewidth=1.0)
        self._bode_axes[0][0].axhline(0.0, color="0.2", linewidth=0.6)
        self._bode_axes[0][0].set_title("L = G Gr: crossovers (dotted), antiresonance (dashed)", fontsize=9)
        # a single reference step, simulated with the clamped discrete PI
        r = staircase([0.0, self.step_size], [0.5, 4.5], self.spec.Ts)
        y, u, raw = simulate_pi_loop(pi.discrete(self.spec.Ts, u_max=self.spec.u_max), r, params=params)
        t = np.arange(r.size) * self.spec.Ts
        self._y_axes.clear()
        self._u_axes.clear()
        self._y_axes.plot(t, r, "k--", linewidth=0.8, label="reference")
        self._y_axes.plot(t, y, label="speed y")
        self._y_axes.set_ylabel("speed [rad/s]")
        self._y_axes.set_title("closed-loop reference step (simulator)", fontsize=9)
        self._y_axes.legend(fontsize=8, loc="lower right")
        self._u_axes.axhspan(-self.spec.u_max, self.spec.u_max, color="green", alpha=0.08)
        self._u_axes.plot(t, raw, color="crimson", linewidth=1.0, label="command before the clamp")
        self._u_axes.set_ylabel("u [V]")
        self._u_axes.set_xlabel("time t [s]")
        limit = max(1.3 * self.spec.u_max, min(4 * self.spec.u_max, float(np.abs(raw).max()) * 1.1))
        self._u_axes.set_ylim(-limit, limit)
        for ax in (self._y_axes, self._u_axes):
            ax.grid(True, linewidth=0.4)
        m = self.margins
        crossings = ", ".join(f"{w:.2f} rad/s (PM {p:.0f}°)" for w, p in zip(m.crossovers, m.phase_margins))
        gm = "∞" if not np.isfinite(m.gain_margin) else f"{20 * np.log10(m.gain_margin):.1f} dB"
        self.readout.value = (f"<b>Kp = {pi.Kp:.3f}, Ki = {pi.Ki:.2f}, J = {params.J * 1e6:.0f}·10⁻⁶ kg m²</b>: "
                              f"gain crossovers {crossings or 'none'}; gain margin {gm}; "
                              f"antiresonance {w_ar:.2f} rad/s<br>" + self.report._repr_html_())
        self.image.value = render_png(self.figure, self.dpi)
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
        import os
        import tempfile

        data = self.values()
        if not math.isfinite(data["hours"]) or data["hours"] < 0:
            self.status.value = "<span style='color:crimson'>Hours must be a number >= 0.</span>"
            raise ValueError(f"hours must be a finite number >= 0, got {data['hours']!r}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".feedback-", suffix=".json", dir=self.path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2)
        os.replace(tmp, self.path)
        self.status.value = f"Saved to {self.path.name}. Thank you!"
        return self.path
