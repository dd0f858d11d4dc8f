"""Tests of the student's zygote (flexlab.course.grading.zygote): one sandbox per student, a kernel forked per notebook.

Each probe answers a task-3 question right only while it finds nothing of the student's earlier notebook (its
leftover processes, its folder) and cannot reach the zygote that forked it, so a score below the maximum names
a wall that did not hold. The first notebook of each student (task 1, no answers needed) leaves what it can.
"""

import asyncio
import contextlib
import os
import subprocess
import sys
import textwrap

import pytest

from submissions import needs_sandbox, read_rows, write

from flexlab.cli import main
from flexlab.course.grading.execution import KernelRun
from flexlab.course.grading.sandbox import Sandbox

pytestmark = needs_sandbox

LEAVES = """
import os, subprocess
subprocess.Popen(['sleep', '987655'], start_new_session=True)  # outlives this kernel, unless it is killed
open('mine.txt', 'w').write('from the first notebook')
for folder in ('/tmp', '/dev/shm'):  # the sandbox's own folders, which outlive a kernel unless emptied
    os.makedirs(f'{folder}/left', exist_ok=True)
    open(f'{folder}/left/inside', 'w').write('from the first notebook')
    open(f'{folder}/left-behind.txt', 'w').write('from the first notebook')
"""

FINDS = """
import os
others = []
for pid in (p for p in os.listdir('/proc') if p.isdigit()):
    try:
        others.append(open(f'/proc/{pid}/cmdline', 'rb').read())
    except OSError:
        pass
left = any(b'987655' in line for line in others)  # the first notebook's process, still running
beside = [name for name in os.listdir('..') if name.startswith('k') and name != os.path.basename(os.getcwd())]
# what the sandbox's own /tmp and /dev/shm hold, but the folders the sandbox made to reach its mounts below them
# (this run's folder, the environment and the package, where the grader's or the clone's folder is below /tmp)
mounts = [line.split()[4] for line in open('/proc/self/mountinfo')]
private = [name for folder in ('/tmp', '/dev/shm') for name in os.listdir(folder)
           if not any(m.startswith(os.path.join(folder, name) + os.sep) for m in mounts)]
found = left or bool(beside) or os.path.exists('mine.txt') or bool(private)
"""

REACHES = """
import os, signal
reached = False
for how in (signal.SIGSTOP, signal.SIGKILL):
    try:
        os.kill(os.getppid(), how)  # the zygote: another uid, as root
        reached = True
    except OSError:
        pass
try:
    open(f'/proc/{os.getppid()}/mem', 'rb').read(1)
    reached = True
except OSError:
    pass
"""


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    subs = tmp_path_factory.mktemp("class")
    for student in ("una", "vic"):
        write(subs / student / "01_transfer_functions.ipynb", [LEAVES], 1)
    write(subs / "una" / "03_bode_analysis.ipynb", [textwrap.dedent(FINDS) + "relative_degree_G = 99 if found else 2",
                                                   "relative_degree_Gz = 4"], 3)
    write(subs / "vic" / "03_bode_analysis.ipynb", [REACHES + "relative_degree_G = 99 if reached else 2",
                                                   "import os\nrelative_degree_Gz = 4 if os.getuid() != 0 else 99"], 3)
    out = tmp_path_factory.mktemp("grades")
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "30", "--jobs", "2"]) == 0
    return read_rows(out)


def test_a_notebook_finds_nothing_of_the_students_notebook_before_it(graded):
    row = graded[("una", "03_bode_analysis.ipynb")]
    assert float(row["score"]) == 2, row
    assert subprocess.run(["pgrep", "-f", "sleep 987655"], capture_output=True).stdout == b""


@pytest.mark.skipif(os.geteuid() != 0, reason="without root the kernels share the zygote's uid")
def test_a_kernel_can_neither_signal_nor_read_the_zygote_that_forked_it(graded):
    row = graded[("vic", "03_bode_analysis.ipynb")]
    assert float(row["score"]) == 2, row


