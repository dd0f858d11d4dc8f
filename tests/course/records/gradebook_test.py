"""Tests of flexlab.course.records.gradebook: the grading sheet, the gradebook and the class report, with a graded class."""

import csv
from pathlib import Path

import nbformat
import pandas
import pytest

from flexlab.cli import main
from flexlab.course.records.gradebook import GradebookError, make_gradebook
from flexlab.course.authoring.release import release_notebook

NOTEBOOKS = Path(__file__).resolve().parents[3] / "notebooks"

ANSWERS = {  # student -> (relative degrees, written answers by question id)
    "ann": ((2, 4), {"3.1": "Antiresonance, then resonance.", "3.2": "Poles: 0.55, 50, a pair near 7.\nZeros: a pair "
                     "near 5, so relative degree 2.", "3.3": 'No zeros; "four" poles, relative degree 4, -80 dB/dec.'}),
    "ben": ((2, 3), {"3.1": "a notch, and a peak", "3.2": "two zeros, four poles"}),  # 3.3 left unanswered
    "cem": ((1, 4), {"3.1": "resonance, antiresonance (in that order, I think)", "3.2": "", "3.3": "4"}),
    "dia": ((2, 4), {"3.1": "Anti-resonance at ≈5 rad/s; resonance at ≈7 rad/s.", "3.2": "see above, twice:\n\n- one\n- two",
                     "3.3": "relative degree four"}),
}


def student_notebook(G, Gz, written):
    """A released notebook 03 with a student's work: their relative degrees and their written answers."""
    stub = 'raise NotImplementedError("your solution goes here")'
    nb = release_notebook(nbformat.read(NOTEBOOKS / "03_bode_analysis.ipynb", as_version=4))
    for cell in nb.cells:
        if cell.cell_type == "code" and stub in cell.source:
            if "relative_degree_Gz=" in cell.source:
                work = f"relative_degree_Gz = {Gz}"
            elif "relative_degree_G=" in cell.source:
                work = f"relative_degree_G = {G}"
            else:
                work = "w_notch, w_peak = 5.0, 7.0"
            cell.source = cell.source.replace(stub, work)
        question = cell.metadata.get("flexlab", {}).get("question")
        if written.get(question):
            cell.source = written[question]
    return nb


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    subs = tmp_path_factory.mktemp("class")
    for student, ((G, Gz), written) in ANSWERS.items():
        (subs / student).mkdir()
        nbformat.write(student_notebook(G, Gz, written), subs / student / "03_bode_analysis.ipynb")
    out = tmp_path_factory.mktemp("grades")
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "60"]) == 0
    return {"subs": subs, "out": out}


def sheet(out):
    return pandas.read_csv(out / "written.csv", keep_default_na=False, dtype=str)


def test_the_sheet_lists_every_answer_by_question_then_student(graded):
    frame = sheet(graded["out"])
    assert list(frame.columns) == ["student", "task", "question", "file", "prompt", "answer", "available", "rubric",
                                   "points", "comment"]
    assert list(zip(frame.question, frame.student)) == [(q, s) for q in ("3.1", "3.2", "3.3") for s in sorted(ANSWERS)]
    # multi-line answers, commas and quotes survive the round trip through a spreadsheet reader
    ann = frame[(frame.student == "ann") & (frame.question == "3.2")].iloc[0]
    assert ann.answer == ANSWERS["ann"][1]["3.2"]
    assert frame[(frame.student == "ann") & (frame.question == "3.3")].iloc[0].answer == ANSWERS["ann"][1]["3.3"]
    assert "relative degree?" in ann.prompt and ann.available == "3" and ann.rubric
    # unanswered questions are pre-filled with 0 and a note
    blank = frame[(frame.student == "ben") & (frame.question == "3.3")].iloc[0]
    assert (blank.points, blank.comment) == ("0", "not answered (pre-filled)")
    empty = frame[(frame.student == "cem") & (frame.question == "3.2")].iloc[0]
    assert empty.points == "0" and empty.answer == ""
    assert frame[(frame.student == "ann") & (frame.question == "3.1")].iloc[0].points == ""


def fill(out, target, rows=None, points=lambda row: 1.0):
    """What a teaching assistant does in a spreadsheet: read the sheet, enter points, save it."""
    frame = sheet(out)
    for index, row in frame.iterrows():
        if (rows is None or rows(row)) and row.points == "":
            frame.loc[index, "points"] = f"{points(row):g}"
            frame.loc[index, "comment"] = f"marked, {row.student}"
    frame.to_csv(target, index=False)
    return target


def book(out):
    with open(out / "gradebook.csv", newline="") as fh:
        return {r["student"]: r for r in csv.DictReader(fh)}


