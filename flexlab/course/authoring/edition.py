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

__all__ = ["EditionError", "TEMPLATES", "build_edition", "solution_traces", "template"]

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


#: The edition's own files, kept as files (a Makefile with its tabs, a README as Markdown): name in the edition ->
#: template in templates/edition/.
TEMPLATES = {"Makefile": "Makefile", "README.md": "README.md", ".gitignore": "gitignore"}
_TEMPLATE_FOLDER = Path(__file__).resolve().parent / "templates" / "edition"


def template(name):
    """The text of the edition's file ``name`` (a key of :data:`TEMPLATES`)."""
    return (_TEMPLATE_FOLDER / TEMPLATES[name]).read_text(encoding="utf-8")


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
        for name in TEMPLATES:
            (staging / name).write_text(template(name), encoding="utf-8")
        (staging / "environment.yml").write_text(_environment_yml(), encoding="utf-8")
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
