"""Benchmark: a slider update of the PI tuner (and of the inertia explorer) against one bare draw of its figure.

    python benchmarks/tuner_benchmark.py [--updates 30]

An update recomputes the design check (margins, the reference profile), the step response and the curves,
and renders the PNG the widget shows. The baseline is one ``canvas.draw()`` of the same figure with every
line drawn (what matplotlib alone needs to show it once, without computing anything or encoding a PNG).
Updates and baseline draws take turns, so that load on the machine affects both alike; the script prints
the median and the min of each and their ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

import matplotlib

matplotlib.use("Agg")

from flexlab import InertiaExplorer, PITuner


def bare_draw(live):
    """One full canvas.draw() of a LiveFigure's figure with all its lines (none left to blitting)."""
    for artist in live.artists:
        artist.set_animated(False)
    start = time.perf_counter()
    live.canvas.draw()
    seconds = time.perf_counter() - start
    for artist in live.artists:
        artist.set_animated(True)
    live._background = None  # the next update redraws its background, as after any full draw
    return seconds


def measure(widget, slider, values, updates):
    update_times, draw_times = [], []
    for k in range(updates):
        start = time.perf_counter()
        slider.value = values[k % len(values)]
        update_times.append(time.perf_counter() - start)
        # rebuild the background outside the timing: one full redraw per baseline draw would not be an update
        widget.live.render()
        draw_times.append(bare_draw(widget.live))
        widget.live.render()
    return update_times, draw_times


def main(updates=30):
    tuner = PITuner()
    tuner_updates, tuner_draws = measure(tuner, tuner.kp_slider, [0.20, 0.30, 0.25, 0.22, 0.28], updates)
    explorer = InertiaExplorer()
    explorer_updates, explorer_draws = measure(explorer, explorer.slider, [500, 700, 402, 900, 300, 804], updates)
    median = statistics.median
    return {
        "update": (min(tuner_updates), median(tuner_updates)), "draw": (min(tuner_draws), median(tuner_draws)),
        "update_ms": 1e3 * median(tuner_updates), "update_vs_draw": median(tuner_updates) / median(tuner_draws),
        "explorer_update": (min(explorer_updates), median(explorer_updates)),
        "explorer_draw": (min(explorer_draws), median(explorer_draws)),
        "explorer_vs_draw": median(explorer_updates) / median(explorer_draws),
        "passed_at_last_value": tuner.report.passed,
    }


def lines(f):
    def ms(pair):
        return f"min {1e3 * pair[0]:6.1f} ms, median {1e3 * pair[1]:6.1f} ms"

    return [f"PITuner update:          {ms(f['update'])}", f"  bare canvas.draw():    {ms(f['draw'])}",
            f"InertiaExplorer update:  {ms(f['explorer_update'])}", f"  bare canvas.draw():    {ms(f['explorer_draw'])}"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=30)
    figures = main(parser.parse_args().updates)
    sys.exit(1 if _common.report("tuner", figures, lines(figures)) else 0)