def test_a_filled_sheet_makes_the_gradebook_and_the_feedback(graded, tmp_path):
    filled = fill(graded["out"], tmp_path / "filled.csv", points=lambda row: 2.0 if row.question == "3.1" else 1.5)
    gradebook = make_gradebook(graded["out"], [filled], tmp_path / "book")
    assert not gradebook.partial
    rows = book(tmp_path / "book")
    # ann: both relative degrees right (2 automatic points), written 2 + 1.5 + 1.5
    assert (rows["ann"]["task03_auto"], rows["ann"]["task03_written"], rows["ann"]["total"]) == ("2", "5", "7")
    # ben: one degree right; 3.3 unanswered (0), 3.1 and 3.2 marked
    assert (rows["ben"]["task03_auto"], rows["ben"]["task03_written"]) == ("1", "3.5")
    assert rows["cem"]["max"] == "10" and rows["cem"]["written_unmarked"] == "0"
    page = next((tmp_path / "book" / "feedback").glob("ann-*.html")).read_text()
    assert "2 of 2 points" in page and "marked, ann" in page
    report = (tmp_path / "book" / "report.html").read_text()
    assert "data:image/png;base64," in report and "relative_degree_Gz" in report
    assert "the most frequent mistakes" in report.lower() and "wrong" in report  # cem's degree: criterion 'wrong'


def test_partial_sheets_of_two_assistants_are_merged(graded, tmp_path, capsys):
    first = fill(graded["out"], tmp_path / "ta1.csv", rows=lambda row: row.question == "3.1")
    second = fill(graded["out"], tmp_path / "ta2.csv", rows=lambda row: row.question == "3.2")
    assert main(["gradebook", str(graded["out"]), "--written", str(first), "--out", str(tmp_path / "a")]) == 0
    assert "partial" in capsys.readouterr().out
    assert book(tmp_path / "a")["ann"]["written_unmarked"] == "2"
    assert main(["gradebook", str(graded["out"]), "--written", str(first), str(second), "--out",
                 str(tmp_path / "b")]) == 0
    assert book(tmp_path / "b")["ann"]["written_unmarked"] == "1"  # 3.3 is nobody's yet


@pytest.mark.parametrize("edit, message", [
    (lambda f: f.assign(points=["many" if i == 2 else p for i, p in enumerate(f.points)]),
     "row 4, column points: 'many' is not a number"),
    (lambda f: f.assign(points=["-1" if i == 0 else p for i, p in enumerate(f.points)]), "row 2, column points: -1"),
    (lambda f: f.assign(points=["9" if i == 0 else p for i, p in enumerate(f.points)]), "outside 0 to 2"),
    (lambda f: f.assign(student=["zoe" if i == 1 else s for i, s in enumerate(f.student)]),
     "row 3, column student: 'zoe' is not a graded student"),
    (lambda f: f.assign(question=["3.9" if i == 1 else q for i, q in enumerate(f.question)]), "no written question '3.9'"),
    (lambda f: pandas.concat([f, f.iloc[[0]]]), "the same answer twice"),
    (lambda f: f.drop(columns=["points"]), "the columns points are missing"),
])
def test_bad_sheets_are_refused_naming_row_and_column(graded, tmp_path, capsys, edit, message):
    frame = sheet(graded["out"])
    edit(frame).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(GradebookError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make_gradebook(graded["out"], [tmp_path / "bad.csv"], tmp_path / "out")
    with pytest.raises(SystemExit) as exit_info:
        main(["gradebook", str(graded["out"]), "--written", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "o")])
    assert exit_info.value.code == 2 and "bad.csv" in capsys.readouterr().err


def test_every_mistake_of_a_sheet_is_named(graded, tmp_path):
    """Not only the first: every bad row and column, up to a limit (issue 19.9)."""
    frame = sheet(graded["out"])
    frame = frame.assign(points=["many" if i == 0 else "99" if i == 1 else p for i, p in enumerate(frame.points)],
                         student=["zoe" if i == 2 else s for i, s in enumerate(frame.student)])
    frame.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(GradebookError) as info:
        make_gradebook(graded["out"], [tmp_path / "bad.csv"], tmp_path / "out")
    message = str(info.value)
    assert "row 2, column points: 'many' is not a number" in message
    assert "row 3, column points: 99 is outside" in message
    assert "row 4, column student: 'zoe' is not a graded student" in message
    assert "(3 mistakes in the grading sheets)" in message


def test_written_answers_are_rendered_and_escaped(graded):
    from flexlab.course.records.feedback import render_markdown

    page = render_markdown("*slow*: $\\omega_c < \\omega_{ar}$ <img src=x onerror=alert(1)> ![t](http://x/p.png)")
    assert "<em>slow</em>" in page and "&lt;img src=x" in page and "<img" not in page and "[image: t]" in page
    assert "\\(\\omega_c &lt; \\omega_{ar}\\)" in page  # math as its source


