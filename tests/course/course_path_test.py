"""The course as one path, walked as its people walk it, every point accounted for.

The instructor builds the student edition; a student unpacks its zip into an empty folder and runs the
edition's own ``make setup``; three students answer in ``work/`` (code from the solutions, written answers
typed, one task left empty, one notebook run twice, one editor that drops cell metadata), take a new release
in the middle, and hand in as the edition's README says (``make handin``, a zip of ``work/``, loose files);
the instructor packs their hand-ins into a Canvas download and a Moodle download as those LMSs make them,
grades both with ``--lms`` and the LMS's own class export as the roster, marks the written sheet, builds the
gradebook and the LMS's import file. Every automatic score, every written answer under its question, every
total and every line of the import files is checked, and the student who handed in nothing is there as
missing.

By default three short notebooks (01, 03, 04) are walked; ``FLEXLAB_FULL_PATH=1`` walks all of them (CI).
"""

import csv
import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import nbformat
import pytest

from submissions import needs_sandbox
from lms_files import (ASSIGNMENT, CANVAS_ASSIGNMENT_ID, canvas_download, canvas_gradebook,
                       moodle_download, moodle_worksheet, zipped_folder)

from flexlab.cli import main
from flexlab.course.verdicts.answers import ANSWERS
from flexlab.course.authoring.edition import build_edition
from flexlab.course.records.lms import read_roster
from flexlab.course.authoring.notebooks import NOTEBOOKS_DIR, find_notebooks
from flexlab.course.authoring.release import MANIFEST, STUB
from flexlab.course.authoring.written import questions
from flexlab.tasks import EXTENSION_TASKS

FULL = os.environ.get("FLEXLAB_FULL_PATH") == "1"
NAMES = [p.name for p in find_notebooks()] if FULL else [
    "01_transfer_functions.ipynb", "03_bode_analysis.ipynb", "04_poles_and_zeros.ipynb"]
EMPTY = "04_poles_and_zeros.ipynb"  # ben leaves this task empty (and hands it in)
PEOPLE = {  # the class: Canvas user id, Moodle participant id, sortable name, full name, email
    "ann": (48213, 7001, "Lee, Ann", "Ann Lee", "ann@uni.example"),
    "ben": (48214, 7002, "Ode, Ben", "Ben Ode", "ben@uni.example"),
    "cem": (48215, 7003, "Ak, Cem", "Cem Ak", "cem@uni.example"),  # hands in nothing
    "dia": (48216, 7004, "Diaz, Dia", "Dia Diaz", "dia@uni.example"),
}
SUBMITTERS = ("ann", "ben", "dia")

RUN = """
import sys, nbformat
from nbclient import NotebookClient
from flexlab.course.authoring.notebooks import ipc_kernel_manager
nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True, resources={"metadata": {"path": sys.argv[2]}},
               kernel_manager_class=ipc_kernel_manager()).execute()
nbformat.write(nb, sys.argv[1])
"""


def written_text(student, question):
    return f"{student.title()} on {question}: the notch comes first, then the peak; poles and zeros as derived."


def answer(student, path):
    """What the student does in one notebook of work/: the code answers (from the solutions), the written ones."""
    nb = nbformat.read(path, as_version=4)
    source = nbformat.read(NOTEBOOKS_DIR / path.name, as_version=4)
    empty = student == "ben" and path.name == EMPTY
    for mine, theirs in zip(nb.cells, source.cells):
        if empty:
            continue
        if mine.cell_type == "code" and STUB in mine.source:
            mine.source = theirs.source
        question = mine.metadata.get("flexlab", {}).get("question")
        if question is not None:
            mine.source = written_text(student, question)
    if student == "ben" and path.name == NAMES[1]:  # an editor that keeps no cell metadata at all
        for cell in nb.cells:
            cell.metadata = {}
    nbformat.write(nb, path)


def run(python, path, cwd):
    done = subprocess.run([str(python), "-c", RUN, str(path), str(path.parent)], capture_output=True, text=True,
                          timeout=900, cwd=cwd)
    assert done.returncode == 0, done.stderr[-3000:]
    return "".join(o.get("text", "") + o.get("ename", "") for c in nbformat.read(path, as_version=4).cells
                   if c.cell_type == "code" for o in c.get("outputs", []))


