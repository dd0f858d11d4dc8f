"""End-to-end tests of flexlab grade: statuses, scores, isolation, shards, and that submissions stay untouched."""

import csv
import hashlib
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from flexlab.cli import main
from flexlab.grading import grade_submissions, merge_grades, parse_shard, select_shard
from flexlab.workflow import release_notebook

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def write(path, cells, task):
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    if task is not None:
        nb.metadata["flexlab"] = {"task": task}
    nbformat.write(nb, path)
    return path


def answer_cell(text):
    cell = new_markdown_cell(text)
    cell.metadata["tags"] = ["answer"]  # as in the released notebooks
    return cell


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_grades(folder):
    with open(Path(folder) / "grades.csv", newline="") as fh:
        return {Path(r["file"]).name: r for r in csv.DictReader(fh)}


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """One batch of every kind of submission, graded with two jobs."""
    subs = tmp_path_factory.mktemp("submissions")
    for name in ("01_transfer_functions", "03_bode_analysis", "04_poles_and_zeros", "05_step_responses",
                 "06_increased_inertia", "07_pi_design", "08_frequency_response"):
        (subs / f"solution_{name}.ipynb").write_bytes((NOTEBOOKS / f"{name}.ipynb").read_bytes())
    for name in ("01_transfer_functions", "07_pi_design"):
        nbformat.write(release_notebook(nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)),
                       subs / f"released_{name}.ipynb")
    write(subs / "liar.ipynb", [new_code_cell("import control\nG = control.tf([1], [1, 1])\nGz = G\n"
                                              "print('all checks passed')")], 1)
    write(subs / "hang.ipynb", [new_code_cell("relative_degree_G = 2"), new_code_cell("import time\ntime.sleep(600)"),
                                new_code_cell("relative_degree_Gz = 4")], 3)
    write(subs / "flood.ipynb", [new_code_cell("for _ in range(200):\n    print('x' * 100_000)")], 3)
    write(subs / "no_task.ipynb", [new_code_cell("x = 1")], None)
    write(subs / "partial.ipynb", [new_code_cell("relative_degree_G = 2"), new_code_cell("1 / 0"),
                                   answer_cell("My answer: the slope is -40 dB/decade.")], 3)
    (subs / "corrupt.ipynb").write_text('{"cells": [')
    before = {p.name: digest(p) for p in subs.iterdir()}
    out = tmp_path_factory.mktemp("grades")
    grades = grade_submissions(sorted(subs.iterdir()), out, timeout=8, jobs=2, output_limit=2_000_000, progress=False)
    return {"subs": subs, "out": out, "grades": grades, "before": before}


def test_solutions_get_full_marks(batch):
    rows = read_grades(batch["out"])
    for name, row in rows.items():
        if name.startswith("solution_"):
            assert row["status"] == "ok", (name, row["reason"])
            assert float(row["score"]) == float(row["max_score"]) > 0, (name, row)


def test_released_versions_get_zero_with_status_error(batch):
    rows = read_grades(batch["out"])
    for name in ("released_01_transfer_functions.ipynb", "released_07_pi_design.ipynb"):
        assert rows[name]["status"] == "error" and float(rows[name]["score"]) == 0
        assert "NotImplementedError" in rows[name]["reason"]


def test_printed_claims_carry_no_weight(batch):
    row = read_grades(batch["out"])["liar.ipynb"]
    assert row["status"] == "ok" and float(row["score"]) == 0 and "not right: G, Gz" in row["reason"]


def test_a_hang_times_out_while_the_rest_finish(batch):
    rows = read_grades(batch["out"])
    assert rows["hang.ipynb"]["status"] == "timeout" and "cell 2 ran longer than 8 s" in rows["hang.ipynb"]["reason"]
    assert float(rows["hang.ipynb"]["score"]) == 2  # the answers around the hanging cell still count
    assert len(rows) == len(batch["before"])


def test_bad_files_are_invalid_or_errors(batch):
    rows = read_grades(batch["out"])
    assert rows["corrupt.ipynb"]["status"] == "invalid" and "not a valid notebook" in rows["corrupt.ipynb"]["reason"]
    assert rows["no_task.ipynb"]["status"] == "invalid" and "metadata.flexlab.task" in rows["no_task.ipynb"]["reason"]
    assert rows["flood.ipynb"]["status"] == "error" and "output limit" in rows["flood.ipynb"]["reason"]


def test_answers_before_an_error_still_count(batch):
    row = read_grades(batch["out"])["partial.ipynb"]
    assert row["status"] == "error" and "ZeroDivisionError" in row["reason"]
    assert float(row["score"]) == 1 and float(row["max_score"]) == 2


def test_submissions_are_never_modified(batch):
    assert {p.name: digest(p) for p in batch["subs"].iterdir()} == batch["before"]


def test_feedback_pages_gather_verdicts_and_written_answers(batch):
    pages = {p.name.rsplit("-", 1)[0]: p.read_text() for p in (batch["out"] / "feedback").glob("*.html")}
    assert len(pages) == len(batch["before"])
    assert "the slope is -40 dB/decade" in pages["partial"]
    assert "relative_degree_G" in pages["partial"] and "right" in pages["partial"]
    assert "Hint:" in pages["liar"]


def test_grades_csv_has_the_documented_columns(batch):
    with open(batch["out"] / "grades.csv", newline="") as fh:
        assert next(csv.reader(fh)) == ["file", "task", "score", "max_score", "status", "reason"]
    assert not list(batch["out"].glob(".grades-*"))  # written atomically, no temporary left


def test_two_shards_merged_equal_one_run(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    for k in range(5):
        write(subs / f"s{k}.ipynb", [new_code_cell(f"relative_degree_G = {2 if k % 2 else 3}\nrelative_degree_Gz = 4")], 3)
    paths = sorted(subs.iterdir())
    whole = tmp_path / "whole"
    assert main(["grade", *map(str, paths), "--out", str(whole), "--jobs", "2", "--no-progress"]) == 0
    for k in (1, 2):
        assert main(["grade", *map(str, paths), "--out", str(tmp_path / f"shard{k}"), "--shard", f"{k}/2",
                     "--no-progress"]) == 0
    assert main(["grade", "--merge", str(tmp_path / "shard1"), str(tmp_path / "shard2"), "--out",
                 str(tmp_path / "merged")]) == 0
    assert (whole / "grades.csv").read_text() == (tmp_path / "merged" / "grades.csv").read_text()
    assert sorted(p.name for p in (whole / "feedback").iterdir()) == sorted(
        p.name for p in (tmp_path / "merged" / "feedback").iterdir())


def test_shards_are_deterministic_and_disjoint():
    names = [f"s{k}.ipynb" for k in range(10)]
    shards = [select_shard(names[::-1], k, 3) for k in (1, 2, 3)]
    assert sorted(sum(shards, [])) == sorted(names)
    assert shards == [select_shard(names, k, 3) for k in (1, 2, 3)]
    for bad in ("0/2", "3/2", "a/b", "2"):
        with pytest.raises(ValueError, match="--shard"):
            parse_shard(bad)


def test_merge_refuses_overlapping_shards(tmp_path):
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "grades.csv").write_text("file,task,score,max_score,status,reason\nx.ipynb,3,2,2,ok,\n")
    with pytest.raises(ValueError, match="more than one shard"):
        merge_grades([tmp_path / "a", tmp_path / "b"], tmp_path / "out")