def test_two_sheets_that_disagree_are_refused(graded, tmp_path):
    one = fill(graded["out"], tmp_path / "one.csv", points=lambda row: 1.0)
    two = fill(graded["out"], tmp_path / "two.csv", points=lambda row: 2.0)
    with pytest.raises(GradebookError, match="differently"):
        make_gradebook(graded["out"], [one, two], tmp_path / "out")


def test_grading_again_keeps_the_marks_entered(graded, tmp_path):
    out = graded["out"]
    filled = fill(out, out / "written.csv", rows=lambda row: row.student == "dia", points=lambda row: 1.0)
    assert main(["grade", str(graded["subs"]), "--out", str(out), "--no-progress", "--timeout", "60"]) == 0
    frame = sheet(out)
    dia = frame[frame.student == "dia"]
    assert list(dia.points) == ["1", "1", "1"] and list(dia.comment) == ["marked, dia"] * 3
    assert filled.exists()


def test_merged_shards_give_the_same_gradebook(graded, tmp_path):
    for k in (1, 2):
        assert main(["grade", str(graded["subs"]), "--out", str(tmp_path / f"s{k}"), "--shard", f"{k}/2",
                     "--no-progress", "--timeout", "60"]) == 0
    assert main(["grade", "--merge", str(tmp_path / "s1"), str(tmp_path / "s2"), "--out", str(tmp_path / "m")]) == 0
    assert sheet(tmp_path / "m")[["student", "question", "answer"]].equals(sheet(graded["out"])[["student", "question",
                                                                                                 "answer"]])
    filled = fill(tmp_path / "m", tmp_path / "f.csv")
    make_gradebook(tmp_path / "m", [filled], tmp_path / "bm")
    make_gradebook(graded["out"], [filled], tmp_path / "bu")
    assert (tmp_path / "bm" / "gradebook.csv").read_text() == (tmp_path / "bu" / "gradebook.csv").read_text()


def test_answers_accepted_without_a_replay_are_listed(tmp_path):
    """A real rig's recording earns points only when allowed, and the gradebook and report say so (issue 19.3)."""
    from flexlab.course.records.gradebook import make_gradebook
    from flexlab.course.records.grades import Grade, write_csv, write_journal

    result = {"name": "measured", "points": 2, "score": 2.0, "correct": True, "message": "ok", "criterion": "",
              "notes": [], "unverified": True}
    grades = [Grade("ann", "/s/ann/09_rig_step_responses.ipynb", 9, 2.0, 4.0, "ok", "fine", "", [result]),
              Grade("ben", "/s/ben/09_rig_step_responses.ipynb", 9, 2.0, 4.0, "ok", "fine", "",
                    [{**result, "unverified": False}])]
    folder = tmp_path / "grades"
    folder.mkdir()
    write_journal(folder, grades)
    write_csv([g.row() for g in grades], folder / "grades.csv")
    book = make_gradebook(folder, out_dir=tmp_path / "book")
    rows = {r["student"]: r for r in book.rows}
    assert rows["ann"]["not_verified"] == "task09:measured" and rows["ben"]["not_verified"] == ""
    report = (tmp_path / "book" / "report.html").read_text()
    assert "Answers accepted without a replay" in report and "<td>ann</td><td>task 9</td><td>measured</td>" in report


def test_the_extensions_points_are_reported_apart(tmp_path):
    """Task 12 (beyond the manual) has columns of its own and stays out of the course's total and maximum."""
    from flexlab.course.records.gradebook import make_gradebook
    from flexlab.course.records.grades import Grade, write_csv, write_journal

    grades = [Grade("ann", "/s/ann/09_rig_step_responses.ipynb", 9, 3.0, 4.0, "ok", "fine", ""),
              Grade("ann", "/s/ann/12_model_identification.ipynb", 12, 5.0, 6.0, "ok", "fine", ""),
              Grade("ben", "/s/ben/09_rig_step_responses.ipynb", 9, 4.0, 4.0, "ok", "fine", "")]
    folder = tmp_path / "grades"
    folder.mkdir()
    write_journal(folder, grades)
    write_csv([g.row() for g in grades], folder / "grades.csv")
    rows = {r["student"]: r for r in make_gradebook(folder, out_dir=tmp_path / "book").rows}
    assert (rows["ann"]["total"], rows["ann"]["max"], rows["ann"]["extension"], rows["ann"]["extension_max"]) == \
        ("3", "4", "5", "6")
    assert (rows["ben"]["total"], rows["ben"]["extension"]) == ("4", "0")
    assert rows["ann"]["task12_total"] == "5"


