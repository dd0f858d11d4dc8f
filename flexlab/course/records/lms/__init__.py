"""The LMSs a course hands in through and grades out to: Canvas and Moodle, one module each, in one registry.

An LMS is a :class:`~flexlab.course.records.lms.base.LMS`: how its submissions download names each student's files
(:mod:`.download` unpacks one as it comes), which of its class exports it gives as a roster, and the file it
re-imports. ``flexlab grade DOWNLOAD --lms NAME --roster EXPORT`` and ``flexlab gradebook --export NAME``
take their choices from :data:`REGISTRY`; a new LMS is a module with one class, added here.

Only students on the roster get a line in an import file: the LMS knows them, and a folder that is on no
roster cannot be matched to anyone there. Every cell goes through
:func:`flexlab.course.records.grades.write_csv`, so nothing in it runs as a spreadsheet formula, and an identifier
that would have to be changed for that (an id or email starting with ``=``, ``+``, ``-``, ``@``) is refused
with the student named: the LMS would match no one.
"""

from __future__ import annotations

from pathlib import Path

from ..grades import write_csv
from ..roster import RosterError, read_plain_roster
from .base import LMS, read_table
from .canvas import Canvas
from .moodle import Moodle

__all__ = ["LMS", "REGISTRY", "EXPORTS", "COLUMNS", "lms", "read_roster", "export_rows", "write_export"]

#: Every LMS the pack knows, by the name ``--lms`` and ``--export`` take.
REGISTRY = {system.name: system for system in (Canvas(), Moodle())}
EXPORTS = tuple(REGISTRY)
COLUMNS = ("total", "tasks")


def lms(name):
    """The registered LMS called ``name``.

    Raises
    ------
    ValueError
        For a name of no LMS, listing the known ones.
    """
    if name not in REGISTRY:
        raise ValueError(f"--lms must be one of {', '.join(REGISTRY)}, got {name!r}")
    return REGISTRY[name]


def read_roster(path):
    """A course's roster, in whichever form it comes: the pack's own (``id, name, email``) or an LMS's export.

    Recognised by its columns: Canvas's gradebook export (``Student, ID, SIS User ID, SIS Login ID,
    Section, ...``), Moodle's grading worksheet (``Identifier, Full name, ...``) or participants list
    (``First name, Last name, Email address, ...``), or a plain ``id, name, email`` table (other columns
    ignored). Comma, semicolon (a European spreadsheet) and tab separated files are read alike.

    Raises
    ------
    RosterError
        For a file of none of these forms (naming what it has and what each needs), an empty id, or an id or
        email given twice (naming the rows).
    """
    path = Path(path)
    if not path.is_file():
        raise RosterError(f"roster {path} does not exist")
    columns, rows = read_table(path)
    for system in REGISTRY.values():
        if system.reads(columns):
            return system.read_roster(columns, rows, path.name)
    if all(c in columns for c in ("id", "name", "email")):
        return read_plain_roster(columns, rows, path.name)
    shown = ", ".join(columns[:8]) + (" ..." if len(columns) > 8 else "")
    raise RosterError(f"roster {path.name} has the columns {shown}: it needs id, name, email (the pack's form), or be "
                      "Canvas's gradebook export (Student, ID, SIS Login ID, ...), Moodle's grading worksheet "
                      "(Identifier, Full name, ...) or Moodle's participants list (First name, Last name, Email "
                      "address, ...)")


def export_rows(kind, book_rows, roster, tasks, assignment="flexlab", columns="total", extension=False):
    """(header, rows) of an LMS import file; one line per rostered student, in the roster's order.

    With the LMS's own export as the roster the rows go back in the form it re-imports (Canvas's gradebook
    keyed by its user ids, the assignment's column found by its title; Moodle's grading worksheet as it came,
    with Grade and Feedback comments filled in); with the pack's plain roster, in the LMS's generic import
    layout (Canvas: the roster's id as SIS User ID, its email as SIS Login ID; Moodle's gradebook import:
    ID number and email).

    Parameters
    ----------
    kind : str
        An LMS of :data:`REGISTRY`.
    book_rows : list of dict
        The rows of ``gradebook.csv`` (keyed by the roster id in ``student``).
    roster : Roster
    tasks : list of int
    assignment : str
        The assignment's (or grade item's) name in the LMS.
    columns : {"total", "tasks"}
        One column with the total, or one per task worth points (the extension left out).
    extension : bool
        Also a column with the extension's points (reported apart from the course's total).

    Raises
    ------
    ValueError
        For an unknown kind or columns, or an identifier the LMS could not match (naming the student).
    """
    return _export(kind, book_rows, roster, tasks, assignment, columns, extension)[:2]


def _export(kind, book_rows, roster, tasks, assignment, columns, extension=False):
    if kind not in REGISTRY:
        raise ValueError(f"--export must be one of {', '.join(REGISTRY)}, got {kind!r}")
    if columns not in COLUMNS:
        raise ValueError(f"--export-columns must be one of {', '.join(COLUMNS)}, got {columns!r}")
    made = REGISTRY[kind].export(book_rows, roster, tasks, assignment, columns, extension)
    return made.header, made.rows, made.notes


def write_export(kind, book_rows, roster, tasks, out_dir, assignment="flexlab", columns="total", extension=False):
    """Write the LMS's import file (``OUT/canvas.csv``, ``OUT/moodle.csv``); return (its path, notes for the import)."""
    header, rows, notes = _export(kind, book_rows, roster, tasks, assignment, columns, extension)
    path = Path(out_dir) / REGISTRY[kind].export_name
    write_csv(rows, path, header)
    return path, notes
