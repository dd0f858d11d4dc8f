"""The written questions of the source notebooks, and the written answers of a submission.

In a source notebook each written answer is a markdown cell tagged ``solution`` whose metadata
``flexlab`` holds the question's ``question`` id (e.g. ``"3.2"``), its ``points`` and a short
``rubric``; the question itself is the markdown cell before it. The student version keeps the
id and the points on the answer cell (tagged ``answer``), through every copy (release, workspace,
update). The grader pairs a submission's answers with the questions of the *sources*, so the
question text a student sees on the feedback page is the instructor's, whatever the submission
did to its own copy:

1. by id: the answer cell whose metadata names the question;
2. by place, where a front end dropped the cells' metadata: the markdown written after the
   question's own cell (as released), up to the next cell of the release;
3. an answer that can be paired neither way (metadata gone and the question's cell edited, or a
   note of the student's own) is kept as *unpaired*: named on the feedback page and on the marking
   sheet, never silently scored 0.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = ["Question", "questions", "WrittenAnswer", "written_answers", "is_placeholder", "excerpt", "EXCERPT"]

#: The characters of a written answer that the grader's records carry (the page, the journal, the sheet); an answer
#: longer than this is cut there with a note (the whole of it stays in the notebook).
EXCERPT = 20_000
_EXCERPT_NOTE = re.compile(r"\n\n\[excerpt: the first [\d,]+ of [\d,]+ characters; the whole answer is in the notebook\]$")


def excerpt(text, limit=EXCERPT):
    r"""An answer as the records carry it: whole up to ``limit`` characters, else its beginning and a note.

    Examples
    --------
    >>> excerpt("short")
    'short'
    >>> excerpt("x" * 30, limit=10)
    'xxxxxxxxxx\n\n[excerpt: the first 10 of 30 characters; the whole answer is in the notebook]'
    """
    text = str(text)
    if len(text) <= limit or (len(text) <= limit + 200 and _EXCERPT_NOTE.search(text)):  # whole, or cut already
        return text
    return (f"{text[:limit]}\n\n[excerpt: the first {limit:,} of {len(text):,} characters; the whole answer is in "
            "the notebook]")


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
    """A submission's answer to one question; ``question`` is None for an answer paired with none.

    ``paired`` says how it was found: ``"id"`` (its cell's metadata), ``"place"`` (after the
    question's cell: the metadata was missing), ``""`` (no answer cell found, or unpaired).
    """

    question: Question | None
    text: str
    answered: bool
    paired: str = ""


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
    return {task: questions for task, (questions, _) in _sources(folder).items()}


@lru_cache(maxsize=4)
def _sources(folder):
    """Task -> (its questions, the texts of its released markdown cells other than answers)."""
    import nbformat

    from .notebooks import find_notebooks

    found = {}
    for path in find_notebooks(Path(folder)):
        nb = nbformat.read(path, as_version=4)
        task = nb.metadata.get("flexlab", {}).get("task")
        listed, released = [], set()
        for index, cell in enumerate(nb.cells):
            meta = cell.metadata.get("flexlab", {})
            if cell.cell_type != "markdown":
                continue
            if "solution" not in cell.metadata.get("tags", []):
                released.add(_normal(cell.source))
            elif "question" in meta:
                listed.append(Question(task, str(meta["question"]), float(meta.get("points", 0)),
                                       str(meta.get("rubric", "")), _question_text(nb.cells, index), cell.source))
        found[task] = (tuple(listed), frozenset(released))
    return found


def _normal(text):
    """A markdown cell's text compared across copies: line ends and trailing blanks do not count."""
    return "\n".join(line.rstrip() for line in str(text).replace("\r\n", "\n").strip().splitlines())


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
        In the order of the task's questions, then the answers paired with no question (see the
        module's notes), in the notebook's order.
    """
    from .notebooks import NOTEBOOKS_DIR
    from .release import UPDATE_NOTE

    listed, released = _sources(str(Path(folder or NOTEBOOKS_DIR).resolve())).get(task, ((), frozenset()))
    known = {q.id: q for q in listed}
    cells = [c if isinstance(c, dict) else {} for c in nb.get("cells", []) or []]
    given, loose = {}, {}  # question id -> (text, how); cell index -> text of cells that may hold an answer
    for index, cell in enumerate(cells):
        if cell.get("cell_type") != "markdown":
            continue
        metadata = cell.get("metadata") if isinstance(cell.get("metadata"), dict) else {}
        tags = metadata.get("tags") if isinstance(metadata.get("tags"), list) else []
        meta = metadata.get("flexlab") if isinstance(metadata.get("flexlab"), dict) else {}
        qid = str(meta["question"]) if meta.get("question") is not None else None
        text = _source(cell)
        if UPDATE_NOTE in tags:
            continue  # the note that opens an update copy (what changed): the pack's words, not the student's
        if {"answer", "solution"} & set(map(str, tags)) and qid in known and qid not in given:
            given[qid] = (text, "id")
        elif {"answer", "solution"} & set(map(str, tags)) or _normal(text) not in released:
            loose[index] = text  # an answer cell without its id, or markdown the student wrote
    prompts = {_normal(q.text): q for q in listed if q.id not in given and q.text.strip()}
    for index, cell in enumerate(cells):
        question = prompts.get(_normal(_source(cell))) if cell.get("cell_type") == "markdown" else None
        if question is None or question.id in given:
            continue
        found = []  # the student's markdown after the question's cell, up to the next cell of the release
        for later in range(index + 1, len(cells)):
            if cells[later].get("cell_type") != "markdown":
                continue
            if later not in loose:
                break
            found.append(loose.pop(later))
        if found:
            written = [t for t in found if not is_placeholder(t)]
            given[question.id] = ("\n\n".join(t.strip("\n") for t in written) if written else found[0], "place")
    answers = []
    for q in known.values():
        text, how = given.get(q.id, ("", ""))
        answers.append(WrittenAnswer(q, text, q.id in given and not is_placeholder(text), how))
    return answers + [WrittenAnswer(None, text, True) for text in loose.values() if not is_placeholder(text)]
