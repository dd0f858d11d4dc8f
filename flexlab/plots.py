"""Figures for the tasks: Bode diagrams with the antiresonance and resonance marked, pole-zero maps.

All drawing goes through python-control's current plotting API
(``control.bode_plot`` and ``control.pole_zero_plot``, which return a
``ControlPlot``). When no axes are given, a new pyplot figure is made, so the
notebooks' inline backend shows it; the widgets pass axes of their own
figures instead.
"""

from __future__ import annotations

import math

import numpy as np
import control
import matplotlib.pyplot as plt

from .model import antiresonance_frequency, resonance_frequency

__all__ = ["DEFAULT_OMEGA", "bode_diagram", "mark_resonances", "mark_margins", "loop_diagram", "pole_zero_map",
           "plot_recordings", "plot_frequency_responses", "plot_correlation_test", "plot_frequency_residuals"]

#: Resolution of the figures made here: modest, so that notebooks committed with their outputs stay small.
FIGURE_DPI = 72

#: Frequency grid of the Bode diagrams, rad/s: 0.1 to 1000, dense enough for the sharp antiresonance.
DEFAULT_OMEGA = np.logspace(-1, 3, 2000)


def _systems_and_labels(systems, labels):
    if isinstance(systems, control.LTI):
        systems = [systems]
    systems = list(systems)
    if not systems or not all(isinstance(s, control.LTI) for s in systems):
        raise TypeError("systems must be a python-control LTI system or a non-empty list of them")
    if labels is None:
        labels = [s.name for s in systems]
    elif isinstance(labels, str):
        labels = [labels]
    if len(labels) != len(systems):
        raise ValueError(f"labels must have one entry per system: {len(systems)} systems, {len(labels)} labels")
    return systems, list(labels)


def mark_resonances(axes, G, color="0.4", label_height=0.04):
    """Draw the antiresonance and resonance of ``G`` as dashed lines on each of ``axes``.

    Parameters
    ----------
    axes : sequence of matplotlib.axes.Axes
        The first axes (the magnitude plot) also gets a text label per line.
    G : control.LTI or FrequencyResponse
        The system whose complex zero and pole pairs give the frequencies, or a
        measurement whose notch and peak give them; a feature it lacks is skipped.
    color : str, optional
        Line colour.
    label_height : float, optional
        Height of the labels in the magnitude plot, as a fraction of its axes.

    Returns
    -------
    dict
        ``{"antiresonance": w or None, "resonance": w or None}`` in rad/s.
    """
    found = {}
    if isinstance(G, control.LTI):
        finders = (("antiresonance", lambda: antiresonance_frequency(G)), ("resonance", lambda: resonance_frequency(G)))
    else:  # a measurement: where its notch and its peak lie
        finders = (("antiresonance", G.antiresonance), ("resonance", G.resonance))
    for feature, finder in finders:
        try:
            w = finder()
        except ValueError:
            found[feature] = None
            continue
        found[feature] = w
        for ax in axes:
            ax.axvline(w, color=color, linestyle="--", linewidth=0.8)
        # both labels low in the magnitude plot, on either side of the pair of lines
        axes[0].text(
            w, label_height, f" {feature} \n {w:.2f} rad/s ", transform=axes[0].get_xaxis_transform(),
            va="bottom", ha="left" if feature == "resonance" else "right", fontsize=8, color=color,
        )
    return found


def bode_diagram(systems, labels=None, omega=None, mark=None, ax=None, title=None):
    """Bode diagram (magnitude in dB, phase in degrees) of one or more SISO systems.

    Parameters
    ----------
    systems : control.LTI or list of control.LTI
        E.g. ``[G, Gz]``.
    labels : list of str, optional
        Legend entries; the systems' names by default.
    omega : array_like, optional
        Frequencies in rad/s; :data:`DEFAULT_OMEGA` by default.
    mark : control.LTI, list of control.LTI, or False, optional
        System (or systems) whose antiresonance and resonance are marked, each
        in the colour of its curve; by default the first one; False marks nothing.
    ax : array of matplotlib.axes.Axes, shape (2, 1), optional
        Axes to draw on; a new figure by default.
    title : str, optional
        Figure title.

    Returns
    -------
    control.ControlPlot
        ``.figure``, ``.axes`` and ``.lines`` of the plot.

    Examples
    --------
    >>> from flexlab import transfer_functions
    >>> G, Gz = transfer_functions()
    >>> cplt = bode_diagram([G, Gz])
    >>> cplt.axes.shape
    (2, 1)
    """
    systems, labels = _systems_and_labels(systems, labels)
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, dtype=float)
    if ax is None:
        _, ax = plt.subplots(2, 1, sharex=True, squeeze=False, figsize=(7, 5), layout="constrained", dpi=FIGURE_DPI)
    responses = [control.frequency_response(s, omega) for s in systems]
    cplt = control.bode_plot(responses, ax=ax, dB=True, label=labels, title=title or "")
    if mark is None:
        mark = systems[0]
    if mark is not False:
        marked = [mark] if isinstance(mark, control.LTI) else list(mark)
        colors = {id(s): line.get_color() for s, line in zip(systems, cplt.lines[0, 0])} if len(marked) > 1 else {}
        for k, system in enumerate(marked):
            mark_resonances(list(np.ravel(cplt.axes)), system, colors.get(id(system), "0.4"), 0.04 + 0.22 * k)
    return cplt


