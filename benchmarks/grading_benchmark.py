"""Benchmark: batch grading, in parallel and against bare papermill execution.

    python benchmarks/grading_benchmark.py [--submissions 20]

Builds SUBMISSIONS copies of the solution notebooks of tasks 1, 3 and 4 (in rotation) and measures, in
this run:

* grading them with --jobs 2 against --jobs 1                     (goal: >= 1.6x faster)
* the grader (--jobs 1) against papermill executing the same notebooks one after another
                                                                   (goal: overhead <= 1.25x)
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import papermill

from flexlab.course.grading import collect_submissions, grade_submissions

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
SOURCES = ["01_transfer_functions.ipynb", "03_bode_analysis.ipynb", "04_poles_and_zeros.ipynb"]


def main(submissions=20):
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        folder = scratch / "submissions"
        folder.mkdir()
        paths = []
        for k in range(submissions):
            target = folder / f"student{k:03d}" / SOURCES[k % len(SOURCES)]
            target.parent.mkdir()
            shutil.copy(NOTEBOOKS / SOURCES[k % len(SOURCES)], target)
            paths.append(target)
        timings = {}
        for jobs in (1, 2):
            start = time.perf_counter()
            grades = grade_submissions(collect_submissions(paths), scratch / f"grades{jobs}", jobs=jobs, progress=False)
            timings[jobs] = time.perf_counter() - start
            assert all(g.status == "ok" and g.score == g.max_score for g in grades)
        start = time.perf_counter()
        for path in paths:
            papermill.execute_notebook(str(path), str(scratch / "bare.ipynb"), cwd=str(scratch), progress_bar=False,
                                       parameters={"results_file": str(scratch / "results.json")})
        bare = time.perf_counter() - start
    return {"jobs1": timings[1], "jobs2": timings[2], "bare": bare, "parallel_speedup": timings[1] / timings[2],
            "overhead": timings[1] / bare}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=20)
    n = parser.parse_args().submissions
    f = main(n)
    print(f"{n} submissions: --jobs 1 {f['jobs1']:.1f} s, --jobs 2 {f['jobs2']:.1f} s, bare papermill {f['bare']:.1f} s")
    print(f"  speed-up of --jobs 2: {f['parallel_speedup']:.2f}x   (goal >= 1.6)")
    print(f"  grader overhead over papermill: {f['overhead']:.2f}x   (goal <= 1.25)")
