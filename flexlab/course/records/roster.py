"""A course's people and its deadline: the class roster, the submission times, the late policy.

The roster is a CSV file with the columns ``id``, ``name`` and ``email`` (an LMS's class list, saved as
CSV; other columns are ignored). A submission folder is matched to a student by their id, or else by
their email (case-insensitive), so that an LMS download whose folders are named either way works.

Submission times come from a manifest (``--times times.csv``: ``student``, ``file``, ``time`` in ISO
8601, as an LMS download provides it) or, without one, from the files' modification times. With
``--deadline`` a submission after it is late by the days started since (a minute late is one day),
and ``--late-penalty`` takes that fraction of its points per day, up to ``--late-cap``. Nothing late
is dropped: the grade says when it came, how late, and what was taken.
"""

from __future__ import annotations

import math
import os
import unicodedata
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from .grades import read_csv

__all__ = ["RosterError", "Student", "Roster", "read_roster", "read_plain_roster", "checked_students", "parse_time",
           "course_zone", "DEFAULT_TIMEZONE", "LatePolicy", "read_times", "submission_time"]


class RosterError(ValueError):
    """A roster, a times manifest or a deadline that cannot be used; the message names the place."""


@dataclass(frozen=True)
class Student:
    """One enrolled student: the roster's id (an LMS's own key for its exports), name and email.

    ``fields`` keeps the LMS's own columns of the student's row (Canvas's SIS ids and section, a Moodle
    worksheet's row as it came), which the import file gives back.
    """

    id: str
    name: str
    email: str
    fields: dict = field(default_factory=dict, compare=False, hash=False, repr=False)


def _email_key(text):
    return unicodedata.normalize("NFC", str(text)).strip().casefold()


class Roster:
    """The enrolled students, in the roster's order, found by id, by email, or by name.

    ``kind`` says which form the roster came in (``plain``, ``canvas``, ``moodle-worksheet``,
    ``moodle-participants``); ``columns`` and ``rows`` are the file's own, for an import file that goes
    back in the same form.
    """

    def __init__(self, students, kind="plain", columns=(), rows=(), source="", notes=()):
        self.students = list(students)
        self.kind, self.columns, self.rows, self.source, self.notes = kind, tuple(columns), list(rows), source, notes
        self.by_id = {s.id: s for s in self.students}
        self.by_email = {_email_key(s.email): s for s in self.students if s.email}

    def __len__(self):
        return len(self.students)

    def __iter__(self):
        return iter(self.students)

    def match(self, folder, name=None, name_key=None):
        """The student a submission folder belongs to, or None.

        By id, else by email (Unicode NFC, case folded), else, when an LMS download names the student
        (``name``, compared through the LMS's ``name_key``), by a name that only one rostered student has.
        """
        found = self.by_id.get(folder) or self.by_email.get(_email_key(folder))
        if found is None and name and name_key is not None:
            same = [s for s in self.students if s.name and name_key(s.name) == name_key(name)]
            found = same[0] if len(same) == 1 else None
        return found


def checked_students(found, source):
    """The students of a roster's rows, each given once.

    Parameters
    ----------
    found : list of (int, str, Student)
        The file's line, the name of the id's column, the student.
    source : str
        The roster's name, for messages.

    Raises
    ------
    RosterError
        For an empty id, or an id or email given twice, naming the rows (at most 20 problems listed).
    """
    students, problems, ids, emails = [], [], {}, {}
    for line, column, student in found:
        if not student.id:
            problems.append(f"roster {source}, row {line}, column {column}: empty")
            continue
        if student.id in ids:
            problems.append(f"roster {source}, rows {ids[student.id]} and {line}: the id {student.id!r} twice")
            continue
        key = _email_key(student.email)
        if key and key in emails:
            problems.append(f"roster {source}, rows {emails[key]} and {line}: the email {student.email!r} twice")
            continue
        ids[student.id] = line
        if key:
            emails[key] = line
        students.append(student)
    if problems:
        raise RosterError("\n".join(problems[:20]) + (f"\n... and {len(problems) - 20} more" if len(problems) > 20
                                                      else ""))
    return students


def read_plain_roster(columns, rows, source):
    """The roster of a table in the pack's own form (columns ``id``, ``name``, ``email``; others kept in ``fields``)."""
    missing = [c for c in ("id", "name", "email") if c not in columns]
    if missing:
        raise RosterError(f"roster {source}: the columns {', '.join(missing)} are missing (it needs id, name, "
                          "email)")
    found = [(line, "id", Student(*(str(row.get(c) or "").strip() for c in ("id", "name", "email")),
                                  fields=dict(row))) for line, row in enumerate(rows, start=2)]
    return Roster(checked_students(found, source), columns=columns, rows=rows, source=source)


