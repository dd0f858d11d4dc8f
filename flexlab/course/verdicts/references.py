"""What answers are compared with: computed from the model (no answer is written into the pack's files), and the
rig as it ships, which a graded measurement must not be of.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

from .verdict import wrong

__all__ = ["model_transfer_functions", "other_inertia", "inertia_text", "shipped_rig_message", "ripple_of"]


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


def shipped_rig_message(name, context, made_on):
    """The verdict on a measurement made on the rig as it ships where another was graded on, else None.

    ``made_on(rig)`` says whether the measurement is that rig's.
    """
    from ...params import LabParams

    shipped = LabParams()
    if context.rig == shipped or not made_on(shipped):
        return None
    return wrong(f"{name} was measured on the virtual rig as it ships, not on the rig this notebook was graded on: "
                 "the grader runs every notebook on a rig of its own (a few per cent from the shipped constants), "
                 "so measure in the notebook itself rather than load a saved measurement.", "not this rig")


def ripple_of(metadata):
    """Which ripple a virtual-rig measurement's metadata name: ``{"seed": s, "measurement": k}``, or None if unreadable.

    What :class:`flexlab.VirtualLab` takes to measure it again.
    """
    ripple = {"seed": metadata.get("seed", 0), "measurement": metadata.get("measurement", 0)}
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in ripple.values()):
        return None
    return ripple
