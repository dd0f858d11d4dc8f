"""The results file: what one notebook hands to a later one.

A small JSON file (``flexlab-results.json`` beside the notebooks by default)
with one section per task, e.g. ``{"task01": {"G": {...}}, "task07": {"Kp":
0.256, "Ki": 2.12}}``. Writing merges into the existing file and replaces it
atomically, so an interrupted notebook never leaves half a file behind. A
later notebook asks for a value with a default, so it also runs when the
earlier task has not been done.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import control

from .atomicfile import write_atomic
from .tasks import LAST_TASK, RESULTS_FILE

__all__ = ["DEFAULT_RESULTS_FILE", "to_jsonable", "save_results", "load_results", "get_result", "summarise"]

#: Default file name, resolved against the working directory (the notebooks' folder in Jupyter).
DEFAULT_RESULTS_FILE = RESULTS_FILE


def _task_key(task):
    if isinstance(task, bool) or not isinstance(task, (int, np.integer)) or not 1 <= int(task) <= LAST_TASK:
        raise ValueError(f"task must be a task number from 1 to {LAST_TASK}, got {task!r}")
    return f"task{int(task):02d}"


def to_jsonable(value):
    """Convert a result to plain JSON types.

    Numpy scalars and arrays become numbers and lists; complex numbers become
    ``[re, im]`` pairs; a SISO system in any LTI form (``tf``, ``ss``, ``zpk``)
    becomes ``{"num": [...], "den": [...]}`` (coefficients, highest power first).

    Raises
    ------
    TypeError
        For a value with no JSON form (the message names its type).
    """
    if isinstance(value, control.LTI) and not isinstance(value, control.FrequencyResponseData):
        if value.ninputs != 1 or value.noutputs != 1:
            raise TypeError(f"only single-input single-output systems can be saved as results, got "
                            f"{value.ninputs} inputs and {value.noutputs} outputs")
        if isinstance(value, control.StateSpace):  # any LTI form: saved as its clean transfer function
            from .model import clean_transfer_function

            value = clean_transfer_function(value) if value.isctime() else control.tf(value)
        return {"num": to_jsonable(value.num[0][0]), "den": to_jsonable(value.den[0][0])}
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, (complex, np.complexfloating)):
        return [float(value.real), float(value.imag)]
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot save a result of type {type(value).__name__}")


def load_results(path=DEFAULT_RESULTS_FILE):
    """Read the results file; an absent file gives an empty dict.

    Raises
    ------
    ValueError
        If the file exists but is not a JSON object (the message names the file).
    """
    path = Path(path)
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"results file {path} is not valid JSON ({exc}); delete or repair it") from None
    if not isinstance(data, dict):
        raise ValueError(f"results file {path} must hold a JSON object, found {type(data).__name__}")
    return data


def save_results(task, values, path=DEFAULT_RESULTS_FILE):
    """Merge ``values`` into the section of ``task`` and write the file atomically.

    Parameters
    ----------
    task : int
        Task number, 1 to 12.
    values : dict
        Name -> value; see :func:`to_jsonable` for what can be saved.
    path : str or Path, optional
        The results file.

    Returns
    -------
    dict
        The JSON form of what was saved for this task.
    """
    key = _task_key(task)
    path = Path(path)
    data = load_results(path)
    section = data.get(key, {})
    section.update(to_jsonable(dict(values)))
    data[key] = section
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(data, indent=2, sort_keys=True) + "\n")
    return section


def get_result(task, name, default=None, path=DEFAULT_RESULTS_FILE):
    """One saved value, or ``default`` when the task or the name is absent."""
    return load_results(path).get(_task_key(task), {}).get(name, default)


def summarise(results):
    """The student's own results across the tasks, model beside measurement, for the conclusion (task 11).

    Missing results (a task not done yet) fall back to what the model gives,
    marked as such, so the table is always complete.

    Parameters
    ----------
    results : dict
        As returned by :func:`load_results`.

    Returns
    -------
    list of dict
        Rows with ``quantity``, ``model``, ``rig`` (text, already rounded) and ``source``.
    """
    from .model import antiresonance_frequency, resonance_frequency, transfer_functions

    def get(task, name):
        return results.get(f"task{task:02d}", {}).get(name)

    G, _ = transfer_functions()
    rows = []

    def row(quantity, model, rig, source):
        rows.append({"quantity": quantity, "model": model, "rig": rig, "source": source})

    ar_model = get(3, "antiresonance") or antiresonance_frequency(G)
    r_model = get(3, "resonance") or resonance_frequency(G)
    ar_rig, r_rig = get(8, "antiresonance"), get(8, "resonance")
    row("antiresonance [rad/s]", f"{ar_model:.2f}", "—" if ar_rig is None else f"{ar_rig:.2f}",
        "tasks 3 and 8" if get(3, "antiresonance") else "model (task 3 not saved); task 8")
    row("resonance [rad/s]", f"{r_model:.2f}", "—" if r_rig is None else f"{r_rig:.2f}", "tasks 3 and 8")
    ratios = get(9, "input_step_ratios")
    row("steady speed, rig / model", "1", "—" if not ratios else f"{min(ratios):.3f} to {max(ratios):.3f}", "task 9")
    Kp, Ki = get(7, "Kp"), get(7, "Ki")
    row("PI design Kp [V s/rad], Ki [1/s]", "—" if Kp is None else f"{Kp:.4f}, {Ki:.4f}", "same on the rig", "task 7")
    over_model, over_rig = get(10, "overshoot_model"), get(10, "overshoot_rig")
    row("overshoot of a reference step [%]", "—" if not over_model else f"{max(over_model):.0f}",
        "—" if not over_rig else f"{max(over_rig):.0f}", "task 10")
    load_model, load_rig = get(10, "load_peak_errors_model"), get(10, "load_peak_errors_rig")
    row("largest error after a load step [rad/s]", "—" if not load_model else f"{max(load_model):.1f}",
        "—" if not load_rig else f"{max(load_rig):.1f}", "task 10")
    return rows
