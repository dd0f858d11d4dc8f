"""The roster, the submission times and the late policy; and a graded class with all three, exported to the LMSs."""

import csv
import os


import pytest

from submissions import answer_cell, needs_sandbox, write

from flexlab.cli import main
from flexlab.course.records.lms import export_rows
from flexlab.course.records.roster import LatePolicy, Roster, RosterError, Student, parse_time, read_roster

DEADLINE = "2026-12-20T23:59:00+00:00"


def roster_file(path, rows):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["id", "name", "email", "section"])
        writer.writerows(rows)
    return path


def test_a_roster_matches_by_id_or_by_email(tmp_path):
    roster = read_roster(roster_file(tmp_path / "r.csv", [["s1", "Ann Lee", "ann@uni.example", "A"],
                                                          ["s2", "Ben Ode", "Ben@Uni.example", "B"]]))
    assert [s.id for s in roster] == ["s1", "s2"]
    assert roster.match("s1").name == "Ann Lee" and roster.match("ben@uni.example").id == "s2"
    assert roster.match("carl") is None


@pytest.mark.parametrize("rows, message", [
    ([["s1", "A", "a@x"], ["s1", "B", "b@x"]], "rows 2 and 3: the id 's1' twice"),
    ([["s1", "A", "a@x"], ["s2", "B", "A@x"]], "the email 'A@x' twice"),
    ([["", "A", "a@x"]], "row 2, column id: empty"),
])
def test_a_bad_roster_is_refused_naming_the_row(tmp_path, rows, message):
    with pytest.raises(RosterError, match=message.replace("(", r"\(")):
        read_roster(roster_file(tmp_path / "r.csv", rows))
    (tmp_path / "cols.csv").write_text("id,name\ns1,A\n")
    with pytest.raises(RosterError, match="the columns email are missing"):
        read_roster(tmp_path / "cols.csv")


def test_lateness_counts_days_started_and_is_capped():
    policy = LatePolicy(parse_time(DEADLINE), 0.1, 0.3)
    on_time = parse_time("2026-12-20T23:58:59+00:00")
    assert policy.lateness(on_time) == (0, 0.0)
    assert policy.lateness(parse_time("2026-12-21T00:00:00+00:00")) == (1, 0.1)  # a minute late: a day started
    assert policy.lateness(parse_time("2026-12-22T23:59:01+00:00")) == (3, 0.3)
    assert policy.lateness(parse_time("2027-01-20T00:00:00+00:00")) == (31, 0.3)  # the cap
    assert policy.lateness(parse_time("2026-12-21T00:59:00+01:00")) == (0, 0.0)  # the same instant in another zone
    with pytest.raises(RosterError, match="--deadline must be an ISO 8601 time"):
        parse_time("next friday")
    with pytest.raises(RosterError, match="--late-penalty must be a fraction"):
        LatePolicy(parse_time(DEADLINE), 1.5)


BOOK = [{"student": "s1", "total": "7.5", "max": "10", "auto": "5", "written": "2.5", "status": "ok", "late": "",
         "written_unmarked": "0", "task03_total": "7.5", "task03_max": "10"},
        {"student": "zed", "total": "9", "max": "10", "auto": "9", "written": "0", "status": "not on the roster",
         "late": "", "written_unmarked": "0", "task03_total": "9", "task03_max": "10"}]
ROSTER = Roster([Student("s1", "Ann Lee", "ann@uni.example"), Student("s2", "Ben Ode", "ben@uni.example")])


def test_the_canvas_layout():
    header, rows = export_rows("canvas", BOOK, ROSTER, [3], "Flexible shaft")
    assert header == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", "Flexible shaft"]
    assert list(rows[0].values()) == ["    Points Possible", "", "", "", "", "10"]
    assert list(rows[1].values()) == ["Ann Lee", "", "s1", "ann@uni.example", "", "7.5"]
    assert list(rows[2].values()) == ["Ben Ode", "", "s2", "ben@uni.example", "", "0"]  # rostered, nothing handed in
    assert len(rows) == 3  # zed, on no roster, has no line
    header, rows = export_rows("canvas", BOOK, ROSTER, [3], "Flexible shaft", columns="tasks")
    assert header[5:] == ["Flexible shaft: task 03"] and list(rows[1].values())[5] == "7.5"


