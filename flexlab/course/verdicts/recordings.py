"""Recordings of the kit's profiles (``recording``): their form, and a judge that verifies them by replay.

The profile is recognised from the recorded inputs and the plant the recording claims is verified by
replaying its inputs on that plant (the simulator and the virtual rig are deterministic); a closed-loop
recording is also replayed through the digital PI it names.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..text import quoted
from .encoding import describe, error, jsonable_metadata, pack_array, unpack_array
from .policy import REAL_RIG_TOLERANCE, RECORDING_SAMPLES, same_figures
from .references import inertia_text, ripple_of, ripple_text, shipped_rig_message
from .verdict import Verdict, right, unreadable, wrong

__all__ = ["encode_recording", "decode_recording", "judge_recording", "longest_profile"]


# ---------------------------------------------------------------------------- form

def encode_recording(value):
    from ...recording import COLUMNS, Recording

    if not isinstance(value, Recording):
        return error(f"must be a Recording (what run_open_loop, run_closed_loop and record_profile return), "
                     f"got {describe(value)}")
    return {"type": "recording", "metadata": jsonable_metadata(value.metadata),
            "columns": {c: pack_array(getattr(value, c)) for c in COLUMNS}}


# ---------------------------------------------------------------------------- judge

#: The defining input of each profile (the one whose first change gives the hold time).
_PROFILE_INPUTS = {"input_steps": ("u", "z", "u"), "disturbance_steps": ("u", "z", "z"),
                   "reference_steps": ("r", "z", "r"), "closed_loop_disturbance": ("r", "z", "z")}
_DEFAULT_HOLD = {"input_steps": 8.0, "disturbance_steps": 8.0, "reference_steps": 4.0, "closed_loop_disturbance": 3.0}


def longest_profile():
    from ...profiles import PROFILES, profile

    return max(len(profile(name)[0]) for name in PROFILES)


def _recognise_profile(columns, Ts):
    """(profile name, hold time) of the recorded inputs, or (None, None)."""
    from ...profiles import profile

    for name, (first, second, defining) in _PROFILE_INPUTS.items():
        signal = columns[defining]
        if not np.all(np.isfinite(signal)):
            continue
        changes = np.flatnonzero(np.diff(signal) != 0)
        if changes.size == 0:
            continue
        hold = (changes[0] + 1) * Ts
        try:
            a, b = profile(name, Ts=Ts, hold=hold)
        except ValueError:
            continue
        if a.size == columns[first].size and np.array_equal(a, columns[first]) and np.array_equal(b, columns[second]):
            return name, hold
    return None, None


def _replay(kind, columns, metadata, context, params=None, rig=None):
    """The speeds the named plant gives for the recorded inputs (open loop), or None.

    ``params``: the simulator's constants, ``rig`` the virtual rig's, if not the context's.
    """
    from ...experiment import run_open_loop
    from ...plant import LinearPlant, VirtualLab

    context.charge()
    if kind == "simulator":
        plant = LinearPlant(context.params if params is None else params)
    else:
        ripple = ripple_of(metadata)
        if ripple is None:
            return None
        plant = VirtualLab(context.rig if rig is None else rig, **ripple)
    try:
        return run_open_loop(plant, columns["u"], columns["z"]).y
    except ValueError:
        return None


def _same(a, b):
    return a is not None and np.allclose(a, b, rtol=0, atol=1e-9 * max(1.0, float(np.abs(b).max())))


def _pi_commands(columns, metadata, context):
    """The digital PI's commands for the recorded r and y, with the gains the recording names, or None."""
    from ...pi import DiscretePI

    context.charge()
    try:
        controller = DiscretePI(metadata["Kp"], metadata["Ki"], metadata.get("Ts", 1e-3),
                                metadata.get("u_max", 18.0), metadata.get("anti_windup", True))
    except (KeyError, TypeError, ValueError):
        return None
    step, commands = controller.step, []
    r, y = columns["r"].tolist(), columns["y"].tolist()
    for start in range(0, len(r), 20_000):  # stoppable at the budget, however long the recording
        context.charge()
        commands += [step(a, b) for a, b in zip(r[start:start + 20_000], y[start:start + 20_000])]
    return np.array(commands)


#: The integrator updates of discretisations other than Tustin's, as students write them: I += Ki Ts times
#: the previous error (forward Euler) or the present one (backward Euler).
_EULER_RULES = {"forward-Euler": lambda e, e_previous: e_previous, "backward-Euler": lambda e, e_previous: e}


