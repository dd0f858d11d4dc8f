"""The written questions of the source notebooks, and the written answers of a submission.

In a source notebook each written answer is a markdown cell tagged ``solution`` whose metadata
``flexlab`` holds the question's ``question`` id (e.g. ``"3.2"``), its ``points`` and a short
``rubric``; the question itself is the markdown cell before it. The student version keeps the
id and the points on the answer placeholder (tagged ``answer``). The grader pairs a submission's
answers with the questions of the *sources* by id, so the question text a student sees on the
feedback page is the instructor's, whatever the submission did to its own copy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = ["Question", "questions", "WrittenAnswer", "written_answers", "is_placeholder"]


@dataclass(frozen=True)
class Question:
    """A written question: its task, id, points, rubric, text and the reference answer."""

    task: int
    id: str
    points: float
    rubric: str
    text: str
    reference: str


@dataclass(frozen=True)
class WrittenAnswer:
    """A submission's answer to one question (``question`` is None for an answer cell without a known id)."""

    question: Question | None
    text: str
    answered: bool


def _question_text(cells, index):
    """The markdown cell before ``index`` that is not itself an answer."""
    for cell in reversed(cells[:index]):
        tags = cell.get("metadata", {}).get("tags", [])
        if cell.get("cell_type") == "markdown" and not {"solution", "answer"} & set(tags):
            return cell.get("source", "")
    return ""


def _source(cell):
    source = cell.get("source", "")
    return "".join(source) if isinstance(source, list) else str(source)


@lru_cache(maxsize=4)
def _questions(folder):
    import nbformat

    from .notebooks import find_notebooks

    found = {}
    for path in find_notebooks(Path(folder)):
        nb = nbformat.read(path, as_version=4)
        task = nb.metadata.get("flexlab", {}).get("task")
        listed = []
        for index, cell in enumerate(nb.cells):
            meta = cell.metadata.get("flexlab", {})
            if cell.cell_type == "markdown" and "solution" in cell.metadata.get("tags", []) and "question" in meta:
                listed.append(Question(task, str(meta["question"]), float(meta.get("points", 0)),
                                       str(meta.get("rubric", "")), _question_text(nb.cells, index), cell.source))
        found[task] = tuple(listed)
    return found


def questions(task=None, folder=None):
    """The written questions of the source notebooks: all (task -> tuple) or those of ``task``."""
    from .notebooks import NOTEBOOKS_DIR

    found = _questions(str(Path(folder or NOTEBOOKS_DIR).resolve()))
    return found if task is None else found.get(task, ())


def is_placeholder(text):
    """True for an answer cell the student has not filled in."""
    from .release import ANSWER_PLACEHOLDER

    stripped = text.strip()
    return not stripped or stripped == ANSWER_PLACEHOLDER or (
        stripped.startswith("**Your answer**") and stripped.endswith("*write it here.*"))


def written_answers(nb, task, folder=None):
    """The written answers in a submitted notebook, one per question of its task (unanswered ones too).

    Parameters
    ----------
    nb : dict or nbformat.NotebookNode
        The submission as read (not executed).
    task : int
        The task it is graded as.

    Returns
    -------
    list of WrittenAnswer
        In the order of the task's questions, then answer cells that name no known question.
    """
    known = {q.id: q for q in questions(task, folder)}
    given, extra = {}, []
    cells = list(nb.get("cells", []))
    for index, cell in enumerate(cells):
        tags = set(cell.get("metadata", {}).get("tags", []) or [])
        if cell.get("cell_type") != "markdown" or not {"answer", "solution"} & tags:
            continue
        meta = cell.get("metadata", {}).get("flexlab", {})
        qid = str(meta.get("question")) if isinstance(meta, dict) and meta.get("question") is not None else None
        text = _source(cell)
        if qid in known and qid not in given:
            given[qid] = text
        else:
            extra.append(WrittenAnswer(None, text if text.strip() else "", not is_placeholder(text)))
    answers = [WrittenAnswer(q, given.get(q.id, ""), q.id in given and not is_placeholder(given[q.id]))
               for q in known.values()]
    return answers + [a for a in extra if a.answered]