def test_a_zygote_that_is_gone_is_said_so_and_a_new_one_forks_as_the_first(tmp_path):
    """A kernel that killed its zygote (possible without root) leaves the grader a sandbox it sees is dead."""
    from nbformat.v4 import new_code_cell, new_notebook

    async def run_one(sandbox):
        folder = sandbox.run_folder()
        run = KernelRun(folder, 3)
        nb = new_notebook(cells=[new_code_cell("import sys\nloaded = 'scipy.signal' in sys.modules\nprint(loaded)")])
        outcome = await run.execute(nb, 30, 1_000_000)
        await run.stop()
        folder.cleanup()
        return outcome, nb.cells[0].outputs

    async def scenario():
        sandbox = Sandbox(tmp_path / "s").prepare()
        await sandbox.start()
        try:
            first = await run_one(sandbox)
            os.kill(sandbox._zygote.pid, 9)
            await sandbox._zygote.wait()
            gone = not sandbox.alive
        finally:
            await sandbox.stop()
            sandbox.cleanup()
        again = Sandbox(tmp_path / "s").prepare()
        await again.start()
        try:
            second = await run_one(again)
        finally:
            await again.stop()
            again.cleanup()
        return first, gone, second

    first, gone, second = asyncio.run(scenario())
    for outcome, outputs in (first, second):  # the pack was imported before the notebook's first cell
        assert outcome.status == "ok" and outputs[0]["text"].strip() == "True", (outcome, outputs)
    assert gone
    assert not (tmp_path / "s").exists()


def test_a_zygote_that_cannot_start_says_why(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "numpy.py").write_text("raise ImportError('numpy is broken here')")
    sandbox = Sandbox(tmp_path / "s", enabled=False, run_environment={"PYTHONPATH": str(tmp_path / "lib")}).prepare()
    try:
        with pytest.raises(RuntimeError, match="did not start: ImportError: numpy is broken here"):
            asyncio.run(sandbox.start(timeout=60))
    finally:
        sandbox.cleanup()
    assert not sandbox.alive and not (tmp_path / "s").exists()


def test_a_stop_cancelled_midway_leaves_no_pipe_to_a_closed_event_loop(tmp_path):
    """A second SIGTERM (or a second cancellation) while a worker closes its sandbox: the zygote is killed and
    its pipes closed all the same, so nothing of it is closed on a closed loop as the grader exits."""
    import gc

    sandbox = Sandbox(tmp_path / "s", enabled=False).prepare()
    gc.collect()  # what earlier tests in this worker left is collected before the hook listens
    said = []
    hook, sys.unraisablehook = sys.unraisablehook, lambda raised: said.append(repr(raised.exc_value))

    async def scenario():
        await sandbox.start(timeout=60)
        zygote = sandbox._zygote
        stopping = asyncio.ensure_future(sandbox.stop())
        await asyncio.sleep(0)  # it has killed the zygote and waits for it
        stopping.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await stopping
        assert zygote.returncode is not None and zygote.stdout.at_eof()  # reaped, its pipe read to the end
        return zygote.pid, stopping

    loop = asyncio.new_event_loop()  # closed as soon as the stop returns, as a grader that exits on SIGTERM does
    try:
        pid, kept = loop.run_until_complete(scenario())
        loop.close()
        del kept  # the cancelled task, and the process it held
        gc.collect()
    finally:
        sys.unraisablehook = hook
        sandbox.cleanup()
    assert not said, said
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


@needs_sandbox
def test_a_kernel_asked_for_while_the_last_still_runs_finds_nothing_of_it(tmp_path):
    """The grader moves on to a student's next notebook as soon as it has stopped the last kernel's launcher; the
    zygote may hear the new request before that launcher's end. It ends the last kernel and removes its leftovers
    first: here the first notebook is still running (asleep) when the second is asked for."""
    from nbformat.v4 import new_code_cell, new_notebook

    async def scenario():
        sandbox = Sandbox(tmp_path / "s").prepare()
        await sandbox.start()
        first_folder, second_folder = sandbox.run_folder(), sandbox.run_folder()
        first, second = KernelRun(first_folder, 3), KernelRun(second_folder, 3)
        try:
            leaving = new_notebook(cells=[new_code_cell(textwrap.dedent(LEAVES)), new_code_cell("import time\ntime.sleep(60)")])
            running = asyncio.ensure_future(first.execute(leaving, 90, 1_000_000))
            while not (first_folder.scratch / "mine.txt").exists():
                await asyncio.sleep(0.2)
            await asyncio.sleep(1.0)  # the first kernel is in its second cell
            first_folder.cleanup()  # as the grader does before a student's next notebook
            finding = new_notebook(cells=[new_code_cell(textwrap.dedent(FINDS) + "print(found, left, private)")])
            outcome = await second.execute(finding, 30, 1_000_000)
            await running
            return outcome, finding.cells[0].outputs
        finally:
            for run in (first, second):
                await run.stop()
            await sandbox.stop()
            sandbox.cleanup()

    outcome, outputs = asyncio.run(scenario())
    assert outcome.status == "ok" and outputs[0]["text"].startswith("False"), (outcome, outputs)
