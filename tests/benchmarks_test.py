"""The benchmark scripts run (on a short experiment) and their two models agree; timings are not tested."""

import importlib.util
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def load(name):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_rig_benchmark_runs_and_the_models_agree():
    figures = load("rig_benchmark").main(duration=4.0, repeats=1)
    assert figures["rig_seconds"] == 4.0
    assert figures["realtime_ratio"] > 0 and figures["speedup"] > 0
    # python-control's integration of the same physics (smoothed friction) as an independent check of the rig
    assert figures["max_difference"] < 0.01 * figures["max_speed"]


def test_frequency_benchmark_runs_and_goertzel_agrees():
    figures = load("frequency_benchmark").main(samples=20_000, frequencies=4, repeat=1)
    assert figures["lab_time"] > 0 and figures["sweep_ratio"] > 0
    assert figures["difference"] < 1e-12


def test_tuner_benchmark_runs():
    figures = load("tuner_benchmark").main(repeats=1)
    assert figures["update"] > 0 and figures["redraw"] > 0 and figures["ratio"] > 0


def test_grading_benchmark_runs():
    figures = load("grading_benchmark").main(submissions=2)
    assert figures["jobs1"] > 0 and figures["jobs2"] > 0 and figures["bare"] > 0
