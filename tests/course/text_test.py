"""Tests of flexlab.course.text: one printable text per name, quoted words, CSV cells no spreadsheet runs."""

import pytest

from flexlab.course.text import neutralise, printable, quoted, restore, visible

FORMULAS = ["=x", "-2+3", "+41", "@SUM(A1)", "\tx", "\rx", "=HYPERLINK(\"http://evil\")", "+cmd|' /C calc'!A0"]
PLAIN = ["-2", "-1.5e-3", "3.5", ".", "-", "", "plain", " =cmd", "'plain"]


@pytest.mark.parametrize("cell", FORMULAS)
def test_a_formula_gets_one_apostrophe(cell):
    assert neutralise(cell) == "'" + cell


@pytest.mark.parametrize("cell", PLAIN)
def test_numbers_and_text_stay_as_they_are(cell):
    assert neutralise(cell) == cell  # a number stays a number, a lone "-" (no date) stays "-"


def test_restore_undoes_exactly_the_apostrophe():
    assert restore("'=x") == "=x" and restore("'plain") == "'plain" and restore("''=x") == "'=x"
    assert all(restore(neutralise(c)) == c for c in FORMULAS + PLAIN + ["'=x", "''@y"])


def test_no_two_names_print_alike():
    typed, byte = "w\\xff", b"w\xff".decode("utf-8", "surrogateescape")
    assert printable(typed) != printable(byte)
    assert printable(byte).encode("utf-8") == b"w\\xff" and printable(typed) == "w\\\\xff"
    assert printable("plain é") == "plain é"


def test_quoted_words_are_escaped_and_cut():
    assert quoted('say "hi"\nnow') == "\"say 'hi'\\nnow\""
    long = quoted("x" * 300, limit=10)
    assert long == '"' + "x" * 10 + '..."'
    assert quoted("\x1b[2J") == '"\\x1b[2J"'  # a terminal's escape is shown, not run


def test_what_does_not_show_is_made_visible():
    assert visible("ann\u200b") == "ann\\u200b" and visible("Ane\u0301") == "Ane\\u0301"
    assert visible("ann\u00a0b") == "ann\\u00a0b" and visible("plain é") == "plain é"
    assert visible("ann") != visible("ann\u200b")
