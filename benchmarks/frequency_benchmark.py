"""Benchmark: the frequency-response sweep on the virtual rig, and the Goertzel algorithm.

    python benchmarks/frequency_benchmark.py

Prints, each measured in this run:

* rig time / wall time of the full default sweep on VirtualLab      (goal >= 1000)
* goertzel on 1e6 samples against the direct DFT sum (np.exp, then one dot product)   (goal: >= 2x faster)
* goertzel against one plain pass over the data (x.sum(), the memory limit)            (reported)
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

from flexlab import VirtualLab, goertzel, measure_frequency_response, sweep_frequencies


def best(function, number, repeat=5):
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number


def main(samples=1_000_000, frequencies=0, repeat=5):
    """Return the measured figures (seconds and ratios)."""
    rig = VirtualLab()
    omegas = sweep_frequencies(frequencies)
    holder = {}

    def sweep():
        holder["fr"] = measure_frequency_response(rig, omegas, progress=False)

    sweep_wall = best(sweep, 1, max(1, repeat // 2))
    lab_time = holder["fr"].lab_time
    x = np.random.default_rng(1).normal(size=samples)
    omega, Ts = 7.03, 1e-3
    n = np.arange(samples)
    t_goertzel = best(lambda: goertzel(x, omega, Ts), 3, repeat)
    t_direct = best(lambda: 2 / samples * (x @ np.exp(-1j * omega * Ts * n)), 3, repeat)
    t_sum = best(lambda: x.sum(), 3, repeat)
    return {
        "lab_time": lab_time, "sweep_wall": sweep_wall, "sweep_ratio": lab_time / sweep_wall,
        "goertzel": t_goertzel, "direct": t_direct, "sum": t_sum,
        "speedup_over_direct": t_direct / t_goertzel, "ratio_to_sum": t_goertzel / t_sum,
        "difference": abs(goertzel(x, omega, Ts) - 2 / samples * (x @ np.exp(-1j * omega * Ts * n))),
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    args = parser.parse_args()
    f = main(args.samples)
    print(f"full sweep: {f['lab_time']:.0f} s of rig time in {f['sweep_wall'] * 1e3:.0f} ms")
    print(f"  rig time / wall time: {f['sweep_ratio']:.0f}   (goal >= 1000)")
    print(f"goertzel on {args.samples:.0e} samples: {f['goertzel'] * 1e3:.2f} ms; direct DFT sum {f['direct'] * 1e3:.2f} ms; "
          f"x.sum() {f['sum'] * 1e3:.3f} ms")
    print(f"  speed-up over the direct sum: {f['speedup_over_direct']:.1f}x   (goal >= 2)")
    print(f"  time relative to one pass x.sum(): {f['ratio_to_sum']:.1f}x   (the memory limit: reported)")
    print(f"  |goertzel - direct sum| = {f['difference']:.1e}")
