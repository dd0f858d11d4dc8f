"""What answers are compared with, computed from the model (no answer is written into the pack's files).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

__all__ = ["model_transfer_functions", "other_inertia", "inertia_text"]


@lru_cache(maxsize=64)
def model_transfer_functions(params):
    from ...model import transfer_functions

    return transfer_functions(params)


def other_inertia(params):
    """The inertia a student most likely used by mistake: the task-6 one, or the nominal one."""
    from ...params import J_INCREASED, J_NOMINAL

    return replace(params, J=J_INCREASED if math.isclose(params.J, J_NOMINAL) else J_NOMINAL)


def inertia_text(J):
    return f"J = {J * 1e6:.0f}e-6 kg m²"