def read_roster(path):
    """Read a roster CSV in the pack's own form (columns id, name, email).

    :func:`flexlab.course.records.lms.read_roster` reads an LMS's class export as well.

    Raises
    ------
    RosterError
        For a missing file or column, an empty id, or an id or email given twice (naming the rows).
    """
    path = Path(path)
    if not path.is_file():
        raise RosterError(f"roster {path} does not exist")
    try:
        columns, rows = read_csv(path, encoding="utf-8-sig")
    except (UnicodeDecodeError, ValueError) as exc:
        raise RosterError(f"roster {path.name} is not a CSV file in UTF-8 ({exc})") from None
    return read_plain_roster(columns, rows, path.name)


#: The course's time zone when ``--timezone`` gives none: a time written without a zone is taken in it.
DEFAULT_TIMEZONE = "UTC"


def course_zone(name=None):
    """The course's time zone (``--timezone``, an IANA name such as Europe/Zurich; default :data:`DEFAULT_TIMEZONE`).

    Raises
    ------
    RosterError
        For a name of no zone.
    """
    from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

    try:
        return ZoneInfo(name or DEFAULT_TIMEZONE)
    except (ZoneInfoNotFoundError, ValueError):
        raise RosterError(f"--timezone must be a time zone such as Europe/Zurich or UTC, got {name!r}") from None


def parse_time(text, name="--deadline", zone=None):
    """An ISO 8601 time as an aware datetime; a time without a zone is taken in the course's ``zone``.

    Not the grading machine's own zone: a server's clock says nothing of where the course is.

    Raises
    ------
    RosterError
        Naming ``name`` and the form it needs.
    """
    try:
        value = datetime.fromisoformat(str(text).strip().replace("Z", "+00:00"))
    except ValueError:
        raise RosterError(f"{name} must be an ISO 8601 time such as 2026-12-20T23:59:00+01:00, got {text!r}") from None
    return value.replace(tzinfo=zone or course_zone()) if value.tzinfo is None else value


@dataclass(frozen=True)
class LatePolicy:
    """The deadline and what lateness costs: ``penalty`` of the points per day started, at most ``cap``.

    Examples
    --------
    >>> policy = LatePolicy(parse_time("2026-12-20T23:59:00+00:00"), 0.1, 0.5)
    >>> policy.lateness(parse_time("2026-12-21T00:05:00+00:00"))
    (1, 0.1)
    >>> policy.lateness(parse_time("2026-12-30T00:00:00+00:00"))
    (10, 0.5)
    """

    deadline: datetime
    penalty: float = 0.0
    cap: float = 1.0

    def __post_init__(self):
        for name, value in (("--late-penalty", self.penalty), ("--late-cap", self.cap)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
                raise RosterError(f"{name} must be a fraction from 0 to 1, got {value!r}")

    def lateness(self, submitted):
        """(days late, started days counted; the fraction of the points taken) for a submission time."""
        if submitted is None or submitted <= self.deadline:
            return 0, 0.0
        days = math.ceil((submitted - self.deadline).total_seconds() / 86400)
        return days, round(min(self.cap, days * self.penalty), 6)


def read_times(path, zone=None):
    """A times manifest (columns student, file, time): (student, file name) -> aware datetime.

    Times without a zone are taken in the course's ``zone`` (:func:`course_zone`).

    Raises
    ------
    RosterError
        For a missing file or column, a time that is not ISO 8601, or a student's file given twice (naming the
        rows).
    """
    path = Path(path)
    if not path.is_file():
        raise RosterError(f"times manifest {path} does not exist")
    columns, rows = read_csv(path, encoding="utf-8-sig")
    missing = [c for c in ("student", "file", "time") if c not in columns]
    if missing:
        raise RosterError(f"times manifest {path.name}: the columns {', '.join(missing)} are missing (it needs "
                          "student, file, time)")
    times, lines = {}, {}
    for line, row in enumerate(rows, start=2):
        student, file = ((row.get(c) or "").strip() for c in ("student", "file"))
        if not student or not file:
            raise RosterError(f"times manifest {path.name}, row {line}: the student or the file is empty")
        key = (student, Path(file).name)
        if key in lines:
            raise RosterError(f"times manifest {path.name}, rows {lines[key]} and {line}: {student}'s {key[1]} twice "
                              "(which time is meant?)")
        lines[key] = line
        times[key] = parse_time(row.get("time") or "", f"times manifest {path.name}, row {line}, column time", zone)
    return times


def submission_time(path, student, times=None):
    """When a submission came, and where the time is from.

    From the manifest if it names it (by the student's id or their folder's name); with a manifest that does
    not, no time ((None, "not in the times manifest"): not late until resolved, never the file's time, which an
    archive carries over from the student's machine); without a manifest, the file's modification time.
    """
    if times is not None:
        for who in (student, Path(path).parent.name):
            found = times.get((who, Path(path).name))
            if found is not None:
                return found, "manifest"
        return None, "not in the times manifest"
    try:
        return datetime.fromtimestamp(os.lstat(path).st_mtime, timezone.utc), "file time"
    except OSError:
        return None, ""


def shown(value):
    """A time as grades.csv shows it (ISO 8601, seconds, its zone)."""
    return value.isoformat(timespec="seconds") if value is not None else ""

