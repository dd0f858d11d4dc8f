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
from matplotlib.figure import Figure

from .formatting import format_roots
from .model import antiresonance_frequency, poles, resonance_frequency, transfer_functions, zeros
from .params import ShaftParams
from .plots import bode_diagram, pole_zero_map

__all__ = ["InertiaExplorer", "render_png"]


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
