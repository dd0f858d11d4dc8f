"""The written answers marked by hand, joined with the automatic points: the sheet, the gradebook, the report.

``flexlab grade`` writes ``written.csv`` beside ``grades.csv``: one row per submission and written
question, ordered by question and then by student, so that one question is marked across the class
at once. A teaching assistant fills in ``points`` (and a ``comment``) in any spreadsheet; unanswered
questions come pre-filled with 0. Several partial sheets (two assistants, each a share of the
questions or of the students) are merged. ``flexlab gradebook GRADES_DIR --out DIR`` then writes

* ``gradebook.csv``: one row per student, the automatic and the written points of every task, totals
  (the extension's points apart: ``extension``, ``extension_max``), and flags for runs that did not end well and for written answers not marked yet;
* ``feedback/``: each student's feedback page again, with the written points and comments;
* ``report.html``: how the class did (distribution of totals, per task and answer the share right,
  the most frequent failing criteria, the statuses of the runs), with figures.

A sheet with a mistake is refused with the sheet, the row and the column named.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import html
import io
import json
import math
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ...tasks import EXTENSION_TASKS
from .feedback import feedback_page
from ..text import printable
from .grades import Grade, read_csv, read_grades, read_journal, write_csv

__all__ = ["SHEET_COLUMNS", "GradebookError", "write_sheet", "read_sheets", "make_gradebook", "Gradebook"]

SHEET_COLUMNS = ("student", "task", "question", "file", "prompt", "answer", "available", "rubric", "points", "comment")
NOT_ANSWERED = "not answered (pre-filled)"
UNPAIRED = "paired with no question: if it answers one, mark it on that question's row"
UNPAIRED_PROMPT = ("(an answer cell that could be paired with no question: its metadata is missing and it does not "
                   "follow a question's cell as released)")
#: A feedback page's name in grades.csv, as the grader writes it (any other is not written to)
_FEEDBACK_PAGE = re.compile(r"feedback/[A-Za-z0-9_.-]+\.html")


class GradebookError(ValueError):
    """A grading sheet or a grades folder that cannot be used; the message names the place."""


def _question_key(question):
    """Natural order of question ids: "3.2" before "3.10"."""
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in re.split(r"[.\s]", str(question)))


def _plain(markdown):
    """An answer's text for the sheet: blank lines around it dropped, a leading space kept (it may be meant), at
    most an excerpt of a very long one (:func:`flexlab.course.authoring.written.excerpt`)."""
    from ..authoring.written import excerpt

    return excerpt(markdown).rstrip().lstrip("\r\n")


def sheet_rows(grades):
    """The rows of ``written.csv`` for a list of :class:`~flexlab.course.grading.batch.Grade` (their written answers).

    An answer paired with no question gets a row of its own (question ``unpaired N``, no points of its
    own): the assistant marks it under the question it answers, whose row is then left blank rather
    than pre-filled with 0.
    """
    rows = []
    for grade in grades:
        unpaired = sum(answer.get("question") is None for answer in grade.written)
        count = 0
        for answer in grade.written:
            if answer.get("question") is None:
                count += 1
                student, task, question, file = _answer_key(grade, unpaired_id(count))
                rows.append({"student": student, "task": task, "question": question, "file": file,
                             "prompt": UNPAIRED_PROMPT, "answer": _plain(answer["text"]), "available": "0",
                             "rubric": "", "points": "", "comment": UNPAIRED})
                continue
            answered = answer.get("answered")
            student, task, question, file = _answer_key(grade, answer["question"])
            empty_comment = NOT_ANSWERED if not unpaired else (
                f"no answer under this question; this notebook has {unpaired} unpaired answer"
                f"{'s' if unpaired != 1 else ''}: see those rows")
            rows.append({"student": student, "task": grade.task, "question": answer["question"],
                         "file": file, "prompt": _plain(answer.get("prompt", "")),
                         "answer": _plain(answer["text"]) if answered else "", "available": f"{answer['points']:g}",
                         "rubric": answer.get("rubric", ""), "points": "" if answered or unpaired else "0",
                         "comment": "" if answered else empty_comment})
    rows.sort(key=lambda r: (int(r["task"]), _question_key(r["question"]), r["student"], r["file"]))
    return rows


def unpaired_id(number):
    """The sheet's name of a notebook's ``number``-th answer paired with no question."""
    return f"unpaired {number}"


def _is_unpaired(question):
    return str(question).startswith("unpaired ")


def _answer_key(grade, question):
    """(student, task, question, file) of a written answer, as the sheet spells them."""
    return (printable(grade.student), str(grade.task), str(question), printable(Path(grade.file).name))


def _row_key(row):
    return (row["student"], str(row["task"]), str(row["question"]), row["file"])


#: The marks entered by hand, as each run of the grader found them in the sheet (beside it): a re-grade merges them
#: back into the new sheet, so a mark once entered is never lost, whatever becomes of the sheet.
MARKS_JOURNAL = ".flexlab-marks.jsonl"
_MARKED = ("student", "task", "question", "file", "points", "comment")


def entered_marks(path):
    """The rows of an existing sheet that hold a mark or a comment, by (student, task, question, file).

    Raises
    ------
    GradebookError
        If the sheet exists but cannot be read, or lacks its columns: it may hold marks entered by hand, so
        the grader stops rather than replace it (saying why).
    """
    path = Path(path)
    if not path.exists():
        return {}
    try:
        columns, rows = read_csv(path, encoding="utf-8-sig")
    except (OSError, csv.Error, UnicodeDecodeError, ValueError) as exc:
        raise GradebookError(f"{path} cannot be read ({type(exc).__name__}: {exc}); it may hold marks entered by "
                             "hand, so it is not replaced: repair it or move it away, then grade again") from None
    missing = [c for c in _MARKED if c not in columns]
    if missing:
        raise GradebookError(f"{path} lacks the columns {', '.join(missing)}; it may hold marks entered by hand, so "
                             "it is not replaced: repair it or move it away, then grade again")
    return {_row_key(row): row for row in rows if (row.get("points") or "").strip() or (row.get("comment") or "").strip()}


def _text_digest(text):
    return hashlib.sha256(str(text).encode("utf-8", "surrogateescape")).hexdigest()


def _journal_marks(folder):
    """The marks journal of a grades folder: the latest entry of every row key."""
    marks = {}
    try:
        with open(Path(folder) / MARKS_JOURNAL, encoding="utf-8") as fh:
            for line in fh:
                try:
                    entry = json.loads(line)
                    marks[tuple(entry["key"])] = entry
                except (ValueError, KeyError, TypeError):
                    continue  # a line cut short by a crash
    except OSError:
        pass
    return marks


def write_sheet(grades, path):
    """Write ``written.csv`` for ``grades``, keeping every mark already entered.

    The marks and comments found in the sheet at ``path`` are added to the marks journal beside it first
    (:data:`MARKS_JOURNAL`); then each row of the new sheet takes the latest mark of its answer from the
    journal, when the answer is unchanged. A re-grade, ``--resume`` or a merge of shards never undoes the
    assistants' work, and a sheet that cannot be read is never replaced (:func:`entered_marks` raises).
    """
    path = Path(path)
    entered = entered_marks(path)
    journal = _journal_marks(path.parent)
    added = []
    for key, row in entered.items():
        entry = {"key": list(key), "answer": _text_digest(row.get("answer", "")), "points": row.get("points", ""),
                 "comment": row.get("comment", "")}
        if journal.get(key) != entry:
            journal[key] = entry
            added.append(entry)
    if added:
        with open(path.parent / MARKS_JOURNAL, "a", encoding="utf-8") as fh:
            fh.writelines(json.dumps(entry) + "\n" for entry in added)
            fh.flush()
            os.fsync(fh.fileno())
    rows = sheet_rows(grades)
    for row in rows:
        mark = journal.get(_row_key(row))
        if mark is not None and mark["answer"] == _text_digest(row["answer"]) and (mark["points"] or mark["comment"]):
            row["points"], row["comment"] = mark["points"], mark["comment"]
    write_csv(rows, path, SHEET_COLUMNS)
    return rows


@dataclass
class Mark:
    """A written answer's points, as a sheet gives them."""

    points: float | None
    available: float
    comment: str
    sheet: str
    line: int