def mark_margins(axes, margins, antiresonance=None):
    """Mark every gain crossover of a loop and its phase margin on a Bode diagram of ``L``.

    Parameters
    ----------
    axes : sequence of two matplotlib.axes.Axes
        Magnitude (dB) and phase (degrees) axes.
    margins : flexlab.pi.LoopMargins
        From :func:`flexlab.loop_margins`.
    antiresonance : float, optional
        Drawn as a dashed line, the limit of the first crossover, rad/s.
    """
    from .pi import printed  # the report's decimals, where the phase margin is judged

    magnitude, phase = axes
    magnitude.axhline(0.0, color="0.2", linewidth=0.6)
    for wc, pm in zip(margins.crossovers, margins.phase_margins):
        for ax in (magnitude, phase):
            ax.axvline(wc, color="crimson", linestyle=":", linewidth=1.0)
        # the margin: from the nearest -180° (modulo 360°, as the curve is unwrapped) to the phase of L
        angle = _phase_at(phase, wc)
        edge = 360.0 * math.floor(angle / 360.0) + 180.0
        edge = edge if abs(edge - angle) <= 180.0 else edge - 360.0
        low, high = sorted(phase.get_ylim())
        if low <= edge <= high:
            phase.annotate("", xy=(wc, angle), xytext=(wc, edge),
                           arrowprops={"arrowstyle": "<->", "color": "crimson", "linewidth": 1.0})
            where = 0.5 * (angle + edge)
        else:  # -180° lies off the chart: label the crossover at the curve
            where = angle
        phase.text(wc * 1.06, where, f"PM {printed(pm, 'phase margin')}°", color="crimson", fontsize=8, va="center")
    if antiresonance is not None:
        for ax in (magnitude, phase):
            ax.axvline(antiresonance, color="0.4", linestyle="--", linewidth=0.8)
        magnitude.text(antiresonance, 0.04, " antiresonance ", transform=magnitude.get_xaxis_transform(),
                       ha="left", va="bottom", fontsize=8, color="0.4")


def _phase_at(ax, w):
    """The phase the first curve on ``ax`` shows at ``w`` (degrees, as unwrapped in the plot)."""
    line = ax.get_lines()[0]
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    return float(np.interp(w, x, y))


def loop_diagram(G, controller, omega=None, ax=None, title=None):
    """Bode diagram of ``L = G Gr`` with its gain crossovers, their phase margins and the antiresonance.

    Parameters
    ----------
    G : control.LTI
        The plant.
    controller : PI or DiscretePI
    omega : array_like, optional
    ax : array of matplotlib.axes.Axes, shape (2, 1), optional
    title : str, optional

    Returns
    -------
    control.ControlPlot
    """
    from .pi import PI, loop_margins

    pi = PI(controller.Kp, controller.Ki)
    margins = loop_margins(G, pi)
    cplt = bode_diagram([G * pi.tf()], labels=["L = G Gr"], omega=omega, mark=False, ax=ax)
    axes = list(np.ravel(cplt.axes))
    axes[0].set_title(title or f"L = G Gr for Kp = {pi.Kp:.3g}, Ki = {pi.Ki:.3g}: crossovers (dotted) and phase margins",
                      fontsize=10)
    mark_margins(axes, margins, antiresonance_frequency(G))
    return cplt


