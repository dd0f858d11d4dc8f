"""Tests of flexlab.course.verdicts.references: what answers are compared with, computed from the model."""

from dataclasses import replace

import numpy as np

from flexlab import J_INCREASED, J_NOMINAL, ShaftParams, transfer_functions
from flexlab.course.verdicts.references import inertia_text, model_transfer_functions, other_inertia


def test_the_other_inertia_is_the_one_a_student_most_likely_took_by_mistake():
    assert other_inertia(ShaftParams()).J == J_INCREASED
    assert other_inertia(ShaftParams(J=J_INCREASED)).J == J_NOMINAL
    assert other_inertia(ShaftParams(J=600e-6)).J == J_NOMINAL
    assert replace(other_inertia(ShaftParams()), J=J_NOMINAL) == ShaftParams()  # only J changes


def test_the_references_are_the_models_and_the_inertia_is_said_in_micro_units():
    G, Gz = model_transfer_functions(ShaftParams(J=J_INCREASED))
    want_G, want_Gz = transfer_functions(ShaftParams(J=J_INCREASED))
    assert np.allclose(G.den[0][0], want_G.den[0][0]) and np.allclose(Gz.num[0][0], want_Gz.num[0][0])
    assert inertia_text(402e-6) == "J = 402e-6 kg m²" and inertia_text(J_INCREASED) == "J = 804e-6 kg m²"