def test_refused_files_are_flagged_on_their_students_row_and_nothing_gradable_is_said(tmp_path):
    """A file refused before it ran (a link, a name without a task number, an unreadable notebook) shows on its
    student's row; a student whose every file was refused is not 'ok' but 'nothing gradable'."""
    from flexlab.course.records.gradebook import make_gradebook
    from flexlab.course.records.grades import Grade, write_csv, write_journal

    grades = [Grade("ann", "/s/ann/03_bode_analysis.ipynb", 3, 2.0, 2.0, "ok", "fine", ""),
              Grade("ann", "/s/ann/mine.ipynb", None, 0.0, 0.0, "invalid", "the file name does not start with a task"),
              Grade("ann", "/s/ann/01_transfer_functions.ipynb", 1, 0.0, 0.0, "invalid", "symbolic link: not read"),
              Grade("ben", "/s/ben/03_bode_analysis.ipynb", 3, 0.0, 0.0, "invalid", "not a notebook"),
              Grade("ben", "/s/ben/x.ipynb", None, 0.0, 0.0, "invalid", "the file name does not start with a task")]
    folder = tmp_path / "grades"
    folder.mkdir()
    write_journal(folder, grades)
    write_csv([g.row() for g in grades], folder / "grades.csv")
    rows = {r["student"]: r for r in make_gradebook(folder, out_dir=tmp_path / "book").rows}
    assert set(rows["ann"]["runs_flagged"].split(" ")) >= {"invalid", "mine.ipynb", "01:invalid"}
    assert (rows["ann"]["status"], rows["ann"]["total"]) == ("ok", "2")
    assert rows["ben"]["status"] == "nothing gradable" and "invalid x.ipynb" in rows["ben"]["runs_flagged"]


def test_a_mark_once_entered_is_never_lost_and_an_unreadable_sheet_is_never_replaced(tmp_path):
    from flexlab.course.records.gradebook import MARKS_JOURNAL, write_sheet
    from flexlab.course.records.grades import Grade

    long_answer = "The notch comes first. " * 9_000  # 207 000 characters: above the csv module's field limit
    written = [{"question": "3.1", "text": long_answer, "answered": True, "points": 2.0, "prompt": "3.1?",
                "rubric": "r"},
               {"question": "3.2", "text": "poles and zeros", "answered": True, "points": 3.0, "prompt": "3.2?",
                "rubric": "r"}]
    grades = [Grade("ann", "subs/ann/03_bode_analysis.ipynb", 3, 2.0, 2.0, "ok", "", written=written)]
    sheet = tmp_path / "written.csv"
    write_sheet(grades, sheet)
    frame = pandas.read_csv(sheet, keep_default_na=False, dtype=str)
    assert len(frame.answer[0]) < 21_000 and "[excerpt: the first 20,000 of 207,000 characters" in frame.answer[0]
    frame.loc[:, "points"] = ["1.5", "3"]
    frame.loc[:, "comment"] = ["good", "right"]
    frame.to_csv(sheet, index=False)
    make_gradebook_known = {("ann", "3", q, "03_bode_analysis.ipynb"): p for q, p in (("3.1", 2.0), ("3.2", 3.0))}
    from flexlab.course.records.gradebook import read_sheets

    assert read_sheets([sheet], make_gradebook_known)[("ann", "3", "3.1", "03_bode_analysis.ipynb")].points == 1.5
    write_sheet(grades, sheet)  # grading again keeps the marks
    assert list(pandas.read_csv(sheet, keep_default_na=False, dtype=str).points) == ["1.5", "3"]
    sheet.unlink()  # the sheet lost: the marks journal brings every mark back
    write_sheet(grades, sheet)
    assert list(pandas.read_csv(sheet, keep_default_na=False, dtype=str).comment) == ["good", "right"]
    assert (tmp_path / MARKS_JOURNAL).is_file()
    broken = b"\xff\xfe not a sheet"
    sheet.write_bytes(broken)
    with pytest.raises(GradebookError, match="cannot be read .* it is not replaced"):
        write_sheet(grades, sheet)
    assert sheet.read_bytes() == broken


def test_one_task_never_counts_more_than_its_maximum(graded, tmp_path):
    import json

    from flexlab.course.records.grades import JOURNAL

    out = tmp_path / "twice"
    import shutil

    shutil.copytree(graded["out"], out)
    lines = (out / JOURNAL).read_text().splitlines()
    ann = json.loads(next(line for line in lines if '"ann"' in line))
    ann["row"]["file"] = ann["row"]["file"].replace("03_bode", "copy/03_bode")  # a second notebook, both counted
    (out / JOURNAL).write_text("\n".join(lines + [json.dumps(ann)]) + "\n")
    with open(out / "grades.csv", "a", newline="") as fh:
        csv.DictWriter(fh, fieldnames=list(ann["row"])).writerow(ann["row"])
    make_gradebook(out, [], tmp_path / "book")
    row = book(tmp_path / "book")["ann"]
    assert float(row["task03_auto"]) <= 2 and "03:2 files" in row["runs_flagged"]
