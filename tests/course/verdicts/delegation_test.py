"""Tests of flexlab.course.verdicts.delegation: a derivation may not hand the work to the pack's model."""

from flexlab import (transfer_functions)
from flexlab.course.verdicts.answers import self_check
from answer_corpus import (derived, through_state_space, through_ss2tf, own_matrices_converted, own_matrices_sliced,
                           derived_as_state_space, derived_in_odd_forms, catches_the_refusal, raises_its_own_delegated)


def test_a_derivation_that_delegates_is_told_why(capsys):
    for function, called in ((transfer_functions, "flexlab's transfer_functions"),
                             (through_state_space, "flexlab's state_space"), (through_ss2tf, "flexlab's state_space"),
                             (own_matrices_converted, "control.ss of matrices"),
                             (own_matrices_sliced, "control.ss of matrices"),
                             (catches_the_refusal, "flexlab's transfer_functions")):
        [result] = self_check(1, shaft_transfer_functions=function)
        assert result.score == 0 and result.criterion == "delegates" and called in result.message, result.message
    [forged] = self_check(1, shaft_transfer_functions=raises_its_own_delegated)
    assert forged.score == 0 and forged.criterion == "raises" and "approved" in forged.message
    for own in (derived, derived_as_state_space, derived_in_odd_forms):  # their own polynomials, in any form
        [result] = self_check(1, shaft_transfer_functions=own)
        assert result.score == 4, (own.__name__, result.message)
    import sys

    assert sys.gettrace() is None  # the hook is gone again
