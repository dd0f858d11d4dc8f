"""The benchmarks run at a small size, and each compares like with like: its baseline computes the same thing.

Timings are not tested (they belong to `make bench` and benchmarks/goals.toml); what is tested is that the
figures a reader would quote compare equal work.
"""

import importlib.util
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))


def load(name):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_goal_names_a_benchmark_and_a_figure_it_reports():
    import _common

    names = {"rig", "frequency", "tuner", "grading", "run", "runall", "edition", "identification"}
    for goal in _common.goals():
        assert goal["benchmark"] in names and goal["what"] and ("at_least" in goal) != ("at_most" in goal)
    assert _common.verdicts("tuner", {"update_vs_draw": 2.0})[0][2] is False  # a goal can fail
    assert [v[2] for v in _common.verdicts("tuner", {})] == [False] * 3  # and a missing figure is a miss


def test_rig_benchmark_compares_the_same_physics_and_the_same_samples():
    f = load("rig_benchmark").main(duration=4.0, repeats=1)
    assert f["rig_seconds"] == 4.0
    assert f["difference_to_flexlab"] < 0.01  # python-control's answer is flexlab's, to the friction model
    assert f["difference_radau_rk45"] < 1e-3  # the stiff and the explicit solver agree with each other
    assert f["cogging_difference_to_flexlab"] < 0.01 and f["cogging_cost"] > 0  # and with motor 1 cogging
    assert f["closed_loop_samples_differing"] == 0  # the fast path gives the stepped samples
    assert f["open_loop_realtime"] > 0 and f["closed_loop_rig_speedup"] > 0


def test_frequency_benchmark_methods_agree():
    f = load("frequency_benchmark").main(sizes=(1_000, 20_000), repeats=1, memory=2_000_000, sweep=False)
    assert f["difference"] < 1e-9
    assert f["memory"]["difference"] < 1e-9
    for result in f["goertzel"].values():
        assert set(result["medians"]) == {"goertzel", "goertzel (cold)", "scipy.fft bin", "recurrence",
                                          "direct exponentials", "precomputed phasor"}


def test_tuner_benchmark_draws_the_same_figure():
    f = load("tuner_benchmark").main(updates=2)
    assert f["update"][1] > 0 and f["draw"][1] > 0 and f["passed_at_last_value"]


def test_identification_benchmark_fits_what_it_measured():
    from flexlab import sweep_frequencies

    f = load("identification_benchmark").main(repeats=1, omegas=sweep_frequencies(8), hold=3.0)
    assert f["frequencies"] == 8 and f["fit_seconds"] > 0
    assert set(f["fitted_errors"]) == {"frequency", "input_steps", "disturbance_steps"}
    assert f["smallest_improvement"] > 1  # the fitted model is the closer one, on every data set


@pytest.mark.skipif(__import__("flexlab.course.grading.sandbox", fromlist=["x"]).sandbox_problem() is not None,
                    reason="no sandbox here")
def test_grading_benchmark_grades_what_papermill_runs():
    f = load("grading_benchmark").main(submissions=2, repeats=1)
    assert f["graded_ok"] == 2 and f["same_rows"]


def test_run_benchmark_runs_the_same_notebooks_both_ways(tmp_path):
    import shutil

    folder = tmp_path / "nbs"
    folder.mkdir()
    shutil.copy(BENCHMARKS.parent / "notebooks" / "03_bode_analysis.ipynb", folder)
    f = load("run_benchmark").main(repeats=1, notebooks=folder)
    assert f["notebooks"] == 1 and f["same_pages"] and f["parallel_vs_serial"] > 0


@pytest.mark.skipif(__import__("flexlab.course.grading.sandbox", fromlist=["x"]).sandbox_problem() is not None,
                    reason="no sandbox here")
def test_runall_benchmark_times_every_cell_and_grades_what_it_ran():
    f = load("runall_benchmark").main(students=1, only=("07", "10"), repeats=2)
    # both graded through: task 10 reads the design task 7 saved, so the results file is handed in with them
    assert list(f["notebooks"]) == ["07", "10"] and f["graded_ok"] == 2
    for name, (start, imports, runall, (slowest, cell)) in f["notebooks"].items():
        assert 0 < imports <= runall and slowest <= runall and cell > 1 and start > 0
        low, high = f["runall_ranges"][name]  # the median of two runs lies between them
        assert low <= runall <= high
    assert f["reference_import_seconds"] > 0 and f["reference_loop_seconds"] > 0  # the machine's speed, printed
