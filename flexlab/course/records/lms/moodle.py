"""Moodle: its "Download all submissions" zip, its grading worksheet (or participants list) as the roster, and the
worksheet filled in for "Upload grading worksheet".

The formats, as Moodle's own source writes and reads them (``mod/assign/locallib.php``, ``download_submissions``;
``mod/assign/feedback/offline``, the grading worksheet) and as nbgrader's ``zip_collect`` reads them:

Download all submissions
    With "Download submissions in folders" (the default since Moodle 3.1): one folder per student and plugin,
    ``{full name}_{participant id}_assignsubmission_file_``, holding the files as uploaded (sub-folders
    kept); without it, flat files ``{full name}_{participant id}_assignsubmission_file_{file name}``. The
    full name has its underscores turned into spaces; with blind marking it is ``Participant``. Online text
    comes as ``..._assignsubmission_onlinetext_`` (``onlinetext.html``).
Grading worksheet (Download grading worksheet)
    ``Identifier, Full name, Email address, ..., Status, Grade, Maximum Grade, Grade can be changed, Last
    modified (submission), ..., Last modified (grade), Feedback comments``; ``Identifier`` is ``Participant
    N``, N the download's participant id. On upload Moodle finds each row by ``Identifier``, takes
    ``Grade`` and ``Feedback comments``, and skips a row whose grade is empty, unchanged, above the
    assignment's maximum, locked, or changed in Moodle after the sheet's ``Last modified (grade)``.
Participants (Participants, Download table data as CSV)
    ``First name, Last name, [ID number,] Email address, ...``: no participant id, so the download's folders
    are matched by the full name; the grades go back as Moodle's gradebook import (Grades, Import, CSV file:
    ``ID number, Email address``, the grade item, ``... (Feedback)``), mapped by email or ID number.
"""

from __future__ import annotations

import re

from ..roster import Roster, Student, checked_students
from .base import LMS, Entry, Export, feedback_text, identifier, items, number, same_name

__all__ = ["Moodle"]

_FOLDER = re.compile(r"^(?P<name>.+?)_(?P<participant>\d+)_assign(?:submission|feedback)_(?P<plugin>[a-z]+)_$")
_FLAT = re.compile(r"^(?P<name>.+?)_(?P<participant>\d+)_assign(?:submission|feedback)_(?P<plugin>[a-z]+)_(?P<file>.+)$")
WORKSHEET = ("Identifier", "Full name")
PARTICIPANTS = ("First name", "Last name", "Email address")


class Moodle(LMS):
    name = "moodle"
    title = "Moodle"
    export_name = "moodle.csv"

    def parse(self, parts):
        folder = _FOLDER.match(parts[0]) if len(parts) > 1 else None
        if folder:
            match, inside = folder, tuple(parts[1:])
        else:
            match = _FLAT.match(parts[0]) if len(parts) == 1 else None
            if not match:
                return None
            inside = (match.group("file"),)
        listed = "" if match.group("plugin") == "file" else f"Moodle's {match.group('plugin')} submission"
        return Entry(match.group("participant"), match.group("name"), inside, listed=listed)

    def reads(self, columns):
        return all(c in columns for c in WORKSHEET) or all(c in columns for c in PARTICIPANTS)

    def read_roster(self, columns, rows, source):
        found = []
        if all(c in columns for c in WORKSHEET):
            for line, row in enumerate(rows, start=2):
                number_ = re.search(r"(\d+)\s*$", row.get("Identifier") or "")
                found.append((line, "Identifier", Student(number_.group(1) if number_ else "",
                                                          (row.get("Full name") or "").strip(),
                                                          (row.get("Email address") or "").strip(), fields=dict(row))))
            kind = "moodle-worksheet"
        else:
            for line, row in enumerate(rows, start=2):
                email = (row.get("Email address") or "").strip()
                key = email or (row.get("ID number") or "").strip()
                name = f"{(row.get('First name') or '').strip()} {(row.get('Last name') or '').strip()}".strip()
                found.append((line, "Email address", Student(key, name, email, fields=dict(row))))
            kind = "moodle-participants"
        return Roster(checked_students(found, source), kind=kind, columns=tuple(columns), rows=rows, source=source)

    def export(self, book_rows, roster, tasks, assignment, columns, extension=False):
        by_id = {r["student"]: r for r in book_rows}
        if roster is not None and roster.kind == "moodle-worksheet":
            return self._worksheet(by_id, book_rows, roster, columns, extension)
        grades = items(book_rows, tasks, assignment, columns, extension)
        feedback = f"{assignment} (Feedback)"
        header = ["ID number", "Email address"] + [name for name, _, _ in grades] + [feedback]
        rows = []
        for student in roster:
            row = by_id.get(student.id)
            number_id = student.fields.get("ID number", student.id) if roster.kind == "moodle-participants" else student.id
            if not student.email:
                raise ValueError(f"{student.name or student.id} has no email address: Moodle's importer, mapping by "
                                 "email, would put their grade on another row; add it to the roster")
            points = [number(value(row)) if row else "0" for _, _, value in grades]
            rows.append(dict(zip(header, [identifier(number_id, "ID number", student.name),
                                          identifier(student.email, "Email address", student.name)] + points
                                 + [feedback_text(row) if row else "nothing handed in"])))
        return Export(header, rows, [f"on import, map {header[0]!r} (or 'Email address') to the user and give the "
                                     "grade item the pack's maximum"])

    def _worksheet(self, by_id, book_rows, roster, columns, extension):
        """The grading worksheet as Moodle gave it, with Grade and Feedback comments filled in."""
        if columns != "total" or extension:
            raise ValueError("a Moodle grading worksheet holds one grade per student: use --export-columns total, "
                             "without --export-extension")
        header = list(roster.columns) + [c for c in ("Grade", "Feedback comments") if c not in roster.columns]
        maximum = max((float(r["max"]) for r in book_rows if r.get("max")), default=0.0)
        rows, notes, locked = [], [], []
        for student in roster:
            row = by_id.get(student.id)
            line = dict(student.fields)  # the worksheet's row as Moodle wrote it: its Last modified (grade) too
            identifier(line.get("Identifier", ""), "Identifier", student.name)
            line["Grade"] = number(row["total"]) if row else "0"
            line["Feedback comments"] = feedback_text(row) if row else "nothing handed in"
            if same_name(line.get("Grade can be changed", "yes")) in ("no", "nein", "non"):
                locked.append(student.name or student.id)
            rows.append(line)
        worksheet_max = {(r.get("Maximum Grade") or "").strip() for r in roster.rows} - {""}
        try:
            stated = {float(m.replace(",", ".")) for m in worksheet_max}
        except ValueError:
            stated = set()
        if stated and stated != {maximum}:
            notes.append(f"the worksheet's Maximum Grade is {', '.join(sorted(worksheet_max))} but the pack's maximum "
                         f"is {number(maximum)}: set the assignment's maximum grade to {number(maximum)} in Moodle "
                         "first (Moodle skips a grade above the maximum, and the points would mean something else)")
        if locked:
            notes.append(f"Moodle will skip the grades it holds locked ('Grade can be changed' = No): "
                         f"{', '.join(locked[:10])}" + (" ..." if len(locked) > 10 else ""))
        return Export(header, rows, notes)