def _number(text, sheet, line, column):
    try:
        value = float(str(text).strip().replace(",", ".")) if str(text).strip() else None
    except ValueError:
        raise GradebookError(f"{sheet}, row {line}, column {column}: {text!r} is not a number") from None
    if value is not None and not math.isfinite(value):
        raise GradebookError(f"{sheet}, row {line}, column {column}: {text!r} is not a finite number")
    return value


#: How many mistakes of the grading sheets one error message lists.
MAX_PROBLEMS_SHOWN = 20


def _read_mark(row, name, line, known, students, questions, seen):
    """(Mark or None if not marked, key) of one sheet row; raises GradebookError naming the row and column."""
    key = (row["student"], str(row["task"]).strip(), str(row["question"]).strip(), row["file"])
    if key[0] not in students:
        raise GradebookError(f"{name}, row {line}, column student: {key[0]!r} is not a graded student")
    if (key[1], key[2]) not in questions:
        raise GradebookError(f"{name}, row {line}, column question: task {key[1]} has no written question {key[2]!r}")
    if key not in known:
        raise GradebookError(f"{name}, row {line}: {key[0]} handed in no {key[3]!r} with question {key[2]}")
    if key in seen:
        raise GradebookError(f"{name}, rows {seen[key]} and {line}: the same answer twice ({key[0]}, question "
                             f"{key[2]})")
    seen[key] = line
    available = known[key]
    points = _number(row.get("points", ""), name, line, "points")
    if points and _is_unpaired(key[2]):
        raise GradebookError(f"{name}, row {line}, column points: an unpaired answer carries no points of its own; "
                             "give them on the row of the question it answers")
    if points is not None and not 0 <= points <= available:
        raise GradebookError(f"{name}, row {line}, column points: {points:g} is outside 0 to {available:g}")
    mark = Mark(points, available, (row.get("comment") or "").strip(), name, line)
    return (None if points is None and not mark.comment else mark), key


