"""Benchmark: grading a class against bare papermill, the sandbox's cost, and the fixed cost of a call.

    python benchmarks/grading_benchmark.py [--submissions 20] [--repeats 2]

A batch of SUBMISSIONS students, each with one of the instructor's notebooks in rotation (01, 03, 04, 07, 08,
10: the heavy 07, 08 and 10 included), is

* graded by ``flexlab grade --jobs 2`` (sandboxed, the command as an instructor runs it, from its start),
* graded the same way with ``--no-sandbox``,
* executed by bare papermill, one notebook after the other (no grading, no sandbox),

taking turns, with the notebooks handed to other students (so another order) in every repeat. The fixed
cost of a call (the command's start, the first kernel) and the marginal cost per submission come from the
same batch graded with one submission and with all of them.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
SOURCES = ["01_transfer_functions.ipynb", "03_bode_analysis.ipynb", "04_poles_and_zeros.ipynb", "07_pi_design.ipynb",
           "08_frequency_response.ipynb", "10_pi_verification.ipynb"]


def make_class(folder, submissions, rotation):
    shutil.rmtree(folder, ignore_errors=True)
    paths = []
    for k in range(submissions):
        source = SOURCES[(k + rotation) % len(SOURCES)]
        target = folder / f"student{k:03d}" / source
        target.parent.mkdir(parents=True)
        shutil.copy(NOTEBOOKS / source, target)
        paths.append(target)
    return paths


def grade(folder, out, *options):
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "flexlab", "grade", str(folder), "--out", str(out), "--jobs", "2",
                           "--no-progress", *options], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"flexlab grade failed: {done.stderr[-2000:]}")
    rows = (out / "grades.csv").read_text().splitlines()[1:]
    return seconds, rows


def bare(paths, scratch):
    import papermill

    from flexlab.course.authoring.notebooks import ipc_kernel_manager

    start = time.perf_counter()
    for path in paths:
        papermill.execute_notebook(str(path), str(scratch / "bare.ipynb"), cwd=str(scratch), progress_bar=False,
                                   parameters={"results_file": str(scratch / "results.json")},
                                   kernel_manager_class=ipc_kernel_manager())
    return time.perf_counter() - start


def main(submissions=20, repeats=2):
    timings = {"sandboxed": [], "unsandboxed": [], "bare": [], "one": []}
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        rows = {}
        for repeat in range(repeats):
            paths = make_class(scratch / "class", submissions, repeat)
            make_class(scratch / "single", 1, repeat)
            steps = [("sandboxed", lambda: grade(scratch / "class", scratch / "out-s")),
                     ("unsandboxed", lambda: grade(scratch / "class", scratch / "out-u", "--no-sandbox")),
                     ("bare", lambda: (bare(paths, scratch), None)),
                     ("one", lambda: grade(scratch / "single", scratch / "out-1"))]
            steps = steps[repeat % len(steps):] + steps[: repeat % len(steps)]
            for name, run in steps:
                seconds, result = run()
                timings[name].append(seconds)
                if result is not None:
                    rows[name] = result
    median = {name: statistics.median(times) for name, times in timings.items()}
    marginal = (median["sandboxed"] - median["one"]) / max(1, submissions - 1)
    full = [r for r in rows["sandboxed"] if ",ok," in r]
    return {
        "submissions": submissions, "timings": {k: (min(v), statistics.median(v)) for k, v in timings.items()},
        "grade_vs_bare_papermill": median["sandboxed"] / median["bare"],
        "sandbox_overhead": median["sandboxed"] / median["unsandboxed"],
        "fixed_cost": median["one"] - marginal, "marginal_cost": marginal,
        "graded_ok": len(full), "same_rows": rows["sandboxed"] == rows["unsandboxed"],
    }


def lines(f):
    t = f["timings"]
    def s(pair):
        return f"min {pair[0]:6.1f} s, median {pair[1]:6.1f} s"

    return [f"{f['submissions']} submissions (01, 03, 04, 07, 08, 10 in rotation):",
            f"  flexlab grade --jobs 2, sandboxed:    {s(t['sandboxed'])}",
            f"  flexlab grade --jobs 2, --no-sandbox: {s(t['unsandboxed'])}",
            f"  bare papermill, one after the other:  {s(t['bare'])}",
            f"  a call: {f['fixed_cost']:.1f} s fixed (start, first kernel), then {f['marginal_cost']:.2f} s per submission",
            f"  {f['graded_ok']} graded ok; the same grades with and without the sandbox: {f['same_rows']}"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    figures = main(args.submissions, args.repeats)
    sys.exit(1 if _common.report("grading", figures, lines(figures)) else 0)
