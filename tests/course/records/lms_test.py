"""Tests of flexlab.course.records.lms: an LMS's download, class export and import file, taken as the LMS makes them.

The files are made by tests/lms_files.py as Canvas's and Moodle's own code writes them; every export is read
back with the same parser the roster uses.
"""

import csv
import io
import json
import os
import re
import stat
import zipfile
from pathlib import Path

import pytest

from lms_files import (ASSIGNMENT, CANVAS_ASSIGNMENT_ID, canvas_download, canvas_gradebook,
                       moodle_download, moodle_worksheet)

from flexlab.course.grading.batch import collect_submissions
from flexlab.course.records.lms import REGISTRY, export_rows, read_roster, write_export
from flexlab.course.records.lms.canvas import original_name
from flexlab.course.records.lms.download import RECORD, stage_download
from flexlab.course.records.grades import read_csv
from flexlab.course.records.roster import RosterError

CANVAS, MOODLE = REGISTRY["canvas"], REGISTRY["moodle"]
NOTEBOOK = json.dumps({"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}).encode()


@pytest.mark.parametrize("name, expected", [
    ("leeann_48213_9000001_01_transfer_functions.ipynb", ("48213", "leeann", "01_transfer_functions.ipynb", ())),
    ("leeann_LATE_48213_9000002_01_transfer_functions-1.ipynb",
     ("48213", "leeann", "01_transfer_functions.ipynb",
      ("Canvas marks it late", "uploaded again: Canvas named it 01_transfer_functions-1.ipynb"))),
    ("o_brienpat_51_7_hand-in.zip", ("51", "o_brienpat", "hand-in.zip", ())),  # an underscore in the name
    ("leeann_48213_9000003_2026_notes_12.txt", ("48213", "leeann", "2026_notes_12.txt", ())),
])
def test_canvas_file_names(name, expected):
    entry = CANVAS.parse((name,))
    assert (entry.student, entry.name, entry.parts[0], entry.notes) == expected
    assert CANVAS.parse(("leeann_48213_text.html",)).listed == "a text entry of Canvas's"
    assert CANVAS.parse(("readme.txt",)) is None and CANVAS.parse(("folder", name)) is None
    with pytest.raises(RosterError, match="anonymous"):
        CANVAS.parse(("anon_x7Ya2_9000004_01_transfer_functions.ipynb",))
    assert original_name("week-2.zip") == ("week.zip", 2) and original_name("a.ipynb") == ("a.ipynb", 0)


def test_moodle_file_names_in_folders_and_flat():
    folder = MOODLE.parse(("Ann Lee_123456_assignsubmission_file_", "work", "01_transfer_functions.ipynb"))
    assert (folder.student, folder.name, folder.parts) == ("123456", "Ann Lee", ("work", "01_transfer_functions.ipynb"))
    flat = MOODLE.parse(("Ann Lee_123456_assignsubmission_file_hand-in.zip",))
    assert (flat.student, flat.parts) == ("123456", ("hand-in.zip",))
    assert MOODLE.parse(("Ann Lee_123456_assignsubmission_onlinetext_", "onlinetext.html")).listed
    assert MOODLE.parse(("Participant_77_assignsubmission_file_", "x.ipynb")).student == "77"  # blind marking
    assert MOODLE.parse(("notes.txt",)) is None


STUDENTS = [{"name": "Lee, Ann", "user": 48213, "sis": "s1", "login": "ann@uni.example"},
            {"name": "=Ode, Ben", "user": 48214, "sis": "s2", "login": "bode"},
            {"name": "Ak, Cem", "user": 48215, "sis": "s3", "login": "cem@uni.example"}]


def test_canvas_gradebook_export_as_the_roster(tmp_path):
    roster = read_roster(canvas_gradebook(tmp_path / "export.csv", STUDENTS))
    assert roster.kind == "canvas" and [s.id for s in roster] == ["48213", "48214", "48215"]
    assert [s.name for s in roster] == ["Lee, Ann", "=Ode, Ben", "Ak, Cem"]  # Canvas's ="..." guard undone
    assert roster.students[1].email == "" and roster.students[1].fields["SIS Login ID"] == "bode"  # no email: a login
    assert any("Test Student" in note for note in roster.notes)  # and the rows of Points Possible and Manual Posting
    assert roster.match("48215").name == "Ak, Cem" and roster.match("ann@uni.example").id == "48213"
    # a European spreadsheet saved it with semicolons
    text = (tmp_path / "export.csv").read_text(encoding="utf-8-sig")
    rows = list(csv.reader(io.StringIO(text)))
    with open(tmp_path / "semicolons.csv", "w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, delimiter=";").writerows(rows)
    assert [s.id for s in read_roster(tmp_path / "semicolons.csv")] == ["48213", "48214", "48215"]


def test_moodle_worksheet_and_participants_as_the_roster(tmp_path):
    people = [{"name": "Ann Lee", "participant": 123456, "email": "ann@uni.example", "files": [1]},
              {"name": "Ben Ode", "participant": 123457, "email": "ben@uni.example"}]
    roster = read_roster(moodle_worksheet(tmp_path / "worksheet.csv", people))
    assert roster.kind == "moodle-worksheet" and [s.id for s in roster] == ["123456", "123457"]
    assert roster.students[0].fields["Identifier"] == "Participant 123456"
    (tmp_path / "participants.csv").write_text("First name,Last name,ID number,Email address,Roles\n"
                                               "Ann,Lee,s1,ann@uni.example,Student\nBen,Ode,,ben@uni.example,Student\n")
    roster = read_roster(tmp_path / "participants.csv")
    assert roster.kind == "moodle-participants" and [s.id for s in roster] == ["ann@uni.example", "ben@uni.example"]
    assert roster.match("123456", "Ann Lee", MOODLE.name_key).id == "ann@uni.example"  # the download's name
    assert roster.match("123456", "ANN  LEE", MOODLE.name_key).id == "ann@uni.example"
    (tmp_path / "odd.csv").write_text("Name,Mail\nAnn,a@x\n")
    with pytest.raises(RosterError, match="has the columns Name, Mail: it needs id, name, email"):
        read_roster(tmp_path / "odd.csv")
    (tmp_path / "twice.csv").write_text("First name,Last name,Email address\nAnn,Lee,a@x\nAnn,Lee,A@X\n")
    with pytest.raises(RosterError, match="rows 2 and 3: the email 'A@X' twice"):
        read_roster(tmp_path / "twice.csv")


BOOK = [{"student": "48213", "total": "71.5", "max": "87", "auto": "60", "written": "11.5", "status": "ok",
         "late": "", "written_unmarked": "0", "task01_total": "10", "task01_max": "10"},
        {"student": "48215", "total": "12", "max": "87", "auto": "12", "written": "0", "status": "ok", "late": "",
         "written_unmarked": "2", "task01_total": "8", "task01_max": "10"}]


def test_the_canvas_import_goes_back_keyed_by_canvas_ids_into_the_assignments_column(tmp_path):
    roster = read_roster(canvas_gradebook(tmp_path / "export.csv", STUDENTS))
    path, notes = write_export("canvas", BOOK, roster, [1], tmp_path, assignment=ASSIGNMENT)
    back = read_roster(path)  # read with the roster's own parser
    column = f"{ASSIGNMENT} ({CANVAS_ASSIGNMENT_ID})"
    assert back.kind == "canvas" and column in back.columns and notes == []
    assert [(s.id, s.fields[column], s.fields["SIS User ID"]) for s in back] == [
        ("48213", "71.5", "s1"), ("48214", "0", "s2"), ("48215", "12", "s3")]
    points_possible = next(row for row in back.rows if row["Student"].strip() == "Points Possible")
    assert points_possible[column] == "87"
    # an assignment the export does not hold is created by Canvas: said, not silent
    _, notes = write_export("canvas", BOOK, roster, [1], tmp_path, assignment="Lab 3.7B")
    assert "creates a new assignment for 'Lab 3.7B'" in notes[0]


def test_the_moodle_worksheet_goes_back_filled_in(tmp_path):
    people = [{"name": "Ann Lee", "participant": 48213, "email": "ann@uni.example", "files": [1]},
              {"name": "Ben Ode", "participant": 48214, "email": "ben@uni.example"},
              {"name": "Cem Ak", "participant": 48215, "email": "cem@uni.example", "files": [1]}]
    roster = read_roster(moodle_worksheet(tmp_path / "worksheet.csv", people))
    path, notes = write_export("moodle", BOOK, roster, [1], tmp_path, assignment=ASSIGNMENT)
    back = read_roster(path)
    assert back.kind == "moodle-worksheet" and list(back.columns) == list(roster.columns)
    assert [(s.fields["Identifier"], s.fields["Grade"]) for s in back] == [
        ("Participant 48213", "71.5"), ("Participant 48214", "0"), ("Participant 48215", "12")]
    assert back.students[1].fields["Feedback comments"] == "nothing handed in"
    assert "2 written answers not marked yet" in back.students[2].fields["Feedback comments"]
    assert [s.fields["Last modified (grade)"] for s in back] == ["-"] * 3  # as Moodle wrote it: its stale check
    assert "Maximum Grade is 100.00 but the pack's maximum is 87" in notes[0]
    with pytest.raises(ValueError, match="one grade per student"):
        export_rows("moodle", BOOK, roster, [1], columns="tasks")


def test_identifiers_that_a_spreadsheet_would_change_are_refused(tmp_path):
    (tmp_path / "r.csv").write_text("id,name,email\n@12,Ann Lee,ann@uni.example\n48215,Cem Ak,\n")
    roster = read_roster(tmp_path / "r.csv")
    with pytest.raises(ValueError, match="the SIS User ID '@12' of Ann Lee would be a spreadsheet formula"):
        export_rows("canvas", BOOK, roster, [1])
    (tmp_path / "r.csv").write_text("id,name,email\n12,Ann Lee,ann@uni.example\n48215,Cem Ak,\n")
    with pytest.raises(ValueError, match="Cem Ak has no email address"):
        export_rows("moodle", BOOK, read_roster(tmp_path / "r.csv"), [1])


def nb(task):
    return (f"{task:02d}_task.ipynb", NOTEBOOK)


def test_a_canvas_download_is_unpacked_student_by_student(tmp_path):
    hand_in = io.BytesIO()
    with zipfile.ZipFile(hand_in, "w") as bundle:
        bundle.writestr("work/01_transfer_functions.ipynb", NOTEBOOK)
        bundle.writestr("work/flexlab-results.json", b"{}")
        bundle.writestr("work/01_transfer_functions.update.ipynb", NOTEBOOK)
        bundle.writestr("work/.ipynb_checkpoints/01_transfer_functions-checkpoint.ipynb", NOTEBOOK)
        bundle.writestr("__MACOSX/work/._01_transfer_functions.ipynb", b"\0")
    download = canvas_download(tmp_path / "submissions.zip", [
        {"name": "Lee, Ann", "user": 48213, "files": [("hand-in.zip", hand_in.getvalue()), ("comment.txt", b"hi")]},
        {"name": "Ak, Cem", "user": 48215, "late": True,
         "files": [("03_bode_analysis.ipynb", NOTEBOOK), ("03_bode_analysis-1.ipynb", NOTEBOOK)]}])
    with zipfile.ZipFile(download, "a") as bundle:
        bundle.writestr("README-from-canvas.txt", b"")
    staged = stage_download(download, CANVAS, tmp_path / "out")
    assert staged.names == {"48213": "leeann", "48215": "akcem"}
    found = {(s.student, Path(s.path).relative_to(staged.folder).as_posix()): s
             for s in collect_submissions([staged.folder], download=staged, lms=CANVAS)}
    assert sorted(found) == [("48213", "48213/hand-in.zip/work/01_transfer_functions.ipynb"),
                             ("48213", "48213/hand-in.zip/work/01_transfer_functions.update.ipynb"),
                             ("48215", "48215/03_bode_analysis.ipynb")]
    assert not found[("48213", "48213/hand-in.zip/work/01_transfer_functions.update.ipynb")].counted
    assert found[("48215", "48215/03_bode_analysis.ipynb")].notes[0] == "Canvas marks it late"
    assert (staged.folder / "48213/hand-in.zip/work/flexlab-results.json").is_file()  # beside its notebooks
    _, records = read_csv(tmp_path / "out" / RECORD)
    actions = {(re.sub(r"^.*?_\d+_(\d+_)?", "", r["lms_file"]), r["inside"]): (r["action"], r["reason"])
               for r in records}
    assert actions[("hand-in.zip", "")][0] == "opened"
    assert actions[("hand-in.zip", "work/flexlab-results.json")][0] == "results file"
    assert actions[("hand-in.zip", "__MACOSX/work/._01_transfer_functions.ipynb")] == ("listed", "macOS metadata")
    assert actions[("hand-in.zip", "work/.ipynb_checkpoints/01_transfer_functions-checkpoint.ipynb")][0] == "listed"
    assert actions[("comment.txt", "")] == ("listed", "not a notebook")
    assert actions[("03_bode_analysis.ipynb", "")][1].startswith("an earlier upload")  # -1 is the latest
    assert actions[("README-from-canvas.txt", "")][0] == "listed"
    assert len(records) == 10  # every file of the download and of the zip inside it, accounted for
    # the same download again gives the same files: --resume finds them unchanged
    before = {p: p.read_bytes() for p in staged.folder.rglob("*") if p.is_file()}
    again = stage_download(download, CANVAS, tmp_path / "out")
    assert {p: p.read_bytes() for p in again.folder.rglob("*") if p.is_file()} == before


def test_a_moodle_download_in_folders_or_flat_or_unpacked(tmp_path):
    people = [{"name": "Ann Lee", "participant": 123456,
               "files": [("work/01_transfer_functions.ipynb", NOTEBOOK), ("work/flexlab-results.json", b"{}")],
               "onlinetext": "<p>see the files</p>"}]
    for folders in (True, False):
        zipped = moodle_download(tmp_path / f"moodle-{folders}.zip", people, folders=folders)
        staged = stage_download(zipped, MOODLE, tmp_path / f"out-{folders}")
        names = sorted(p.relative_to(staged.folder).as_posix() for p in staged.folder.rglob("*") if p.is_file())
        expected = (["123456/work/01_transfer_functions.ipynb", "123456/work/flexlab-results.json"] if folders
                    else ["123456/01_transfer_functions.ipynb", "123456/flexlab-results.json"])  # flat: no folders
        assert names == expected
        assert staged.names == {"123456": "Ann Lee"}
    # the folder it unpacks to, with the zip's own top folder around it
    with zipfile.ZipFile(tmp_path / "moodle-True.zip") as bundle:
        bundle.extractall(tmp_path / "unpacked" / "Lab 3.7A-123")
    staged = stage_download(tmp_path / "unpacked", MOODLE, tmp_path / "out-folder")
    assert (staged.folder / "123456/work/01_transfer_functions.ipynb").is_file()
    with pytest.raises(RosterError, match="holds no file named as a Canvas download names them"):
        stage_download(tmp_path / "moodle-True.zip", CANVAS, tmp_path / "out-wrong")


def test_nothing_in_a_hostile_download_leaves_its_folder_or_is_followed(tmp_path):
    hostile = io.BytesIO()
    with zipfile.ZipFile(hostile, "w", zipfile.ZIP_DEFLATED) as bundle:
        bundle.writestr("../../escaped.ipynb", NOTEBOOK)
        bundle.writestr("/etc/absolute.ipynb", NOTEBOOK)
        bundle.writestr("C:/windows.ipynb", NOTEBOOK)
        link = zipfile.ZipInfo("work/02_bode_diagram.ipynb")
        link.external_attr = (stat.S_IFLNK | 0o777) << 16
        bundle.writestr(link, "/etc/shadow")
        bundle.writestr("work/05_step_responses.ipynb", b"{" + b" " * 21_000_000 + b"}")  # over the 20 MB limit
        inner = io.BytesIO()
        with zipfile.ZipFile(inner, "w") as deeper:
            deeper.writestr("06_increased_inertia.ipynb", NOTEBOOK)
        bundle.writestr("work/more.zip", inner.getvalue())
        bundle.writestr("work/04_poles_and_zeros.ipynb", NOTEBOOK)
    download = canvas_download(tmp_path / "submissions.zip", [{"name": "Evil, Eve", "user": 66,
                                                               "files": [("hand-in.zip", hostile.getvalue())]}])
    out = tmp_path / "grades"
    staged = stage_download(download, CANVAS, out)
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file() or p.is_symlink())
    assert written == ["download.csv", "download/66/hand-in.zip/work/04_poles_and_zeros.ipynb"]
    assert not any(p.is_symlink() for p in out.rglob("*"))
    _, records = read_csv(out / RECORD)
    reasons = {r["inside"]: (r["action"], r["reason"]) for r in records}
    assert reasons["../../escaped.ipynb"] == ("refused", "a path that leaves its folder or is not a plain name")
    assert reasons["work/02_bode_diagram.ipynb"] == ("refused", "a symbolic link in the archive: not followed")
    assert reasons["work/05_step_responses.ipynb"][1] == "21.0 MB, more than the 20 MB allowed"
    assert reasons["work/more.zip"] == ("listed", "a zip inside a zip (opened one level deep only)")
    # a refused notebook is still the student's: graded as invalid under its task, with the reason
    found = {Path(s.path).name: s for s in collect_submissions([staged.folder], download=staged, lms=CANVAS)}
    assert found["05_step_responses.ipynb"].task == 5 and "more than the 20 MB" in found["05_step_responses.ipynb"].problem
    assert found["02_bode_diagram.ipynb"].problem.startswith("a symbolic link")
    # a download folder with a link in it: the link is refused, not followed
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "eveevil_66_1_01_transfer_functions.ipynb").symlink_to("/etc/passwd")
    staged = stage_download(tmp_path / "folder", CANVAS, tmp_path / "out2")
    assert [p for p in staged.folder.rglob("*") if p.is_file()] == []
    assert staged.refused[0][2] == "a symbolic link: not followed, not read"
    assert not os.path.exists(tmp_path / "grades" / "escaped.ipynb")
