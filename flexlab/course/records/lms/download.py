"""An LMS's submissions download, unpacked as it comes into one folder per student for the grader.

``flexlab grade DOWNLOAD --lms NAME`` takes the download as the LMS gives it: the zip, or the folder it
unpacks to. Each file is given to its student by the LMS's way of naming files (:mod:`.canvas`,
:mod:`.moodle`), under the name the student gave it, and a zip a student handed in (``hand-in.zip``, a
zipped ``work/`` folder) is opened one level deep. The result is ``OUT/download/<student>/...``, the layout
``flexlab grade`` reads, with every file of the download accounted for in ``OUT/download.csv``: graded,
the results file, listed (not a notebook: an LMS's comment file, an image, macOS metadata, a checkpoint
copy), or refused with its reason.

A download is a student's archive too, so nothing in it is trusted: no link is followed or created, no
path leaves the student's folder (``..``, absolute paths, odd names are refused), an encrypted member is
refused, and the bytes written are bounded before they are read (a notebook at most
:data:`~flexlab.course.files.MAX_NOTEBOOK_BYTES`, a results file at most ``MAX_RESULTS_BYTES``, a
student's zip at most :data:`MAX_ZIP_BYTES`, a student's files at most :data:`MAX_FILES`), whatever the
archive claims. A refused notebook is still that student's: it is graded as invalid, with the reason.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from ...files import MAX_NOTEBOOK_BYTES, MAX_RESULTS_BYTES, RESULTS_FILE, kind_of
from ...text import printable
from ..grades import write_csv
from ..roster import RosterError

__all__ = ["Download", "stage_download", "MAX_ZIP_BYTES", "MAX_FILES", "RECORD", "FOLDER"]

#: The largest zip of a student's that is opened (bytes, as stored).
MAX_ZIP_BYTES = 500_000_000
#: The most files one student's submission may put into the grader's folder.
MAX_FILES = 200
#: The members of one archive that are looked at, at most.
MAX_MEMBERS = 100_000
#: Where the unpacked download goes, and its account, in the grader's ``--out`` folder.
FOLDER, RECORD = "download", "download.csv"
RECORD_COLUMNS = ("student", "name", "lms_file", "inside", "action", "graded_as", "reason")


@dataclass
class Download:
    """An unpacked download: the folder of student folders, each student's name, and what became of each file.

    ``refused`` holds (path the notebook would have had, student, reason) for notebooks that were not
    written, so that the grader lists them as that student's invalid submissions.
    """

    folder: Path
    names: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)
    records: list = field(default_factory=list)
    refused: list = field(default_factory=list)

    def summary(self):
        counts = {}
        for record in self.records:
            counts[record["action"]] = counts.get(record["action"], 0) + 1
        parts = ", ".join(f"{n} {action}" for action, n in sorted(counts.items()))
        return f"{len(self.names)} student{'s' if len(self.names) != 1 else ''}, {len(self.records)} files ({parts})"


class _Item:
    """A file of the download or of a student's zip: its path parts, its size as claimed, how to read it."""

    def __init__(self, parts, size, opener, problem="", shown=None):
        self.parts, self.size, self.opener, self.problem = parts, size, opener, problem
        self.shown = printable(shown if shown is not None else "/".join(parts))  # as the archive names it


def _parts(name):
    """A member's path as parts; None if it could leave its folder or is no plain relative path."""
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
    if not parts or name.startswith(("/", "\\")) or any(p == ".." or "\0" in p or len(os.fsencode(p)) > 255
                                                         for p in parts) or ":" in parts[0]:
        return None
    return tuple(parts)


def _leaf(name):
    """A refused member's last name part, made harmless: it names the file in the records, never a place."""
    leaf = name.replace("\\", "/").rstrip("/").rsplit("/", 1)[-1].replace(":", "_").replace("\0", "_")
    return printable(leaf if leaf not in ("", ".", "..") else "_")


def _zip_items(archive, where):
    """The files of an open zip as items (directories skipped, links and encrypted members refused)."""
    members = archive.infolist()
    if len(members) > MAX_MEMBERS:
        raise RosterError(f"{where} has {len(members)} members, more than the {MAX_MEMBERS} looked at")
    for info in members:
        if info.is_dir():
            continue
        parts = _parts(info.filename)
        mode = info.external_attr >> 16
        problem = ("a path that leaves its folder or is not a plain name" if parts is None else
                   "a symbolic link in the archive: not followed" if stat.S_ISLNK(mode) else
                   "encrypted: cannot be read" if info.flag_bits & 0x1 else "")
        yield _Item(parts or (_leaf(info.filename),), info.file_size, lambda info=info: archive.open(info), problem,
                    info.filename)


