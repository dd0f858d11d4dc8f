"""Tests of flexlab.course.verdicts.references: what answers are compared with, computed from the model."""

from dataclasses import replace

import numpy as np
import pytest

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


@pytest.mark.parametrize("metadata, ripple", [
    ({}, {"seed": 0, "measurement": 0}), ({"seed": 3, "measurement": 2}, {"seed": 3, "measurement": 2}),
    ({"seed": True}, None), ({"seed": 1.0}, None), ({"measurement": -1}, None), ({"seed": 2**32}, None),
    ({"seed": 2**32 - 1}, {"seed": 2**32 - 1, "measurement": 0}), ({"measurement": "1"}, None),
])
def test_the_ripple_a_measurement_names_is_read_only_when_a_rig_can_make_it(metadata, ripple):
    from flexlab import VirtualLab
    from flexlab.course.verdicts.references import ripple_of

    assert ripple_of(metadata) == ripple
    if ripple is not None:
        VirtualLab(**ripple)  # the rig takes what is read
    else:
        with pytest.raises((ValueError, TypeError)):
            VirtualLab(seed=metadata.get("seed", 0), measurement=metadata.get("measurement", 0))


def test_the_ripple_is_said_plainly_and_a_submissions_words_quoted():
    from flexlab.course.verdicts.references import ripple_text

    assert ripple_text({"seed": 3}) == "seed 3" and ripple_text({"seed": 3, "measurement": 2}) == "seed 3, measurement 2"
    said = ripple_text({"seed": "\n" * 3 + "y" * 100, "measurement": 1.5})
    assert said.startswith('seed "\\n') and 'measurement "1.5"' in said and len(said) < 100
