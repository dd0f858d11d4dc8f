"""What every LMS of the pack has in common: the interface a module of :mod:`flexlab.course.records.lms` fills in, and the
helpers its readers and writers share (reading an LMS's table, numbers as an LMS takes them, the feedback text).
"""

from __future__ import annotations

import csv
import io
import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

from ...text import neutralise, printable
from ..grades import FIELD_LIMIT
from ..roster import RosterError

__all__ = ["LMS", "Entry", "Export", "read_table", "number", "feedback_text", "identifier", "same_name"]


@dataclass(frozen=True)
class Entry:
    """One file of an LMS download, as the LMS names it: whose it is and under what name the student handed it in.

    ``student`` is the LMS's own key (Canvas's user id, Moodle's participant number), ``name`` the student's name
    as the download writes it, ``parts`` the file's path inside the student's submission (its original name),
    ``notes`` what the LMS says of it (``late``, uploaded again), ``listed`` a reason not to grade it at all,
    ``again`` the LMS's count of uploads under the same name (Canvas's ``-N``: the highest is the latest).
    """

    student: str
    name: str
    parts: tuple
    notes: tuple = ()
    listed: str = ""
    again: int = 0


@dataclass
class Export:
    """An LMS import file: its header, its rows, and what the instructor must know before importing it."""

    header: list
    rows: list
    notes: list = field(default_factory=list)


class LMS:
    """An LMS: its downloads, its class exports, and the file it re-imports. Subclasses fill these in."""

    #: The name given to ``--lms`` and ``--export``.
    name = ""
    #: How messages name it.
    title = ""
    #: The file name of its import file in the gradebook's folder.
    export_name = ""

    def parse(self, parts):
        """The :class:`Entry` of a download's file at ``parts`` (its path in the download), or None if it is not one."""
        raise NotImplementedError

    def name_key(self, text):
        """A student's name as this LMS's download spells it, for matching a roster by name."""
        return same_name(text)

    def reads(self, columns):
        """True if a table with these columns is one of this LMS's class exports."""
        raise NotImplementedError

    def read_roster(self, columns, rows, source):
        """The :class:`~flexlab.course.records.roster.Roster` of one of this LMS's class exports."""
        raise NotImplementedError

    def export(self, book_rows, roster, tasks, assignment, columns, extension=False):
        """The :class:`Export` of the gradebook's rows in this LMS's import layout (see :func:`items`)."""
        raise NotImplementedError


def read_table(path):
    """(columns, rows) of an LMS's CSV export: UTF-8 (with or without a BOM), comma, semicolon or tab separated.

    Cells are taken as the LMS wrote them; a name Canvas wrote as ``="=x"`` (its guard against formulas) is read
    as ``=x``.

    Raises
    ------
    RosterError
        For a missing file, text that is not UTF-8, or an empty table (naming the file).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RosterError(f"roster {path} cannot be read ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise RosterError(f"roster {path.name} is not UTF-8: save it as 'CSV UTF-8' (the LMS's export is)") from None
    first = text.split("\n", 1)[0]
    delimiter = max((",", ";", "\t"), key=lambda d: _outside_quotes(first).count(d))
    csv.field_size_limit(FIELD_LIMIT)
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    try:
        table = [row for row in reader]
    except csv.Error as exc:
        raise RosterError(f"roster {path.name} is not a readable CSV file ({exc})") from None
    if not table or not any(cell.strip() for cell in table[0]):
        raise RosterError(f"roster {path.name} is empty")
    columns = [_unguarded(c).strip() for c in table[0]]
    rows = [{c: _unguarded(v) for c, v in zip(columns, row)} for row in table[1:] if any(v.strip() for v in row)]
    return columns, rows


def _outside_quotes(line):
    return re.sub(r'"[^"]*"', "", line)


def _unguarded(cell):
    match = re.fullmatch(r'="(.*)"', cell, re.S)
    return match.group(1) if match else cell


def same_name(text):
    """A name compared across an LMS and a roster: Unicode NFC, case folded, blanks and underscores as one space."""
    return " ".join(unicodedata.normalize("NFC", str(text)).replace("_", " ").casefold().split())


def number(value):
    """Points as an LMS import takes them: at most two decimals, no exponent, no ``-0``."""
    text = f"{float(value):.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def identifier(value, column, student):
    """An identifier cell of an import file, which must reach the LMS exactly as it is.

    Raises
    ------
    ValueError
        If a spreadsheet would run it as a formula (so it would have to be changed), naming the student.
    """
    text = str(value)
    if neutralise(text) != text:
        raise ValueError(f"the {column} {printable(text)!r} of {printable(student)} would be a spreadsheet formula: "
                         "the import file would have to change it and the LMS would match no one; correct it in the "
                         "LMS or the roster")
    return text


def feedback_text(row):
    """What the student reads beside their grade in the LMS: the points, and what is special about them."""
    parts = [f"{number(row['total'])} of {number(row['max'])} points (automatic {number(row['auto'])}, written "
             f"{number(row['written'])})"]
    if row.get("status") == "missing":
        parts.append("nothing handed in")
    elif row.get("status") == "nothing gradable":
        parts.append("no file that could be graded was handed in")
    if row.get("late"):
        parts.append(f"late: {row['late']}")
    if row.get("written_unmarked") not in ("", "0", None):
        parts.append(f"{row['written_unmarked']} written answer{'' if row['written_unmarked'] == '1' else 's'} "
                     "not marked yet")
    return "; ".join(parts)


def items(book_rows, tasks, assignment, columns, extension=False):
    """(header, points possible, row -> points) of each grade column: the total, or one per task.

    One per task leaves out the tasks worth no points and the extension (its points are the course's
    ``extension`` column, apart from the total), unless ``extension``: then the extension gets a column of its
    own, with either layout.
    """
    from ....tasks import EXTENSION_TASKS

    def maximum(column):
        return max((float(r[column]) for r in book_rows if r.get(column)), default=0.0)

    if columns == "total":
        found = [(assignment, maximum("max"), lambda r: r["total"])]
    else:
        found = [(f"{assignment}: task {task:02d}", maximum(f"task{task:02d}_max"),
                  lambda r, t=task: r.get(f"task{t:02d}_total") or "0")
                 for task in tasks if task not in EXTENSION_TASKS and maximum(f"task{task:02d}_max") > 0]
    if extension:
        found.append((f"{assignment}: extension", maximum("extension_max"), lambda r: r.get("extension") or "0"))
    return found
