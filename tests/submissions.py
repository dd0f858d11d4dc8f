"""Submissions as the grading tests write them: notebooks of given cells, answer cells, the grades read back."""

from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from flexlab.course.grading.sandbox import sandbox_problem

#: Marks a test that runs kernels in the sandbox (skipped, saying why, where bubblewrap cannot run).
needs_sandbox = pytest.mark.skipif(sandbox_problem() is not None, reason=f"no sandbox here: {sandbox_problem()}")


def write(path, cells, task=None):
    nb = new_notebook(cells=[new_code_cell(c) if isinstance(c, str) else c for c in cells])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    if task is not None:
        nb.metadata["flexlab"] = {"task": task}
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return path


def answer_cell(text, question="3.2"):
    cell = new_markdown_cell(text)
    cell.metadata["tags"] = ["answer"]  # as in the released notebooks
    cell.metadata["flexlab"] = {"question": question, "points": 3}
    return cell


def read_rows(folder):
    from flexlab.course.records.grades import read_grades

    return {(r["student"], Path(r["file"]).name): r for r in read_grades(folder)}