def read_sheets(paths, known):
    """The marks of one or more sheets, merged: (student, task, question, file) -> Mark.

    Parameters
    ----------
    paths : list of str or Path
    known : dict
        (student, task, question, file) -> available points, from the graded submissions.

    Raises
    ------
    GradebookError
        For a missing column, a value that is not a number, points below 0 or above the maximum, an
        unknown student or question, a row twice in a sheet, or two sheets marking a row differently.
    """
    marks, problems = {}, []
    students = {key[0] for key in known}
    questions = {(key[1], key[2]) for key in known}
    for path in map(Path, paths):
        name = path.name
        if not path.is_file():
            problems.append(f"grading sheet {path} does not exist")
            continue
        try:
            fieldnames, sheet = read_csv(path, encoding="utf-8-sig")
        except (UnicodeDecodeError, csv.Error) as exc:
            problems.append(f"{name}: not a CSV file in UTF-8 ({type(exc).__name__}: {exc})")
            continue
        missing = [c for c in ("student", "task", "question", "file", "points", "comment") if c not in fieldnames]
        if missing:
            problems.append(f"{name}: the columns {', '.join(missing)} are missing (a sheet written by flexlab grade "
                            "has them)")
            continue
        seen = {}
        for line, row in enumerate(sheet, start=2):
            try:
                mark, key = _read_mark(row, name, line, known, students, questions, seen)
            except GradebookError as exc:
                problems.append(str(exc))
                continue
            if mark is None:
                continue  # not marked in this sheet
            earlier = marks.get(key)
            if earlier is not None and (earlier.points, earlier.comment) != (mark.points, mark.comment):
                problems.append(f"{earlier.sheet} row {earlier.line} and {name} row {line} mark {key[0]}'s answer to "
                                f"question {key[2]} differently")
                continue
            marks[key] = mark
    if problems:
        shown = problems[:MAX_PROBLEMS_SHOWN]
        more = len(problems) - len(shown)
        raise GradebookError("\n".join(shown) + (f"\n... and {more} more" if more else "")
                             + f"\n({len(problems)} mistake{'s' if len(problems) != 1 else ''} in the grading sheets)"
                             if len(problems) > 1 else shown[0])
    return marks


