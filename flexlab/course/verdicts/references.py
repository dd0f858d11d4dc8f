"""What answers are compared with: computed from the model (no answer is written into the pack's files), and the
rig as it ships, which a graded measurement must not be of.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

from .verdict import wrong

__all__ = ["model_transfer_functions", "other_inertia", "inertia_text", "shipped_rig_message", "ripple_of",
           "ripple_text"]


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
    """Which ripple a virtual-rig measurement's metadata name, as :class:`flexlab.VirtualLab` takes it to measure
    it again.

    Parameters
    ----------
    metadata : dict

    Returns
    -------
    dict or None
        ``{"seed": s, "measurement": k}``; None if either is not a whole number in range.
    """
    from ...plant import RIPPLE_SEEDS

    ripple = {"seed": metadata.get("seed", 0), "measurement": metadata.get("measurement", 0)}
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in ripple.values()):
        return None
    return ripple if ripple["seed"] < RIPPLE_SEEDS else None


def ripple_text(metadata):
    """The seed and the measurement a measurement's metadata name, in words for a message ("seed 3, measurement 1";
    what is not a modest whole number quoted as the submission's own words)."""
    from ..text import quoted

    def shown(value):
        plain = isinstance(value, int) and not isinstance(value, bool) and abs(value) < 10**12
        return str(value) if plain else quoted(value, 30)

    measurement = metadata.get("measurement", 0)
    return f"seed {shown(metadata.get('seed', 0))}" + (f", measurement {shown(measurement)}" if measurement else "")
