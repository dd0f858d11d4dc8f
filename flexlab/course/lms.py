"""The gradebook in the import layouts of the LMSs: Canvas and Moodle (``flexlab gradebook --export``).

Only students on the roster get a line: the LMS knows them, and a folder that is on no roster
cannot be matched to anyone there. Every cell goes through :func:`flexlab.course.records.write_csv`,
so nothing in it runs as a spreadsheet formula.

Canvas (Grades, Import)
    ``Student, ID, SIS User ID, SIS Login ID, Section``, then one column per assignment, then a
    ``Points Possible`` row. Canvas matches a line by its ID (Canvas's own user id, which a roster
    does not have: left empty), then by SIS User ID (the roster's ``id``), then by SIS Login ID (the
    roster's ``email``). An assignment column without ``(id)`` is matched to an assignment of that
    title, or creates one.
Moodle (Grades, Import, CSV file)
    ``ID number, Email address``, then the grade items, then ``<name> (Feedback)``. On import the
    instructor maps "ID number" to the user's ID number (or "Email address" to the email) and the
    feedback column to "Feedback for <item>". Moodle refuses grades above an item's maximum (100 by
    default): give the item the pack's maximum, which the feedback states.
"""

from __future__ import annotations

from pathlib import Path

from .records import write_csv

__all__ = ["EXPORTS", "export_rows", "write_export"]

EXPORTS = ("canvas", "moodle")
COLUMNS = ("total", "tasks")


def _number(value):
    text = f"{float(value):.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _items(book_rows, tasks, assignment, columns):
    """(header, points possible, row -> points) of each grade column."""
    if columns == "total":
        maximum = max((float(r["max"]) for r in book_rows if r.get("max")), default=0.0)
        return [(assignment, maximum, lambda r: r["total"])]
    items = []
    for task in tasks:
        maxima = [float(r[f"task{task:02d}_max"]) for r in book_rows if r.get(f"task{task:02d}_max")]
        items.append((f"{assignment}: task {task:02d}", max(maxima, default=0.0),
                      lambda r, t=task: r.get(f"task{t:02d}_total") or "0"))
    return items


def _feedback(row):
    parts = [f"{_number(row['total'])} of {_number(row['max'])} points (automatic {_number(row['auto'])}, written "
             f"{_number(row['written'])})"]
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


def export_rows(kind, book_rows, roster, tasks, assignment="flexlab", columns="total"):
    """(header, rows) of an LMS import file; one line per rostered student, in the roster's order.

    Parameters
    ----------
    kind : {"canvas", "moodle"}
    book_rows : list of dict
        The rows of ``gradebook.csv`` (keyed by the roster id in ``student``).
    roster : Roster
    tasks : list of int
    assignment : str
        The assignment's (or grade item's) name in the LMS.
    columns : {"total", "tasks"}
        One column with the total, or one per task.

    Raises
    ------
    ValueError
        For an unknown kind or columns.
    """
    if kind not in EXPORTS:
        raise ValueError(f"--export must be one of {', '.join(EXPORTS)}, got {kind!r}")
    if columns not in COLUMNS:
        raise ValueError(f"--export-columns must be one of {', '.join(COLUMNS)}, got {columns!r}")
    by_id = {r["student"]: r for r in book_rows}
    items = _items(book_rows, tasks, assignment, columns)
    lines = []
    if kind == "canvas":
        header = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"] + [name for name, _, _ in items]
        lines.append(dict(zip(header, ["    Points Possible", "", "", "", ""] + [_number(m) for _, m, _ in items])))
        for student in roster:
            row = by_id.get(student.id)
            points = [_number(value(row)) if row else "0" for _, _, value in items]
            lines.append(dict(zip(header, [student.name, "", student.id, student.email, ""] + points)))
    else:
        feedback = f"{assignment} (Feedback)"
        header = ["ID number", "Email address"] + [name for name, _, _ in items] + [feedback]
        for student in roster:
            row = by_id.get(student.id)
            points = [_number(value(row)) if row else "0" for _, _, value in items]
            lines.append(dict(zip(header, [student.id, student.email] + points
                                  + [_feedback(row) if row else "nothing handed in"])))
    return header, lines


def write_export(kind, book_rows, roster, tasks, out_dir, assignment="flexlab", columns="total"):
    """Write ``OUT/canvas.csv`` or ``OUT/moodle.csv``; return its path."""
    header, lines = export_rows(kind, book_rows, roster, tasks, assignment, columns)
    path = Path(out_dir) / f"{kind}.csv"
    write_csv(lines, path, header)
    return path
