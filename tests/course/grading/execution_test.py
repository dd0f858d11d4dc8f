"""Tests of flexlab.course.grading.execution: one sandboxed run bounds the grader's memory and the notebook's time.

The grader's own memory stays within the output limit whatever a kernel sends (one huge message, many
frames, a flood of widget states), and a notebook's total time is bounded with the answers before it kept.
"""

import re
import subprocess
import sys

import pytest

from flexlab.course.grading.batch import collect_submissions, grade_submissions
from submissions import needs_sandbox, read_rows, write

pytestmark = needs_sandbox


GRADER_PEAK = """
import resource, sys
from flexlab.course.grading.batch import collect_submissions, grade_submissions
grade_submissions(collect_submissions([sys.argv[1]]), sys.argv[2], timeout=60, jobs=1, output_limit=5_000_000,
                  progress=False)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def grader_peak(tmp_path, name, cells):
    write(tmp_path / name / "s" / "03_bode_analysis.ipynb", cells, 3)
    done = subprocess.run([sys.executable, "-c", GRADER_PEAK, str(tmp_path / name), str(tmp_path / f"{name}-out")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return int(done.stdout.split()[-1]), read_rows(tmp_path / f"{name}-out")[("s", "03_bode_analysis.ipynb")]


def test_the_graders_memory_stays_within_the_output_limit_whatever_the_kernel_sends(tmp_path):
    ordinary, _ = grader_peak(tmp_path, "ordinary", ["relative_degree_G = 2"])
    hostile, row = grader_peak(tmp_path, "hostile", ["relative_degree_G = 2",
                                                     "display({'text/plain': 'm' * 400_000_000}, raw=True)"])
    assert row["status"] == "error" and "message larger than the output limit" in row["reason"]
    assert hostile <= ordinary + 5_000_000 + 100 * 2**20, (ordinary, hostile)


COMM = """from comm import create_comm
channel = create_comm(target_name="flood")
"""


@pytest.mark.parametrize("name, cell, reason", [
    # 200 buffers of 4 MB in one comm message: every frame below ZeroMQ's frame limit, 800 MB in all
    ("buffers", COMM + "channel.send({}, buffers=[b'x' * 4_000_000] * 200)", "larger than the output limit"),
    # comm messages below the limit, one after another: nbclient keeps every widget state it is sent
    ("states", COMM + "for k in range(300):\n    channel.send({'state': {f'k{k}': 'x' * 4_000_000}})",
     "the traffic limit"),
])
def test_the_graders_memory_is_bounded_per_message_not_per_frame(tmp_path, name, cell, reason):
    ordinary, _ = grader_peak(tmp_path, "ordinary", ["relative_degree_G = 2"])
    hostile, row = grader_peak(tmp_path, name, ["relative_degree_G = 2", cell, "print('after')"])
    assert row["status"] == "error" and reason in row["reason"] and "cell [2]" in row["reason"], row
    assert float(row["score"]) == 1  # what was answered before is kept
    assert hostile <= ordinary + 5_000_000 + 100 * 2**20, (ordinary, hostile)


def test_a_notebooks_total_time_is_bounded_and_its_answers_kept(tmp_path):
    sub = write(tmp_path / "s" / "slowpoke" / "03_bode_analysis.ipynb",
                ["relative_degree_G = 2"] + ["import time\ntime.sleep(2.5)"] * 20, 3)
    [grade] = grade_submissions(collect_submissions([sub]), tmp_path / "out", timeout=6, notebook_timeout=10,
                                progress=False)
    assert grade.status == "timeout" and grade.reason.startswith("the notebook ran longer than 10 s in all")
    # its 20 sleeps would take 50 s: within 10 s run the first cell and four sleeps at most, fewer on a loaded machine.
    # (Counted in cells, not timed: the wall clock counts the sandbox's and the kernel's start too, which two busy
    # cores stretched past 40 s.)
    stopped = re.search(r"cell \[(\d+)\]", grade.reason)
    assert stopped and int(stopped.group(1)) <= 6, grade.reason
    assert grade.score == 1




def test_a_graded_kernel_draws_no_figure_and_shows_them_as_ever(tmp_path):
    """Nothing keeps a graded run's outputs, so its figures are not drawn (a figure costs the grader 0.15 to 0.25 s
    of drawing): plt.show() closes them as in the student's kernel, code that draws explicitly still draws, the
    answers are captured and graded."""
    sub = write(tmp_path / "s" / "figures" / "03_bode_analysis.ipynb", [
        "import matplotlib.pyplot as plt\nfrom matplotlib_inline.backend_inline import InlineBackend",
        "assert not InlineBackend.instance().figure_formats",
        "fig, ax = plt.subplots()\nax.loglog([1, 2, 3], [1, 4, 9])\nplt.show()\nassert not plt.get_fignums()",
        "fig, ax = plt.subplots()\nfig.canvas.draw()\nassert fig.canvas.get_renderer() is not None",
        "from flexlab import check\ncheck(3, relative_degree_G=2)\nrelative_degree_G = 2",
    ], 3)
    [grade] = grade_submissions(collect_submissions([sub]), tmp_path / "out", progress=False)
    assert grade.status == "ok", grade.reason
    assert grade.score == 1


def test_a_cell_that_raised_is_named_as_jupyterlab_numbers_it_with_its_first_line(tmp_path):
    """The reason names the cell by the prompt JupyterLab shows beside it after a Run All, [3] for the third code
    cell whatever markdown lies between, and by its first line (issue 29.3)."""
    from nbformat.v4 import new_markdown_cell

    sub = write(tmp_path / "s" / "ann" / "03_bode_analysis.ipynb",
                [new_markdown_cell("# Task 3"), "relative_degree_G = 2", new_markdown_cell("## 3.2"), "x = 1",
                 new_markdown_cell("## 3.3"), "# Your code here: the slope\nraise NotImplementedError('not yet')",
                 "print('after')"], 3)
    [grade] = grade_submissions(collect_submissions([sub]), tmp_path / "out", timeout=60, progress=False)
    row = read_rows(tmp_path / "out")[("ann", "03_bode_analysis.ipynb")]
    assert row["status"] == "error", row
    assert row["reason"].startswith('cell [3] ("# Your code here: the slope") raised "NotImplementedError"'), row
    assert float(row["score"]) == 1  # the answer before it counts