@dataclass
class Gradebook:
    """What :func:`make_gradebook` wrote, with the figures its summary reports."""

    out_dir: Path
    students: int
    written_total: int
    written_marked: int
    flags: int
    rows: list = field(default_factory=list)
    exported: Path = None
    missing: int = 0
    export_notes: list = field(default_factory=list)

    @property
    def partial(self):
        return self.written_marked < self.written_total

    def summary(self):
        state = (f"{self.written_marked} of {self.written_total} written answers marked"
                 + (" (partial: the gradebook flags the rest)" if self.partial else ""))
        return (f"gradebook of {self.students} students in {self.out_dir}/gradebook.csv"
                + (f" ({self.missing} handed in nothing)" if self.missing else "") + f"; {state}; "
                f"{self.flags} runs flagged; report in {self.out_dir}/report.html"
                + (f"; LMS import file {self.exported}" if self.exported else "")
                + "".join(f"\nbefore importing: {note}" for note in self.export_notes))


def _load_grades(folder):
    """The grades of ``grades.csv``, with their details (verdicts, written answers) from the journal."""
    details = {printable(key): grade for key, grade in read_journal(folder).items()}
    return [details.get(row["file"]) or Grade.from_journal({"row": row}) for row in read_grades(folder)]


def _unverified(grades):
    """``task09:measured`` for every answer accepted without a replay (a real rig's recording)."""
    return [f"task{g.task:02d}:{r['name']}" for g in grades for r in g.results if r.get("unverified") and r["score"]]


def _figure_png(figure):
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=80)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _report(grades, book_rows, marks, out_dir):
    """report.html: what an instructor looks at before the discussion of task 11."""
    from matplotlib.figure import Figure

    totals = [float(r["total"]) for r in book_rows]
    figure = Figure(figsize=(6, 3), layout="constrained")
    ax = figure.add_subplot()
    ax.hist(totals, bins=min(20, max(5, len(totals))), color="tab:blue", edgecolor="white")
    ax.set_xlabel("total points")
    ax.set_ylabel("students")
    ax.set_title("distribution of totals", fontsize=10)
    histogram = _figure_png(figure)

    answers = {}
    for grade in grades:
        for result in grade.results:
            key = (grade.task, result["name"])
            right, count = answers.get(key, (0, 0))
            answers[key] = (right + (result["score"] >= result["points"]), count + 1)
    for key, mark in marks.items():
        if mark.points is not None:
            entry = (int(key[1]), f"written {key[2]}")
            right, count = answers.get(entry, (0, 0))
            answers[entry] = (right + (mark.points >= mark.available), count + 1)
    ordered = sorted(answers.items(), key=lambda item: (item[0][0] or 0, item[0][1]))
    figure = Figure(figsize=(7, max(2.5, 0.22 * len(ordered) + 1)), layout="constrained")
    ax = figure.add_subplot()
    labels = [f"task {t}: {name}" for (t, name), _ in ordered]
    shares = [right / count for _, (right, count) in ordered]
    ax.barh(range(len(ordered)), shares, color="tab:green")
    ax.set_yticks(range(len(ordered)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of the students who got it right")
    shares_png = _figure_png(figure)

    failures = Counter()
    for grade in grades:
        for result in grade.results:
            if result["score"] < result["points"] and result.get("criterion"):
                failures[(grade.task, result["name"], result["criterion"])] += 1
    statuses = Counter(g.status for g in grades)
    reasons = Counter(g.reason for g in grades if g.status != "ok")
    failing = "".join(f"<tr><td>task {t}</td><td>{html.escape(n)}</td><td>{html.escape(c)}</td><td>{k}</td></tr>"
                      for (t, n, c), k in failures.most_common(15))
    status_rows = "".join(f"<tr><td>{html.escape(s)}</td><td>{k}</td></tr>" for s, k in sorted(statuses.items()))
    reason_rows = "".join(f"<tr><td>{html.escape(r)}</td><td>{k}</td></tr>" for r, k in reasons.most_common(10))
    share_rows = "".join(f"<tr><td>task {t}</td><td>{html.escape(n)}</td><td>{right} of {count}</td></tr>"
                         for (t, n), (right, count) in ordered)
    class_rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{n}</td></tr>"
                         for k, n in sorted(Counter(r.get("status", "ok") for r in book_rows).items()))
    missing_names = html.escape(", ".join(printable(r.get("name") or r["student"]) for r in book_rows
                                          if r.get("status") == "missing") or "(nobody)")
    unverified_rows = "".join(f"<tr><td>{html.escape(printable(g.student))}</td><td>task {g.task}</td>"
                              f"<td>{html.escape(answer.split(':', 1)[1])}</td></tr>"
                              for g in grades if g.counted for answer in _unverified([g]))
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>Class report</title><style>"
        "body{font-family:sans-serif;max-width:60em;margin:auto} td,th{padding:2px 8px;text-align:left}</style>"
        f"</head><body><h1>Class report</h1><p>{len(book_rows)} students, {len(grades)} submissions.</p>"
        f"<h2>Totals</h2><img alt='distribution of totals' src='data:image/png;base64,{histogram}'>"
        f"<h2>Each answer: the share right</h2><img alt='share right per answer' "
        f"src='data:image/png;base64,{shares_png}'><table><tr><th>task</th><th>answer</th><th>right</th></tr>"
        f"{share_rows}</table>"
        f"<h2>The most frequent mistakes</h2><table><tr><th>task</th><th>answer</th><th>criterion</th>"
        f"<th>students</th></tr>{failing or '<tr><td colspan=4>(none)</td></tr>'}</table>"
        f"<h2>The class</h2><table><tr><th>status</th><th>students</th></tr>{class_rows}</table>"
        f"<p>Handed in nothing: {missing_names}</p>"
        f"<h2>Answers accepted without a replay</h2><p>Recordings of a real rig (allowed with --allow-real-rig) are "
        f"judged for plausibility only.</p><table><tr><th>student</th><th>task</th><th>answer</th></tr>"
        f"{unverified_rows or '<tr><td colspan=3>(none: every answer was verified by replay)</td></tr>'}</table>"
        f"<h2>The runs</h2><table><tr><th>status</th><th>submissions</th></tr>{status_rows}</table>"
        f"<table><tr><th>reason (other than ok)</th><th>submissions</th></tr>{reason_rows}</table></body></html>")
    (Path(out_dir) / "report.html").write_text(page, encoding="utf-8")


