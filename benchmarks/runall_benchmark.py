"""Benchmark: Run All as a student meets it, and a class of 200 graded on two cores.

    python benchmarks/runall_benchmark.py [--students 4] [--repeats 3]

Every released notebook, its required answers filled in (the instructor's solutions, the optional cells left as
released), runs in the released order in one workspace that shares its results file, as a student's Run All
does it: the kernel is started, then every cell executed, each cell timed. The kernels run with
``PYTHONDONTWRITEBYTECODE=1`` (containers and some hubs set it): what the set-up compiled is all they have. Each
notebook runs REPEATS times in a row, each time in a kernel of its own, and its figures are the medians (as every
benchmark's are): one Run All of the same notebook on the same machine varies by a quarter from one minute to
the next, the slowest and the fastest are printed beside the median.

Then STUDENTS copies of that workspace (its notebooks and its results file, as a student hands them in) are
graded by ``flexlab grade --jobs 2`` (sandboxed, from the command's start), and the class of 200 is extrapolated
from it; the summary says how many graded "ok" (a run that stops early costs the grader less than a student's).
The grader's own cost of a notebook (its worker-seconds: the wall time times the two workers, over the notebooks)
is compared with what the same notebooks cost a student (kernel start and Run All), which the grader cannot do
without.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

ROOT = Path(__file__).resolve().parent.parent
CLASS = 200


def answered_workspace(work):
    """The released workspace with every required answer filled in from the sources; the released order."""
    import nbformat

    from flexlab.course.authoring.release import STUB, update_workspace

    update_workspace(work)
    order = []
    for source_path in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        mine = work / source_path.name
        nb = nbformat.read(mine, as_version=4)
        source = nbformat.read(source_path, as_version=4)
        for cell, theirs in zip(nb.cells, source.cells):
            optional = cell.source.lstrip().startswith("# Your code here (optional)")
            if cell.cell_type == "code" and STUB in cell.source and not optional:
                cell.source = theirs.source
        nbformat.write(nb, mine)
        order.append(mine)
    return order


def run_all(path):
    """(kernel start, import cell, Run All after the kernel started, slowest cell (s, index)) of one notebook."""
    import nbformat
    from nbclient import NotebookClient

    from flexlab.course.authoring.notebooks import ipc_kernel_manager

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(path.parent)}},
                            kernel_manager_class=ipc_kernel_manager())
    start = time.perf_counter()
    with client.setup_kernel():
        started = time.perf_counter()
        cells = []
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            before = time.perf_counter()
            client.execute_cell(cell, index)
            cells.append((time.perf_counter() - before, index + 1))
        finished = time.perf_counter()
    return started - start, cells[0][0], finished - started, max(cells[1:])  # the slowest after the imports


def machine_speed(repeats=3):
    """(a fresh interpreter's ``import scipy.signal``, a closed loop on the virtual rig over task 10's reference
    profile), seconds, the fastest of ``repeats`` each: this machine's speed at the time, printed beside the
    absolute goals. The same machine ran the notebooks twice as fast at one hour as at another, and the import
    alone does not show it (it stayed within 10 %, where the closed loop took 0.085 s and 0.16 s)."""
    from flexlab import PI, VirtualLab, run_closed_loop
    from flexlab.profiles import reference_steps

    imports, loops = [], []
    r, z = reference_steps()
    design = PI(0.2, 2.0).discrete()
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import scipy.signal"], check=True)
        imports.append(time.perf_counter() - start)
        start = time.perf_counter()
        run_closed_loop(VirtualLab(seed=1), design, r, z)
        loops.append(time.perf_counter() - start)
    return min(imports), min(loops)


def grade(folder, out, jobs=2):
    """(seconds, rows of grades.csv graded ok) of ``flexlab grade`` on a class folder."""
    import csv

    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "flexlab", "grade", str(folder), "--out", str(out), "--jobs",
                           str(jobs), "--no-progress"], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"flexlab grade failed: {done.stderr[-2000:]}")
    with open(out / "grades.csv", newline="", encoding="utf-8") as table:
        return seconds, sum(row["status"] == "ok" for row in csv.DictReader(table))


def median_run(runs):
    """Of repeated :func:`run_all` results of one notebook, the median of each figure (the slowest cell the median
    run's), and the range of its Run All."""
    import statistics

    by_runall = sorted(runs, key=lambda run: run[2])
    middle = by_runall[(len(runs) - 1) // 2]
    start, imports, runall = (statistics.median(run[k] for run in runs) for k in range(3))
    return (start, imports, runall, middle[3]), (by_runall[0][2], by_runall[-1][2])


def main(students=4, only=None, repeats=3):
    """The figures; ``only`` (task numbers as two-digit strings) runs a few notebooks, as the tests do."""
    from flexlab.results import DEFAULT_RESULTS_FILE

    previous = os.environ.get("PYTHONDONTWRITEBYTECODE")
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"  # the kernels inherit it
    scratch = Path(tempfile.mkdtemp(prefix="flexlab-runall-bench-"))
    reference = machine_speed()
    try:
        order = [p for p in answered_workspace(scratch / "work") if only is None or p.stem[:2] in only]
        notebooks, ranges = {}, {}
        for path in order:
            notebooks[path.stem[:2]], ranges[path.stem[:2]] = median_run([run_all(path) for _ in range(repeats)])
        for k in range(students):
            target = scratch / "class" / f"student{k:02d}"
            target.mkdir(parents=True)
            for path in order:
                shutil.copy(path, target / path.name)
            results = scratch / "work" / DEFAULT_RESULTS_FILE  # handed in beside the notebooks: task 10 reads it
            if results.exists():
                shutil.copy(results, target / results.name)
        seconds, graded_ok = grade(scratch / "class", scratch / "out")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        if previous is None:
            os.environ.pop("PYTHONDONTWRITEBYTECODE")
        else:
            os.environ["PYTHONDONTWRITEBYTECODE"] = previous
    graded = students * len(notebooks)
    student_cost = sum(start + runall for start, _, runall, _ in notebooks.values())
    per_notebook = 2 * seconds / graded
    return {
        "notebooks": notebooks, "runall_ranges": ranges, "repeats": repeats, "students": students, "grade_seconds": seconds, "graded_ok": graded_ok,
        "reference_import_seconds": reference[0], "reference_loop_seconds": reference[1],
        "runall_max_seconds": max(runall for _, _, runall, _ in notebooks.values()),
        "import_cell_max_seconds": max(imports for _, imports, _, _ in notebooks.values()),
        "kernel_start_seconds": max(start for start, _, _, _ in notebooks.values()),
        "grader_vs_student": per_notebook / (student_cost / len(notebooks)),
        "class_hours": seconds * CLASS / students / 3600,
    }


def lines(f):
    out = [f"  this machine now: a fresh interpreter imports scipy.signal in {f['reference_import_seconds']:.2f} s, "
           f"a closed loop on the virtual rig (task 10's reference profile) takes {f['reference_loop_seconds']:.3f} s",
           f"  medians of {f['repeats']} runs each",
           "  notebook  kernel start  import cell  Run All (fastest to slowest)  slowest cell after the imports"]
    for name, (start, imports, runall, (slowest, cell)) in f["notebooks"].items():
        low, high = f["runall_ranges"][name]
        out.append(f"  {name}        {start:9.2f}  {imports:11.2f}  {runall:7.2f} ({low:.2f} to {high:.2f})"
                   f"        {slowest:.2f} in cell {cell}")
    out.append(f"  {f['students']} students x {len(f['notebooks'])} notebooks graded (--jobs 2, sandboxed; "
               f"{f['graded_ok']} ran through) in "
               f"{f['grade_seconds']:.0f} s: a class of {CLASS} in {f['class_hours']:.2f} h; the grader's worker-"
               f"seconds per notebook are {f['grader_vs_student']:.2f} x a student's kernel start and Run All")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--students", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3, help="Run Alls of each notebook, whose medians count")
    arguments = parser.parse_args()
    figures = main(arguments.students, repeats=arguments.repeats)
    sys.exit(1 if _common.report("runall", figures, lines(figures)) else 0)
