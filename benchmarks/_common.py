"""What the benchmarks share: pinned threads, interleaved repeats, min and median, the goals table.

Import this module before numpy: it pins the BLAS and OpenMP thread pools to one thread, so that a figure
does not depend on how busy the other core is (and flexlab and its baselines run under the same rule).
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import statistics
import time
import tomllib
from pathlib import Path

GOALS = Path(__file__).resolve().parent / "goals.toml"


def interleaved(functions, repeats):
    """Time each of ``functions`` (name -> callable) ``repeats`` times, taking turns, with a rotating order.

    Returns
    -------
    dict
        name -> list of seconds; the last result of each function under ``results``.
    """
    names = list(functions)
    times = {name: [] for name in names}
    results = {}
    for k in range(repeats):
        order = names[k % len(names):] + names[: k % len(names)]
        for name in order:
            start = time.perf_counter()
            results[name] = functions[name]()
            times[name].append(time.perf_counter() - start)
    times["results"] = results
    return times


def spread(seconds):
    """(min, median) of a list of times."""
    return min(seconds), statistics.median(seconds)


def goals(benchmark=None):
    """The goals of one benchmark (or all): a list of dicts with figure, at_least / at_most and what."""
    table = tomllib.loads(GOALS.read_text(encoding="utf-8"))["goal"]
    return [g for g in table if benchmark is None or g["benchmark"] == benchmark]


def verdicts(benchmark, figures):
    """(goal, value, met) for each goal of ``benchmark``; a missing figure is a missed goal."""
    out = []
    for goal in goals(benchmark):
        value = figures.get(goal["figure"])
        if value is None:
            out.append((goal, None, False))
        elif "at_least" in goal:
            out.append((goal, value, value >= goal["at_least"]))
        else:
            out.append((goal, value, value <= goal["at_most"]))
    return out


def report(benchmark, figures, lines=()):
    """Print a benchmark's measurements and each of its goals with the verdict; return the missed goals."""
    for line in lines:
        print(line)
    missed = []
    for goal, value, met in verdicts(benchmark, figures):
        bound = f">= {goal['at_least']:g}" if "at_least" in goal else f"<= {goal['at_most']:g}"
        shown = "missing" if value is None else f"{value:.4g}"
        print(f"  [{'met' if met else 'MISSED'}] {goal['figure']} = {shown} (goal {bound}): {goal['what']}")
        if not met:
            missed.append(f"{benchmark}.{goal['figure']}")
    return missed
