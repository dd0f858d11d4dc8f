"""The grader's hook in a submission's kernel: the task's answers written out after every cell.
"""

from __future__ import annotations

import json

from .answers import encode_answers, graded_run

__all__ = ["install_capture"]


def _write_atomically(data, path):
    from ...atomicfile import write_atomic

    write_atomic(path, json.dumps(data))


def install_capture(task, path):
    """Write the task's answers to ``path`` after every cell (the grader starts its kernels with this).

    A later crash, hang or output flood then keeps what was answered before it. Each write replaces
    the file atomically, so a run killed mid-write leaves the previous answers. The kernel is then a
    graded run (:func:`.answers.graded_run`): its self-checks judge nothing.
    """
    from IPython import get_ipython

    graded_run(True)  # the notebook's self-checks judge nothing here: the grader judges what is written
    shell = get_ipython()
    cells = {"count": 0}

    def capture(result=None):
        cells["count"] += 1
        try:
            forms = encode_answers(shell.user_ns, task)
        except Exception as exc:  # never disturb the notebook: record the problem instead
            forms = {"_capture_error": f"{type(exc).__name__}: {exc}"}
        _write_atomically({"task": task, "cells": cells["count"], "answers": forms}, path)

    shell.events.register("post_run_cell", capture)
    capture()
