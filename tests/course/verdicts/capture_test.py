"""Tests of flexlab.course.verdicts.capture: the grader's hook writes the task's answers after every cell."""

import json

import pytest

from flexlab.course.verdicts.answers import check, graded_run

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
        graded_run(False)


def test_a_graded_kernel_judges_nothing_but_stops_where_the_laptop_stops(tmp_path, capsys):
    """In the grader's kernels (the capture installed) the self-check says nothing and costs nothing: the grader
    judges the captured answers after the run. A check the notebook cannot make raises there as on the laptop, so
    the graded run stops where the student's Run All did."""
    import time

    from IPython.core.interactiveshell import InteractiveShell

    from flexlab import ShaftParams
    from flexlab.course.verdicts.capture import install_capture

    InteractiveShell.instance()
    try:
        install_capture(7, str(tmp_path / "answers.json"))
        started = time.process_time()
        check(7, Kp=0.2, Ki=2.0, params=ShaftParams(J=2 * 402e-6))  # the grader's fastest design: a second alone
        assert time.process_time() - started < 0.2 and capsys.readouterr().out == ""
        with pytest.raises(ValueError, match="task 7 has no answer called"):
            check(7, kp=0.2)
    finally:
        InteractiveShell.clear_instance()
        graded_run(False)
    check(7, Kp=0.2, Ki=2.0)
    assert "crossover" in capsys.readouterr().out  # a notebook's own kernel checks as before