def _folder_items(folder):
    """The files under a folder as items; a link or a special file is refused, never followed."""
    for here, folders, files in os.walk(folder, followlinks=False):
        base = Path(here)
        for name in sorted(folders):
            if kind_of(base / name) == "symbolic link":
                folders.remove(name)
                yield _Item(tuple((base / name).relative_to(folder).parts), 0, None,
                            "a symbolic link: not followed, not read")
        folders.sort()
        for name in sorted(files):
            path = base / name
            kind = kind_of(path)
            problem = "" if kind == "file" else ("a symbolic link: not followed, not read" if kind == "symbolic link"
                                                 else "not a regular file: not read")
            size = os.lstat(path).st_size if kind == "file" else 0
            yield _Item(tuple(path.relative_to(folder).parts), size,
                        (lambda path=path: open(path, "rb", opener=_no_follow)) if not problem else None, problem)


def _no_follow(path, flags):
    return os.open(path, flags | os.O_NOFOLLOW)


def _copy_capped(source, target, limit):
    """Copy at most ``limit`` bytes; True if it all fit (else the partial file is removed)."""
    written = 0
    with source, open(target, "xb") as out:
        while chunk := source.read(1 << 20):
            written += len(chunk)
            if written > limit:
                break
            out.write(chunk)
    if written > limit:
        target.unlink()
        return False
    return True


class _Student:
    """One student's files as they are put into the grader's folder."""

    def __init__(self, folder, key):
        self.folder, self.key, self.count = folder / key, key, 0
        self.folder.mkdir(parents=True, exist_ok=True)

    def place(self, parts):
        """A free path for ``parts`` in the student's folder (a second file of one name gets ``.N`` before it)."""
        target = self.folder.joinpath(*parts)
        number = 1
        while target.exists():
            number += 1
            target = self.folder.joinpath(*parts[:-1], f"{Path(parts[-1]).stem}.copy-{number}{Path(parts[-1]).suffix}")
        target.parent.mkdir(parents=True, exist_ok=True)
        return target


def stage_download(source, system, out_dir):
    """Unpack the LMS download ``source`` (a zip or a folder) into ``out_dir/download`` for grading.

    Parameters
    ----------
    source : str or Path
        The download as the LMS gives it.
    system : LMS
        The LMS it comes from (:data:`flexlab.course.records.lms.REGISTRY`).
    out_dir : str or Path
        The grader's ``--out`` folder; its ``download/`` is made afresh (the same download gives the same
        files, so ``--resume`` finds them unchanged), and ``download.csv`` accounts for every file.

    Returns
    -------
    Download

    Raises
    ------
    RosterError
        For a download that is no zip or folder, or that holds no file of this LMS's naming (saying what
        its names look like instead).
    """
    source, out_dir = Path(source), Path(out_dir)
    folder = out_dir / FOLDER
    if kind_of(folder) == "symbolic link":
        raise RosterError(f"{folder} is a symbolic link: remove it, then grade again")
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    download = Download(folder)
    opened = []
    try:
        entries = _entries(_items(source, opened), system, source)
        _stage_entries(entries, download, system, opened)
    finally:
        for archive in opened:
            archive.close()
    write_csv(download.records, out_dir / RECORD, RECORD_COLUMNS)
    return download


def _items(source, opened):
    """The files of a download (a folder, or a zip file added to ``opened``)."""
    if kind_of(source) == "folder":
        return list(_folder_items(source))
    if kind_of(source) == "file" and zipfile.is_zipfile(source):
        archive = zipfile.ZipFile(source)
        opened.append(archive)
        return list(_zip_items(archive, source.name))
    raise RosterError(f"the download {source} is neither a zip file nor a folder")


def _entries(items, system, source):
    """Each file with what its LMS name says (None: not a submission file); RosterError if none is one."""
    entries = [(item, system.parse(item.parts)) for item in items]
    if items and not any(entry for _, entry in entries):  # unpacked into a folder of its own name, say
        tops = {item.parts[0] for item in items}
        if len(tops) == 1 and all(len(item.parts) > 1 for item in items):
            entries = [(item, system.parse(item.parts[1:])) for item in items]
    if not any(entry for _, entry in entries):
        shown = ", ".join(sorted({printable("/".join(i.parts)) for i in items})[:3]) or "nothing"
        raise RosterError(f"{source.name} holds no file named as a {system.title} download names them "
                          f"(it holds {shown}): is it the download of another LMS?")
    return entries