def make_gradebook(grades_dir, sheets=None, out_dir=None, roster=None, allow_unknown=False, export=None,
                   export_columns="total", assignment="flexlab", export_extension=False):
    """Join the automatic grades and the written marks; write gradebook.csv, the feedback pages and the report.

    Parameters
    ----------
    grades_dir : str or Path
        The ``--out`` folder of ``flexlab grade`` (or of ``--merge``).
    sheets : list of str or Path, optional
        Filled-in grading sheets; by default ``grades_dir/written.csv``.
    out_dir : str or Path, optional
        Default: ``grades_dir``.
    roster : Roster, optional
        The class: every rostered student gets a row (those who handed in nothing: 0, status
        "missing"; those whose every file was invalid, unreadable or a link: 0, status "nothing
        gradable"); graded students not on it are refused, unless ``allow_unknown``.
    allow_unknown : bool
        Keep graded students who are on no roster (status "not on the roster"; in no LMS export).
    export : {"canvas", "moodle"}, optional
        Also write the LMS's import file (``canvas.csv`` or ``moodle.csv``); needs the roster.
    export_columns : {"total", "tasks"}
        The export's grade columns: the total, or one per task worth points (the extension left out).
    export_extension : bool
        Also a column with the extension's points.
    assignment : str
        The assignment's (grade item's) name in the LMS.

    Returns
    -------
    Gradebook

    Raises
    ------
    GradebookError
        For a sheet with a mistake (naming the sheet, the row and the column), a folder without
        grades, graded students not on the roster, or an export without a roster.
    """
    grades_dir = Path(grades_dir)
    out_dir = Path(out_dir or grades_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise GradebookError(f"--out {out_dir} is a file; it must be a folder")
    if export is not None and roster is None:
        raise GradebookError("--export needs --roster: the LMS matches its students by the roster's ids and emails")
    try:
        grades = _load_grades(grades_dir)
    except (OSError, ValueError) as exc:
        raise GradebookError(str(exc)) from None
    if roster is not None:
        _match_to_roster(grades, roster, allow_unknown)
    known, questions_total = _known_answers(grades)
    if not sheets:  # the sheet flexlab grade wrote, if there is one (a class without written questions has none)
        sheets = [grades_dir / "written.csv"] if (grades_dir / "written.csv").is_file() else []
    marks = read_sheets(list(sheets), known)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "feedback").mkdir(exist_ok=True)

    tasks = sorted({g.task for g in grades if g.task is not None})
    rows, flags, marked_total = _rows(grades, roster, tasks, marks)
    columns = ["student", "name", "email",
               *[f"task{t:02d}_{part}" for t in tasks for part in ("auto", "written", "total", "max")], "auto",
               "written", "late_penalty", "total", "max", "extension", "extension_max", "status", "late",
               "runs_flagged", "written_unmarked", "not_verified"]
    write_csv(rows, out_dir / "gradebook.csv", columns)
    _write_feedback_pages(grades, marks, out_dir)
    _report(grades, rows, marks, out_dir)
    exported, export_notes = None, []
    if export is not None:
        from .lms import write_export

        try:
            exported, export_notes = write_export(export, rows, roster, tasks, out_dir, assignment, export_columns,
                                                  export_extension)
        except ValueError as exc:
            raise GradebookError(str(exc)) from None
    return Gradebook(out_dir, len(rows), questions_total, marked_total, flags, rows, exported,
                     sum(r["status"] == "missing" for r in rows), export_notes)


