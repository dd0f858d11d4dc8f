"""Tests of flexlab.course.verdicts.roots: unordered sets at three significant figures per part."""

import control
import numpy as np
import pytest

from answer_corpus import (SYS, EIGENVALUES, ZEROS_G, significant, grader_path_plain, assert_own_hint,
                           assert_read_or_named)


def test_roots_hints():
    messages = {r.answer.name: r.message for r in grader_path_plain(4, {
        "eigenvalues_A": -EIGENVALUES, "zeros_G": ZEROS_G * 2 * np.pi, "zeros_Gz": [1.0]})}
    assert "opposite sign" in messages["eigenvalues_A"] and "2π" in messages["zeros_G"]
    near = grader_path_plain(4, {"eigenvalues_A": significant(EIGENVALUES, 2)})[0]
    assert "three significant figures" in near.message


def test_three_significant_figures_is_the_edge_for_roots():
    # one unit in the third significant figure per part is accepted, two are not
    assert grader_path_plain(4, {"zeros_G": ZEROS_G + (0.01 + 0.0001j) * np.array([1, 1])})[1].correct is False
    nudged = np.array([complex(z.real + 0.00009, z.imag + 0.009) for z in ZEROS_G])
    assert grader_path_plain(4, {"zeros_G": nudged})[1].correct


@pytest.mark.parametrize("task, values, name, phrase, criterion", [
    (4, {"zeros_Gz": None}, "zeros_Gz", "is None", "form"),
    (4, {"zeros_G": ZEROS_G.imag * 1j}, "zeros_G", "the damping", "damping dropped"),
    (4, {"eigenvalues_A": [str(e) for e in EIGENVALUES]}, "eigenvalues_A", "not text", "form"),
    (4, {"zeros_G": ["-0.02488+4.98748j", "-0.02488-4.98748j"]}, "zeros_G", "not text", "form"),
    # task 6 answered at the manual's inertia (the notebook's J changed back): named the task's J, never "this
    # notebook's", which is exactly the J these poles are of
    (6, {"poles_G": control.poles(control.tf(SYS[0, 0]))}, "poles_G",
     "holds the values for J = 402e-6 kg m²; it is judged for J = 804e-6 kg m².",
     "J"),
])
def test_each_mistake_gets_its_own_hint(task, values, name, phrase, criterion, capsys):
    """Roots: the mistake named, the same in the self-check and the grader, never a distance."""
    assert_own_hint(task, values, name, phrase, criterion)


@pytest.mark.parametrize("task, values, name, phrase, criterion, points", [
    (4, {"eigenvalues_A": EIGENVALUES[EIGENVALUES.imag >= 0]}, "eigenvalues_A", "conjugate pairs",
     "pair listed once", 0),
    (4, {"eigenvalues_A": np.column_stack([EIGENVALUES.real, EIGENVALUES.imag]).ravel()}, "eigenvalues_A",
     "read as 4 (re, im) pairs one after another", "pairs flattened", 0),
    (4, {"eigenvalues_A": np.column_stack([EIGENVALUES.real, EIGENVALUES.imag])}, "eigenvalues_A",
     "read as 4 (re, im) pairs", "", 2),
    (4, {"zeros_G": control.tf(SYS[0, 0]).zeros()}, "zeros_G", "round-off", "round-off", 0),
    (4, {"zeros_Gz": control.tf(SYS[0, 1]).zeros()}, "zeros_Gz", "sys[0, 1].zeros()", "round-off", 0),
    # the sizes said as they are (1.5e6: "1e+06 or more", never the "2e+06 or more" rounding once made of it)
    (4, {"zeros_Gz": control.tf(SYS[0, 1]).zeros()}, "zeros_Gz", "3 values of size 1e+06 or more", "round-off", 0),
])
def test_shapes_students_write_are_read_or_named(task, values, name, phrase, criterion, points, capsys):
    """A pair listed once, (re, im) tables, round-off of a conversion."""
    assert_read_or_named(task, values, name, phrase, criterion, points)
