"""Headless execution of the notebooks: ``flexlab run`` and the maintainers' ``flexlab refresh``.

``run`` executes every notebook with papermill into an output folder and writes
an HTML copy beside each executed notebook; a failing notebook is reported
(which cell, which error) and the others still run. ``refresh`` re-executes
the committed notebooks in place, without timing metadata, so that their
outputs (nbval's reference) are regenerated after a deliberate change.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

from .. import SOURCE_ROOT

__all__ = ["NOTEBOOKS_DIR", "NotebookRun", "find_notebooks", "run_notebooks", "refresh_notebooks"]

#: The notebooks folder of a source checkout.
NOTEBOOKS_DIR = SOURCE_ROOT / "notebooks"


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


def ipc_kernel_manager(base=None):
    """A kernel-manager class whose kernels talk over Unix-domain sockets (jupyter_client's ``ipc``).

    Kernels started side by side over TCP race for free ports (jupyter_client picks them by binding
    and releasing, and a second process can take the same port before the kernel binds it);
    socket files named after the kernel's own connection file cannot collide.

    Parameters
    ----------
    base : type, optional
        The manager to derive from: ``AsyncKernelManager`` (nbclient, papermill) by default.
    """
    import uuid

    from jupyter_client.manager import AsyncKernelManager
    from jupyter_core.paths import jupyter_runtime_dir
    from traitlets import default

    class IpcKernelManager(base or AsyncKernelManager):
        @default("transport")
        def _default_transport(self):
            return "ipc"

        @default("ip")
        def _default_ip(self):
            folder = jupyter_runtime_dir()
            os.makedirs(folder, exist_ok=True)
            return os.path.join(folder, f"kernel-{uuid.uuid4().hex[:12]}")

    return IpcKernelManager


def _prompt(target, exc):
    """The prompt JupyterLab shows beside the failed cell after a Run All of the notebook as the student has it:
    its code cells counted, without the parameters cell papermill injected into the run (``exec_count`` counts it)."""
    import nbformat

    try:
        cells = nbformat.read(target, as_version=4).cells
    except Exception:  # no output notebook to count in: papermill's own count
        return exc.exec_count
    number = 0  # (the output holds papermill's own error banners too, markdown cells, so it is counted, not indexed)
    for cell in cells:
        if cell.cell_type != "code" or "injected-parameters" in cell.get("metadata", {}).get("tags", []):
            continue
        number += 1
        if cell.get("metadata", {}).get("papermill", {}).get("exception"):
            return number
    return exc.exec_count


def _run_one(path, target, params, kernel_manager):
    import papermill

    # The kernel starts in the notebook's folder (nbclient's resources path). papermill's own ``cwd=`` would
    # chdir the whole process, which breaks every relative path of the threads running beside this one.
    try:
        papermill.execute_notebook(str(path), str(target), parameters=params, progress_bar=False,
                                   kernel_manager_class=kernel_manager,
                                   resources={"metadata": {"path": str(path.parent)}})
    except papermill.PapermillExecutionError as exc:
        first = (str(exc.source).strip().splitlines() or [""])[0][:80]
        return NotebookRun(path, target, False, f"cell [{_prompt(target, exc)}] ({first!r}): {exc.ename}: {exc.evalue}")
    except Exception as exc:  # a kernel that died, a corrupt file: report it, go on
        return NotebookRun(path, target if target.exists() else None, False, f"{type(exc).__name__}: {exc}")
    finally:
        _close_thread_loop()
    return NotebookRun(path, target, True)


def _close_thread_loop():
    """Close the event loop that papermill's client made for this worker thread (it never closes it itself)."""
    import asyncio
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            loop = asyncio.get_event_loop_policy().get_event_loop()
        except RuntimeError:
            return
    if not loop.is_running():
        loop.close()


def run_notebooks(out_dir, notebooks=None, parameters=None, progress=True, html=True, jobs=1):
    """Execute notebooks with papermill into ``out_dir`` (with HTML copies), ``jobs`` at a time.

    Each notebook runs in a kernel of its own, in its own folder as working directory, with the
    parameter ``results_file`` pointed into ``out_dir`` so that the run does not touch a student's
    own results file.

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
    jobs : int, optional
        Notebooks executed at once.

    Returns
    -------
    list of NotebookRun
        In the order of ``notebooks``.
    """
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from tqdm.auto import tqdm

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number >= 1, got {jobs!r}")
    out_dir = Path(out_dir).resolve()  # absolute: nothing below depends on the working directory
    out_dir.mkdir(parents=True, exist_ok=True)
    notebooks = find_notebooks() if notebooks is None else [Path(p).resolve() for p in notebooks]
    params = {"results_file": str((out_dir / "flexlab-results.json").resolve())}
    params.update(parameters or {})
    manager = ipc_kernel_manager()
    runs = {}
    with ThreadPoolExecutor(max_workers=jobs) as pool, tqdm(total=len(notebooks), desc="notebooks", unit="nb",
                                                            disable=not progress) as bar:
        futures = {pool.submit(_run_one, path, out_dir / path.name, params, manager): path for path in notebooks}
        for future in as_completed(futures):
            run = future.result()
            if html and run.output is not None and run.output.exists():
                try:
                    _html_copy(run.output)
                except Exception as exc:  # an executed notebook nbconvert cannot render: say so, go on
                    run = dataclasses.replace(run, ok=False, reason=(run.reason + "; " if run.reason else "")
                                              + f"no HTML copy ({type(exc).__name__}: {exc})")
            runs[futures[future]] = run
            bar.update(1)
    return [runs[path] for path in notebooks]


_PROGRESS_BAR = re.compile(r"^\s*[^|]*\d+%\|.*\|\s*\d+/\d+")


def _is_progress_bar(output):
    """A tqdm bar's output (its widget, or its text), which says nothing the next run would repeat."""
    data = output.get("data", {})
    text = output.get("text", "") if output.get("output_type") == "stream" else data.get("text/plain", "")
    return bool(_PROGRESS_BAR.search(text if isinstance(text, str) else "".join(text)))


def refresh_notebooks(notebooks=None, timeout=600):
    """Re-execute notebooks in place (maintainers: after a deliberate change of outputs).

    Uses nbclient directly without timing metadata, and merges each cell's consecutive stream outputs, so the
    committed files change only where outputs change; progress bars are left out of the saved outputs.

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
    from nbconvert.preprocessors import CoalesceStreamsPreprocessor

    notebooks = find_notebooks() if notebooks is None else [Path(p) for p in notebooks]
    for path in notebooks:
        nb = nbformat.read(path, as_version=4)
        NotebookClient(
            nb, timeout=timeout, kernel_name="python3", record_timing=False,
            resources={"metadata": {"path": str(path.parent)}}, kernel_manager_class=ipc_kernel_manager(),
        ).execute()
        nb.metadata.pop("papermill", None)
        for cell in nb.cells:
            cell.metadata.pop("papermill", None)
            cell.metadata.pop("execution", None)
            if cell.cell_type == "code":
                cell.outputs = [o for o in cell.outputs if not _is_progress_bar(o)]
        # a cell's stdout comes in as many outputs as the kernel happened to flush it in (the bars taken out first,
        # whole): merged, a refresh changes the committed file only where the printed text changes
        nb, _ = CoalesceStreamsPreprocessor().preprocess(nb, {})
        _drop_unused_widget_state(nb)
        nbformat.write(nb, path)
    return notebooks


def _drop_unused_widget_state(nb):
    """Keep only the saved widget models that a remaining output shows (directly or through its children)."""
    state = nb.metadata.get("widgets", {}).get("application/vnd.jupyter.widget-state+json", {}).get("state")
    if not state:
        return
    wanted = [o.get("data", {}).get("application/vnd.jupyter.widget-view+json", {}).get("model_id")
              for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    keep, queue = set(), [m for m in wanted if m]
    while queue:
        model = queue.pop()
        if model in keep or model not in state:
            continue
        keep.add(model)
        queue.extend(re.findall(r"IPY_MODEL_([0-9a-f]+)", str(state[model])))
    for model in list(state):
        if model not in keep:
            del state[model]
