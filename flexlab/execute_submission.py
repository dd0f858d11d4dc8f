"""Execute one submission in a kernel of its own: the child process of :func:`flexlab.grading.grade_submission`.

The grader starts :func:`execute` in a process forked from a server that has nbclient and nbformat
imported already (their import takes seconds, more than many notebooks take to run). It executes the
grader's copy of a submission with a per-cell timeout and a limit on the bytes of output, writes the
kernel's process id (so the grader can stop a run that hangs beyond every timeout) and, at the end,
``{"status": ..., "reason": ...}``.
"""

import json
from pathlib import Path


def execute(notebook_path, status_path, timeout, output_limit, pid_path=None):
    """Run the notebook; write the kernel's pid to ``pid_path`` and what happened to ``status_path``."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    class OutputLimitExceeded(RuntimeError):
        pass

    class LimitedClient(NotebookClient):
        produced = 0

        def output(self, outs, msg, display_id, cell_index):
            self.produced += len(json.dumps(msg.get("content", {})))
            if self.produced > output_limit:
                raise OutputLimitExceeded(f"output limit of {output_limit} bytes exceeded")
            return super().output(outs, msg, display_id, cell_index)

    # the kernel's and nbclient's own chatter goes to a log beside the copy, not to the instructor's terminal
    import os

    log = os.open(str(Path(notebook_path).with_name("execution.log")), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(log, 1)
    os.dup2(log, 2)
    nb = nbformat.read(notebook_path, as_version=4)
    def note_kernel(**_):
        if pid_path is not None:
            Path(pid_path).write_text(str(getattr(client.km.provisioner, "pid", "") or ""), encoding="utf-8")

    # interrupt_on_timeout: a cell that runs too long is interrupted and the rest still runs, so the answers
    # given before it (and the grader's final cell) are not lost
    client = LimitedClient(nb, timeout=timeout, allow_errors=True, interrupt_on_timeout=True, kernel_name="python3",
                           record_timing=False,
                           resources={"metadata": {"path": str(Path(notebook_path).parent)}},
                           on_notebook_start=note_kernel)
    status = {"status": "ok", "reason": ""}
    try:
        client.execute()
    except CellTimeoutError:
        status = {"status": "timeout", "reason": f"a cell ran longer than {timeout:g} s"}
    except DeadKernelError as exc:
        status = {"status": "error", "reason": f"the kernel died: {exc}"}
    except OutputLimitExceeded as exc:
        status = {"status": "error", "reason": str(exc)}
    except Exception as exc:
        status = {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}
    if status["status"] == "ok":
        for index, cell in enumerate(nb.cells):
            errors = [o for o in cell.get("outputs", []) if o.output_type == "error"]
            if errors and errors[0].ename == "KeyboardInterrupt":  # interrupted by the timeout
                status = {"status": "timeout", "reason": f"cell {index + 1} ran longer than {timeout:g} s"}
                break
            if errors:
                status = {"status": "error", "reason": f"cell {index + 1} raised {errors[0].ename}: {errors[0].evalue}"[:300]}
                break
    Path(status_path).write_text(json.dumps(status), encoding="utf-8")

