"""The student version of the notebooks, generated from the sources, and the student's workspace.

The source notebooks hold the solutions; the student version is made from them
and nothing else, so the two cannot drift:

* code between ``### BEGIN SOLUTION`` and ``### END SOLUTION`` becomes a stub
  that raises ``NotImplementedError``;
* lines between ``### BEGIN PROMPT`` and ``### END PROMPT`` are comments in the
  source and become code in the student version, in place of the cell's
  solution blocks (no stub): e.g. notebook 10 asks for task 7's design where
  the instructor's copy falls back to a reference design;
* markdown cells tagged ``solution`` (the written answers) become a placeholder
  tagged ``answer`` that shows the question's points, with the question's id
  in its metadata (the rubric stays in the source);
* outputs, execution counts, attachments and saved widget state are dropped.

:func:`update_workspace` is the student's door (``make lab``): it releases the
notebooks into a workspace folder and, on later runs, never overwrites a
student's file.
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
from pathlib import Path

from ...atomicfile import write_atomic
from ...tasks import RESULTS_FILE

__all__ = ["STUB", "ANSWER_PLACEHOLDER", "strip_solution_code", "release_notebook", "release_notebooks",
           "update_workspace", "WorkspaceChange", "answer_placeholder", "MANIFEST", "UPDATE_SUFFIX", "hand_in",
           "HAND_IN"]

#: What replaces a solution in the student's copy.
STUB = 'raise NotImplementedError("your solution goes here")'
#: What replaces a written answer (markdown cell tagged ``solution``) in the student's copy.
ANSWER_PLACEHOLDER = "**Your answer:** *write it here.*"
#: The workspace's record of what was released into it.
MANIFEST = ".flexlab-workspace.json"

_BEGIN, _END = "### BEGIN SOLUTION", "### END SOLUTION"
_PROMPT_BEGIN, _PROMPT_END = "### BEGIN PROMPT", "### END PROMPT"


def answer_placeholder(points=None):
    """The placeholder of a written answer, with its points when they are known."""
    if points is None:
        return ANSWER_PLACEHOLDER
    return f"**Your answer** ({points:g} point{'s' if points != 1 else ''}): *write it here.*"


def _uncomment(line):
    indent = line[: len(line) - len(line.lstrip())]
    body = line.lstrip()
    if body.startswith("# "):
        return indent + body[2:]
    if body.startswith("#"):
        return indent + body[1:]
    return line


def strip_solution_code(source):
    """The student version of a code cell's source.

    Every ``### BEGIN SOLUTION`` ... ``### END SOLUTION`` block becomes an
    indented stub, or disappears when the cell has a ``### BEGIN PROMPT`` ...
    ``### END PROMPT`` block, whose commented lines become code.

    Raises
    ------
    ValueError
        For unbalanced or nested markers (the message quotes the source's first line).
    """
    lines, out = source.splitlines(), []
    has_prompt = any(line.strip() == _PROMPT_BEGIN for line in lines)
    inside = None
    for line in lines:
        stripped = line.strip()
        if stripped in (_BEGIN, _PROMPT_BEGIN):
            if inside:
                raise ValueError(f"{stripped!r} inside {inside!r} in cell starting {lines[0]!r}")
            inside = stripped
            if stripped == _BEGIN and not has_prompt:
                out.append(line[: len(line) - len(line.lstrip())] + STUB)
        elif stripped in (_END, _PROMPT_END):
            opening = _BEGIN if stripped == _END else _PROMPT_BEGIN
            if inside != opening:
                raise ValueError(f"{stripped!r} without {opening!r} in cell starting {lines[0]!r}")
            inside = None
        elif inside == _PROMPT_BEGIN:
            out.append(_uncomment(line))
        elif inside is None:
            out.append(line)
    if inside:
        raise ValueError(f"{inside!r} without its end marker in cell starting {lines[0]!r}")
    return "\n".join(out)


def release_notebook(nb):
    """The student version of a source notebook (a new object; the source is not changed).

    The metadata is reduced to the kernel, the language and ``flexlab.task``:
    saved widget state, which holds solution outputs, is dropped. Cell
    metadata keeps only the tags (without ``solution``) and, on answer
    cells, the question's id and points.

    Releasing a released notebook changes nothing (the edition's own ``make lab``
    releases its notebooks into ``work/`` again): an answer cell keeps its text,
    its tag and the id and points that pair it with its question.
    """
    import nbformat

    released = copy.deepcopy(nb)
    released.metadata = nbformat.NotebookNode(
        {k: copy.deepcopy(nb.metadata[k]) for k in ("kernelspec", "language_info", "flexlab") if k in nb.metadata})
    for cell in released.cells:
        tags = [t for t in cell.metadata.get("tags", []) if t != "solution"]
        question = cell.metadata.get("flexlab", {})
        question = dict(question) if isinstance(question, dict) else {}
        metadata = {}
        if cell.cell_type == "markdown" and "solution" in cell.metadata.get("tags", []):
            cell.source = answer_placeholder(question.get("points"))
            if "answer" not in tags:
                tags.append("answer")
        if cell.cell_type == "markdown" and "answer" in tags and "question" in question:
            metadata["flexlab"] = {k: question[k] for k in ("question", "points") if k in question}
        if cell.cell_type == "code":
            cell.source = strip_solution_code(cell.source)
            cell.outputs = []
            cell.execution_count = None
        cell.pop("attachments", None)
        if tags:
            metadata["tags"] = tags
        cell.metadata = nbformat.NotebookNode(metadata)
    return released


def _release_text(source_path):
    import nbformat

    return nbformat.writes(release_notebook(nbformat.read(source_path, as_version=4))) + "\n"


def release_notebooks(out_dir, notebooks=None):
    """Write the student versions of the notebooks into ``out_dir``; return the paths written."""
    from .notebooks import find_notebooks

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for path in find_notebooks() if notebooks is None else [Path(p) for p in notebooks]:
        target = out_dir / path.name
        target.write_text(_release_text(path), encoding="utf-8")
        written.append(target)
    return written


class WorkspaceChange:
    """What :func:`update_workspace` did with one notebook: ``added``, ``unchanged`` or ``updated``."""

    def __init__(self, name, action, path):
        self.name, self.action, self.path = name, action, Path(path)

    def __repr__(self):
        return f"WorkspaceChange({self.name!r}, {self.action!r}, {str(self.path)!r})"


def _digest(text):
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


#: What :func:`update_workspace` names the newer release it writes beside a student's notebook (never graded).
UPDATE_SUFFIX = ".update.ipynb"


def _fresh_copy_name(name):
    return re.sub(r"\.ipynb$", UPDATE_SUFFIX, name)


#: The tag of the note that opens a ``.update.ipynb`` (what changed); no answer of the student's.
UPDATE_NOTE = "flexlab-update-note"


def _cells(nb):
    """Each cell as (kind, the heading it stands under, a digest of its text): what a release is made of."""
    heading, cells = "the notebook's start", []
    for cell in nb.cells:
        first = cell.source.strip().splitlines()[0] if cell.source.strip() else ""
        if cell.cell_type == "markdown" and first.startswith("#"):
            heading = first.lstrip("#").strip()
        cells.append([cell.cell_type, heading, _digest(cell.source.strip())[:16]])
    return cells


def _student_places(nb):
    """The student's copy as cells, with the places they write in left out (they differ from any release)."""
    kept = copy.deepcopy(nb)
    kept.cells = [c for c in kept.cells if "answer" not in c.metadata.get("tags", [])
                  and not (c.cell_type == "code" and c.source.lstrip().startswith("# Your code here"))]
    return kept


def _what_changed(old, new, against):
    """Markdown listing the cells added, changed and removed between two releases, by heading."""
    import difflib

    lines = []
    matcher = difflib.SequenceMatcher(a=[c[2] for c in old], b=[c[2] for c in new], autojunk=False)
    for op, a0, a1, b0, b1 in matcher.get_opcodes():
        if op == "equal":
            continue
        if op == "replace" and a1 - a0 == b1 - b0:
            lines += [f"- changed: a {kind} cell under *{heading}*" for kind, heading, _ in new[b0:b1]]
            continue
        lines += [f"- removed: a {kind} cell under *{heading}*" for kind, heading, _ in old[a0:a1]]
        lines += [f"- added: a {kind} cell under *{heading}*" for kind, heading, _ in new[b0:b1]]
    listed = "\n".join(lines[:30]) + (f"\n- ... and {len(lines) - 30} more" if len(lines) > 30 else "")
    listed = listed or "- nothing but the notebook's settings"
    return (f"**A new version of this notebook.** What changed against {against}:\n\n{listed}\n\n"
            "Your own notebook is untouched. Copy what you need from here into it; or, to start afresh with this "
            "version, rename your notebook, rename this one to the released name (without `.update`), and work "
            "on. Only the notebook with the released name is graded: a `.update.ipynb` is not.")


def _update_copy(released, target, recorded):
    """The ``.update.ipynb`` text: the new release opened by a note of what changed against the student's copy."""
    import nbformat

    if recorded is not None:
        note = _what_changed(recorded, _cells(released), "the version your notebook was copied from")
    else:  # a workspace set up before releases were recorded: compared with the student's copy itself
        try:
            mine = _student_places(nbformat.read(target, as_version=4))
            ours = _student_places(released)
            note = _what_changed(_cells(mine), _cells(ours), "your notebook (the places you write in left out)")
        except Exception:  # the student's copy is no readable notebook: the update says so, and is still written
            note = "**A new version of this notebook.** Your copy could not be read, so what changed is not listed."
    fresh = copy.deepcopy(released)
    fresh.cells.insert(0, nbformat.v4.new_markdown_cell(note, metadata={"tags": [UPDATE_NOTE]}))
    return nbformat.writes(fresh) + "\n"


def update_workspace(workspace, notebooks=None):
    """Release the notebooks into the student's ``workspace``, never overwriting a file in it.

    The first run writes every student notebook. Later runs add the notebooks that are new in the
    sources; a notebook whose release has changed since it was written gets its fresh copy beside
    the student's, as ``NN_name.update.ipynb`` (announced once), opened by a note of the cells added,
    changed and removed (by heading) against the version the student's copy came from; the student's
    own file is left as it is. What was released is recorded in ``workspace/.flexlab-workspace.json``.

    Parameters
    ----------
    workspace : str or Path
        The folder (created if needed).
    notebooks : list of Path, optional
        Source notebooks; default: the pack's.

    Returns
    -------
    list of WorkspaceChange
    """
    import nbformat

    from .notebooks import find_notebooks

    workspace = Path(workspace)
    if workspace.exists() and not workspace.is_dir():
        raise NotADirectoryError(f"the workspace {workspace} is a file, not a folder")
    workspace.mkdir(parents=True, exist_ok=True)
    manifest_path = workspace / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        if not isinstance(manifest, dict):
            manifest = {}
    except (OSError, ValueError):
        manifest = {}
    changes = []
    for source in find_notebooks() if notebooks is None else [Path(p) for p in notebooks]:
        released = release_notebook(nbformat.read(source, as_version=4))
        text = nbformat.writes(released) + "\n"
        digest = _digest(text)
        entry = manifest.get(source.name)
        recorded_digest = entry.get("digest") if isinstance(entry, dict) else entry
        recorded_cells = entry.get("cells") if isinstance(entry, dict) else None
        target = workspace / source.name
        if not target.exists():
            target.write_text(text, encoding="utf-8")
            changes.append(WorkspaceChange(source.name, "added", target))
        elif recorded_digest == digest:
            changes.append(WorkspaceChange(source.name, "unchanged", target))
        elif recorded_digest is None and _digest(target.read_text(encoding="utf-8", errors="replace")) == digest:
            changes.append(WorkspaceChange(source.name, "unchanged", target))
        else:  # the sources changed since this notebook was released (or it was never recorded)
            fresh = workspace / _fresh_copy_name(source.name)
            fresh.write_text(_update_copy(released, target, recorded_cells), encoding="utf-8")
            changes.append(WorkspaceChange(source.name, "updated", fresh))
        manifest[source.name] = {"digest": digest, "cells": _cells(released)}
    write_atomic(manifest_path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return changes


#: The file a student hands in: the workspace's notebooks and results, zipped (``make handin``).
HAND_IN = "hand-in.zip"


def hand_in(workspace="work", out=None):
    """Zip what a student hands in: the task notebooks under their released names and the results file.

    Left out, and said why: update copies (``NN_name.update.ipynb``, never graded), notebooks untouched
    since they were released into the workspace (nothing in them to grade), JupyterLab's checkpoints, and
    anything else in the workspace. A notebook saved with code cells that never
    ran is put in, and named, since the grader runs it anyway but the student may have meant to.

    Parameters
    ----------
    workspace : str or Path
        The student's workspace (default ``work``).
    out : str or Path, optional
        The zip to write (default: ``hand-in.zip`` beside the workspace).

    Returns
    -------
    (Path, list of str, list of str)
        The zip, the names put in (as ``work/NAME``), and notes on what was left out or looks unfinished.
    """
    import zipfile

    workspace = Path(workspace)
    if not workspace.is_dir():
        raise NotADirectoryError(f"the workspace {workspace} is not a folder: run make lab first")
    out = Path(out) if out is not None else workspace.parent / HAND_IN
    task_name = re.compile(r"^\d\d_[^/]*\.ipynb$")
    try:
        manifest = json.loads((workspace / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        manifest = {}
    released = {name: entry.get("digest") if isinstance(entry, dict) else entry for name, entry in
                (manifest.items() if isinstance(manifest, dict) else ())}
    put, notes = [], []
    for path in sorted(workspace.iterdir()):
        if path.name.endswith(UPDATE_SUFFIX):
            notes.append(f"left out {path.name}: an update copy is not graded (copy what you need into your own "
                         "notebook)")
        elif path.name in released and path.is_file() and _digest(path.read_text(encoding="utf-8",
                                                                                 errors="replace")) == released[path.name]:
            notes.append(f"left out {path.name}: untouched since it was copied into {workspace.name}/")
        elif path.is_file() and not path.is_symlink() and (task_name.match(path.name)
                                                             or path.name == RESULTS_FILE):
            put.append(path)
            if path.suffix == ".ipynb":
                try:
                    cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
                except (OSError, ValueError):
                    notes.append(f"{path.name} is not a readable notebook: it is handed in as it is")
                    continue
                unrun = sum(1 for c in cells if c.get("cell_type") == "code" and c.get("execution_count") is None
                            and "".join(c.get("source", "")).strip())
                if unrun:
                    notes.append(f"{path.name}: {unrun} code cell{'s' if unrun != 1 else ''} never ran (Run All "
                                 "and save before handing in, if you meant to)")
    if not any(p.suffix == ".ipynb" for p in put):
        raise FileNotFoundError(f"no task notebook (NN_name.ipynb) in {workspace}: nothing to hand in")
    tmp = out.with_name(f".{out.name}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as bundle:
        for path in put:
            bundle.write(path, f"work/{path.name}")
    tmp.replace(out)
    return out, [f"work/{p.name}" for p in put], notes
