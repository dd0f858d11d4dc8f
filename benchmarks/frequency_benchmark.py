"""Benchmark: the Goertzel against fair baselines, the memory bound, and the sweep's speed and accuracy.

    python benchmarks/frequency_benchmark.py [--repeats 5]

* ``goertzel`` (blocks; its weights cached, as a sweep uses it: input and output, window after window, at
  one frequency) against the baselines that compute the same sum from the signal: a ``scipy.fft`` bin (the
  window spans whole periods, so the bin is exact), the classic recurrence (``lfilter``) and the direct
  exponentials; beside them a precomputed phasor's dot product (the same arithmetic without validation),
  and goertzel with its cache cleared. N = 1e3, 1e5, 1e6; BLAS runs on one thread (``_common``), for both.
* The memory bound: goertzel over 32e6 samples (256 MB, beyond any cache) against ``x.sum()`` of the same
  array, which reads it once.
* The default sweep: on the rig, rig seconds per wall second; on the simulator, the error against the exact
  ZOH model and the rig time it takes.

Every comparison is interleaved over the repeats, and all methods must give the same number (to 1e-5: the
recurrence loses digits over long signals, which is why the pack sums in blocks).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

import control
import numpy as np
import scipy.fft

from flexlab import LinearPlant, VirtualLab, goertzel, measure_frequency_response, state_space
from flexlab.goertzel import _weights

TS = 1e-3


def _signal(n, periods=7):
    omega = 2 * math.pi * periods / (n * TS)
    return omega, 3.0 * np.cos(omega * np.arange(n) * TS + 0.3) + 0.5, periods


def compare_goertzel(n, repeats):
    omega, x, periods = _signal(n)
    phasor = np.exp(-1j * omega * TS * np.arange(n))
    inner = max(1, int(2e5 // n))  # calls per timing, so that small sizes are timed above the clock's grain

    def timed(function):
        def run():
            for _ in range(inner):
                value = function()
            return value
        return run

    def cold():
        _weights.cache_clear()
        return goertzel(x, omega, TS)

    functions = {
        "goertzel": timed(lambda: goertzel(x, omega, TS)),
        "goertzel (cold)": timed(cold),
        "scipy.fft bin": timed(lambda: 2.0 / n * scipy.fft.rfft(x)[periods]),
        "recurrence": timed(lambda: goertzel(x, omega, TS, method="recurrence")),
        "direct exponentials": timed(lambda: 2.0 / n * (x @ np.exp(-1j * omega * TS * np.arange(n)))),
        "precomputed phasor": timed(lambda: 2.0 / n * (x @ phasor)),
    }
    goertzel(x, omega, TS)  # warm the cache, as the second call of a sweep's window finds it
    times = _common.interleaved(functions, repeats)
    exact = 3.0 * np.exp(0.3j)
    difference = max(abs(complex(value) - exact) for value in times.pop("results").values())
    medians = {name: _common.spread(seconds)[1] / inner for name, seconds in times.items()}
    minima = {name: _common.spread(seconds)[0] / inner for name, seconds in times.items()}
    best = min(medians[name] for name in ("scipy.fft bin", "recurrence", "direct exponentials"))
    return {"medians": medians, "minima": minima, "ratio": medians["goertzel"] / best, "difference": difference}


def memory_bound(repeats, n=32_000_000):
    omega, x, _ = _signal(n)
    times = _common.interleaved({"goertzel": lambda: goertzel(x, omega, TS), "x.sum()": lambda: x.sum()}, repeats)
    value = times.pop("results")["goertzel"]
    return {"goertzel": _common.spread(times["goertzel"]), "sum": _common.spread(times["x.sum()"]),
            "ratio": _common.spread(times["goertzel"])[1] / _common.spread(times["x.sum()"])[1],
            "difference": abs(value - 3.0 * np.exp(0.3j)), "bytes": x.nbytes}


def main(sizes=(1_000, 100_000, 1_000_000), repeats=5, memory=32_000_000, sweep=True):
    figures = {"goertzel": {}}
    for n in sizes:
        result = compare_goertzel(n, repeats)
        figures["goertzel"][n] = result
        figures[f"goertzel_vs_best_baseline_{n:.0e}".replace("+0", "")] = result["ratio"]
    figures["difference"] = max(r["difference"] for r in figures["goertzel"].values())
    if memory:
        figures["memory"] = memory_bound(max(3, repeats // 2), memory)
        figures["goertzel_vs_memory_bound"] = figures["memory"]["ratio"]
    if sweep:
        rig_times = _common.interleaved({"rig": lambda: measure_frequency_response(VirtualLab(), progress=False)},
                                        max(3, repeats // 2))
        fr = rig_times["results"]["rig"]
        figures["sweep_realtime"] = fr.lab_time / _common.spread(rig_times["rig"])[1]
        simulated = measure_frequency_response(LinearPlant(), progress=False)
        sampled = control.sample_system(state_space()[0, 0], TS, method="zoh")
        exact = sampled(np.exp(1j * simulated.omega * TS))
        figures["sweep_magnitude_error"] = float(np.abs(np.abs(simulated.response) / np.abs(exact) - 1).max())
        figures["sweep_phase_error"] = float(np.degrees(np.abs(np.angle(simulated.response / exact))).max())
        notch = np.abs(exact) < 0.5
        figures["sweep_notch_error"] = float(np.abs(simulated.response - exact)[notch].max())
        figures["sweep_lab_minutes"] = simulated.lab_time / 60
        figures["rig_sweep_minutes"] = fr.lab_time / 60
        figures["rig_sweep_spread"] = float(fr.spread.max())
    return figures


def lines(f):
    out = ["goertzel against the baselines (median per call; BLAS on one thread):"]
    for n, result in f["goertzel"].items():
        cells = ", ".join(f"{name} {1e6 * t:.1f} µs" for name, t in result["medians"].items())
        out.append(f"  N = {n:.0e}: {cells}")
    out.append(f"  all methods agree to {f['difference']:.1e}")
    if "memory" in f:
        m = f["memory"]
        out.append(f"memory bound, {m['bytes'] / 1e6:.0f} MB: goertzel {1e3 * m['goertzel'][1]:.1f} ms, x.sum() "
                   f"{1e3 * m['sum'][1]:.1f} ms ({m['bytes'] / m['sum'][1] / 1e9:.1f} GB/s)")
    if "sweep_realtime" in f:
        out.append(f"default sweep: rig {f['rig_sweep_minutes']:.1f} min of rig time at {f['sweep_realtime']:.0f}x real "
                   f"time, spread up to {100 * f['rig_sweep_spread']:.2f} %; simulator {f['sweep_lab_minutes']:.1f} min, "
                   f"{100 * f['sweep_magnitude_error']:.3f} % / {f['sweep_phase_error']:.3f}° from the ZOH model, "
                   f"{f['sweep_notch_error']:.1e} in the notch")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    figures = main(repeats=parser.parse_args().repeats)
    sys.exit(1 if _common.report("frequency", figures, lines(figures)) else 0)
