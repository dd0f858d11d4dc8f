"""The student edition: what an instructor hands the class (``flexlab edition --out DIR``, ``make edition``).

A course hands its students the exercises, never the instructor's sources. The edition is a folder,
and a zip of it, that works on its own:

* ``notebooks/``: the released notebooks (:mod:`flexlab.course.authoring.release`): no solution, no output, no
  rubric, no saved widget state;
* ``data/``: the rig's constants and the example recordings;
* ``flexlab/``, ``pyproject.toml``, ``constraints.txt``: the package's sources, from the same commit
  as the notebooks, and the pins that made the instructor's outputs (no notebooks, tests or
  benchmarks of the pack);
* ``Makefile``: ``make lab`` installs flexlab with its runtime and the ``lab`` extra (pinned; no test
  tools) into ``.venv/``, copies the exercises into ``work/`` (never over a student's file) and opens
  JupyterLab there; ``environment.yml`` does the same for conda;
* ``README.md``: for the students (set-up, the workflow, the results file, handing in).

The build checks its own result: a solution block, a solution cell, an output or a rubric text in
any notebook of the edition stops it with the notebook named.
"""

from __future__ import annotations

import json
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

from .. import SOURCE_ROOT

__all__ = ["EditionError", "build_edition", "solution_traces"]

_ROOT = SOURCE_ROOT
_MARKER = ".flexlab-edition"
#: What a rebuild keeps of an earlier edition: its git history, a set-up and a workspace tried in it.
_KEPT = {".git", ".venv", "work"}
_SOLUTION_BLOCK = re.compile(r"###\s*BEGIN SOLUTION\s*\n.*?###\s*END SOLUTION", re.S)


class EditionError(RuntimeError):
    """The edition cannot be written (a folder in the way, a solution that would leak)."""


def _rubrics(notebooks):
    """The rubric texts of the sources' written questions (none may appear in the edition)."""
    import nbformat

    found = set()
    for path in notebooks:
        for cell in nbformat.read(path, as_version=4).cells:
            rubric = cell.metadata.get("flexlab", {}).get("rubric")
            if isinstance(rubric, str) and len(rubric) > 20:
                found.add(rubric)
    return found


def solution_traces(folder, rubrics=()):
    """Everything in ``folder`` that would give a solution away: a list of "file: what" strings.

    Looked for: a solution block (``### BEGIN SOLUTION`` ... ``### END SOLUTION``) in any text file;
    in the notebooks, a marker of either kind, a cell tagged ``solution``, an output, an execution
    count, saved widget state; and any of the ``rubrics``.
    """
    traces = []
    for path in sorted(Path(folder).rglob("*")):
        if not path.is_file() or {".venv", ".git", "work"} & set(path.relative_to(folder).parts):
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        where = str(path.relative_to(folder))
        if _SOLUTION_BLOCK.search(text):
            traces.append(f"{where}: a solution block")
        for rubric in rubrics:
            if rubric in text or json.dumps(rubric)[1:-1] in text:
                traces.append(f"{where}: a rubric ({rubric[:40]}...)")
        if path.suffix == ".ipynb":
            nb = json.loads(text)
            for number, cell in enumerate(nb.get("cells", []), start=1):
                source = "".join(cell.get("source", ""))
                if "BEGIN SOLUTION" in source or "END SOLUTION" in source:
                    traces.append(f"{where}: cell {number} holds a solution marker")
                if "solution" in cell.get("metadata", {}).get("tags", []):
                    traces.append(f"{where}: cell {number} is tagged solution")
                if cell.get("outputs") or cell.get("execution_count"):
                    traces.append(f"{where}: cell {number} has outputs")
            if nb.get("metadata", {}).get("widgets"):
                traces.append(f"{where}: saved widget state")
    return traces