def pole_zero_map(systems, labels=None, zoom=(-1.2, 0.3, -9.0, 9.0), ax=None, title=None):
    """Pole-zero map, whole and zoomed on the lightly damped pairs.

    Poles are crosses, zeros circles. Each later system is drawn with smaller
    markers, so that coinciding poles (those of ``G`` and ``Gz``) stay visible.

    Parameters
    ----------
    systems : control.LTI or list of control.LTI
    labels : list of str, optional
    zoom : tuple of 4 floats or None, optional
        ``(re_min, re_max, im_min, im_max)`` of the zoomed panel; None draws
        only the whole map.
    ax : sequence of matplotlib.axes.Axes, optional
        One axes (whole map) or two (whole, zoom).
    title : str, optional

    Returns
    -------
    list of matplotlib.axes.Axes
    """
    systems, labels = _systems_and_labels(systems, labels)
    panels = 1 if zoom is None else 2
    if ax is None:
        _, ax = plt.subplots(1, panels, figsize=(7 if panels == 2 else 4.5, 3.6), layout="constrained", dpi=FIGURE_DPI)
    axes = list(np.atleast_1d(ax))
    if len(axes) != panels:
        raise ValueError(f"ax must hold {panels} axes for zoom={zoom!r}, got {len(axes)}")
    for k, (system, label) in enumerate(zip(systems, labels)):
        for a in axes:
            control.pole_zero_plot(system, ax=a, label=label, marker_size=9 - 3 * min(k, 2), title="")
    axes[0].set_title("pole-zero map" if title is None else title, fontsize=10)
    if panels == 2:
        re_min, re_max, im_min, im_max = zoom
        axes[1].set_xlim(re_min, re_max)
        axes[1].set_ylim(im_min, im_max)
        axes[1].set_title("zoom on the oscillatory pairs", fontsize=10)
        if axes[1].get_legend() is not None:
            axes[1].get_legend().remove()
    for a in axes:
        a.grid(True, linewidth=0.4)
        a.set_xlabel("Re s [1/s]")
    axes[0].set_ylabel("Im s [rad/s]")
    return axes



def plot_recordings(recordings, columns=("y", "u", "z"), title=None, ax=None):
    """Recordings over time, overlaid: e.g. ``{"virtual rig": rec, "model": sim}``.

    Parameters
    ----------
    recordings : dict of str -> Recording
        Label -> recording; drawn in order, so put the measurement first.
    columns : sequence of {"y", "r", "u", "z"}
        One panel each, sharing the time axis; the reference (if any) is drawn
        dashed in the ``y`` panel.
    title : str, optional
    ax : sequence of matplotlib.axes.Axes, optional
        One per column.

    Returns
    -------
    list of matplotlib.axes.Axes
    """
    from .recording import UNITS

    if not isinstance(recordings, dict) or not recordings:
        raise TypeError("recordings must be a non-empty dict of label -> Recording")
    columns = list(columns)
    unknown = [c for c in columns if c not in ("y", "r", "u", "z")]
    if unknown:
        raise ValueError(f"columns must be among 'y', 'r', 'u', 'z', got {unknown}")
    if ax is None:
        heights = [2.2 if c in ("y", "r") else 1.0 for c in columns]
        _, ax = plt.subplots(len(columns), 1, sharex=True, figsize=(8, 1.2 + 1.4 * sum(heights)),
                             gridspec_kw={"height_ratios": heights}, layout="constrained", squeeze=False,
                             dpi=FIGURE_DPI)
        ax = ax[:, 0]
    axes = list(np.atleast_1d(ax))
    names = {"y": "speed y", "r": "reference r", "u": "voltage u", "z": "load current z"}
    for a, column in zip(axes, columns):
        for k, (label, rec) in enumerate(recordings.items()):
            a.plot(rec.t, getattr(rec, column), label=label, linewidth=1.0 if k == 0 else 1.3,
                   alpha=0.9 if k == 0 else 0.8)
        if column == "y":
            first = next(iter(recordings.values()))
            if not np.all(np.isnan(first.r)):
                a.plot(first.t, first.r, "k--", linewidth=0.8, label="reference r")
        a.set_ylabel(f"{names[column]} [{UNITS[column]}]")
        a.grid(True, linewidth=0.4)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time t [s]")
    if title:
        axes[0].set_title(title, fontsize=10)
    return axes