def _other_discretisation(columns, metadata, context):
    """The name of the Euler rule whose PI gives the recorded commands (with or without the clamp), or ""."""
    try:
        Kp, Ki = float(metadata["Kp"]), float(metadata["Ki"])
        Ts, u_max = float(metadata.get("Ts", 1e-3)), float(metadata.get("u_max", 18.0))
    except (KeyError, TypeError, ValueError):
        return ""
    r, y, recorded = columns["r"].tolist(), columns["y"].tolist(), columns["u"]
    for rule, error_of in _EULER_RULES.items():
        for anti_windup in (True, False):
            context.charge()
            integral, e_previous, commands = 0.0, 0.0, []
            for a, b in zip(r, y):
                e = a - b
                candidate = integral + Ki * Ts * error_of(e, e_previous)
                u = Kp * (e + candidate)
                if abs(u) > u_max:
                    if anti_windup and e * u > 0:
                        candidate = integral
                    u = math.copysign(u_max, u)
                integral, e_previous = candidate, e
                commands.append(u)
            if _same(np.array(commands), recorded):
                return rule
    return ""


def decode_recording(name, data):
    from ...recording import COLUMNS

    bad = unreadable(name, data)
    if bad:
        return None, None, bad
    if data.get("type") != "recording" or not isinstance(data.get("columns"), dict):
        return None, None, wrong(f"{name} must be a Recording.", "form")
    try:  # each column's declared length is checked before a byte of it is decompressed
        columns = {c: unpack_array(data["columns"][c], limit=RECORDING_SAMPLES) for c in COLUMNS}
    except (KeyError, ValueError) as exc:
        return None, None, wrong(f"{name} could not be read ({exc}; the profiles at their default hold need at most "
                                  f"{longest_profile()} samples).", "form")
    sizes = {c: v.size for c, v in columns.items()}
    if len(set(sizes.values())) != 1 or sizes["t"] < 2:
        return None, None, wrong(f"{name} has columns of different lengths or fewer than two samples.", "form")
    if not all(np.all(np.isfinite(columns[c])) for c in ("t", "u", "z", "y")):
        return None, None, wrong(f"{name} holds NaN or inf.", "NaN")
    metadata = data.get("metadata") if isinstance(data.get("metadata"), dict) else {}
    return columns, metadata, None


def judge_recording(name, data, context, profile, plant, closed):
    columns, metadata, bad = decode_recording(name, data)
    if bad:
        return bad
    Ts = float(columns["t"][1] - columns["t"][0])
    if not math.isclose(Ts, 1e-3, rel_tol=1e-6):
        return wrong(f"{name} is sampled at {Ts * 1e3:g} ms; the plants run at 1 ms.", "form")
    recorded_closed = not np.all(np.isnan(columns["r"]))
    if recorded_closed != closed:
        return wrong(f"{name} is a{' closed' if recorded_closed else 'n open'}-loop recording; the task asks for "
                      f"a{' closed' if closed else 'n open'}-loop one.", "loop")
    found, hold = _recognise_profile(columns, Ts)
    if found is None:
        return wrong(f"{name} does not hold the inputs of the {profile} profile (its levels in order, each held "
                      "equally long, to the end).", "profile")
    if found != profile:
        return wrong(f"{name} is a recording of the {found} profile; the task asks for {profile}.", "profile")
    if hold < 0.5 * _DEFAULT_HOLD[profile] - 1e-9:
        return wrong(f"{name} holds each level for {hold:g} s: too short for the responses to settle (at least "
                      f"{0.5 * _DEFAULT_HOLD[profile]:g} s).", "hold")
    claimed = metadata.get("plant")
    y = columns["y"]
    simulated = _replay("simulator", columns, metadata, context)
    notes = []
    if plant == "simulator":
        if not _same(simulated, y):
            if _same(_replay("virtual rig", columns, metadata, context), y):
                return wrong(f"{name} was recorded on the virtual rig; the task asks for the simulator.", "plant")
            J = metadata.get("J")
            if isinstance(J, float) and J > 0 and not math.isclose(J, context.params.J) and _same(
                    _replay("simulator", columns, metadata, context, replace(context.params, J=J)), y):
                return wrong(f"{name} was simulated with {inertia_text(J)}; it is judged for "
                              f"{inertia_text(context.params.J)}.", "J")
            return wrong(f"{name} is not the simulator's response to its own inputs: replayed on the simulator, the "
                          "speeds differ.", "not genuine")
    else:
        if _same(simulated, y):
            return wrong(f"{name} holds the simulator's speeds (whatever its metadata says); the task asks for the "
                          "rig.", "relabelled")
        if claimed == "virtual rig":  # the label exactly: "virtual rig " is another plant's
            if not _same(_replay("virtual rig", columns, metadata, context), y):
                shipped = shipped_rig_message(name, context, lambda rig: _same(
                    _replay("virtual rig", columns, metadata, context, rig=rig), y))
                return shipped or wrong(f"{name} is not the virtual rig's response to its own inputs (replayed "
                                        f"with {ripple_text(metadata)}, the speeds differ).", "not genuine")
        elif claimed == "simulator":
            return wrong(f"{name} says it was made on the simulator; the task asks for the rig.", "plant")
        else:
            real = _judge_real_rig(name, claimed, simulated, y, context)
            if real is not None:
                return real
            notes.append(f"{name} was recorded on {quoted(claimed, 60)}, which the grader cannot replay: it was "
                         f"accepted as plausible (within {100 * REAL_RIG_TOLERANCE:g} % of the model's prediction for its inputs), "
                         "not verified by replay.")
    unverified = bool(notes)
    if closed:
        commands = _pi_commands(columns, metadata, context)
        if commands is None:
            return wrong(f"{name} does not say which PI ran (its metadata has no Kp and Ki): run it with "
                          "run_closed_loop and the digital PI.", "controller")
        if not _same(commands, columns["u"]):
            rule = _other_discretisation(columns, metadata, context)
            if rule:
                return wrong(f"{name}'s voltages are the commands of a {rule} PI (Kp = {metadata['Kp']:g}, "
                              f"Ki = {metadata['Ki']:g}); the task runs the Tustin (trapezoidal) PI the control unit "
                              "runs: controller.discrete(), or DiscretePI.", "not Tustin")
            return wrong(f"{name}'s voltages are not the commands of the digital PI (Kp = {metadata['Kp']:g}, "
                          f"Ki = {metadata['Ki']:g}) for its reference and speeds.", "not genuine")
        if plant != "simulator":
            verdict = _judge_design_on_rig(name, columns, metadata, context, profile)
            if verdict is not None:
                return replace(verdict, notes=tuple(notes) + verdict.notes, unverified=unverified)
    where = "the simulator" if plant == "simulator" else ("the virtual rig" if claimed == "virtual rig" else
                                                           quoted(claimed, 60))
    return replace(right(f"{name} is a recording of the {profile} profile on {where}"
                          + (", with your design and the digital PI" if closed else "") + ".", notes=notes),
                   unverified=unverified)