def _rows(grades, roster, tasks, marks):
    """(gradebook rows, runs flagged, written answers marked): one row per student, the roster's order first."""
    by_student = {}
    for grade in grades:
        by_student.setdefault(grade.student, []).append(grade)
    people = {s.id: s for s in roster} if roster is not None else {}
    order = ([s.id for s in roster] + sorted(set(by_student) - set(people))) if roster is not None else sorted(by_student)
    maxima = {task: _task_maximum(grades, task) for task in tasks}
    course_max = sum(m for t, m in maxima.items() if t not in EXTENSION_TASKS) if roster is not None else None
    rows, flags, marked_total = [], 0, 0
    for student in order:
        row, flagged, marked = _student_row(student, by_student.get(student, []), people.get(student), tasks, maxima,
                                            course_max, marks, roster is not None)
        rows.append(row)
        flags, marked_total = flags + flagged, marked_total + marked
    return rows, flags, marked_total


def _match_to_roster(grades, roster, allow_unknown):
    """Each grade's student by the roster's id, as the grader matches folders (by id, else by email)."""
    for grade in grades:
        match = roster.match(grade.student) if grade.student else None
        if match is not None:
            grade.student = match.id
    unknown = sorted({printable(g.student) for g in grades if g.student not in roster.by_id})
    if unknown and not allow_unknown:
        raise GradebookError(f"{len(unknown)} graded student{'s are' if len(unknown) != 1 else ' is'} not on the "
                             f"roster: {', '.join(unknown[:20])}{' ...' if len(unknown) > 20 else ''}; pass "
                             "--allow-unknown to keep them (they are in no LMS export)")


def _known_answers(grades):
    """(answer key -> points available, the number of paired written answers): what a sheet may mark."""
    known, questions_total = {}, 0
    for grade in grades:
        count = 0
        for answer in grade.written:
            if answer.get("question") is not None:
                known[_answer_key(grade, answer["question"])] = float(answer["points"])
                questions_total += 1
            else:
                count += 1
                known[_answer_key(grade, unpaired_id(count))] = 0.0
    return known, questions_total


