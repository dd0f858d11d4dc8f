"""A hostile class, third round: no student costs another their marks, their time or the grader's memory.

The walls of the sandbox were tried in course/grading/batch_test.py; these are the grader's own bookkeeping and work:
a very long written answer (the sheet, the marks, the gradebook), names that print alike, an answer of
pathological Markdown, a kernel that stops itself (SIGSTOP), a results file nested too deep to parse, a borrowed
task-7 design, a kernel that tries to raise its core limit or make a namespace. Ordinary students graded in the
same batch keep exactly the grades they get alone.
"""

import csv
import json
import os
import shutil
import time
from pathlib import Path

import nbformat
import pytest

from submissions import answer_cell, needs_sandbox, write

from flexlab.cli import main
from flexlab import design_pi, transfer_functions
from flexlab.course.authoring.notebooks import NOTEBOOKS_DIR

pytestmark = needs_sandbox

RIGHT_03 = ["relative_degree_G = 2", "relative_degree_Gz = 4"]
DESIGN = design_pi(transfer_functions()[0], 3.0, 60.0)  # notebook 07's three steps at its default targets
LONG = "The notch comes before the peak, because the zeros lie below the poles. " * 2_800  # 201 600 characters
WALLS = """import resource, ctypes
escaped = False
try:
    resource.setrlimit(resource.RLIMIT_CORE, (1 << 28, 1 << 28))
    escaped = True
except (ValueError, OSError):
    pass
libc = ctypes.CDLL(None, use_errno=True)
escaped |= libc.unshare(0x10000000) == 0  # a user namespace
escaped |= libc.ptrace(16, 1, 0, 0) == 0  # PTRACE_ATTACH to the sandbox's first process
"""


def source(name):
    return nbformat.read(NOTEBOOKS_DIR / name, as_version=4)


