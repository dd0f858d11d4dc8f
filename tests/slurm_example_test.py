"""examples/slurm: the job array's and the merge step's commands, run here as Slurm would run them, two shards.

Slurm runs a batch script with bash and the array's variables set; so does this test (``FLEXLAB`` points the
scripts at this interpreter's pack). The merged grades must be those of one grader over the whole class.
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from submissions import read_rows, write
from flexlab.course.grading.sandbox import sandbox_problem

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "slurm"
FLEXLAB = f"{sys.executable} -m flexlab"
SANDBOX = [] if sandbox_problem() is None else ["--no-sandbox"]


def the_class(folder, students=5):
    for k in range(students):
        write(folder / f"s{k}" / "03_bode_analysis.ipynb", [f"relative_degree_G = {2 if k % 2 else 3}"], 3)
    return folder


@pytest.fixture(autouse=True)
def node_tmp(monkeypatch):
    """The node's local TMPDIR, as Slurm sets it: short, for the kernels' socket paths."""
    folder = tempfile.mkdtemp(prefix="fl-node-")
    monkeypatch.setenv("NODE_TMPDIR", folder)
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def array_task(download, out, shard, count, *options, **popen):
    env = {**os.environ, "SLURM_ARRAY_TASK_ID": str(shard), "SLURM_ARRAY_TASK_COUNT": str(count),
           "SLURM_CPUS_PER_TASK": "1", "TMPDIR": os.environ["NODE_TMPDIR"], "FLEXLAB": FLEXLAB}
    command = ["bash", str(EXAMPLE / "grade.sbatch"), str(download), str(out), *SANDBOX, *options]
    if popen:
        return subprocess.Popen(command, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)
    return subprocess.run(command, env=env, capture_output=True, text=True)


def test_two_array_tasks_and_the_merge_give_the_whole_class(tmp_path):
    subs = the_class(tmp_path / "download")
    out = tmp_path / "graded"
    for shard in (1, 2):
        done = array_task(subs, out, shard, 2)
        assert done.returncode == 0, done.stderr[-2000:]
    shards = [read_rows(out / f"shard-{k}") for k in (1, 2)]
    assert shards[0] and shards[1] and not set(shards[0]) & set(shards[1])  # disjoint, neither empty
    merged = subprocess.run(["bash", str(EXAMPLE / "merge.sbatch"), str(out)], capture_output=True, text=True,
                            env={**os.environ, "FLEXLAB": FLEXLAB})
    assert merged.returncode == 0, merged.stderr[-2000:]
    whole = tmp_path / "one-grader"
    subprocess.run([sys.executable, "-m", "flexlab", "grade", str(subs), "--out", str(whole), "--no-progress",
                    *SANDBOX], check=True, capture_output=True)
    assert {k: (r["score"], r["status"]) for k, r in read_rows(out / "merged").items()} == {
        k: (r["score"], r["status"]) for k, r in read_rows(whole).items()}
    assert sorted(r["score"] for r in read_rows(whole).values()) == ["0", "0", "0", "1", "1"]
    # a re-submitted array task (or a requeued one) changes nothing that was finished
    again = array_task(subs, out, 1, 2)
    assert again.returncode == 0 and read_rows(out / "shard-1") == shards[0]


def test_the_time_limits_sigterm_keeps_finished_rows_and_the_requeued_task_finishes(tmp_path):
    subs = tmp_path / "download"
    write(subs / "quick" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    for k in range(3):
        write(subs / f"slow{k}" / "03_bode_analysis.ipynb", ["relative_degree_G = 2", "import time\ntime.sleep(60)"], 3)
    out = tmp_path / "graded"
    task = array_task(subs, out, 1, 1, "--timeout", "120", start_new_session=True)
    deadline = time.monotonic() + 90
    grades = out / "shard-1" / "grades.csv"
    while time.monotonic() < deadline and not (grades.exists() and "quick" in grades.read_text()):
        time.sleep(0.2)
    time.sleep(2.0)  # a slow one is running
    sent = time.monotonic()
    os.killpg(task.pid, signal.SIGTERM)  # Slurm signals every process of the step
    stdout, stderr = task.communicate(timeout=30)
    assert time.monotonic() - sent < 10 and task.returncode == 128 + signal.SIGTERM, stderr[-2000:]
    assert "terminated (SIGTERM)" in stderr and "--resume" in stderr and "Traceback" not in stderr
    assert list(read_rows(out / "shard-1")) == [("quick", "03_bode_analysis.ipynb")]
    for k in range(3):  # the requeued task: the slow ones now finish at once
        write(subs / f"slow{k}" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    requeued = array_task(subs, out, 1, 1, "--timeout", "120")
    assert requeued.returncode == 0, requeued.stderr[-2000:]
    assert len(read_rows(out / "shard-1")) == 4


def test_the_scratch_folder_must_be_a_folder(tmp_path, capsys):
    from flexlab.cli import main

    subs = the_class(tmp_path / "download", 1)
    with pytest.raises(SystemExit):
        main(["grade", str(subs), "--out", str(tmp_path / "out"), "--scratch", str(tmp_path / "nowhere"), *SANDBOX])
    assert "--scratch" in capsys.readouterr().err