def _requirements():
    """(runtime, lab) requirement strings from pyproject.toml."""
    import tomllib

    project = tomllib.loads((_ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    return project["dependencies"], project["optional-dependencies"]["lab"]


def _environment_yml():
    runtime, lab = _requirements()
    lines = ["# Conda environment for the flexible-shaft lab (conda-forge): the package and JupyterLab.",
             "#   conda env create -f environment.yml && conda activate flexlab-lab",
             "#   pip install --no-deps -e . && flexlab workspace work && jupyter lab work",
             "# The pinned versions of the instructor's environment are in constraints.txt.",
             "name: flexlab-lab", "channels:", "  - conda-forge", "dependencies:", "  - python>=3.11", "  - pip"]
    lines += [f"  - {requirement}" for requirement in runtime + lab]
    return "\n".join(lines) + "\n"


MAKEFILE = """\
# The flexible-shaft lab: set up and open your workspace.
#   make lab      set up (the first time, a few minutes), then open JupyterLab in work/
#   make setup    set up without opening JupyterLab: .venv/ with what the notebooks need (installed again only
#                 when a new version of this folder needs other packages), and the exercises copied into work/
#                 (new ones added, never over your own files)
#   make handin   zip your notebooks and results into hand-in.zip, to hand in
#   make clean    remove .venv/ (your work/ stays as it is)

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
WORKSPACE ?= work
# the set-up is named by what it installs, by content: unpacking a new version over this folder reinstalls only
# when pyproject.toml or constraints.txt really changed, whatever the files' times say
DEPS := $(shell $(PYTHON) -c 'import hashlib; print(hashlib.sha256(open("pyproject.toml", "rb").read() + open("constraints.txt", "rb").read()).hexdigest()[:16])' 2>/dev/null)
STAMP := $(VENV)/.flexlab-installed-$(DEPS)

.PHONY: lab setup handin clean

$(STAMP):
\t@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "the lab needs Python 3.11 or newer: run make with PYTHON=python3.11 (or newer)")'
\t$(PYTHON) -m venv $(VENV)
\t$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e ".[lab]"
\t@# compiled here, once, on every core (pip compiles one file after the other): a kernel where
\t@# PYTHONDONTWRITEBYTECODE is set (containers, some hubs) would otherwise compile scipy and control every time
\t$(BIN)/python -m compileall -q -j 0 $(VENV)/lib flexlab
\t@rm -f $(VENV)/.flexlab-installed*
\t@touch $@

# root (a container) must say so to JupyterLab; everyone else starts it plainly
ROOT_FLAG := $(if $(filter 0,$(shell id -u 2>/dev/null)),--allow-root,)

setup: $(STAMP)
\t$(BIN)/flexlab workspace $(WORKSPACE)

lab: setup
\t$(BIN)/jupyter lab $(ROOT_FLAG) $(WORKSPACE)

handin: $(STAMP)
\t$(BIN)/flexlab handin $(WORKSPACE)

clean:
\trm -rf $(VENV)
"""

README = """\
# The flexible-shaft lab

Two flywheels on a torsional spring, a drive motor and a load motor: in these notebooks you model the
shaft, find its antiresonance and resonance, design a PI speed controller, and verify model and
controller on the rig (a virtual rig stands in for the hardware, close to the model but not equal to it).
There is one notebook per task of the lab manual, 01 to 11, and 12, an extension beyond it (its points are
reported apart).

## Set up and open

You need Python 3.11 or newer and `make` (on Windows: WSL, or the conda way below).

```sh
make lab
```

`make lab` is `make setup` followed by JupyterLab. **`make setup`** does two things:

1. it sets up `.venv/`, a Python environment of this folder's own with exactly the packages the notebooks
   need (pinned in `constraints.txt`; a few minutes, the first time only: later runs find it ready);
2. it copies the exercises from `notebooks/` into `work/`, your workspace: new notebooks are added, and a
   file of yours there is never overwritten.

Run `make lab` whenever you come back. With conda instead: `conda env create -f environment.yml`,
`conda activate flexlab-lab`, `pip install --no-deps -e .`, then `flexlab workspace work` and
`jupyter lab work`.

On the course's JupyterHub there is nothing to install: the link your instructor gives you opens the
notebooks in JupyterLab, in `flexlab-lab/notebooks/` (the folder is named after the course's repository).
There you work in those notebooks themselves (there is no `work/`): clicking the link again brings a new
version in and keeps what you wrote (where you and your instructor changed the same lines, yours wins; a
notebook you deleted comes back). To hand in, download your notebooks and `flexlab-results.json` from
JupyterLab's file browser (right-click, Download) and upload them as your course asks.

## How you work

- **Work only in `work/`.** The notebooks in `notebooks/` are the pristine copies that `make setup` copies
  from; what you write goes into `work/`.
- **Each notebook** opens with the task's purpose and one cell of parameters. Every question has its own
  place right after it: a code cell marked `# Your code here` for a computed answer, a markdown cell
  `Your answer (N points)` for a written one. Write your written answer into that cell (it carries what
  pairs it with its question); more cells of your own right after it are read with it.
- **Check as you go.** After each computed answer a check cell (`check(...)`) says whether it is right,
  with a hint about what is wrong if not, but never the expected value. It gives the same verdict the
  grader will. Numbers count to three significant figures, a transfer function in any form (`tf`, `ss`,
  `zpk`, any realisation) by its frequency response, recordings and measurements by their content: run
  them, do not edit them.
- **Your results** (task 7's design, your measured frequencies, ...) are saved to
  `work/flexlab-results.json`, where later tasks pick them up: task 10 verifies *your* task-7 design on
  the rig, so run notebook 07 to its last cell before notebook 10. Task 11 sums them all up.

## Handing in

1. Run each notebook from top to bottom (Run All) and save it.
2. `make handin` writes `hand-in.zip`: your notebooks in `work/` under their released names
   (`01_transfer_functions.ipynb` ... `11_conclusion.ipynb`, and `12_model_identification.ipynb` if you did
   the extension) and `work/flexlab-results.json`. It says what it left out and which notebooks have cells
   that never ran. (Zipping the whole `work/` folder yourself is fine too.)
3. Upload `hand-in.zip` as your course asks (its LMS assignment, say). Handing in again replaces the earlier
   one.

Keep the names: the grader finds a task by its file name, and of two notebooks of one task only the one
with the released name counts. **`NN_name.update.ipynb` files are never counted** (see below). A late
hand-in is graded all the same, with the course's late policy.

## A new version of the lab

When your instructor publishes a new version (a fix, a new task), get it the way you got this one:

- *a zip*: unpack it over this folder (the same place, replacing files). `work/` is not in the zip, so your
  work stays as it is;
- *git*: `git pull`.

Then run `make setup` (or `make lab`). It installs packages again only if the new version needs other ones
(by the files' content), adds new notebooks to `work/`, and for a notebook that changed it writes the new
version **beside** yours as `NN_name.update.ipynb`, opening with a list of what changed (cells added,
changed or removed, by heading). Your own notebook is never touched: copy what you need from the update
into it, or rename yours, rename the update to the released name, and go on there.

## Something does not work

- `make: command not found` or a Python older than 3.11: install them, or use the conda way.
- A check says a value is close but not precise enough: use more digits or the exact constants.
- To start a notebook afresh: rename yours, run `make setup` again, and the released version is copied in.
"""


def _copy_package(target):
    def ignore(folder, names):
        return {n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo"))}

    shutil.copytree(_ROOT / "flexlab", target / "flexlab", ignore=ignore)
    (target / "data").mkdir()
    shutil.copy(_ROOT / "data" / "lab_params.toml", target / "data" / "lab_params.toml")
    if (_ROOT / "data" / "recordings").is_dir():
        shutil.copytree(_ROOT / "data" / "recordings", target / "data" / "recordings")
    for name in ("pyproject.toml", "constraints.txt"):
        shutil.copy(_ROOT / name, target / name)


def build_edition(out_dir, notebooks=None, make_zip=True):
    """Write the student edition into ``out_dir`` (and ``out_dir.zip``); return the folder.

    Parameters
    ----------
    out_dir : str or Path
        A new or empty folder, or an earlier edition (its files replaced; its ``.git``, ``.venv`` and
        ``work`` kept, so a published repository takes the new release as a commit).
    notebooks : list of Path, optional
        The source notebooks; default: the pack's.
    make_zip : bool
        Also write ``out_dir.zip`` (the folder inside it by its name).

    Raises
    ------
    EditionError
        If ``out_dir`` holds something that is not an earlier edition, or the edition would hold a
        solution (naming where).
    """
    from .notebooks import find_notebooks
    from .release import release_notebooks

    out = Path(out_dir)
    if out.exists():
        if not out.is_dir():
            raise EditionError(f"--out {out} is a file; it must be a folder")
        if any(out.iterdir()) and not (out / _MARKER).is_file():
            raise EditionError(f"--out {out} holds files that are not a student edition: choose a new folder")
    sources = find_notebooks() if notebooks is None else [Path(p) for p in notebooks]
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".edition-", dir=out.parent))  # the new edition, checked before it lands
    try:
        _copy_package(staging)
        release_notebooks(staging / "notebooks", sources)
        (staging / "Makefile").write_text(MAKEFILE, encoding="utf-8")
        (staging / "README.md").write_text(README, encoding="utf-8")
        (staging / "environment.yml").write_text(_environment_yml(), encoding="utf-8")
        (staging / ".gitignore").write_text(".venv/\nwork/\nhand-in.zip\n__pycache__/\n*.egg-info/\n.ipynb_checkpoints/\n",
                                            encoding="utf-8")
        (staging / _MARKER).write_text("a flexlab student edition (flexlab edition); safe to rebuild\n", encoding="utf-8")
        traces = solution_traces(staging, _rubrics(sources))
        if traces:
            raise EditionError("the edition would give solutions away: " + "; ".join(traces[:10]))
        out.mkdir(exist_ok=True)
        for old in out.iterdir():  # an earlier edition: its files go, its git history and set-up stay
            if old.name not in _KEPT:
                shutil.rmtree(old) if old.is_dir() and not old.is_symlink() else old.unlink()
        for new in staging.iterdir():
            new.rename(out / new.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    if make_zip:
        archive = Path(f"{out}.zip")
        archive.unlink(missing_ok=True)
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as bundle:
            for path in sorted(out.rglob("*")):
                relative = path.relative_to(out)
                if relative.parts[0] in _KEPT or not path.is_file():
                    continue
                bundle.write(path, Path(out.name) / relative)
    return out