def _stage_entries(entries, download, system, opened):
    """Place each student's latest files in their folder, and account for every file in ``download.records``."""
    latest, students = {}, {}
    for item, entry in entries:
        if entry is not None:
            key = (entry.student, entry.parts)
            latest[key] = max(latest.get(key, 0), entry.again)

    def record(student, entry_name, lms_file, inside, action, graded_as="", reason=""):
        download.records.append({"student": student, "name": entry_name, "lms_file": lms_file, "inside": inside,
                                 "action": action, "graded_as": graded_as, "reason": reason})

    for item, entry in entries:
        lms_file = item.shown
        if entry is None:
            record("", "", lms_file, "", "listed", reason=f"not named as a {system.title} submission file")
            continue
        download.names.setdefault(entry.student, entry.name)
        for note in entry.notes:
            if note not in download.notes.setdefault(entry.student, []):
                download.notes[entry.student].append(note)
        if entry.listed:
            record(entry.student, entry.name, lms_file, "", "listed", reason=entry.listed)
            continue
        if entry.again < latest[(entry.student, entry.parts)]:
            record(entry.student, entry.name, lms_file, "", "listed",
                   reason="an earlier upload of a file uploaded again (the latest is graded)")
            continue
        student = students.get(entry.student) or students.setdefault(entry.student,
                                                                      _Student(download.folder, entry.student))
        if entry.parts[-1].lower().endswith(".zip"):
            _unzip(item, entry, student, lms_file, record, download, opened)
        else:
            _place(item, entry.parts, student, lms_file, "", record, download)


def _what(parts):
    """What a file handed in is to the grader: "notebook", "results", or why it is only listed."""
    name = parts[-1]
    if "__MACOSX" in parts or name.startswith("._"):
        return "macOS metadata"
    if ".ipynb_checkpoints" in parts:
        return "a checkpoint copy of JupyterLab's"
    if name.endswith(".ipynb"):
        return "notebook"
    if name == RESULTS_FILE:
        return "results"
    if name.lower().endswith(".zip"):
        return "a zip inside a zip (opened one level deep only)"
    return "not a notebook"


def _place(item, parts, student, lms_file, inside, record, download):
    """Write one file of a student's into their folder (or say why not)."""
    what = _what(parts)
    if what not in ("notebook", "results"):
        record(student.key, download.names.get(student.key, ""), lms_file, inside, "listed", reason=what)
        return
    limit = MAX_NOTEBOOK_BYTES if what == "notebook" else MAX_RESULTS_BYTES

    def refuse(reason, target=None):
        target = target or student.folder / _leaf(parts[-1])  # named, never made
        record(student.key, download.names.get(student.key, ""), lms_file, inside, "refused",
               printable(target.name), reason)
        if what == "notebook":
            download.refused.append((str(target), student.key, reason))

    if item.problem:
        return refuse(item.problem)
    target = student.place(parts)
    shown = printable("/".join(target.relative_to(student.folder).parts))
    if student.count >= MAX_FILES:
        return refuse(f"more than {MAX_FILES} files of one student's: not unpacked")
    if item.size > limit:
        return refuse(f"{item.size / 1e6:.1f} MB, more than the {limit / 1e6:g} MB allowed", target)
    try:
        fits = _copy_capped(item.opener(), target, limit)
    except (OSError, zipfile.BadZipFile, RuntimeError, ValueError) as exc:
        target.unlink(missing_ok=True)
        return refuse(f"cannot be read ({type(exc).__name__}: {exc})", target)
    if not fits:
        return refuse(f"more than the {limit / 1e6:g} MB allowed (its archive claimed less)", target)
    student.count += 1
    record(student.key, download.names.get(student.key, ""), lms_file, inside,
           "notebook" if what == "notebook" else "results file", shown)


def _unzip(item, entry, student, lms_file, record, download, opened):
    """Open a student's zip (one level deep) and place its files under ``<zip name>/`` in their folder."""
    def listed(action, reason):
        record(student.key, entry.name, lms_file, "", action, reason=reason)

    if item.problem:
        return listed("refused", item.problem)
    if item.size > MAX_ZIP_BYTES:
        return listed("refused", f"a zip of {item.size / 1e6:.0f} MB, more than the {MAX_ZIP_BYTES / 1e6:g} MB opened")
    scratch = tempfile.NamedTemporaryFile(prefix=".flexlab-zip-", suffix=".zip", dir=student.folder.parent,
                                          delete=False)
    scratch.close()
    scratch_path = Path(scratch.name)
    scratch_path.unlink()
    try:
        try:
            if not _copy_capped(item.opener(), scratch_path, MAX_ZIP_BYTES):
                return listed("refused", f"a zip of more than {MAX_ZIP_BYTES / 1e6:g} MB (it claimed less)")
            archive = zipfile.ZipFile(scratch_path)
        except (OSError, zipfile.BadZipFile, RuntimeError, ValueError) as exc:
            return listed("refused", f"not a readable zip ({type(exc).__name__}: {exc})")
        opened.append(archive)
        try:
            members = list(_zip_items(archive, printable(entry.parts[-1])))
        except RosterError as exc:
            return listed("refused", str(exc))
        listed("opened", f"{len(members)} file{'s' if len(members) != 1 else ''} inside")
        for member in members:
            _place(member, entry.parts + member.parts, student, lms_file, member.shown, record, download)
    finally:
        scratch_path.unlink(missing_ok=True)
