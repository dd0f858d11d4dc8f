"""Canvas: its "Download Submissions" zip, its gradebook export as the roster, and its gradebook import.

The formats, as Canvas's own source writes them (``lib/content_zipper.rb``, ``lib/gradebook_exporter.rb`` in
instructure/canvas-lms), and as nbgrader's ``zip_collect`` and otter-grader read them:

Download Submissions
    One flat folder (or zip) of files named ``{name}_{user id}_{attachment id}_{original name}``, with
    ``LATE`` between the name and the user id for a late submission. ``{name}`` is the student's sortable
    name, lower case, without punctuation or spaces (``doejane``). A file the student uploaded again under
    a name already taken gets Canvas's ``-1``, ``-2`` before its extension (``01_transfer_functions-1.ipynb``).
    Text entries and URLs come as ``{name}_{user id}_text.html`` and ``..._link.html``. With anonymous grading
    on, ``anon_{anonymous id}`` stands for the student, whom nothing else in the download names.
Gradebook export (Grades, Export)
    ``Student, ID, SIS User ID, SIS Login ID, [Integration ID,] Section``, custom columns, one column per
    assignment titled ``Title (assignment id)``, then totals; a row of "Manual Posting" flags may come
    first, then the ``    Points Possible`` row; names starting with ``=`` are written ``="..."``. ``ID`` is
    Canvas's user id, the number in the download's file names.
Gradebook import (Grades, Import)
    The same layout: Canvas matches a row by ``ID`` (then SIS User ID, SIS Login ID) and an assignment
    column by its title with ``(assignment id)``; a column with a title of no assignment creates one. Its
    late policy, if the course has one, is applied on import to submissions Canvas holds late.
"""

from __future__ import annotations

import re
import unicodedata

from ..roster import Roster, RosterError, Student, checked_students
from .base import LMS, Entry, Export, identifier, items, number

__all__ = ["Canvas"]

_FILE = re.compile(r"^(?P<name>.*?)(?:_(?P<late>LATE|late))?_(?P<user>\d+)_(?:(?P<attachment>\d+)_(?P<file>.+)|"
                   r"(?P<entry>text\.html|link\.html))$")
_ANONYMOUS = re.compile(r"^(?:(?:LATE|late)_)?anon_[A-Za-z0-9]+_")
_AGAIN = re.compile(r"^(?P<stem>.+?)-(?P<n>\d+)(?P<ext>\.[^.]+)$")
_TEST_STUDENT = "Student, Test"


def original_name(name):
    """The name a student gave a file, without the ``-N`` Canvas adds to one uploaded again: (name, N)."""
    match = _AGAIN.match(name)
    return (match.group("stem") + match.group("ext"), int(match.group("n"))) if match else (name, 0)


class Canvas(LMS):
    name = "canvas"
    title = "Canvas"
    export_name = "canvas.csv"

    def parse(self, parts):
        if len(parts) != 1:
            return None
        text = parts[0]
        if _ANONYMOUS.match(text):
            raise RosterError("the Canvas download is anonymous (anonymous grading is on): its file names name no "
                              "student; turn anonymous grading off for the download, or grade it without --lms")
        match = _FILE.match(text)
        if not match:
            return None
        notes = ("Canvas marks it late",) if match.group("late") else ()
        if match.group("entry"):
            return Entry(match.group("user"), match.group("name"), (text,), notes,
                         listed=f"a {'text entry' if match.group('entry') == 'text.html' else 'link'} of Canvas's")
        original, again = original_name(match.group("file"))
        if again:
            notes += (f"uploaded again: Canvas named it {match.group('file')}",)
        return Entry(match.group("user"), match.group("name"), (original,), notes, again=again)

    def name_key(self, text):
        """Canvas's spelling of a name in its file names: the letters and digits, lower case (``doejane``)."""
        return re.sub(r"[\W_]", "", unicodedata.normalize("NFC", str(text))).lower()

    def reads(self, columns):
        return "ID" in columns and "SIS Login ID" in columns and ("Student" in columns or "LastName" in columns)

    def read_roster(self, columns, rows, source):
        found, notes = [], []
        for line, row in enumerate(rows, start=2):
            first = (row.get("Student") if "Student" in columns else row.get("LastName")) or ""
            if first.strip() == "Points Possible":
                continue
            if not (row.get("ID") or "").strip():
                if any("Manual Posting" in (v or "") for v in row.values()):
                    continue  # the row of posting flags above "Points Possible"
            name = first.strip() if "Student" in columns else f"{(row.get('FirstName') or '').strip()} {first.strip()}"
            if name.strip() == _TEST_STUDENT:
                notes.append(f"row {line}: Canvas's Test Student left out")
                continue
            login = (row.get("SIS Login ID") or "").strip()
            found.append((line, "ID", Student((row.get("ID") or "").strip(), name.strip(),
                                              login if "@" in login else "", fields=dict(row))))
        return Roster(checked_students(found, source), kind=self.name, columns=tuple(columns), rows=rows,
                      source=source, notes=tuple(notes))

    def export(self, book_rows, roster, tasks, assignment, columns, extension=False):
        by_id = {r["student"]: r for r in book_rows}
        grades = items(book_rows, tasks, assignment, columns, extension)
        own = roster is not None and roster.kind == self.name
        titles = []
        for title, _, _ in grades:  # an assignment of the export's own is named with its id, so Canvas finds it
            known = [c for c in (roster.columns if own else ()) if c == title or re.fullmatch(
                re.escape(title) + r" \(\d+\)", c)]
            titles.append(known[0] if known else title)
        header = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"] + titles
        rows = [dict(zip(header, ["    Points Possible", "", "", "", ""] + [number(m) for _, m, _ in grades]))]
        notes = []
        for student in roster:
            row = by_id.get(student.id)
            points = [number(value(row)) if row else "0" for _, _, value in grades]
            if own:
                ids = [identifier(student.id, "ID", student.name),
                       identifier(student.fields.get("SIS User ID", ""), "SIS User ID", student.name),
                       identifier(student.fields.get("SIS Login ID", ""), "SIS Login ID", student.name),
                       student.fields.get("Section", "")]
            else:
                ids = ["", identifier(student.id, "SIS User ID", student.name),
                       identifier(student.email, "SIS Login ID", student.name), ""]
            rows.append(dict(zip(header, [student.name] + ids + points)))
        new = [t for t in titles if not re.search(r" \(\d+\)$", t)]
        if new:
            notes.append(f"Canvas creates a new assignment for {', '.join(repr(t) for t in new)} on import (no "
                         "assignment of that title is in the roster's export)")
        return Export(header, rows, notes)
