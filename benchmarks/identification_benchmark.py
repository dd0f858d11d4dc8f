"""Benchmark: identifying the virtual rig from the default recordings (task 8's sweep, task 9's steps, a ramp).

    python benchmarks/identification_benchmark.py [--repeats 3]

The measurements are made once (they are the rig's time, not the fit's); :func:`flexlab.identification.fit_rig`
is then timed on them: the frequency fit, the breakaway, the step fit and the intervals. The issue's goal is an
absolute one (a student waits for it in the notebook): at most 5 s on a 2-core machine. The fitted and the
nominal model's prediction errors are reported beside it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported


def measurements(seed=0, omegas=None, hold=8.0):
    """The default recordings of the virtual rig: (sweep, [input steps, load steps], ramp)."""
    from flexlab import VirtualLab, measure_frequency_response, record_profile, run_open_loop
    from flexlab.identification import breakaway_ramp

    rig = VirtualLab(seed=seed)
    sweep = measure_frequency_response(rig, omegas, progress=False)
    steps = [record_profile("input_steps", rig, hold=hold), record_profile("disturbance_steps", rig, hold=hold)]
    return sweep, steps, run_open_loop(rig, *breakaway_ramp())


def main(repeats=3, omegas=None, hold=8.0):
    from flexlab import ShaftParams
    from flexlab.identification import fit_rig, prediction_errors

    sweep, steps, ramp = measurements(omegas=omegas, hold=hold)
    times = _common.interleaved({"fit": lambda: fit_rig(sweep, steps, ramp=ramp)}, repeats)
    fit = times["results"]["fit"]
    fitted, nominal = prediction_errors(fit.lab, sweep, steps), prediction_errors(ShaftParams(), sweep, steps)
    return {"fit_seconds": statistics.median(times["fit"]), "fit_seconds_min": min(times["fit"]),
            "frequencies": int(sweep.omega.size), "fitted_errors": fitted, "nominal_errors": nominal,
            "smallest_improvement": min(nominal[k] / fitted[k] for k in fitted)}


def lines(f):
    shown = ", ".join(f"{k} {f['nominal_errors'][k]:.3g} -> {v:.3g}" for k, v in f["fitted_errors"].items())
    return [f"  fit_rig on the default recordings ({f['frequencies']} frequencies, both step profiles, a ramp): "
            f"{f['fit_seconds']:.2f} s (min {f['fit_seconds_min']:.2f} s)",
            f"  RMS errors, nominal -> fitted: {shown} (at least {f['smallest_improvement']:.0f}x smaller)"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    figures = main(parser.parse_args().repeats)
    sys.exit(1 if _common.report("identification", figures, lines(figures)) else 0)
