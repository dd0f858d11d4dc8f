"""Tests of flexlab.course.records.grades: grades.csv with cells no spreadsheet runs, kept whole, and its journal."""

import csv

import pytest

from flexlab.course.text import printable
from flexlab.course.records.grades import (CSV_COLUMNS, Grade, read_csv, read_grades, read_journal, write_csv,
                                           write_journal)

CELLS = ["=x", "-2+3", " =cmd", "'=x", "''@y", "-2", "-1.5e-3", "+41", "@SUM(A1)", "\tx", "\rx", "'plain", "plain",
         "=HYPERLINK(\"http://evil\")", "+cmd|' /C calc'!A0", "", "a,b\n\"c\"", "3.5", "."]


@pytest.mark.parametrize("cell", CELLS)
def test_a_round_trip_keeps_every_cell_as_written(tmp_path, cell):
    write_csv([{"a": cell, "b": "x"}], tmp_path / "t.csv", ("a", "b"))
    columns, rows = read_csv(tmp_path / "t.csv")
    assert columns == ("a", "b") and rows == [{"a": cell, "b": "x"}]


def test_nothing_a_spreadsheet_would_run_reaches_the_file(tmp_path):
    write_csv([{"a": c} for c in CELLS], tmp_path / "t.csv", ("a",))
    with open(tmp_path / "t.csv", newline="", encoding="utf-8") as fh:
        written = [row[0] for row in csv.reader(fh)][1:]
    for original, cell in zip(CELLS, written):
        runs = cell[:1] in ("=", "+", "@", "\t", "\r") or (cell[:1] == "-" and cell not in ("-2", "-1.5e-3"))
        assert not runs, (original, cell)
    assert written[CELLS.index("-2")] == "-2"  # a number stays a number
    assert written[CELLS.index("=x")] == "'=x"  # OWASP: a leading apostrophe


def test_a_header_is_neutralised_and_read_back_as_written(tmp_path):
    """Headers hold an instructor's words too (an LMS export's column is named after the --assignment)."""
    columns = ("Student", "=Lab 3.7A", "@Lab: task 01", "-2")
    write_csv([dict(zip(columns, ("ann", "1", "2", "3")))], tmp_path / "t.csv", columns)
    with open(tmp_path / "t.csv", newline="", encoding="utf-8") as fh:
        header = next(csv.reader(fh))
    assert header == ["Student", "'=Lab 3.7A", "'@Lab: task 01", "-2"]
    back, rows = read_csv(tmp_path / "t.csv")
    assert back == columns and rows == [dict(zip(columns, ("ann", "1", "2", "3")))]


def test_names_that_are_not_utf8_are_written_with_escapes(tmp_path):
    name = b"caf\xe9".decode("utf-8", "surrogateescape")
    assert printable(name) == "caf\\xe9"
    grade = Grade(name, f"/subs/{name}/03_x.ipynb", 3, 1.0, 2.0, "ok", "fine")
    write_journal(tmp_path, [grade])
    write_csv([grade.row()], tmp_path / "grades.csv")
    assert read_journal(tmp_path)[grade.file].student == name  # the journal keeps it exactly
    [row] = read_grades(tmp_path)
    assert row["student"] == "caf\\xe9" and list(row) == list(CSV_COLUMNS)


def test_a_journal_line_cut_short_is_skipped(tmp_path):
    grade = Grade("ann", "/s/ann/03_x.ipynb", 3, 2.0, 2.0, "ok", "all right", counted=False)
    write_journal(tmp_path, [grade])
    with open(tmp_path / ".flexlab-journal.jsonl", "a") as fh:
        fh.write('{"row": {"student": "b')
    [back] = read_journal(tmp_path).values()
    assert back == grade and back.counted is False


def test_grades_without_the_columns_are_refused(tmp_path):
    (tmp_path / "grades.csv").write_text("student,file\nann,x\n")
    with pytest.raises(ValueError, match="does not have the columns"):
        read_grades(tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no grades.csv"):
        read_grades(tmp_path / "empty")
