"""The files an LMS gives an instructor, made as the LMS makes them (for the tests).

Canvas (instructure/canvas-lms, lib/content_zipper.rb and lib/gradebook_exporter.rb) and Moodle
(mod/assign/locallib.php download_submissions, mod/assign/feedback/offline): see flexlab.course.records.lms.canvas and
flexlab.course.records.lms.moodle for the formats and where they are written down.
"""

import csv
import re
import zipfile
from pathlib import Path

ASSIGNMENT = "Lab 3.7A"
CANVAS_ASSIGNMENT_ID = 20301


def canvas_slug(sortable_name):
    """Canvas's spelling of a student in its file names: the sortable name's word characters, lower case."""
    return re.sub(r"[^\w]", "", sortable_name).lower()


def canvas_download(path, students):
    """A Canvas "Download Submissions" zip.

    ``students``: list of dicts with ``name`` (sortable, "Lee, Ann"), ``user`` (Canvas user id), ``files``
    (list of (original name, bytes), in upload order), and optionally ``late``.
    """
    attachment = 9_000_000
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as bundle:
        for student in students:
            prefix = "_".join([canvas_slug(student["name"])] + (["LATE"] if student.get("late") else [])
                              + [str(student["user"])])
            for name, data in student["files"]:
                attachment += 1
                bundle.writestr(f"{prefix}_{attachment}_{name}", data)
    return path


def canvas_gradebook(path, students, other_assignments=("Quiz 1 (20302)",), manual_posting=True):
    """Canvas's gradebook export (Grades, Export) as the class roster: ``students`` as for canvas_download, with
    ``sis`` and ``login``."""
    assignment = f"{ASSIGNMENT} ({CANVAS_ASSIGNMENT_ID})"
    header = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", assignment, *other_assignments,
              "Current Points", "Final Points", "Current Score", "Unposted Current Score", "Final Score",
              "Unposted Final Score"]
    rows = []
    if manual_posting:
        rows.append(["", "", "", "", "", "Manual Posting"] + [""] * (len(header) - 6))
    rows.append(["    Points Possible", "", "", "", "", "100"] + ["10"] * len(other_assignments)
                + ["(read only)"] * 6)
    for student in students:
        name = student["name"]
        rows.append([f'="{name}"' if name.startswith("=") else name, str(student["user"]), student.get("sis", ""),
                     student.get("login", ""), "Lab A", "", *["7"] * len(other_assignments), "", "", "", "", "", ""])
    rows.append(["Student, Test", "99999", "", "", "Lab A", "", *[""] * len(other_assignments), "", "", "", "", "",
                 ""])
    with open(path, "w", newline="", encoding="utf-8-sig") as fh:
        csv.writer(fh).writerows([header] + rows)
    return path


def moodle_download(path, students, folders=True):
    """A Moodle "Download all submissions" zip: in folders (the default) or flat.

    ``students``: list of dicts with ``name`` (full name), ``participant`` (the download's id) and ``files``
    (list of (path inside the submission, bytes)).
    """
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as bundle:
        for student in students:
            prefix = f"{student['name'].replace('_', ' ')}_{student['participant']}_assignsubmission_file_"
            for name, data in student["files"]:
                bundle.writestr(f"{prefix}/{name}" if folders else f"{prefix}{name.rsplit('/', 1)[-1]}", data)
            if student.get("onlinetext"):
                text = f"{student['name']}_{student['participant']}_assignsubmission_onlinetext_"
                bundle.writestr(f"{text}/onlinetext.html" if folders else f"{text}onlinetext.html",
                                student["onlinetext"])
    return path


WORKSHEET = ["Identifier", "Full name", "Email address", "Status", "Grade", "Maximum Grade", "Grade can be changed",
             "Last modified (submission)", "Last modified (grade)", "Feedback comments"]


def moodle_worksheet(path, students, maximum="100.00"):
    """Moodle's grading worksheet (Download grading worksheet) as the class roster."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(WORKSHEET)
        for student in students:
            writer.writerow([f"Participant {student['participant']}", student["name"], student.get("email", ""),
                             "Submitted for grading" if student.get("files") else "No submission", "", maximum,
                             "Yes", "Wednesday, 16 December 2026, 9:12 PM" if student.get("files") else "-",
                             "-", ""])
    return path


def read_zip_names(path):
    with zipfile.ZipFile(path) as bundle:
        return bundle.namelist()


def zipped_folder(folder, inside="work"):
    """The bytes of a zip of ``folder`` as a student makes it (the folder inside, by the name ``inside``)."""
    import io

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as bundle:
        for file in sorted(Path(folder).rglob("*")):
            if file.is_file():
                bundle.write(file, f"{inside}/{file.relative_to(folder)}")
    return buffer.getvalue()