def plot_frequency_responses(measurements, models=None, omega=None, mark=None, ax=None, title=None, error_bars=True):
    """Measured frequency responses (markers) over model Bode diagrams (lines).

    Parameters
    ----------
    measurements : dict of str -> FrequencyResponse
        Label -> measurement.
    models : dict of str -> control.LTI, optional
        Label -> model, drawn as lines over ``omega``.
    omega : array_like, optional
        Frequencies of the model lines; :data:`DEFAULT_OMEGA` by default.
    mark : control.LTI, FrequencyResponse or False, optional
        What the antiresonance and resonance marks show: by default the first
        measurement's (where its notch and peak lie); False marks nothing.
    ax : array of matplotlib.axes.Axes, shape (2, 1), optional
    title : str, optional
    error_bars : bool, optional
        Draw each point's uncertainty as an error bar of one standard deviation: the one a fit weights the point
        by (:func:`flexlab.identification.point_uncertainty`: the measurement's own noise, and for a sweep what its
        transient left), in magnitude and in phase.

    Returns
    -------
    control.ControlPlot
        Of the last call to ``control.bode_plot`` (all on the same axes).
    """
    if not isinstance(measurements, dict) or not measurements:
        raise TypeError("measurements must be a non-empty dict of label -> FrequencyResponse")
    models = dict(models or {})
    if ax is None:
        _, ax = plt.subplots(2, 1, sharex=True, squeeze=False, figsize=(7, 5), layout="constrained", dpi=FIGURE_DPI)
    cplt = None
    if models:
        cplt = bode_diagram(list(models.values()), labels=list(models), omega=omega, mark=False, ax=ax)
    markers = "os^v"
    for k, (label, fr) in enumerate(measurements.items()):
        cplt = control.bode_plot(fr.to_frd(), None, markers[k % len(markers)], ax=ax, dB=True, label=label,
                                 markersize=4, markerfacecolor="none", title=title or "")
        if error_bars:
            from .identification import point_uncertainty

            # sigma of each part of the complex point: its magnitude's (radially) and, over |H|, its phase's
            relative = point_uncertainty(fr) / np.abs(fr.response)
            magnitude, phase = np.ravel(cplt.axes)[:2]
            color = magnitude.get_lines()[-1].get_color()
            dB = 20 * np.log10(fr.magnitude)
            low, high = 20 * np.log10(np.maximum(1 - relative, 1e-12)), 20 * np.log10(1 + relative)
            magnitude.errorbar(fr.omega, dB, yerr=[-low, high], fmt="none", ecolor=color, elinewidth=0.8, capsize=2)
            plotted = phase.get_lines()[-1].get_ydata()
            phase.errorbar(fr.omega, plotted, yerr=np.degrees(relative), fmt="none", ecolor=color, elinewidth=0.8,
                           capsize=2)
    if mark is None:
        mark = next(iter(measurements.values()))
    if mark is not False:
        mark_resonances(list(np.ravel(cplt.axes)), mark)
    return cplt


def plot_correlation_test(test, ax=None, title=None):
    """A residual test of :mod:`flexlab.validation`: each lag's correlation, and the band a residual that passes
    lies within (shaded).

    Parameters
    ----------
    test : flexlab.validation.CorrelationTest
    ax : matplotlib.axes.Axes, optional
    title : str, optional
        Default: what is tested, and whether it passed.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 2.6), layout="constrained", dpi=FIGURE_DPI)
    lag = test.lags * test.Ts
    ax.fill_between(lag, -test.band, test.band, color="0.88", step="mid", label=f"{test.level:.0%} band")
    ax.vlines(lag, 0, test.correlation, linewidth=1.0)
    ax.plot(lag, test.correlation, "o", markersize=3)
    ax.axhline(0, color="k", linewidth=0.5)
    ax.set_xlabel("lag [s]")
    ax.set_ylabel("correlation")
    ax.set_title(title or f"{test.what}: {'passes' if test.passed else 'fails'}", fontsize=9)
    ax.grid(True, linewidth=0.4)
    return ax


def plot_frequency_residuals(omega, residuals, ax=None, title=None):
    """A fit's residuals in units of each point's uncertainty (:func:`flexlab.validation.frequency_residuals`),
    real and imaginary parts over the frequency, with the ±2 band where about 95 % of them lie if the model is right.

    Returns
    -------
    matplotlib.axes.Axes
    """
    residuals = np.asarray(residuals, dtype=complex)
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 2.6), layout="constrained", dpi=FIGURE_DPI)
    ax.axhspan(-2, 2, color="0.88", label="±2σ")
    ax.semilogx(omega, residuals.real, "o", markersize=3, label="real part")
    ax.semilogx(omega, residuals.imag, "s", markersize=3, markerfacecolor="none", label="imaginary part")
    ax.axhline(0, color="k", linewidth=0.5)
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("residual / σ")
    ax.set_title(title or "residuals in units of their uncertainty", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, which="both", linewidth=0.4)
    return ax
