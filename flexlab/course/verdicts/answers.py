"""What each task's graded answers are, and the students' self-check.

One :class:`Answer` per graded notebook variable, with its points, its kind and
what it is compared with. The self-check (:func:`check`, in the notebooks) and
the grader (:mod:`flexlab.course.grading.batch`) take the same path: the value is
encoded into its JSON form (:func:`flexlab.course.verdicts.kinds.encode`) and the
form is judged (:func:`flexlab.course.verdicts.kinds.judge`); the grader only does the
encoding inside the submission's kernel and the judging in its own process.
So the two always agree, and nothing a notebook prints carries weight. The
tolerance policy is in :mod:`flexlab.course.verdicts.policy`.

A self-check judges with the constants the notebook runs with (pass
``params=``); the grader judges with the defaults of the task.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from ...params import J_INCREASED, rig_variant_seed
from ...tasks import EXTENSION_TASKS  # re-exported: the tasks whose points are reported apart
from .kinds import KINDS, encode, judge
from .verdict import Context

__all__ = ["Answer", "ANSWERS", "EXTENSION_TASKS", "Result", "default_context", "evaluate", "grade_answers",
           "self_check", "check", "verdict_line", "encode_answers", "ENCODERS"]

#: The JSON form each kind of answer is encoded in (from the one table of kinds).
ENCODERS = {kind: entry.form for kind, entry in KINDS.items()}


@dataclass(frozen=True)
class Answer:
    """One graded answer: the notebook variable, its points, how it is judged and a hint.

    Attributes
    ----------
    task : int
    name : str
        The variable's name in the notebook.
    points : float
    kind : str
        A key of :data:`ENCODERS`: how the value is encoded and judged.
    hint : str
        Said when the answer is wrong; never the expected value.
    reference : object
        What the judge compares with (e.g. ``"G"``, a whole number, a profile).
    """

    task: int
    name: str
    points: float
    kind: str
    hint: str
    reference: object = None


@dataclass
class Result:
    """The verdict on one answer, with the points it earns."""

    answer: Answer
    correct: bool
    message: str
    score: float = 0.0
    criterion: str = ""
    notes: list = field(default_factory=list)
    unverified: bool = False


_SIMULATOR, _RIG = "simulator", "virtual rig"

ANSWERS = {
    1: (Answer(1, "G", 2, "tf", "G goes from the voltage u to the speed y: the first input of the model", "G"),
        Answer(1, "Gz", 2, "tf", "Gz goes from the load current z to y: the second input", "Gz"),
        Answer(1, "shaft_transfer_functions", 4, "tf_function",
               "write G and Gz in terms of p.J, p.R, p.Kt, p.Ku, p.Kv, p.f and p.T1, from eq. (1.11)")),
    3: (Answer(3, "relative_degree_G", 1, "whole_number",
               "count the poles minus the zeros, or read the final slope in dB/decade and divide by -20", "G"),
        Answer(3, "relative_degree_Gz", 1, "whole_number",
               "the load acts on the far flywheel: how many integrations lie between z and y?", "Gz")),
    4: (Answer(4, "eigenvalues_A", 2, "roots", "the eigenvalues of sys.A (np.linalg.eigvals)", "eigenvalues"),
        Answer(4, "zeros_G", 2, "roots", "the zeros of G: the roots of its numerator, or the transmission zeros "
                                          "of sys[0, 0]", "zeros_G"),
        Answer(4, "zeros_Gz", 1, "roots", "look at the numerator of Gz", "zeros_Gz")),
    5: (Answer(5, "steps", 2, "recording", "run the input-step profile on the simulator with run_open_loop",
               ("input_steps", _SIMULATOR, False)),
        Answer(5, "load_steps", 2, "recording", "run the disturbance-step profile on the simulator (u = 0)",
               ("disturbance_steps", _SIMULATOR, False))),
    6: (Answer(6, "poles_G", 2, "roots", f"the poles of G for the increased inertia the task asks, J = "
               f"{J_INCREASED * 1e6:g}e-6 kg m² (twice the nominal)", "poles"),
        Answer(6, "zeros_G", 2, "roots", f"the zeros of G for the increased inertia the task asks, J = "
               f"{J_INCREASED * 1e6:g}e-6 kg m²", "zeros_G")),
    7: (Answer(7, "Kp", 4, "design", "follow the hint procedure: crossover first, then Ki for the phase margin, "
                                     "then Kp for |L(j wc)| = 1"),
        Answer(7, "Ki", 0, "companion", "Ki is judged together with Kp")),
    8: (Answer(8, "measured", 3, "frequency_response",
               "measure the virtual rig (not the simulator) with measure_frequency_response at the given omegas"),),
    9: (Answer(9, "measured", 2, "recording", "record the input-step profile on the rig (record_profile)",
               ("input_steps", _RIG, False)),
        Answer(9, "measured_load", 2, "recording", "record the disturbance-step profile on the rig",
               ("disturbance_steps", _RIG, False))),
    10: (Answer(10, "rig_reference", 2, "recording", "run the reference profile on the rig with your task-7 design "
                                                     "as a digital PI (run_closed_loop)", ("reference_steps", _RIG, True)),
         Answer(10, "rig_disturbance", 2, "recording", "run the closed-loop disturbance profile on the rig with your "
                                                       "task-7 design as a digital PI",
                ("closed_loop_disturbance", _RIG, True)),
         Answer(10, "Kp", 0, "companion", "the design the notebook names (when the results file has none)"),
         Answer(10, "Ki", 0, "companion", "the design the notebook names (when the results file has none)")),
    # the extension: its points are reported apart (EXTENSION_TASKS, flexlab.results)
    12: (Answer(12, "sweep", 1, "frequency_response", "measure the virtual rig's frequency response as in task 8 "
                                                       "(measure_frequency_response)"),
         Answer(12, "steps", 1, "recording", "record the input-step profile on the rig (record_profile)",
                ("input_steps", _RIG, False)),
         Answer(12, "load_steps", 1, "recording", "record the disturbance-step profile on the rig",
                ("disturbance_steps", _RIG, False)),
         Answer(12, "fitted", 3, "fitted_constants", "fit the constants with fit_rig on sweep, steps and load_steps "
                                                     "(and the breakaway ramp, for the stiction) and hand in fit.lab",
                ("sweep", ("steps", "load_steps")))),
}


def _task(task):
    if task not in ANSWERS:
        raise ValueError(f"task {task!r} has no graded answers; tasks with answers are {sorted(ANSWERS)}")
    return ANSWERS[task]


def default_context(task):
    """What the grader judges a task with: the nominal constants, and task 6's increased inertia."""
    from ...params import J_INCREASED, ShaftParams

    return Context(ShaftParams(J=J_INCREASED) if task == 6 else ShaftParams())