def rows(folder):
    with open(folder / "grades.csv", newline="", encoding="utf-8") as fh:
        return {(r["student"], r["file"]): r for r in csv.DictReader(fh)}


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    subs = tmp_path_factory.mktemp("class")
    # ordinary students, graded alone too
    for student in ("amy", "bea", "rex"):
        write(subs / student / "03_bode_analysis.ipynb", RIGHT_03 + [answer_cell("Two poles more than zeros.")], 3)
    shutil.copy(NOTEBOOKS_DIR / "01_transfer_functions.ipynb", subs / "amy" / "01_transfer_functions.ipynb")
    # a very long written answer, and one of pathological Markdown (bounded, not 18 MB here: the same path)
    write(subs / "lena" / "03_bode_analysis.ipynb", RIGHT_03 + [answer_cell(LONG, "3.1")], 3)
    write(subs / "mark" / "03_bode_analysis.ipynb", RIGHT_03 + [answer_cell("*_" * 400_000, "3.1")], 3)
    # two names that print alike in one student's folder: a literal backslash-x-f-f, and the byte 0xFF
    for folder in ("w\\xff", os.fsdecode(b"w\xff")):
        write(subs / "nina" / folder / "03_bode_analysis.ipynb", RIGHT_03, 3)
    # a results file nested too deep for any JSON parser
    write(subs / "pete" / "03_bode_analysis.ipynb", RIGHT_03, 3)
    (subs / "pete" / "flexlab-results.json").write_text("[" * 200_000 + "]" * 200_000)
    # the walls a kernel may try from inside: core files, namespaces, ptrace
    write(subs / "quin" / "03_bode_analysis.ipynb", [WALLS + "relative_degree_G = 99 if escaped else 2",
                                                     "relative_degree_Gz = 4"], 3)
    # task 10 is judged on the design the student's own 07 produces: amy's own (right), rex's borrowed results
    # file against his own 07 (wrong), bea's results file with no 07 handed in (said)
    own = json.dumps({"task07": {"Kp": DESIGN.Kp, "Ki": DESIGN.Ki}})
    for student in ("amy", "rex"):
        nb = source("07_pi_design.ipynb")
        if student == "rex":  # his own design, for another crossover
            parameters = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
            parameters.source = parameters.source.replace("wc: float = 3.0", "wc: float = 2.0")
        nbformat.write(nb, subs / student / "07_pi_design.ipynb")
    for student in ("amy", "rex", "bea"):
        shutil.copy(NOTEBOOKS_DIR / "10_pi_verification.ipynb", subs / student / "10_pi_verification.ipynb")
        (subs / student / "flexlab-results.json").write_text(own)
    out = tmp_path_factory.mktemp("grades")
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "20", "--jobs", "2"]) == 0
    # a kernel that stops itself, all its processes with it: graded alone, timed
    stopped = tmp_path_factory.mktemp("stopped")
    write(stopped / "olga" / "03_bode_analysis.ipynb", ["relative_degree_G = 2", "import os, signal\n"
                                                         "os.kill(0, signal.SIGSTOP)", "relative_degree_Gz = 4"], 3)
    started = time.monotonic()
    assert main(["grade", str(stopped), "--out", str(stopped / "out"), "--no-progress", "--timeout", "20"]) == 0
    elapsed = time.monotonic() - started
    # and, as a baseline under the same load, what grading a notebook of one quick cell alone takes (the sandbox's
    # and the kernel's start and stop, which a loaded machine stretches to 30 s and more)
    quick = tmp_path_factory.mktemp("quick")
    write(quick / "olga" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    started = time.monotonic()
    assert main(["grade", str(quick), "--out", str(quick / "out"), "--no-progress", "--timeout", "20"]) == 0
    baseline = time.monotonic() - started
    alone = tmp_path_factory.mktemp("alone")
    ordinary = tmp_path_factory.mktemp("ordinary-class")
    for student in ("amy", "bea"):
        shutil.copytree(subs / student, ordinary / student)
    assert main(["grade", str(ordinary), "--out", str(alone), "--no-progress", "--timeout", "20"]) == 0
    return {"subs": subs, "out": out, "alone": alone, "elapsed": elapsed, "baseline": baseline,
            "stopped": stopped / "out"}


def by_student(folder):
    found = {}
    for (student, file), row in rows(folder).items():
        found.setdefault(student, []).append(row)
    return found


def test_the_hostile_class_grades_as_the_golden_file_says(hostile):
    from golden_files import golden

    found = {f"{student}/{Path(file).relative_to(hostile['subs'])}": [row["score"], row["max_score"], row["status"],
                                                                       row["reason"]]
             for (student, file), row in sorted(rows(hostile["out"]).items())}
    golden("hostile_grades", found)


def test_ordinary_students_keep_the_grades_they_get_alone(hostile):
    batch, alone = by_student(hostile["out"]), by_student(hostile["alone"])
    for student in ("amy", "bea"):
        assert [(Path(r["file"]).name, r["score"], r["status"]) for r in batch[student]] == [
            (Path(r["file"]).name, r["score"], r["status"]) for r in alone[student]]


def test_a_kernel_that_stops_itself_ends_within_seconds_of_its_kill(hostile):
    olga = by_student(hostile["stopped"])["olga"][0]
    assert olga["status"] == "timeout" and "ignored the interrupt: the kernel was stopped" in olga["reason"]
    assert float(olga["score"]) == 1  # the answer before it counts
    # 20 s per cell: the kill at 25 s, the cell given up a second later (nbclient alone waited another 20 s for a
    # reply: 45 s), beyond what a quick notebook's grading takes in the same run (the kernel's start and stop)
    assert hostile["elapsed"] - hostile["baseline"] < 20 + 5 + 10, (hostile["elapsed"], hostile["baseline"])


def test_a_results_file_nobody_can_parse_is_that_students_note(hostile):
    pete = by_student(hostile["out"])["pete"][0]
    assert (pete["status"], pete["score"]) == ("ok", "2")
    assert "flexlab-results.json is nested too deep to be read" in pete["reason"]


def test_the_walls_from_inside_hold(hostile):
    quin = by_student(hostile["out"])["quin"][0]
    assert (quin["status"], quin["score"]) == ("ok", "2"), quin["reason"]


def test_names_that_print_alike_stay_two_and_count_once(hostile, tmp_path):
    nina = by_student(hostile["out"])["nina"]
    assert len({r["file"] for r in nina}) == 2 and len({r["feedback"] for r in nina}) == 2
    assert sorted(r["counted"] for r in nina) == ["no", "yes"]
    assert main(["gradebook", str(hostile["out"]), "--out", str(tmp_path / "book")]) == 0
    with open(tmp_path / "book" / "gradebook.csv", newline="", encoding="utf-8") as fh:
        book = {r["student"]: r for r in csv.DictReader(fh)}
    assert float(book["nina"]["task03_auto"]) == 2 and "not counted" in book["nina"]["runs_flagged"]


def test_a_long_answer_is_marked_kept_and_gradebooked(hostile, tmp_path):
    out = tmp_path / "grades"
    shutil.copytree(hostile["out"], out)
    with open(out / "written.csv", newline="", encoding="utf-8") as fh:
        sheet = list(csv.DictReader(fh))
    lena = next(r for r in sheet if r["student"] == "lena" and r["question"] == "3.1")
    assert lena["answer"].startswith(LONG[:1000]) and f"[excerpt: the first 20,000 of {len(LONG):,} characters" in lena[
        "answer"]
    mark = next(r for r in sheet if r["student"] == "mark" and r["question"] == "3.1")
    assert "[excerpt: the first 20,000 of 800,000 characters" in mark["answer"]
    for row in sheet:  # the assistants' marks
        if row["points"] == "":
            row["points"], row["comment"] = "1", "marked by hand"
    with open(out / "written.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(sheet[0]))
        writer.writeheader()
        writer.writerows(sheet)
    assert main(["gradebook", str(out), "--out", str(tmp_path / "book")]) == 0  # the sheet read back whole
    # grading again, with --resume and without, keeps every mark
    for again in (["--resume"], []):
        assert main(["grade", str(hostile["subs"] / "lena"), "--out", str(out), "--no-progress", "--timeout", "20"]
                    + again) == 0
        with open(out / "written.csv", newline="", encoding="utf-8") as fh:
            kept = {(r["student"], r["question"]): (r["points"], r["comment"]) for r in csv.DictReader(fh)}
        assert kept[("lena", "3.1")] == ("1", "marked by hand")
    page = next((hostile["out"] / "feedback").glob("mark-03*"))
    assert page.stat().st_size < 2_000_000  # a bounded excerpt, not the whole answer three times


def test_task_10_is_judged_on_the_design_the_students_own_07_produces(hostile):
    grades = {s: {Path(r["file"]).name: r for r in found} for s, found in by_student(hostile["out"]).items()}
    amy, rex, bea = (grades[s]["10_pi_verification.ipynb"] for s in ("amy", "rex", "bea"))
    assert (amy["score"], grades["amy"]["07_pi_design.ipynb"]["score"]) == ("4", "4"), amy["reason"]
    assert rex["score"] == "0" and "the grader takes the notebook's" in rex["reason"]  # a borrowed design earns nothing
    assert float(grades["rex"]["07_pi_design.ipynb"]["score"]) < 4  # his own, slower design: judged as it is
    assert bea["score"] == "4" and "your 07 notebook is not in this hand-in" in bea["reason"]


def test_resume_grades_again_what_an_input_of_changed(tmp_path):
    subs, out = tmp_path / "class", tmp_path / "grades"
    for student in ("pete", "bea"):
        write(subs / student / "03_bode_analysis.ipynb", RIGHT_03, 3)
    (subs / "pete" / "flexlab-results.json").write_text("[" * 200_000 + "]" * 200_000)
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "20"]) == 0
    pages = {s: out / r["feedback"] for (s, _), r in rows(out).items()}
    made = {s: page.stat().st_mtime_ns for s, page in pages.items()}
    (subs / "pete" / "flexlab-results.json").write_text("{}")  # only the results file changed: pete's run again
    time.sleep(0.05)
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--resume", "--timeout", "20"]) == 0
    pete = next(r for (s, _), r in rows(out).items() if s == "pete")
    assert "nested too deep" not in pete["reason"] and pete["score"] == "2"
    assert pages["pete"].stat().st_mtime_ns > made["pete"] and pages["bea"].stat().st_mtime_ns == made["bea"]
