"""Headless execution of the notebooks: ``flexlab run`` and the maintainers' ``flexlab refresh``.

``run`` executes every notebook with papermill into an output folder and writes
an HTML copy beside each executed notebook; a failing notebook is reported
(which cell, which error) and the others still run. ``refresh`` re-executes
the committed notebooks in place, without timing metadata, so that their
outputs (nbval's reference) are regenerated after a deliberate change.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

__all__ = ["NOTEBOOKS_DIR", "NotebookRun", "find_notebooks", "run_notebooks", "refresh_notebooks", "STUB",
           "ANSWER_PLACEHOLDER", "strip_solution_code", "release_notebook", "release_notebooks"]

#: The notebooks folder of a source checkout.
NOTEBOOKS_DIR = Path(__file__).resolve().parent.parent / "notebooks"


@dataclasses.dataclass
class NotebookRun:
    """Outcome of executing one notebook."""

    notebook: Path
    output: Path | None
    ok: bool
    reason: str = ""


def find_notebooks(folder=NOTEBOOKS_DIR):
    """The task notebooks ``NN_name.ipynb`` in ``folder``, in task order.

    Raises
    ------
    FileNotFoundError
        If ``folder`` does not exist or holds no task notebook.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"notebooks folder {folder} does not exist")
    found = sorted(p for p in folder.glob("[0-9][0-9]_*.ipynb"))
    if not found:
        raise FileNotFoundError(f"no task notebooks (NN_name.ipynb) in {folder}")
    return found


def _html_copy(notebook_path):
    import nbformat
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter().from_notebook_node(nbformat.read(notebook_path, as_version=4))
    html_path = notebook_path.with_suffix(".html")
    html_path.write_text(body, encoding="utf-8")
    return html_path


def run_notebooks(out_dir, notebooks=None, parameters=None, progress=True, html=True):
    """Execute notebooks with papermill into ``out_dir`` (with HTML copies).

    Each notebook runs in its own folder as working directory, with the
    parameter ``results_file`` pointed into ``out_dir`` so that the run does
    not touch a student's own results file.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    notebooks : list of Path, optional
        Default: every task notebook in :data:`NOTEBOOKS_DIR`.
    parameters : dict, optional
        Extra papermill parameters for every notebook.
    progress : bool, optional
        Show a progress bar over the notebooks.
    html : bool, optional
        Write an HTML copy beside each executed notebook.

    Returns
    -------
    list of NotebookRun
    """
    import papermill
    from tqdm.auto import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    notebooks = find_notebooks() if notebooks is None else [Path(p) for p in notebooks]
    params = {"results_file": str((out_dir / "flexlab-results.json").resolve())}
    params.update(parameters or {})
    runs = []
    bar = tqdm(notebooks, desc="notebooks", unit="nb", disable=not progress)
    for path in bar:
        bar.set_postfix_str(path.name)
        target = out_dir / path.name
        try:
            papermill.execute_notebook(
                str(path), str(target), parameters=params, cwd=str(path.parent), progress_bar=False
            )
        except papermill.PapermillExecutionError as exc:
            runs.append(NotebookRun(path, target, False, f"cell {exc.exec_count}: {exc.ename}: {exc.evalue}"))
        except Exception as exc:  # a kernel that died, a corrupt file: report it, go on
            runs.append(NotebookRun(path, target if target.exists() else None, False, f"{type(exc).__name__}: {exc}"))
        else:
            runs.append(NotebookRun(path, target, True))
        if html and target.exists():
            _html_copy(target)
    return runs


def refresh_notebooks(notebooks=None, timeout=600):
    """Re-execute notebooks in place (maintainers: after a deliberate change of outputs).

    Uses nbclient directly without timing metadata, so the committed files
    change only where outputs change.

    Parameters
    ----------
    notebooks : list of Path, optional
        Default: every task notebook.
    timeout : int, optional
        Seconds per cell.

    Returns
    -------
    list of Path
    """
    import nbformat
    from nbclient import NotebookClient

    notebooks = find_notebooks() if notebooks is None else [Path(p) for p in notebooks]
    for path in notebooks:
        nb = nbformat.read(path, as_version=4)
        NotebookClient(
            nb, timeout=timeout, kernel_name="python3", record_timing=False,
            resources={"metadata": {"path": str(path.parent)}},
        ).execute()
        nb.metadata.pop("papermill", None)
        for cell in nb.cells:
            cell.metadata.pop("papermill", None)
            cell.metadata.pop("execution", None)
        nbformat.write(nb, path)
    return notebooks


# ---------------------------------------------------------------------------- the student release

#: What replaces a solution in the student's copy.
STUB = 'raise NotImplementedError("your solution goes here")'
#: What replaces a written answer (markdown cell tagged ``solution``) in the student's copy.
ANSWER_PLACEHOLDER = "**Your answer:** *write it here.*"

_BEGIN, _END = "### BEGIN SOLUTION", "### END SOLUTION"


def strip_solution_code(source):
    """Replace every ``### BEGIN SOLUTION`` ... ``### END SOLUTION`` block by an indented stub.

    Raises
    ------
    ValueError
        For unbalanced markers (the message quotes the source's first line).
    """
    lines, out, inside = source.splitlines(), [], False
    for line in lines:
        stripped = line.strip()
        if stripped == _BEGIN:
            if inside:
                raise ValueError(f"nested {_BEGIN!r} in cell starting {lines[0]!r}")
            inside = True
            out.append(line[: len(line) - len(line.lstrip())] + STUB)
        elif stripped == _END:
            if not inside:
                raise ValueError(f"{_END!r} without {_BEGIN!r} in cell starting {lines[0]!r}")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise ValueError(f"{_BEGIN!r} without {_END!r} in cell starting {lines[0]!r}")
    return "\n".join(out)


def release_notebook(nb):
    """The student version of a source notebook (a new object; the source is not changed).

    Solution code becomes a stub that raises ``NotImplementedError``, markdown
    cells tagged ``solution`` become an answer placeholder (tagged ``answer``, so
    the grader can gather what the student writes there), every output and
    execution count is cleared, and metadata is reduced to the kernel, the
    language and ``flexlab.task``: saved widget state, which holds solution
    outputs, is dropped.
    """
    import copy

    import nbformat

    released = copy.deepcopy(nb)
    released.metadata = nbformat.NotebookNode(
        {k: copy.deepcopy(nb.metadata[k]) for k in ("kernelspec", "language_info", "flexlab") if k in nb.metadata})
    for cell in released.cells:
        tags = [t for t in cell.metadata.get("tags", []) if t != "solution"]
        if cell.cell_type == "markdown" and "solution" in cell.metadata.get("tags", []):
            cell.source = ANSWER_PLACEHOLDER
            tags.append("answer")
        if cell.cell_type == "code":
            cell.source = strip_solution_code(cell.source)
            cell.outputs = []
            cell.execution_count = None
        cell.pop("attachments", None)
        cell.metadata = nbformat.NotebookNode({"tags": tags} if tags else {})
    return released


def release_notebooks(out_dir, notebooks=None):
    """Write the student versions of the notebooks into ``out_dir``; return the paths written."""
    import nbformat

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for path in find_notebooks() if notebooks is None else [Path(p) for p in notebooks]:
        target = out_dir / path.name
        nbformat.write(release_notebook(nbformat.read(path, as_version=4)), target)
        written.append(target)
    return written