def make(folder, *targets):
    done = subprocess.run(["make", *targets], cwd=folder, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done.stdout


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """The path up to the hand-ins: the edition set up by a student, answered by three, a new release taken."""
    root = tmp_path_factory.mktemp("course")
    published = build_edition(root / "published" / "flexlab-lab")
    laptop = root / "laptop"
    with zipfile.ZipFile(f"{published}.zip") as archive:  # as a student gets it: the zip, unpacked anywhere
        archive.extractall(laptop)
    edition = laptop / "flexlab-lab"
    first = make(edition, "setup")
    assert "pip install" in first
    python = edition / ".venv" / "bin" / "python"
    found = subprocess.run([str(python), "-c", "import flexlab, importlib.util as u; print(flexlab.__file__); "
                            "print(u.find_spec('pytest') is None, u.find_spec('papermill') is None)"],
                           capture_output=True, text=True, check=True, cwd=edition).stdout.split()
    assert found[0].startswith(str(edition)) and found[1:] == ["True", "True"]  # its own package, no test tools
    # compiled at set-up: a kernel that may not write bytecode (PYTHONDONTWRITEBYTECODE) still finds it
    uncompiled = subprocess.run([str(python), "-c", "import importlib.util as u, pathlib, control, scipy.signal, "
                                 "matplotlib.pyplot, flexlab.model\nfor m in (control, scipy.signal, matplotlib.pyplot, "
                                 "flexlab.model):\n    if not pathlib.Path(u.cache_from_source(m.__file__)).is_file(): "
                                 "print(m.__name__)"], capture_output=True, text=True, check=True, cwd=edition,
                                env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}).stdout.split()
    assert uncompiled == [], f"make setup left {uncompiled} uncompiled"
    pristine = root / "pristine-work"  # what make setup made, before anyone answered: ben's and dia's start
    shutil.copytree(edition / "work", pristine)
    works, outputs = {"ann": edition / "work"}, {}  # ann works in the edition's own folder, on her laptop
    for student in SUBMITTERS:
        if student != "ann":
            works[student] = root / student / "work"
            shutil.copytree(pristine, works[student])
        for name in NAMES:
            answer(student, works[student] / name)
            outputs[(student, name)] = run(python, works[student] / name, edition)
    outputs[("ann", NAMES[1])] = run(python, works["ann"] / NAMES[1], edition)  # ann runs one notebook twice
    before = {p.name: p.read_bytes() for p in works["ann"].iterdir() if p.is_file() and p.name != MANIFEST}
    # a new release in the middle of the course: notebook 04 gets an erratum; the zip unpacked over the old folder
    changed = root / "sources"
    shutil.copytree(NOTEBOOKS_DIR, changed)
    erratum = nbformat.read(changed / EMPTY, as_version=4)
    erratum.cells.insert(1, nbformat.v4.new_markdown_cell("*Erratum: the zeros are those of G, not of Gz.*"))
    nbformat.write(erratum, changed / EMPTY)
    build_edition(published, notebooks=find_notebooks(changed))
    with zipfile.ZipFile(f"{published}.zip") as archive:
        archive.extractall(laptop)
    again = make(edition, "setup")
    return {"root": root, "edition": edition, "python": python, "works": works, "outputs": outputs,
            "first": first, "again": again, "before": before}


def test_the_student_sees_every_check_right_and_is_told_the_empty_task(course):
    for (student, name), text in course["outputs"].items():
        if student == "ben" and name == EMPTY:
            assert "NotImplementedError" in text and "✔" not in text
        elif ANSWERS.get(int(name[:2])):
            assert "✔" in text and "✘" not in text, (student, name, text[-1500:])