def test_the_moodle_layout():
    header, rows = export_rows("moodle", BOOK, ROSTER, [3], "Flexible shaft")
    assert header == ["ID number", "Email address", "Flexible shaft", "Flexible shaft (Feedback)"]
    assert list(rows[0].values())[:3] == ["s1", "ann@uni.example", "7.5"]
    assert rows[0]["Flexible shaft (Feedback)"].startswith("7.5 of 10 points (automatic 5, written 2.5)")
    assert list(rows[1].values()) == ["s2", "ben@uni.example", "0", "nothing handed in"]
    assert [r["ID number"] for r in rows] == ["s1", "s2"]
    with pytest.raises(ValueError, match="--export must be one of canvas, moodle"):
        export_rows("blackboard", BOOK, ROSTER, [3])


@needs_sandbox
def test_a_class_with_a_roster_a_deadline_and_the_lms(tmp_path, capsys):
    subs = tmp_path / "download"
    right = ["relative_degree_G = 2\nrelative_degree_Gz = 4", answer_cell("The slope falls by 40 dB/decade.")]
    write(subs / "s1" / "03_bode_analysis.ipynb", right, 3)  # by id
    write(subs / "ben@uni.example" / "03_bode_analysis.ipynb", right, 3)  # by email
    write(subs / "=cmd" / "03_bode_analysis.ipynb", right, 3)  # on no roster
    roster = roster_file(tmp_path / "class.csv", [["s1", "Ann Lee", "ann@uni.example"],
                                                  ["s2", "Ben Ode", "ben@uni.example"],
                                                  ["s3", "Cem Ak", "cem@uni.example"]])
    times = tmp_path / "times.csv"
    times.write_text("student,file,time\ns1,03_bode_analysis.ipynb,2026-12-20T23:00:00+00:00\n"
                     "ben@uni.example,03_bode_analysis.ipynb,2026-12-22T10:00:00+00:00\n")
    out = tmp_path / "grades"
    base = ["grade", str(subs), "--out", str(out), "--roster", str(roster), "--no-progress"]
    with pytest.raises(SystemExit) as exit_info:
        main(base)
    assert exit_info.value.code == 2 and "matches no one on the roster" in capsys.readouterr().err
    os.rename(subs / "=cmd", tmp_path / "elsewhere")
    assert main(base + ["--deadline", DEADLINE, "--times", str(times), "--late-penalty", "0.1"]) == 0
    with open(out / "grades.csv", newline="", encoding="utf-8") as fh:
        rows = {r["student"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"s1", "s2"}
    assert rows["s1"]["late_days"] == "0" and rows["s1"]["submitted"].startswith("2026-12-20T23:00:00+00:00")
    assert rows["s2"]["late_days"] == "2" and rows["s2"]["penalty"] == "0.2"
    page = (out / rows["s2"]["feedback"]).read_text()
    assert "2 days late: 20 % of its points are taken" in page
    book = tmp_path / "book"
    with open(out / "written.csv", newline="", encoding="utf-8") as fh:
        marked = list(csv.DictReader(fh))
    for row in marked:  # full points for each answer given (the unanswered come pre-filled with 0)
        row["points"] = row["points"] or row["available"]
    with open(tmp_path / "marked.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(marked[0]))
        writer.writeheader()
        writer.writerows(marked)
    given = sum(float(r["points"]) for r in marked if r["student"] == "s1")
    assert main(["gradebook", str(out), "--written", str(tmp_path / "marked.csv"), "--out", str(book), "--roster",
                 str(roster), "--export", "canvas", "--assignment", "Flexible shaft"]) == 0
    assert "3 students" in capsys.readouterr().out
    with open(book / "gradebook.csv", newline="", encoding="utf-8") as fh:
        table = {r["student"]: r for r in csv.DictReader(fh)}
    assert list(table) == ["s1", "s2", "s3"]  # the roster's order; Cem handed in nothing
    assert float(table["s1"]["total"]) == 2 + given  # the automatic points of task 3, and the written ones
    assert float(table["s2"]["total"]) == pytest.approx(0.8 * (2 + given))  # two days late: 20 % taken
    assert float(table["s2"]["late_penalty"]) == pytest.approx(0.2 * (2 + given))
    assert table["s3"]["status"] == "missing" and table["s3"]["total"] == "0" and table["s3"]["name"] == "Cem Ak"
    with open(book / "canvas.csv", newline="", encoding="utf-8") as fh:
        lines = list(csv.reader(fh))
    assert lines[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", "Flexible shaft"]
    assert lines[1] == ["    Points Possible", "", "", "", "", table["s1"]["max"]]
    assert lines[2:] == [["Ann Lee", "", "s1", "ann@uni.example", "", table["s1"]["total"]],
                         ["Ben Ode", "", "s2", "ben@uni.example", "", table["s2"]["total"]],
                         ["Cem Ak", "", "s3", "cem@uni.example", "", "0"]]
    report = (book / "report.html").read_text()
    assert "Handed in nothing: Cem Ak" in report


def test_times_without_a_zone_are_the_courses_and_a_manifest_is_read_strictly(tmp_path):
    from datetime import timedelta

    from flexlab.course.records.roster import course_zone, read_times, submission_time

    zurich = course_zone("Europe/Zurich")
    assert parse_time("2026-12-20T23:59:00", zone=zurich).utcoffset() == timedelta(hours=1)
    assert parse_time("2026-12-20T23:59:00").utcoffset() == timedelta(0)  # the stated default: UTC, not the server's
    with pytest.raises(RosterError, match="--timezone must be a time zone"):
        course_zone("Mars/Olympus")
    (tmp_path / "times.csv").write_text("student,file,time\ns1,03_bode_analysis.ipynb,2026-12-21T10:00:00\n"
                                        "s1,03_bode_analysis.ipynb,2026-12-21T11:00:00\n")
    with pytest.raises(RosterError, match="rows 2 and 3: s1's 03_bode_analysis.ipynb twice"):
        read_times(tmp_path / "times.csv")
    (tmp_path / "times.csv").write_text("student,file,time\ns1,03_bode_analysis.ipynb,2026-12-21T10:00:00\n")
    times = read_times(tmp_path / "times.csv", zurich)
    assert times[("s1", "03_bode_analysis.ipynb")].utcoffset() == timedelta(hours=1)
    notebook = tmp_path / "s2" / "03_bode_analysis.ipynb"
    notebook.parent.mkdir()
    notebook.write_text("{}")  # its file time says nothing: a student missing from the manifest is named, not late
    assert submission_time(notebook, "s2", times) == (None, "not in the times manifest")
    assert LatePolicy(parse_time(DEADLINE), 0.1).lateness(None) == (0, 0.0)


def test_the_export_of_tasks_leaves_out_the_extension_and_the_tasks_worth_nothing():
    book = [dict(BOOK[0], task11_total="0", task11_max="0", task12_total="4", task12_max="6", extension="4",
                 extension_max="6")]
    header, rows = export_rows("canvas", book, ROSTER, [3, 11, 12], "Lab", columns="tasks")
    assert header[5:] == ["Lab: task 03"]
    header, rows = export_rows("canvas", book, ROSTER, [3, 11, 12], "Lab", columns="tasks", extension=True)
    assert header[5:] == ["Lab: task 03", "Lab: extension"] and list(rows[1].values())[-1] == "4"
    assert list(rows[0].values())[-1] == "6"  # its points possible
