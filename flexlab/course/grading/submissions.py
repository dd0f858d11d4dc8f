"""The submissions to grade: found under the paths given, each file once, each given its student and task.

No link is followed and nothing but a regular file is read (:mod:`flexlab.course.files`); of two notebooks of
one task by one student the released name counts; with a roster, each folder is matched to its student.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from ...tasks import LAST_TASK
from ..authoring.release import UPDATE_SUFFIX
from ..files import kind_of
from ..text import printable, quoted, visible

__all__ = ["Submission", "collect_submissions", "row_order"]

_TASK_NAME = re.compile(r"^(\d\d)_[^/\\]*\.ipynb$")


@dataclass(frozen=True)
class Submission:
    """One file to grade: where it is, whose it is, which task it is graded as.

    ``problem`` says why it is not run (invalid); ``counted`` is False for a second notebook of
    a task by the same student.
    """

    path: str
    student: str
    task: int | None
    problem: str = ""
    counted: bool = True
    notes: tuple = ()

    @property
    def key(self):
        return self.path


def _released_names():
    """Task number -> the released notebook's file name (from the pack's sources; {} without them)."""
    from ..authoring.notebooks import find_notebooks

    try:
        return {int(p.name[:2]): p.name for p in find_notebooks()}
    except (FileNotFoundError, ValueError):
        return {}


def _student_of(path):
    return path.parent.name if path.parent != Path(".") else ""


class _Collector:
    """The submissions found under the paths given, each file once (see :func:`collect_submissions`)."""

    def __init__(self, task):
        self.task, self.found, self.seen = task, [], set()

    def add(self, path, problem="", student=None):
        key = os.path.abspath(path)
        if key in self.seen:
            return  # the same file named twice (or through a folder and by name) is graded once
        self.seen.add(key)
        student, number = (_student_of(path) if student is None else student), self.task
        if number is None:  # a refused file keeps the task its name gives, so it is flagged under that task
            match = _TASK_NAME.match(path.name)
            if match and 1 <= int(match.group(1)) <= LAST_TASK:
                number = int(match.group(1))
            elif not problem:
                problem = (f"the file name {printable(path.name)!r} does not start with a task number (NN_name.ipynb, "
                           "as released); give --task N to grade it as task N")
        update_copy = path.name.endswith(UPDATE_SUFFIX) and not problem
        if update_copy:
            problem = (f"not counted: {quoted(printable(path.name))} is an update copy (a newer release of the notebook, "
                       "written beside the student's own by make lab); the notebook with the released name is graded")
        self.found.append(Submission(str(path), student, number, problem, counted=not update_copy))

    def refuse(self, path, kind, student=None):
        if kind == "symbolic link":
            self.add(path, "symbolic link: not followed, not read (hand in the file itself)", student)
        else:
            self.add(path, "not a regular file: not read", student)

    def collect(self, given):
        """Add what one path the instructor gave holds."""
        kind = kind_of(given)
        if kind == "symbolic link":  # a path the instructor typed is theirs to trust; links inside it are not
            given = Path(os.path.realpath(given))
            kind = kind_of(given)
        if kind == "missing":
            raise FileNotFoundError(f"submission {given} does not exist")
        if kind == "special file":
            self.refuse(given, kind)
        elif kind == "file":
            self.add(given)
        else:
            self.walk(given)

    def walk(self, given):
        for folder, folders, files in os.walk(given, onerror=None, followlinks=False):
            here = Path(folder)
            # the student is the folder directly under the one given, however deep inside it a notebook lies
            # (a student who zipped their work/ folder); a notebook directly in it is its folder's
            below = here.relative_to(given).parts
            student = below[0] if below else None
            for name in sorted(folders):
                if name == ".ipynb_checkpoints":
                    folders.remove(name)
                elif kind_of(here / name) == "symbolic link":  # listed by os.walk, never entered
                    folders.remove(name)
                    self.add(here / name, "symbolic link: a linked folder is not followed, not read",
                             student=student or name)
            folders.sort()
            for name in sorted(files):
                if name.endswith(".ipynb"):
                    path = here / name
                    kind = kind_of(path)
                    if kind == "file":
                        self.add(path, student=student)
                    else:
                        self.refuse(path, kind, student)


def collect_submissions(paths, task=None, roster=None, allow_unknown=False, download=None, lms=None):
    """The submissions named by ``paths`` (files, or folders searched for ``*.ipynb``), each once.

    No link is followed: a symbolic link among them (to a notebook, or to a folder) and anything
    that is not a regular file are submissions with a ``problem`` ("symbolic link: ..."), graded as
    invalid without reading a byte of them. Of two or more notebooks of one task by one student,
    the one with the released name (else the first by name) counts; the others are marked
    ``counted=False`` and are not run.

    Parameters
    ----------
    paths : sequence of str or Path
    task : int, optional
        Grade every file as this task (``--task``); by default the file name's ``NN_`` prefix.
    roster : Roster, optional
        The class: each student folder is matched to a rostered student by id, else by email, and
        the submission carries the student's id.
    allow_unknown : bool
        Grade folders that are on no roster too (under their folder's name); by default they are refused.
    download : Download, optional
        An LMS download unpacked by :func:`flexlab.course.records.lms.download.stage_download` (``paths`` is then
        its folder): its refused notebooks are that student's invalid submissions, what the LMS says of a
        student (late) goes into their grades' notes, and the names it gives match the roster when the
        LMS's key does not.
    lms : LMS, optional
        The download's LMS (how it spells names).

    Returns
    -------
    list of Submission
        Sorted by student, then file.

    Raises
    ------
    FileNotFoundError
        For a path that does not exist.
    RosterError
        For student folders that match no one on the roster (naming them), unless ``allow_unknown``.
    """
    collector = _Collector(task)
    for given in map(Path, paths):
        collector.collect(given)
    found = collector.found
    names = {}
    if download is not None:
        from dataclasses import replace

        for path, student, reason in download.refused:
            collector.add(Path(path), reason, student)
        found = [replace(s, notes=tuple(download.notes.get(s.student, ()))) for s in found]
        names = download.names
    if roster is not None:
        found = _assign_students(found, roster, allow_unknown, names, lms.name_key if lms is not None else None)
    return _mark_not_counted(sorted(found, key=lambda s: row_order(s.student, s.path)))


def _assign_students(submissions, roster, allow_unknown, names=None, name_key=None):
    """The submissions with each folder's rostered student id (matched by id, email, or the download's name)."""
    from dataclasses import replace

    from ..records.roster import RosterError

    names = names or {}
    assigned, unknown = [], []
    for s in submissions:
        match = roster.match(s.student, names.get(s.student), name_key) if s.student else None
        if match is not None:
            assigned.append(replace(s, student=match.id))
        else:
            unknown.append(s)
            assigned.append(s)
    if unknown and not allow_unknown:
        folders = sorted({visible(s.student or Path(s.path).name) + (f" ({visible(names[s.student])})"
                                                                      if s.student in names else "")
                          for s in unknown})
        raise RosterError(f"{len(folders)} submission folder{'s match' if len(folders) != 1 else ' matches'} no one on the "
                          f"roster (by id or email): {', '.join(folders[:20])}"
                          + (f" and {len(folders) - 20} more" if len(folders) > 20 else "")
                          + "; correct the roster or the folders, or pass --allow-unknown to grade them too")
    return assigned


def _mark_not_counted(submissions):
    """Of several notebooks of one task by one student, keep the released name's (else the first); mark the rest."""
    from dataclasses import replace

    released = _released_names()
    groups = {}
    for s in submissions:
        if s.student and s.task is not None and not s.problem:
            groups.setdefault((s.student, s.task), []).append(s)
    dropped = {}
    for (student, number), group in groups.items():
        if len(group) < 2:
            continue
        keep = next((s for s in group if Path(s.path).name == released.get(number)), group[0])
        for s in group:
            if s is not keep:
                dropped[s.path] = (f"not counted: {quoted(printable(Path(keep.path).name))} is this student's "
                                   f"notebook for task {number} (the released name counts, else the first by name)")
    return [replace(s, problem=dropped[s.path], counted=False) if s.path in dropped else s for s in submissions]


def row_order(student, path):
    """The order of grades.csv: by student, then file name."""
    return student, Path(path).name, str(path)