def test_a_new_release_reinstalls_nothing_and_keeps_the_students_work(course):
    assert "pip install" not in course["again"]  # unpacked over the folder: new file times, the same content
    work = course["edition"] / "work"
    update = work / EMPTY.replace(".ipynb", ".update.ipynb")
    note = nbformat.read(update, as_version=4).cells[0].source
    assert "- added: a markdown cell under" in note and "Erratum" in update.read_text()
    assert {name: (work / name).read_bytes() for name in course["before"]} == course["before"]  # nothing of hers touched
    results = work / "flexlab-results.json"
    assert oct(results.stat().st_mode & 0o777) == oct((work / NAMES[0]).stat().st_mode & 0o777)
    out = make(course["edition"], "handin")
    assert "left out " + update.name in out
    names = zipfile.ZipFile(course["edition"] / "hand-in.zip").namelist()
    assert sorted(names) == sorted([f"work/{n}" for n in NAMES] + ["work/flexlab-results.json"])


def hand_ins(course):
    """Each student's files as they upload them: ann with make handin, ben a zip of work/, dia loose files."""
    root = course["root"]
    ann_zip = course["edition"] / "hand-in.zip"
    if not ann_zip.exists():
        make(course["edition"], "handin")
    uploads = {"ann": [("hand-in.zip", ann_zip.read_bytes())],
               "ben": [("work.zip", zipped_folder(course["works"]["ben"]))]}
    dia = course["works"]["dia"]
    uploads["dia"] = [(p.name, p.read_bytes()) for p in sorted(dia.iterdir()) if p.name in NAMES
                      or p.name == "flexlab-results.json"]  # the files she worked on, one by one
    (root / "uploads.json").write_text(json.dumps({k: [n for n, _ in v] for k, v in uploads.items()}))
    return uploads


def graded_class(course, system):
    """The download and the roster of one LMS, graded with --lms: (grades folder, roster path)."""
    root = course["root"] / system
    root.mkdir(exist_ok=True)
    uploads = hand_ins(course)
    if system == "canvas":
        students = [{"name": PEOPLE[s][2], "user": PEOPLE[s][0], "late": s == "dia", "files": uploads[s]}
                    for s in SUBMITTERS]
        # dia uploaded 01 again in a later submission: Canvas names that file "-1"
        students[2]["files"] = [(n.replace(".ipynb", "-1.ipynb") if n == NAMES[0] else n, d)
                                for n, d in students[2]["files"]]
        download = canvas_download(root / "submissions.zip", students)
        roster = canvas_gradebook(root / "export.csv", [{"name": PEOPLE[s][2], "user": PEOPLE[s][0], "sis": s,
                                                         "login": PEOPLE[s][4]} for s in PEOPLE])
    else:
        students = [{"name": PEOPLE[s][3], "participant": PEOPLE[s][1], "files": uploads[s],
                     "onlinetext": "<p>see my files</p>" if s == "ben" else ""} for s in SUBMITTERS]
        download = moodle_download(root / "submissions.zip", students)
        roster = moodle_worksheet(root / "worksheet.csv", [{"name": PEOPLE[s][3], "participant": PEOPLE[s][1],
                                                            "email": PEOPLE[s][4], "files": s in SUBMITTERS}
                                                           for s in PEOPLE])
    out = root / "grades"
    assert main(["grade", str(download), "--lms", system, "--roster", str(roster), "--out", str(out),
                 "--no-progress", "--timeout", "300"]) == 0
    return out, roster


