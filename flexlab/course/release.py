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

__all__ = ["STUB", "ANSWER_PLACEHOLDER", "strip_solution_code", "release_notebook", "release_notebooks",
           "update_workspace", "WorkspaceChange", "answer_placeholder", "MANIFEST"]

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
    placeholders, the question's id and points.
    """
    import nbformat

    released = copy.deepcopy(nb)
    released.metadata = nbformat.NotebookNode(
        {k: copy.deepcopy(nb.metadata[k]) for k in ("kernelspec", "language_info", "flexlab") if k in nb.metadata})
    for cell in released.cells:
        tags = [t for t in cell.metadata.get("tags", []) if t != "solution"]
        question = dict(cell.metadata.get("flexlab", {}))
        metadata = {}
        if cell.cell_type == "markdown" and "solution" in cell.metadata.get("tags", []):
            cell.source = answer_placeholder(question.get("points"))
            tags.append("answer")
            if "question" in question:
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


def _fresh_copy_name(name):
    return re.sub(r"\.ipynb$", ".update.ipynb", name)


def update_workspace(workspace, notebooks=None):
    """Release the notebooks into the student's ``workspace``, never overwriting a file in it.

    The first run writes every student notebook. Later runs add the notebooks that are new in the
    sources; a notebook whose release has changed since it was written gets its fresh copy beside
    the student's, as ``NN_name.update.ipynb`` (announced once), and the student's own file is left
    as it is. What was released is recorded in ``workspace/.flexlab-workspace.json``.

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
        text = _release_text(source)
        digest = _digest(text)
        target = workspace / source.name
        if not target.exists():
            target.write_text(text, encoding="utf-8")
            changes.append(WorkspaceChange(source.name, "added", target))
        elif manifest.get(source.name) == digest:
            changes.append(WorkspaceChange(source.name, "unchanged", target))
        else:  # the sources changed since this notebook was released (or it was never recorded)
            fresh = workspace / _fresh_copy_name(source.name)
            if manifest.get(source.name) is None and _digest(target.read_text(encoding="utf-8")) == digest:
                changes.append(WorkspaceChange(source.name, "unchanged", target))
            else:
                fresh.write_text(text, encoding="utf-8")
                changes.append(WorkspaceChange(source.name, "updated", fresh))
        manifest[source.name] = digest
    tmp = manifest_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(manifest_path)
    return changes
