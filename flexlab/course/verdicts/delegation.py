"""The formula question's guard: a student's G and Gz may not be the pack's model handed back.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["Delegated", "refusing_delegation"]


class Delegated(Exception):
    """A student's formula called one of the pack's model functions, converted a state-space model or built one."""


def _delegations():
    """Code object -> what it is, for the functions a student's own formula may not call."""
    import control
    import scipy.signal

    from ... import model

    # a state-space model turned into a transfer function skips the derivation; a transfer function turned
    # into a realisation (control.ss(G), tf2ss) does not, so those stay allowed
    named = {model.transfer_functions: "flexlab's transfer_functions", model.state_space: "flexlab's state_space",
             model.clean_transfer_function: "flexlab's clean_transfer_function",
             control.ss2tf: "control.ss2tf", scipy.signal.ss2tf: "scipy.signal.ss2tf",
             scipy.signal.ss2zpk: "scipy.signal.ss2zpk"}
    return {getattr(f, "__code__", None): label for f, label in named.items() if hasattr(f, "__code__")}


def _constructions():
    """Code object -> a check of the call's frame: what that call of control.tf, control.ss or StateSpace
    converts or builds that the formula question refuses, or None.

    ``control.tf`` of a state-space model (a conversion), and a state-space model built from matrices
    (``control.ss(A, B, C, D)``, ``StateSpace(A, B, C, D)``) by the student's own code: both are the model
    itself, not a derivation of G and Gz, whatever form the function then returns. python-control's
    internal constructions (``control.ss(G)`` of a transfer function builds its matrices) are not the student's.
    """
    import os

    import control

    package = os.path.dirname(control.__file__) + os.sep

    def tf_of(frame):
        args = frame.f_locals.get("args") or ()
        return "control.tf of a state-space model" if args and isinstance(args[0], control.StateSpace) else None

    def ss_of(frame):
        caller = frame.f_back
        if caller is not None and caller.f_code.co_filename.startswith(package):
            return None
        if len(frame.f_locals.get("args") or ()) >= 4:  # A, B, C, D: matrices, not one system to convert
            return "control.ss of matrices (the state-space model itself)"
        return None

    checks = {control.tf: tf_of, control.ss: ss_of, control.StateSpace.__init__: ss_of}
    return {f.__code__: check for f, check in checks.items() if hasattr(f, "__code__")}


@contextmanager
def refusing_delegation():
    """While a student's formula runs: the pack's model functions, ss-to-tf conversions and ss constructions refuse.

    The question asks for the student's own formula, so a function that calls ``transfer_functions``,
    ``state_space``, ``control.ss2tf`` or ``control.tf(state_space)``, or builds a state-space model from
    matrices, raises :class:`Delegated` (``control.ss`` of the student's own G is fine), the
    same in the self-check and in the grader's kernel (a trace hook sees every call, whatever name
    the student imported it under). The hook also notes the first such call, so a function that
    catches the exception (and Python, which stops tracing once a hook raises) changes nothing:
    the context yields that note (a dict; its ``"called"`` is what was called, or None).
    """
    import sys

    forbidden, constructions = _delegations(), _constructions()  # built once: the hook runs on every call
    seen = {"called": None}

    def tracer(frame, event, arg):
        if event == "call":
            label = forbidden.get(frame.f_code)
            if label is None and frame.f_code in constructions:
                label = constructions[frame.f_code](frame)
            if label:
                seen["called"] = seen["called"] or label
                raise Delegated(label)
        return None

    previous = sys.gettrace()
    sys.settrace(tracer)
    try:
        yield seen
    finally:
        sys.settrace(previous)
