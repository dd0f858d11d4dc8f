"""Tests of flexlab.course.grading.submissions: each file once, its student the folder under the one given."""

from pathlib import Path

from flexlab.course.grading.submissions import collect_submissions
from submissions import write


def test_folders_are_expanded_each_file_once(tmp_path):
    a = write(tmp_path / "subs" / "ann" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    write(tmp_path / "subs" / "ben" / "03_bode_analysis.ipynb", ["relative_degree_G = 3"], 3)
    (tmp_path / "subs" / "ben" / ".ipynb_checkpoints").mkdir()
    write(tmp_path / "subs" / "ben" / ".ipynb_checkpoints" / "03_bode_analysis-checkpoint.ipynb", ["x = 1"], 3)
    found = collect_submissions([tmp_path / "subs", a, a])
    assert [(s.student, Path(s.path).name, s.task) for s in found] == [
        ("ann", "03_bode_analysis.ipynb", 3), ("ben", "03_bode_analysis.ipynb", 3)]
    assert [s.task for s in collect_submissions([a], task=7)] == [7]


def test_an_update_copy_is_never_counted_even_alone(tmp_path):
    write(tmp_path / "subs" / "ann" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    write(tmp_path / "subs" / "ann" / "03_bode_analysis.update.ipynb", ["relative_degree_G = 2"], 3)
    write(tmp_path / "subs" / "ben" / "03_bode_analysis.update.ipynb", ["relative_degree_G = 2"], 3)
    found = {(s.student, Path(s.path).name): s for s in collect_submissions([tmp_path / "subs"])}
    assert found[("ann", "03_bode_analysis.ipynb")].counted
    for key in (("ann", "03_bode_analysis.update.ipynb"), ("ben", "03_bode_analysis.update.ipynb")):
        assert not found[key].counted and "is an update copy" in found[key].problem and found[key].task == 3


def test_the_student_is_the_folder_under_the_download_however_deep_the_notebook(tmp_path):
    """Two students who zipped their work/ folders stay two students; a link keeps the task its name gives."""
    subs = tmp_path / "subs"
    write(subs / "s001" / "work" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    write(subs / "s002" / "work" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    write(subs / "s003" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    (subs / "s003" / "deep").mkdir()
    (subs / "s003" / "deep" / "01_transfer_functions.ipynb").symlink_to("/etc/passwd")
    found = collect_submissions([subs])
    assert [(s.student, s.task, s.counted, bool(s.problem)) for s in found] == [
        ("s001", 3, True, False), ("s002", 3, True, False), ("s003", 1, True, True), ("s003", 3, True, False)]
    # a student's own folder given: its notebooks are its own
    assert [s.student for s in collect_submissions([subs / "s003"]) if not s.problem] == ["s003"]
