"""Run every benchmark at full size, print each goal with its figure, exit non-zero naming every missed goal.

    python benchmarks/run.py            (what `make bench` runs)

The goals are in benchmarks/goals.toml; each benchmark can also be run on its own.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported
import edition_benchmark

import frequency_benchmark
import grading_benchmark
import identification_benchmark
import rig_benchmark
import run_benchmark
import runall_benchmark
import tuner_benchmark

BENCHMARKS = [("rig", rig_benchmark), ("frequency", frequency_benchmark), ("tuner", tuner_benchmark),
              ("identification", identification_benchmark), ("grading", grading_benchmark),
              ("run", run_benchmark), ("runall", runall_benchmark), ("edition", edition_benchmark)]


def main():
    missed = []
    for name, module in BENCHMARKS:
        print(f"== {name} ({Path(module.__file__).name})", flush=True)
        figures = module.main()
        missed += _common.report(name, figures, module.lines(figures))
    if missed:
        print(f"\nmissed goals: {', '.join(missed)}")
        return 1
    print(f"\nall {len(_common.goals())} goals met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