def _task_points(task, mine, marks):
    """One task of one student: its figures, the late entries, the runs flagged, and how many answers are marked."""
    auto = sum(g.score for g in mine)
    written = available = 0.0
    marked = unmarked = 0
    problems, late = [], []
    for g in mine:
        for answer in g.written:
            if answer.get("question") is None:
                continue
            available += float(answer["points"])
            mark = marks.get(_answer_key(g, answer["question"]))
            if mark is not None and mark.points is not None:
                written += mark.points
                marked += 1
            else:
                unmarked += 1
        problems += [f"{task:02d}:{g.status}" for g in mine if g.status != "ok"]
    if len(mine) > 1:  # never: one notebook of a task counts; if ever, the task still counts at most its maximum
        auto, written = min(auto, max(g.max_score for g in mine)), min(written, available / len(mine))
        problems.append(f"{task:02d}:{len(mine)} files")
    taken = max((g.penalty for g in mine), default=0.0) * (auto + written)
    late = [f"{task:02d}: {g.late_days} day{'s' if g.late_days != 1 else ''} (-{100 * g.penalty:g} %)"
            for g in mine if g.late_days]
    return {"auto": auto, "written": written, "available": available, "taken": taken,
            "max": sum(g.max_score for g in mine) + available, "late": late, "problems": problems,
            "marked": marked, "unmarked": unmarked}


def _student_row(student, mine_all, person, tasks, maxima, course_max, marks, rostered):
    """(gradebook.csv's row of one student, the runs flagged, the written answers marked)."""
    row = {"student": student, "name": person.name if person else "", "email": person.email if person else ""}
    total = {"auto": 0.0, "written": 0.0, "taken": 0.0, "max": 0.0}
    extension = extension_max = 0.0  # tasks beyond the manual: reported apart, not in the course's total
    problems, late, unmarked, marked = [], [], 0, 0
    for grade in mine_all:
        if grade.task not in tasks:  # a file refused before its task was known (its name): flagged by name
            problems.append(f"{grade.status} {printable(Path(grade.file).name)}")
        elif not grade.counted:
            problems.append(f"{grade.task:02d}:not counted {printable(Path(grade.file).name)}")
    for task in tasks:
        mine = [g for g in mine_all if g.task == task and g.counted]
        points = _task_points(task, mine, marks)
        problems += points["problems"]
        late += points["late"]
        marked, unmarked = marked + points["marked"], unmarked + points["unmarked"]
        net = points["auto"] + points["written"] - points["taken"]
        row[f"task{task:02d}_auto"] = f"{points['auto']:g}" if mine else ""
        row[f"task{task:02d}_written"] = f"{points['written']:g}" if mine and points["available"] else ""
        row[f"task{task:02d}_total"] = f"{net:g}" if mine else ""
        row[f"task{task:02d}_max"] = f"{maxima[task]:g}"
        if task in EXTENSION_TASKS:
            extension += net
            extension_max += maxima[task]
            continue
        for key in total:
            total[key] += points[key]
    if person is None and rostered:
        status = "not on the roster"
    elif not mine_all:
        status = "missing"
    elif all(g.status == "invalid" or not g.counted for g in mine_all):
        status = "nothing gradable"  # handed in, but not one notebook that could be run
    else:
        status = "ok"
    row.update({"auto": f"{total['auto']:g}", "written": f"{total['written']:g}",
                "late_penalty": f"{total['taken']:g}",
                "total": f"{total['auto'] + total['written'] - total['taken']:g}",
                "max": f"{course_max if course_max is not None else total['max']:g}",
                "extension": f"{extension:g}", "extension_max": f"{extension_max:g}", "status": status,
                "late": "; ".join(late), "runs_flagged": " ".join(problems), "written_unmarked": str(unmarked),
                "not_verified": " ".join(_unverified(g for g in mine_all if g.counted))})
    return row, len(problems), marked


def _write_feedback_pages(grades, marks, out_dir):
    """Every submission's feedback page again, with its written marks and comments."""
    for grade in grades:
        points = {}
        for answer in grade.written:
            mark = marks.get(_answer_key(grade, answer.get("question")))
            if mark is not None and mark.points is not None:
                points[answer["question"]] = (mark.points, mark.available, mark.comment)
        if grade.feedback and _FEEDBACK_PAGE.fullmatch(grade.feedback):  # a page's name as the grader makes it
            (out_dir / grade.feedback).write_text(feedback_page(grade, points), encoding="utf-8")


def _task_maximum(grades, task):
    """The points a task is worth: automatic and written, as its counted notebooks show them."""
    best = 0.0
    for g in grades:
        if g.task == task and g.counted:
            written = sum(float(a["points"]) for a in g.written if a.get("question") is not None)
            best = max(best, g.max_score + written)
    return best
