"""A PI design (Kp with its companion Ki): judged by :func:`flexlab.check_design`, its one verdict everywhere.
"""

from __future__ import annotations

import math

from .scalars import read_number
from .verdict import Verdict, wrong

__all__ = ["judge_design"]


def judge_design(name, data, others, context):
    from ...pi import PI, check_design

    Kp, bad = read_number("Kp", data)
    if bad:
        return bad
    Ki, bad = read_number("Ki", others.get("Ki"))
    if bad:
        return bad if others.get("Ki") is not None else wrong(
            "Ki is not defined: Kp and Ki are judged together (check(7, Kp=Kp, Ki=Ki)).", "missing")
    try:
        design = PI(Kp, Ki)
    except (TypeError, ValueError) as exc:
        if Kp > 0 and Ki < 0:
            return wrong(f"Kp and Ki are not a valid PI: {exc}. A negative Ki is the tangent of more than 90°: the "
                          "phase the PI takes away at the crossover, 180° + ∠G(j wc) - pm, must lie between 0 and 90° "
                          "(check that every angle in it is in degrees, pm included).", "negative Ki")
        return wrong(f"Kp and Ki are not a valid PI: {exc}.", "invalid gains")
    report = check_design(design, context.params, context.spec)  # its grade is the one verdict everywhere
    criterion = {"full": "", "half": "no integral action" if Ki == 0 else "slow design"}.get(
        report.grade, next((c.name for c in report.criteria if not c.passed), "fails"))
    if report.grade != "full":
        named = _design_form(Kp, Ki, report, context)
        if named is not None:
            return Verdict(False, f"{report.verdict} {named[0]}", report.share, named[1])
    return Verdict(report.grade == "full", report.verdict, report.share, criterion)


def _design_form(Kp, Ki, report, context):
    """(what the student most likely wrote instead, criterion) for a design short of full points, or None.

    The pack's PI is ``Gr(s) = Kp (1 + Ki/s)``: Ki is the inverse of the integral time. Written as the integral
    time Ti, or as the parallel form's integral gain ``Kp Ki``, a full-points design loses its points; one
    designed for a phase margin given in radians has a margin of a degree or two.
    """
    from ...pi import PI, check_design

    achieved = report.margins.phase_margins
    if not report.passed and achieved.size and 0 < float(achieved.min()) <= math.pi:
        return (f"A phase margin of {float(achieved.min()):.2g}° looks like one meant in radians: phase margins "
                "(pm, DesignSpec, the design procedure) are in degrees.", "phase margin in radians")
    forms = []
    if Ki > 0:
        forms.append((1.0 / Ki, "Ki looks like the integral time Ti (in s): the pack's PI is Kp (1 + Ki/s), so "
                                "Ki = 1/Ti.", "Ti for Ki"))
        forms.append((Ki / Kp, "Ki looks like the integral gain of the parallel form Kp + Ki'/s: the pack's PI is "
                               "Kp (1 + Ki/s), so its Ki is Ki'/Kp.", "parallel form"))
    readings = []
    for other, message, criterion in forms:
        try:
            if check_design(PI(Kp, other), context.params, context.spec).grade == "full":
                readings.append((message, criterion))
        except (TypeError, ValueError):
            continue
    if len(readings) == 2:  # both make a full-points design of it: which one was meant, the numbers cannot tell
        return ("Ki looks like the integral time Ti (in s) or the integral gain Ki' of the parallel form Kp + Ki'/s: "
                "the pack's PI is Kp (1 + Ki/s), so Ki = 1/Ti, or Ki'/Kp.", "Ti or parallel form")
    return readings[0] if readings else None
