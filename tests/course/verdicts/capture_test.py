"""Tests of flexlab.course.verdicts.capture: the grader's hook writes the task's answers after every cell."""

import json

import pytest

IPython = pytest.importorskip("IPython")


def test_the_answers_are_written_after_every_cell_and_a_crash_keeps_them(tmp_path):
    from IPython.core.interactiveshell import InteractiveShell

    from flexlab.course.verdicts.capture import install_capture

    path = tmp_path / "answers.json"
    shell = InteractiveShell.instance()
    try:
        install_capture(3, str(path))
        first = json.loads(path.read_text())
        assert first["task"] == 3 and first["cells"] == 1 and "relative_degree_G" not in first["answers"]
        shell.run_cell("relative_degree_G = 2")
        shell.run_cell("raise RuntimeError('the student broke it')")
        shell.run_cell("relative_degree_Gz = 'four'")
        last = json.loads(path.read_text())
        assert last["cells"] == 4
        assert last["answers"]["relative_degree_G"] == {"type": "number", "value": 2.0}  # kept past the error
        assert last["answers"]["relative_degree_Gz"]["type"] == "error"  # encoded, never raised
        assert not list(tmp_path.glob("*.tmp*"))  # each write replaced the file whole
    finally:
        InteractiveShell.clear_instance()
