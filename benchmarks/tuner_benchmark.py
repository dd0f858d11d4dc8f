"""Benchmark: one update of the PI tuner against matplotlib alone redrawing the same figure.

    python benchmarks/tuner_benchmark.py

An update recomputes the model for the sliders' J, the margins of L, the design check (with the simulated
reference profile) and the step response, and redraws. The baseline draws exactly the same lines (taken
from the tuner's figure) on the same axes with plain matplotlib calls and renders the PNG, with nothing
computed. Both are measured in this run; the script prints the ratio (goal <= 1.5).
"""

from __future__ import annotations

import argparse
import time

import matplotlib

matplotlib.use("Agg")

from flexlab import PITuner  # noqa: E402
from flexlab.widgets import render_png  # noqa: E402


def snapshot(figure):
    """Every line of every axes: (axes, [(x, y, style)])."""
    return [(ax, [(line.get_xdata(), line.get_ydata(), dict(color=line.get_color(), linestyle=line.get_linestyle(),
                                                           linewidth=line.get_linewidth()))
                  for line in ax.get_lines()], ax.get_xscale(), ax.get_xlim(), ax.get_ylim()) for ax in figure.axes]


def redraw(tuner, lines):
    for ax, drawn, xscale, xlim, ylim in lines:
        ax.clear()
        for x, y, style in drawn:
            ax.plot(x, y, **style)
        ax.set_xscale(xscale)
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
    return render_png(tuner.figure, tuner.dpi)


def main(repeats=5):
    """Return the best times of a slider update and of the plain redraw, and their ratio."""
    tuner = PITuner()
    values = [0.20, 0.30]
    update_times = []
    for k in range(repeats):
        start = time.perf_counter()
        tuner.kp_slider.value = values[k % 2]
        update_times.append(time.perf_counter() - start)
    lines = snapshot(tuner.figure)
    redraw_times = []
    for _ in range(repeats):
        start = time.perf_counter()
        redraw(tuner, lines)
        redraw_times.append(time.perf_counter() - start)
    update, plain = min(update_times), min(redraw_times)
    return {"update": update, "redraw": plain, "ratio": update / plain}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    f = main(parser.parse_args().repeats)
    print(f"one slider update:              {f['update'] * 1e3:7.1f} ms")
    print(f"matplotlib redrawing the same:  {f['redraw'] * 1e3:7.1f} ms")
    print(f"ratio: {f['ratio']:.2f}   (goal <= 1.5)")
