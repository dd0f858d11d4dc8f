"""Tests of flexlab.course.verdicts.scalars: a whole number by its value, at the pack's precision."""

import pytest

from answer_corpus import (assert_read_or_named)


@pytest.mark.parametrize("task, values, name, phrase, criterion, points", [
    (3, {"relative_degree_G": 1.9999999}, "relative_degree_G", "three significant figures", "", 1),
])
def test_shapes_students_write_are_read_or_named(task, values, name, phrase, criterion, points, capsys):
    """A computed relative degree (1.9999999) is the number at three figures."""
    assert_read_or_named(task, values, name, phrase, criterion, points)
