"""The grader's records: the journal of graded submissions, and every CSV file the pack writes or reads.

Grading (:mod:`flexlab.course.grading.batch`) appends one :class:`Grade` to the journal as each submission
finishes and rewrites ``grades.csv`` from it; the gradebook (:mod:`flexlab.course.records.gradebook`) reads
both back. Both take their files from here, so that the format lives in one place. Every cell is written
neutralised and read back restored (:mod:`flexlab.course.text`); the journal keeps names exactly.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from ...atomicfile import write_atomic
from ..text import neutralise, restore

__all__ = ["CSV_COLUMNS", "JOURNAL", "Grade", "write_csv", "read_csv", "read_journal", "append_journal",
           "write_journal", "read_grades"]

#: The columns of ``grades.csv``.
CSV_COLUMNS = ("student", "file", "task", "score", "max_score", "status", "reason", "feedback", "counted", "submitted",
               "late_days", "penalty")
#: The largest CSV cell the pack's readers take (Python's default, 128 kB, is less than one long written answer).
FIELD_LIMIT = 2**31 - 1
#: The journal of a grading run, in its ``--out`` folder: one JSON line per graded submission.
JOURNAL = ".flexlab-journal.jsonl"

def write_csv(rows, path, columns=CSV_COLUMNS):
    """Write ``rows`` (dicts) to ``path`` atomically, every cell neutralised; a reader never sees half a file."""
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow([neutralise(column) for column in columns])  # a header can hold an instructor's words
    for row in rows:
        writer.writerow([neutralise(row.get(column, "")) for column in columns])
    write_atomic(path, buffer.getvalue())


def read_csv(path, encoding="utf-8"):
    """The header and the rows (dicts, cells restored) of a CSV file written by :func:`write_csv` or a spreadsheet.

    Returns
    -------
    (tuple of str, list of dict)
    """
    csv.field_size_limit(FIELD_LIMIT)  # every cell the pack's writers write, a 20 MB answer included
    with open(path, newline="", encoding=encoding) as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames:
            reader.fieldnames = [restore(name) for name in reader.fieldnames]
        rows = [{key: restore(value) if isinstance(value, str) else value for key, value in row.items()}
                for row in reader]
        return tuple(reader.fieldnames or ()), rows


@dataclass
class Grade:
    """The grade of one submission, with what its feedback page shows.

    ``counted`` is False for a second notebook of the same task by the same student (the one with the
    released name counts; ``reason`` says which). ``submitted`` is when it came (ISO 8601, with where the
    time is from), ``late_days`` the days started after the deadline, ``penalty`` the fraction of its
    points the late policy takes (the gradebook applies it).
    """

    student: str
    file: str
    task: int | None
    score: float
    max_score: float
    status: str
    reason: str
    feedback: str = ""
    results: list = field(default_factory=list)
    written: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    sha256: str = ""
    counted: bool = True
    submitted: str = ""
    late_days: int = 0
    penalty: float = 0.0
    design: list = None  # task 7: the (Kp, Ki) the notebook produced, which the student's task 10 is judged on

    def row(self):
        """The row of ``grades.csv``."""
        return {"student": self.student, "file": self.file, "task": "" if self.task is None else self.task,
                "score": f"{self.score:g}", "max_score": f"{self.max_score:g}", "status": self.status,
                "reason": self.reason, "feedback": self.feedback, "counted": "yes" if self.counted else "no",
                "submitted": self.submitted, "late_days": str(self.late_days), "penalty": f"{self.penalty:g}"}

    def to_journal(self):
        return {"row": self.row(), "sha256": self.sha256, "results": self.results, "written": self.written,
                "notes": self.notes, "design": self.design}

    @classmethod
    def from_journal(cls, entry):
        row = entry["row"]
        return cls(row["student"], row["file"], int(row["task"]) if str(row["task"]).strip() else None,
                   float(row["score"]), float(row["max_score"]), row["status"], row["reason"], row["feedback"],
                   entry.get("results", []), entry.get("written", []), entry.get("notes", []),
                   entry.get("sha256", ""), row.get("counted", "yes") != "no", row.get("submitted", ""),
                   int(row.get("late_days") or 0), float(row.get("penalty") or 0.0), entry.get("design"))


def read_journal(out_dir):
    """The grades in ``out_dir``'s journal, by file (the last entry of a file wins); {} if there is none."""
    entries = {}
    try:
        with open(Path(out_dir) / JOURNAL, encoding="utf-8") as fh:
            for line in fh:
                try:
                    grade = Grade.from_journal(json.loads(line))
                except (ValueError, KeyError, TypeError):
                    continue  # a line cut short by a crash
                entries[grade.file] = grade
    except OSError:
        pass
    return entries


def append_journal(out_dir, grade):
    """Add one grade to the journal, on disk before this returns (a crash right after keeps it)."""
    with open(Path(out_dir) / JOURNAL, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(grade.to_journal()) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def write_journal(out_dir, grades):
    """Start the journal afresh with ``grades`` (atomically: a crash leaves the old journal or the new one)."""
    write_atomic(Path(out_dir) / JOURNAL, "".join(json.dumps(g.to_journal()) + "\n" for g in grades))


def read_grades(folder):
    """The rows of ``folder/grades.csv``.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing folder or file, or a file without the documented columns.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder of grades")
    path = folder / "grades.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{folder} has no grades.csv: is it the --out folder of a grading run?")
    columns, rows = read_csv(path)
    if columns != CSV_COLUMNS:
        raise ValueError(f"{path} does not have the columns {', '.join(CSV_COLUMNS)}")
    return rows
