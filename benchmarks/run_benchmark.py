"""Benchmark: ``flexlab run`` (what ``make run`` does) on every notebook, in parallel and one at a time.

    python benchmarks/run_benchmark.py [--repeats 1]

``flexlab run --jobs 2`` (the default on two cores) against ``--jobs 1``, each from the command's start, taking
turns. The README quotes the parallel figure as the time ``make run`` takes.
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


def run(out, jobs, notebooks=None):
    shutil.rmtree(out, ignore_errors=True)
    command = [sys.executable, "-m", "flexlab", "run", "--out", str(out), "--jobs", str(jobs), "--no-progress"]
    if notebooks:
        command += ["--notebooks", str(notebooks)]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"flexlab run failed: {done.stdout[-2000:]}{done.stderr[-2000:]}")
    return seconds, sorted(p.name for p in Path(out).glob("*.html"))


def main(repeats=1, notebooks=None):
    scratch = Path(tempfile.mkdtemp(prefix="flexlab-run-bench-"))
    try:
        times = _common.interleaved({"parallel": lambda: run(scratch / "parallel", 2, notebooks),
                                     "serial": lambda: run(scratch / "serial", 1, notebooks)}, repeats)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    parallel = statistics.median(times["parallel"])
    serial = statistics.median(times["serial"])
    pages = times["results"]["parallel"][1]
    return {"seconds_jobs_2": parallel, "seconds_jobs_1": serial, "parallel_vs_serial": parallel / serial,
            "notebooks": len(pages), "same_pages": pages == times["results"]["serial"][1]}


def lines(f):
    return [f"  flexlab run --jobs 2: {f['seconds_jobs_2']:.1f} s for {f['notebooks']} notebooks with HTML copies; "
            f"--jobs 1: {f['seconds_jobs_1']:.1f} s"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    figures = main(parser.parse_args().repeats)
    sys.exit(1 if _common.report("run", figures, lines(figures)) else 0)