def encode_answers(namespace, task):
    """The JSON forms of the task's answers found in ``namespace`` (a notebook's globals)."""
    return {a.name: encode(ENCODERS[a.kind], namespace[a.name]) for a in _task(task) if a.name in namespace}


def _hint(answer):
    return answer.hint if answer.hint.endswith(("?", ".", "!")) else answer.hint + "."


def _positive(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def task7_design(results=None, forms=None):
    """The student's task-7 design (Kp, Ki): from their results file, else as their notebook names it; or None.

    Parameters
    ----------
    results : dict, optional
        The parsed results file (``flexlab-results.json``).
    forms : dict, optional
        The JSON forms of the notebook's answers (task 10 names ``Kp`` and ``Ki``).
    """
    saved = (results or {}).get("task07") if isinstance(results, dict) else None
    if isinstance(saved, dict) and _positive(saved.get("Kp")) and isinstance(saved.get("Ki"), (int, float)):
        return float(saved["Kp"]), float(saved["Ki"])
    forms = forms or {}
    named = [forms.get(k, {}).get("value") if isinstance(forms.get(k), dict) else None for k in ("Kp", "Ki")]
    if _positive(named[0]) and isinstance(named[1], (int, float)) and not isinstance(named[1], bool):
        return float(named[0]), float(named[1])
    return None


def same_design(a, b):
    """True if two designs (Kp, Ki) are one at the pack's precision (three significant figures each)."""
    from .policy import same_figures

    return all(same_figures(x, y) for x, y in zip(a, b))


def evaluate(task, forms, context=None, budget=None, results=None, allow_real_rig=False, design=None, rig=None):
    """Judge the JSON forms of a task's answers; one :class:`Result` per answer of the task.

    Parameters
    ----------
    task : int
    forms : dict
        Answer name -> JSON form (absent: not defined).
    context : Context, optional
        Default: :func:`default_context`.
    budget : float, optional
        Seconds the replays of all these answers may take together (default: the context's,
        :data:`flexlab.course.verdicts.policy.VERIFY_BUDGET`).
    results : dict, optional
        The student's results file: task 10 is judged against the task-7 design saved in it.
    allow_real_rig : bool, optional
        Let plausible recordings of a real rig earn points (``flexlab grade --allow-real-rig``).
    design : (float, float) or (), optional
        Task 10: the task-7 design to judge against (the one the student's 07 notebook in the same batch
        produced; ``()`` when it produced none), instead of the results file's.
    rig : LabParams, optional
        The virtual rig's constants the notebook ran on (the grader's variant for its student); default the
        context's.
    """
    from dataclasses import replace

    context = default_context(task) if context is None else context
    if budget is not None:
        context = replace(context, budget=float(budget))
    if allow_real_rig:
        context = replace(context, allow_real_rig=True)
    if rig is not None:
        context = replace(context, rig=rig)
    both = []
    if task == 10 and design is not None:
        context = replace(context, design=tuple(design) or None)
    elif task == 10 and context.design is None:
        context = replace(context, design=task7_design(results, forms))
        saved, named = task7_design(results, None), task7_design(None, forms)
        if saved is not None and named is not None and not same_design(saved, named):  # really two designs
            both.append(f"this notebook names Kp = {named[0]:.4g}, Ki = {named[1]:.4g}, your results file holds "
                        f"Kp = {saved[0]:.4g}, Ki = {saved[1]:.4g} (your task-7 design): the grader takes the "
                        "results file's")
    context = context.started()  # one budget for the whole submission
    results = []
    for answer in _task(task):
        if answer.kind == "companion":  # judged with another answer; nothing of its own to say
            results.append(Result(answer, True, "", 0.0))
            continue
        if answer.kind == "fitted_constants":  # judged on its data only when the data themselves passed
            failed = [r.answer.name for r in results if r.answer.name in _data_names(answer) and not r.correct]
            if failed:
                message = (f"{answer.name} is judged on the measurements it was fitted to, and "
                           f"{' and '.join(failed)} did not pass: fix {'them' if len(failed) > 1 else 'it'} first.")
                results.append(Result(answer, False, message + f" Hint: {_hint(answer)}", 0.0, "data not verified"))
                continue
        verdict = judge(answer, forms.get(answer.name), forms, context)
        message = verdict.message
        if not verdict.correct:
            message += f" Hint: {_hint(answer)}"
        results.append(Result(answer, verdict.correct, message, answer.points * verdict.share, verdict.criterion,
                              list(verdict.notes) + (both if answer.points else []), verdict.unverified))
    return results


def _data_names(answer):
    sweep, recordings = answer.reference
    return (sweep, *recordings)


def grade_answers(task, values, context=None, results=None):
    """Check live values of a task's answers (name -> value) as the grader would; return the Results."""
    forms = json.loads(json.dumps(encode_answers(values, task)))  # through JSON, as from the grader's kernel
    return evaluate(task, forms, context, results=results)


def _results_of(results_file):
    """The results file the self-check reads (as the grader reads the student's): {} if there is none."""
    from ...results import DEFAULT_RESULTS_FILE, load_results

    try:
        return load_results(DEFAULT_RESULTS_FILE if results_file is None else results_file)
    except (OSError, ValueError):
        return {}


def _known_answers(task, values):
    """The task's answers by name; ValueError if ``values`` names one the task does not have."""
    answers = {a.name: a for a in _task(task)}
    unknown = sorted(set(values) - set(answers))
    if unknown:
        raise ValueError(f"task {task} has no answer called {unknown}; its answers are {sorted(answers)}")
    return answers


_GRADED_RUN = {"on": False}


def graded_run(on):
    """Mark this process a graded run (``on``), or not: :func:`check` then judges nothing.

    The grader's kernels capture the answers and the grader judges them after the run
    (:func:`flexlab.course.verdicts.capture.install_capture` marks them), so their self-checks would only
    spend the grader's time: a class's worth of fits and replays.
    """
    _GRADED_RUN["on"] = bool(on)


def self_check(task, params=None, results_file=None, **values):
    """The verdicts of the self-check, without printing: one :class:`Result` per value given.

    Parameters are those of :func:`check`.
    """
    answers = _known_answers(task, values)
    graded = default_context(task)
    context = graded if params is None else Context(params, graded.spec)
    results = {r.answer.name: r for r in grade_answers(task, values, context, _results_of(results_file))}
    judged = [a.name for a in _task(task) if a.kind != "companion"]
    if not set(values) & set(judged):  # only companions given: nothing would be said at all
        together = ", ".join(f"{n}={n}" for n in judged + list(values))
        for name in values:
            results[name] = Result(answers[name], False, f"{name} is not judged alone: it goes with "
                                   f"{' and '.join(judged)}. Check them together: check({task}, {together}).",
                                   0.0, "missing")
    return [results[name] for name in values]


def check(task, params=None, results_file=None, **values):
    """The students' self-check: say what is right and what is wrong, with hints, never the answer.

    Parameters
    ----------
    task : int
        The task number.
    params : ShaftParams, optional
        The constants the notebook runs with; the check says so when they are not the ones the
        grader uses.
    results_file : str, optional
        The results file (default ``flexlab-results.json``): task 10 is checked against the task-7
        design saved there, as the grader does with the student's file.
    **values
        The answers to check, by their names in the notebook.

    Examples
    --------
    >>> from flexlab import transfer_functions
    >>> G, Gz = transfer_functions()
    >>> check(1, G=G, Gz=-Gz)
    ✔ G is right: its frequency response matches the model's.
    ✘ Gz has the right magnitude but the opposite sign: check the sign of the input where it acts. Hint: Gz goes from the load current z to y: the second input.
    """
    if _GRADED_RUN["on"]:  # the grader judges every answer after the run; a verdict here would reach no one
        _known_answers(task, values)  # but a check the notebook cannot make stops its run as on the laptop
        return
    results = self_check(task, params, results_file, **values)
    graded = default_context(task)
    if params is not None and params != graded.params:
        print(f"(checked for this notebook's J = {params.J * 1e6:g}e-6 kg m²; the grader checks the "
              f"task for J = {graded.params.J * 1e6:g}e-6 kg m²)")
    for result in results:
        if result.message:
            print(verdict_line(result))
        for note in result.notes:
            print(f"  note: {note}")
    if task not in _RIG_NOTED and any(_on_the_rig(r.answer) for r in results) and rig_variant_seed() is None:
        _RIG_NOTED.add(task)  # said once a session: it holds for every rig answer of the task
        print(f"  note: {RIG_NOTE}")


#: What the self-check says once of a task measured on the rig (the grader's rig is another).
RIG_NOTE = ("the grader runs this notebook on a rig of its own, a little off the one you measure here (each "
            "student's is another): measure and fit in the notebook, and right work stays right there; a "
            "measurement loaded from a file does not count.")
_RIG_NOTED = set()


def _on_the_rig(answer):
    """Whether an answer is measured on the virtual rig (so the grader's own rig gives it other numbers)."""
    return answer.kind in ("frequency_response", "fitted_constants") or (
        answer.kind == "recording" and answer.reference[1] == _RIG)


def verdict_line(result):
    """How the self-check shows one result: ✔ right, ◐ partly right, ✘ wrong (empty for a companion)."""
    if not result.message:
        return ""
    mark = "✔" if result.correct else ("◐" if result.score > 0 else "✘")
    return f"{mark} {result.message}"
