"""A verdict, and the context an answer is judged in (with its verification budget).

:func:`right`, :func:`wrong` and :func:`unreadable` are the verdicts every judge starts from.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

from .policy import VERIFY_BUDGET

__all__ = ["Context", "OutOfTime", "BudgetedPlant", "Verdict", "right", "wrong", "unreadable"]


@dataclass(frozen=True)
class Context:
    """What an answer is judged against: the notebook's constants and the design specification.

    Attributes
    ----------
    params : ShaftParams
        The model constants the notebook runs with (its ``J``).
    spec : DesignSpec or None
        The task-7 specification (default: :class:`flexlab.DesignSpec`).
    budget : float
        Seconds the verification of one submission's answers may take (replays, re-measurements).
    deadline : float or None
        The ``time.thread_time()`` at which that budget runs out (set by :meth:`started`).
    design : (float, float) or None
        The student's task-7 design (Kp, Ki): task 10's recordings must be of it.
    allow_real_rig : bool
        Whether recordings of a real rig (any plant label but the simulator's and the virtual rig's)
        may earn points, when plausible (``flexlab grade --allow-real-rig``; off by default).
    rig : LabParams
        The virtual rig's constants the notebook ran on: the grader's variant for this student, or (default)
        the rig of this process (:func:`flexlab.params.default_rig`: in a notebook, the shipped one).
    """

    def started(self):
        """This context with its budget's clock started now.

        The clock is the judging thread's CPU time, so other submissions graded at the same time
        (``--jobs``) do not eat into this one's budget.
        """
        return replace(self, deadline=time.thread_time() + self.budget)

    def charge(self):
        """Raise :class:`OutOfTime` if the budget is spent (called before and during every replay)."""
        if self.deadline is not None and time.thread_time() > self.deadline:
            raise OutOfTime()

    params: object = None
    spec: object = None
    budget: float = VERIFY_BUDGET
    deadline: float = None
    design: tuple = None
    allow_real_rig: bool = False
    rig: object = None

    def __post_init__(self):
        from ...params import LabParams, ShaftParams, default_rig
        from ...pi import DesignSpec

        object.__setattr__(self, "rig", default_rig() if self.rig is None else self.rig)
        if not isinstance(self.rig, LabParams):
            raise TypeError(f"rig must be a LabParams, got {type(self.rig).__name__}")

        object.__setattr__(self, "params", ShaftParams() if self.params is None else self.params)
        object.__setattr__(self, "spec", DesignSpec() if self.spec is None else self.spec)
        if not isinstance(self.params, ShaftParams):
            raise TypeError(f"params must be a ShaftParams, got {type(self.params).__name__}")
        if not isinstance(self.spec, DesignSpec):
            raise TypeError(f"spec must be a DesignSpec, got {type(self.spec).__name__}")


class OutOfTime(Exception):
    """The submission's verification budget is spent."""


class BudgetedPlant:
    """A plant whose every batch run first checks the budget (the sweep's re-measurement runs through it)."""

    def __init__(self, plant, context):
        self._plant, self._context = plant, context

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def simulate(self, u, z):
        self._context.charge()
        return self._plant.simulate(u, z)


@dataclass(frozen=True)
class Verdict:
    """A judge's finding: right or not, the share of the points, what to tell the student, why."""

    correct: bool
    message: str
    share: float = None
    criterion: str = ""
    notes: tuple = field(default=())
    unverified: bool = False  # accepted without a replay (a real rig's recording, judged for plausibility)

    def __post_init__(self):
        if self.share is None:
            object.__setattr__(self, "share", 1.0 if self.correct else 0.0)


def right(message, share=1.0, notes=()):
    return Verdict(True, message, share, "", tuple(notes))


def wrong(message, criterion):
    return Verdict(False, message, 0.0, criterion)


def unreadable(name, data):
    """A verdict for a value with no form of its kind, or None if ``data`` has the form ``expected``."""
    if not isinstance(data, dict):
        return wrong(f"{name} could not be read.", "form")
    if data.get("type") == "error":
        said = str(data.get("message", "could not be read"))
        return wrong(f"{name} {said}" + ("" if said.endswith((".", "…")) else "."), "form")  # one stop
    return None
