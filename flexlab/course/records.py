"""The grader's records: the journal of graded submissions, and every CSV file the pack writes or reads.

Grading (:mod:`flexlab.course.grading`) appends one :class:`Grade` to the journal as each submission
finishes and rewrites ``grades.csv`` from it; the gradebook (:mod:`flexlab.course.gradebook`) reads
both back. Both take their files from here, so that the format lives in one place.

CSV cells a spreadsheet would run
---------------------------------
A student chooses their folder's name and writes their answers, and both end up in CSV files that an
instructor opens in a spreadsheet. A cell that begins with ``=``, ``+``, ``-``, ``@``, a tab or a
carriage return is a formula there (``=HYPERLINK(...)``, ``+cmd|' /C calc'!A0``). As OWASP's guidance
on CSV injection says, :func:`write_csv` puts an apostrophe before such a cell, which makes the
spreadsheet show it as text; a plain number (``-2``, ``-1.5e-3``) stays a number. :func:`read_csv`
takes exactly that apostrophe away again, so a round trip keeps every cell as written (``=x``,
``-2+3``, `` =cmd``, ``'=x``, ``-2``).

Names that are not valid UTF-8 (a folder unpacked from an archive with another encoding) are written
with their odd bytes as ``\\xNN`` escapes and a backslash of their own twice (:func:`printable`: no two
names print alike); the journal keeps them exactly.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..atomicfile import write_atomic

__all__ = ["CSV_COLUMNS", "JOURNAL", "Grade", "neutralise", "restore", "printable", "quoted", "write_csv", "read_csv",
           "read_journal", "append_journal", "write_journal", "read_grades"]

#: The columns of ``grades.csv``.
CSV_COLUMNS = ("student", "file", "task", "score", "max_score", "status", "reason", "feedback", "counted", "submitted",
               "late_days", "penalty")
#: The largest CSV cell the pack's readers take (Python's default, 128 kB, is less than one long written answer).
FIELD_LIMIT = 2**31 - 1
#: The journal of a grading run, in its ``--out`` folder: one JSON line per graded submission.
JOURNAL = ".flexlab-journal.jsonl"

_FORMULA = re.compile(r"^'*(=|[+\-@].|[\t\r])", re.S)  # a lone "-" (an LMS's "no date") is no formula
_NUMBER = re.compile(r"^-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def neutralise(cell):
    """The text of a CSV cell that no spreadsheet runs as a formula (see the module's notes).

    Examples
    --------
    >>> neutralise("=HYPERLINK(\\"http://x\\")"), neutralise("-2"), neutralise("-2+3"), neutralise("ann")
    ('\\'=HYPERLINK("http://x")', '-2', "'-2+3", 'ann')
    """
    text = printable(cell)
    return "'" + text if _FORMULA.match(text) and not _NUMBER.match(text) else text


def restore(cell):
    """The cell as it was before :func:`neutralise` (the inverse, for the pack's own files).

    Examples
    --------
    >>> all(restore(neutralise(x)) == x for x in ("=x", "-2+3", " =cmd", "'=x", "''@y", "-2", "'plain"))
    True
    """
    return cell[1:] if cell.startswith("'") and _FORMULA.match(cell[1:]) else cell


def printable(value):
    r"""``str(value)`` that can be written as UTF-8, one text per name: bytes that are not UTF-8 become ``\xNN``.

    The escape cannot collide with a name that holds those characters itself: a backslash of the name is
    written twice, so ``w\xff`` typed as four characters and ``w`` followed by the byte 0xFF stay two
    names. Records are keyed by these texts (grades.csv, the sheet, merged shards).

    Examples
    --------
    >>> typed, byte = "w\\xff", b"w\xff".decode("utf-8", "surrogateescape")
    >>> print(printable(typed), printable(byte), printable("plain é"))
    w\\xff w\xff plain é
    """
    text = str(value).replace("\\", "\\\\")
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def quoted(text, limit=200):
    r"""A submission's words, quoted for a reason or a message: control characters escaped, cut at ``limit``.

    Whatever a submission says (an exception's message, a file name, a plant's label, its kernel's last
    line) is shown as its own words, never as the grader's.

    Examples
    --------
    >>> print(quoted("grading stopped\nsee the instructor"))
    "grading stopped\nsee the instructor"
    """
    text = printable(text)
    cut = len(text) > limit
    text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[:limit])
    return '"' + text.replace('"', "'") + ('..."' if cut else '"')


def visible(text):
    r"""A name as an error message shows it: what does not show on a screen is written as ``\uXXXX``.

    Zero-width and other format characters, spaces other than the plain one, control characters and
    combining marks (the second half of a letter not in NFC) are made visible, so that two names that look
    alike can be told apart.

    Examples
    --------
    >>> print(visible("ann\u200b"), visible("Ane\u0301"), visible("plain é"))
    ann\u200b Ane\u0301 plain é
    """
    import unicodedata

    return "".join(c if c == " " or unicodedata.category(c)[0] not in "CMZ" else f"\\u{ord(c):04x}"
                   for c in printable(text))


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