def rows_of(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def key_of(system, student):
    return str(PEOPLE[student][0] if system == "canvas" else PEOPLE[student][1])


@needs_sandbox
@pytest.mark.parametrize("system", ["canvas", "moodle"])
def test_the_download_is_graded_as_it_comes_and_every_point_is_accounted_for(course, system, capsys):
    out, roster = graded_class(course, system)
    keys = {key_of(system, s): s for s in PEOPLE}
    grades = rows_of(out / "grades.csv")
    counted = {(keys[g["student"]], Path(g["file"]).name): g for g in grades if g["counted"] == "yes"}
    # every automatic answer's score: full points for the right work, none for ben's empty task
    for student in SUBMITTERS:
        for name in NAMES:
            maximum = sum(a.points for a in ANSWERS.get(int(name[:2]), ()))
            grade = counted[(student, name)]
            assert float(grade["max_score"]) == maximum
            expected = 0 if (student, name) == ("ben", EMPTY) else maximum
            assert float(grade["score"]) == expected, (student, name, grade["reason"])
            assert grade["status"] == ("error" if (student, name) == ("ben", EMPTY) else "ok"), grade["reason"]
    assert not [k for k in counted if k[0] == "cem"]
    if system == "canvas":
        assert "Canvas marks it late" in counted[("dia", NAMES[0])]["reason"]
    # every written answer on the sheet, under its question, with its text (ben's editor dropped the metadata)
    sheet = rows_of(out / "written.csv")
    by_answer = {(keys[r["student"]], int(r["task"]), r["question"]): r for r in sheet}
    for student in SUBMITTERS:
        for name in NAMES:
            for question in questions(int(name[:2])):
                row = by_answer[(student, question.task, question.id)]
                if (student, name) == ("ben", EMPTY):
                    assert (row["answer"], row["points"]) == ("", "0")
                else:
                    assert row["answer"] == written_text(student, question.id), (student, question.id)
                    assert row["points"] == ""
    assert not [r for r in sheet if r["question"].startswith("unpaired")]
    # the assistant marks: full points for ann, half for ben, one point for dia
    share = {"ann": 1.0, "ben": 0.5, "dia": None}
    for row in sheet:
        if row["points"] == "":
            available = float(row["available"])
            mark = share[keys[row["student"]]]
            row["points"] = f"{available * mark:g}" if mark is not None else "1"
    marked = out.parent / "marked.csv"
    with open(marked, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(sheet[0]))
        writer.writeheader()
        writer.writerows(sheet)
    book = out.parent / "book"
    capsys.readouterr()
    assert main(["gradebook", str(out), "--written", str(marked), "--roster", str(roster), "--out", str(book),
                 "--export", system, "--assignment", ASSIGNMENT]) == 0
    said = capsys.readouterr().out
    table = {keys[r["student"]]: r for r in rows_of(book / "gradebook.csv")}
    assert list(table) == list(PEOPLE)  # every rostered student, in the roster's order
    assert table["cem"]["status"] == "missing" and table["cem"]["total"] == "0"
    for student in SUBMITTERS:  # the course's total, and the extension's points apart from it
        for part, tasks in (("course", lambda t: t not in EXTENSION_TASKS), ("extension", lambda t: t in EXTENSION_TASKS)):
            auto = sum(float(g["score"]) for (s, name), g in counted.items() if s == student and tasks(int(name[:2])))
            written = sum(float(r["points"]) for r in sheet if keys[r["student"]] == student and tasks(int(r["task"])))
            if part == "course":
                assert float(table[student]["auto"]) == pytest.approx(auto)
                assert float(table[student]["written"]) == pytest.approx(written)
                assert float(table[student]["total"]) == pytest.approx(auto + written)
            else:
                assert float(table[student]["extension"]) == pytest.approx(auto + written)
        assert table[student]["written_unmarked"] == "0" and table[student]["status"] == "ok"
    # the import file, read back with the roster's own parser: one line per student, equal to the gradebook
    back = read_roster(book / f"{system}.csv")
    if system == "canvas":
        column = f"{ASSIGNMENT} ({CANVAS_ASSIGNMENT_ID})"
        assert back.kind == "canvas" and column in back.columns
        assert {s.id: float(s.fields[column]) for s in back} == {
            key_of(system, p): float(table[p]["total"]) for p in PEOPLE}
    else:
        assert back.kind == "moodle-worksheet"
        assert {s.id: float(s.fields["Grade"]) for s in back} == {
            key_of(system, p): float(table[p]["total"]) for p in PEOPLE}
        assert back.by_id[key_of(system, "cem")].fields["Feedback comments"].endswith("; nothing handed in")
        assert "Maximum Grade is 100.00" in said  # the instructor is told to set the item's maximum first
    # every file of the download accounted for
    accounted = rows_of(out / "download.csv")
    assert all(r["action"] in ("notebook", "results file", "listed", "opened", "refused") for r in accounted)
    assert not [r for r in accounted if r["action"] == "refused"]
