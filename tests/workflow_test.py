"""Tests of flexlab.workflow and the CLI: headless runs and the student release."""

import re
from pathlib import Path

import nbformat
import pytest

from flexlab.cli import main
from flexlab.workflow import (ANSWER_PLACEHOLDER, STUB, find_notebooks, release_notebook, release_notebooks,
                              strip_solution_code)

NOTEBOOKS = find_notebooks()


def solution_lines(nb):
    """Every substantial line of solution code and of written answers in a source notebook."""
    lines = set()
    for cell in nb.cells:
        if cell.cell_type == "code":
            inside = False
            for line in cell.source.splitlines():
                if line.strip() == "### BEGIN SOLUTION":
                    inside = True
                elif line.strip() == "### END SOLUTION":
                    inside = False
                elif inside and len(line.strip()) > 12:
                    lines.add(line.strip())
        elif "solution" in cell.metadata.get("tags", []):
            lines.update(l.strip() for l in cell.source.splitlines() if len(l.strip()) > 25)
    return lines


def test_strip_solution_code_keeps_the_rest_and_the_indentation():
    source = "x = 1\nif x:\n    ### BEGIN SOLUTION\n    y = 2\n    ### END SOLUTION\nprint(y)"
    assert strip_solution_code(source) == f"x = 1\nif x:\n    {STUB}\nprint(y)"
    with pytest.raises(ValueError, match="without"):
        strip_solution_code("### BEGIN SOLUTION\ny = 1")
    with pytest.raises(ValueError, match="without"):
        strip_solution_code("y = 1\n### END SOLUTION")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_release_leaves_no_solution_anywhere(path):
    source = nbformat.read(path, as_version=4)
    released = release_notebook(source)
    text = nbformat.writes(released)
    for line in solution_lines(source):
        assert line not in text, f"solution text left in the release: {line!r}"
    assert "BEGIN SOLUTION" not in text and "widgets" not in released.metadata
    assert set(released.metadata) <= {"kernelspec", "language_info", "flexlab"}
    assert released.metadata["flexlab"]["task"] == source.metadata["flexlab"]["task"]
    for cell in released.cells:
        assert "solution" not in cell.metadata.get("tags", [])
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
    stubs = sum(c.source.count(STUB) for c in released.cells)
    assert stubs == sum(c.source.count("### BEGIN SOLUTION") for c in source.cells if c.cell_type == "code")
    placeholders = [c for c in released.cells if c.source == ANSWER_PLACEHOLDER]
    assert all("answer" in c.metadata["tags"] for c in placeholders)
    assert len(placeholders) == sum("solution" in c.metadata.get("tags", []) for c in source.cells)
    # the source is untouched
    assert nbformat.writes(source) == nbformat.writes(nbformat.read(path, as_version=4))


def test_release_command_writes_every_notebook(tmp_path, capsys):
    assert main(["release", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.ipynb")) == [p.name for p in NOTEBOOKS]
    assert "released 11 notebooks" in capsys.readouterr().out


def test_run_command_reports_failures(tmp_path, capsys):
    good = tmp_path / "nbs" / "01_ok.ipynb"
    bad = tmp_path / "nbs" / "02_bad.ipynb"
    good.parent.mkdir()
    for path, source in ((good, "print('fine')"), (bad, "1 / 0")):
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source)])
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nbformat.write(nb, path)
    assert main(["run", "--notebooks", str(good.parent), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "1 of 2 notebooks ran" in out and re.search(r"FAILED 02_bad.ipynb: cell \d+: ZeroDivisionError: division by zero", out)
    assert (tmp_path / "out" / "01_ok.html").exists() and (tmp_path / "out" / "02_bad.html").exists()


def test_find_notebooks_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_notebooks(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no task notebooks"):
        find_notebooks(tmp_path)
