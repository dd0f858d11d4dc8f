"""Tests of flexlab.course.authoring.written: every written answer is paired with its question, whatever a copy did to it.

A student's notebook reaches the grader through copies (release, the edition's own workspace, an update, an
editor that drops cell metadata). The answer must be found under its question by id, else by its place after
the question's cell; what can be paired neither way is named, never silently scored 0.
"""

import copy

import nbformat
import pytest

from flexlab.course.records.gradebook import GradebookError, read_sheets, sheet_rows
from flexlab.course.authoring.notebooks import NOTEBOOKS_DIR
from flexlab.course.records.grades import Grade
from flexlab.course.authoring.release import release_notebook
from flexlab.course.authoring.written import questions, written_answers

SOURCE = nbformat.read(NOTEBOOKS_DIR / "03_bode_analysis.ipynb", as_version=4)
TEXTS = {"3.1": "Antiresonance (the notch), then resonance (the peak).",
         "3.2": "A real pole near 0.55, zeros near 5, poles near 7; relative degree 2.",
         "3.3": "No zeros; relative degree 4."}


def answered(texts=TEXTS):
    """Notebook 03 as released, with the written answers typed into their answer cells."""
    nb = release_notebook(SOURCE)
    for cell in nb.cells:
        question = cell.metadata.get("flexlab", {}).get("question")
        if question in texts:
            cell.source = texts[question]
    return nb


def found(nb):
    return {a.question.id: (a.text, a.answered, a.paired) for a in written_answers(nb, 3) if a.question}


def unpaired(nb):
    return [a.text for a in written_answers(nb, 3) if a.question is None]


def test_answers_are_paired_by_their_id():
    assert found(answered()) == {q: (text, True, "id") for q, text in TEXTS.items()}
    assert unpaired(answered()) == []


def test_an_answer_cell_without_its_id_is_paired_by_its_place():
    # what the edition's make lab did before release kept the ids: the tag stayed, the id went
    nb = answered()
    for cell in nb.cells:
        cell.metadata.pop("flexlab", None)
    assert found(nb) == {q: (text, True, "place") for q, text in TEXTS.items()}
    # an editor that drops every cell's metadata, tags included
    for cell in nb.cells:
        cell.metadata = {}
    assert found(nb) == {q: (text, True, "place") for q, text in TEXTS.items()}
    assert unpaired(nb) == []


def test_an_unanswered_question_stays_unanswered_when_the_metadata_is_gone():
    nb = answered({"3.1": TEXTS["3.1"]})
    for cell in nb.cells:
        cell.metadata = {}
    answers = found(nb)
    assert answers["3.1"] == (TEXTS["3.1"], True, "place")
    assert [answers[q][1] for q in ("3.2", "3.3")] == [False, False]  # the placeholders, found in their place


def test_an_answer_in_two_cells_after_its_question_is_taken_whole():
    nb = answered()
    for cell in nb.cells:
        cell.metadata = {}
    at = next(i for i, c in enumerate(nb.cells) if c.source == TEXTS["3.2"])
    nb.cells.insert(at + 1, nbformat.v4.new_markdown_cell("And the phase ends at -180 degrees."))
    assert found(nb)["3.2"] == (TEXTS["3.2"] + "\n\nAnd the phase ends at -180 degrees.", True, "place")
    # with the ids kept, the second cell is the student's own: named as unpaired, not dropped
    nb = answered()
    at = next(i for i, c in enumerate(nb.cells) if c.source == TEXTS["3.2"])
    nb.cells.insert(at + 1, nbformat.v4.new_markdown_cell("And the phase ends at -180 degrees."))
    assert found(nb)["3.2"][0] == TEXTS["3.2"] and unpaired(nb) == ["And the phase ends at -180 degrees."]


def test_an_answer_that_can_be_paired_neither_way_is_named():
    nb = answered()
    for cell in nb.cells:
        cell.metadata = {}
        if cell.source.startswith("## Question 3.1"):
            cell.source = "## My notes on 3.1"  # the question's cell edited: no place to pair by
    assert found(nb)["3.1"][1] is False
    assert TEXTS["3.1"] in unpaired(nb)


def test_the_sheet_lists_unpaired_answers_and_leaves_their_notebooks_questions_open():
    nb = answered()
    for cell in nb.cells:
        cell.metadata = {}
        if cell.source.startswith("## Question 3.1"):
            cell.source = "## My notes on 3.1"
    from flexlab.course.grading.batch import _written_records

    grade = Grade("ann", "subs/ann/03_bode_analysis.ipynb", 3, 0.0, 4.0, "ok", "", written=_written_records(nb, 3))
    rows = {r["question"]: r for r in sheet_rows([grade])}
    # the edited heading is the student's own markdown too: both are listed, in the notebook's order
    assert [rows[f"unpaired {k}"]["answer"] for k in (1, 2)] == ["## My notes on 3.1", TEXTS["3.1"]]
    assert rows["unpaired 2"]["available"] == "0" and "mark it on that question's row" in rows["unpaired 2"]["comment"]
    assert (rows["3.1"]["points"], rows["3.1"]["answer"]) == ("", "")  # not pre-filled with 0: someone must look
    assert "2 unpaired answers" in rows["3.1"]["comment"]
    assert rows["3.2"]["answer"] == TEXTS["3.2"]
    known = {("ann", "3", "3.1", "03_bode_analysis.ipynb"): 2.0, ("ann", "3", "unpaired 1", "03_bode_analysis.ipynb"): 0.0}
    bad = [{"student": "ann", "task": "3", "question": "unpaired 1", "file": "03_bode_analysis.ipynb", "points": "2",
            "comment": ""}]
    import csv
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sheet.csv"
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, ["student", "task", "question", "file", "points", "comment"])
            writer.writeheader()
            writer.writerows(bad)
        with pytest.raises(GradebookError, match="unpaired answer carries no points of its own"):
            read_sheets([path], known)
        bad[0]["question"], bad[0]["points"] = "3.1", "2"  # marked where it belongs
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, ["student", "task", "question", "file", "points", "comment"])
            writer.writeheader()
            writer.writerows(bad)
        assert read_sheets([path], known)[("ann", "3", "3.1", "03_bode_analysis.ipynb")].points == 2.0


@pytest.mark.parametrize("task", sorted(questions()))
def test_every_question_of_every_notebook_is_found_in_its_place(task):
    path = next(NOTEBOOKS_DIR.glob(f"{task:02d}_*.ipynb"))
    nb = release_notebook(nbformat.read(path, as_version=4))
    texts = {q.id: f"my answer to {q.id}" for q in questions(task)}
    for cell in nb.cells:
        question = cell.metadata.get("flexlab", {}).get("question")
        if question in texts:
            cell.source = texts[question]
    stripped = copy.deepcopy(nb)
    for cell in stripped.cells:
        cell.metadata = {}
    for copy_ in (nb, stripped):
        answers = {a.question.id: a.text for a in written_answers(copy_, task) if a.question}
        assert answers == texts