def _judge_real_rig(name, claimed, predicted, y, context):
    """None if a real rig's recording may count (allowed, and plausible); else the verdict that says why not."""
    if not context.allow_real_rig:
        return wrong(f"{name} says it was recorded on {quoted(claimed, 60)}, which the grader cannot replay; a "
                      "real rig's recordings count only where the instructor allows them for the class (flexlab grade "
                      "--allow-real-rig). Record the virtual rig.", "not verified")
    if predicted is None:
        return wrong(f"{name} could not be compared with the model's prediction for its inputs.", "not verified")
    scale = float(np.sqrt(np.mean(predicted**2)))
    mismatch = float(np.sqrt(np.mean((y - predicted) ** 2))) / scale if scale > 0 else math.inf
    if not mismatch <= REAL_RIG_TOLERANCE:
        return wrong(f"{name} is not plausible as a recording of this rig: its speeds differ from the model's "
                      f"prediction for the same inputs by {100 * mismatch:.0f} % (RMS; a real rig lies within "
                      f"{100 * REAL_RIG_TOLERANCE:g} %).", "implausible")
    return None


def _judge_design_on_rig(name, columns, metadata, context, profile):
    """None if a closed-loop rig recording is of the student's design and meets the specification on the rig."""
    from ...pi import check_on_rig
    from ...recording import Recording

    design = context.design
    if design is None:
        return wrong(f"{name} cannot be matched with your task-7 design: run notebook 07 to its last cell (it saves "
                      "Kp and Ki in the results file), or name Kp and Ki in this notebook.", "no design")
    Kp, Ki = metadata.get("Kp"), metadata.get("Ki")
    if not all(same_figures(v, w) for v, w in ((Kp, design[0]), (Ki, design[1]))):  # as notebook 07 prints it
        # both named (the design is the student's own, from their 07 notebook or results file: the notes say which)
        return wrong(f"{name} was run with Kp = {Kp:g}, Ki = {Ki:g}: not your task-7 design, Kp = {design[0]:.4g}, "
                      f"Ki = {design[1]:.4g}. Task 10 verifies your own controller.", "another design")
    spec = context.spec
    if metadata.get("anti_windup", True) is not True or not math.isclose(float(metadata.get("u_max", spec.u_max)),
                                                                         spec.u_max):
        return wrong(f"{name} ran the PI without the pack's anti-windup and ±{spec.u_max:g} V clamp "
                      "(use controller.discrete()).", "anti-windup")
    recording = Recording(columns["t"], columns["r"], columns["u"], columns["z"], columns["y"], {})
    criteria = check_on_rig(recording, profile, spec)
    missed = [c for c in criteria if not c.passed]
    if not missed:
        return None
    share = 1 - len(missed) / len(criteria)
    return Verdict(False, f"{name} is your design on the rig, but it misses the specification there: "
                          + "; ".join(f"{c.name} ({c.reason})" for c in missed) + ".", share, "response on the rig")
