"""The student edition: nothing in it gives a solution away, and it works alone in an empty folder."""

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import nbformat
import pytest

from flexlab.course.edition import _rubrics, build_edition, solution_traces
from flexlab.course.notebooks import NOTEBOOKS_DIR, find_notebooks

RUBRICS = _rubrics(find_notebooks())


@pytest.fixture(scope="module")
def edition(tmp_path_factory):
    return build_edition(tmp_path_factory.mktemp("published") / "flexlab-lab")


def test_the_edition_holds_what_a_student_needs(edition):
    assert sorted(p.name for p in (edition / "notebooks").glob("*.ipynb")) == [p.name for p in find_notebooks()]
    for name in ("README.md", "Makefile", "environment.yml", "pyproject.toml", "constraints.txt",
                 "data/lab_params.toml", "flexlab/__init__.py"):
        assert (edition / name).is_file(), name
    assert not [p for p in edition.rglob("*") if p.name in ("tests", "benchmarks", ".ci") or p.suffix == ".pyc"]
    makefile = (edition / "Makefile").read_text()
    assert '".[lab]"' in makefile and "test" not in makefile.replace("the first time", "")
    assert "make lab" in (edition / "README.md").read_text()


def test_nothing_in_the_folder_or_the_zip_gives_a_solution_away(edition, tmp_path):
    assert RUBRICS and solution_traces(edition, RUBRICS) == []
    with zipfile.ZipFile(edition.with_suffix(".zip")) as archive:
        assert all(name.startswith("flexlab-lab/") for name in archive.namelist())
        archive.extractall(tmp_path)
    assert solution_traces(tmp_path / "flexlab-lab", RUBRICS) == []
    planted = tmp_path / "flexlab-lab" / "notebooks" / "01_transfer_functions.ipynb"  # the search can fail
    nb = json.loads(planted.read_text())
    nb["cells"][3]["source"] = "### BEGIN SOLUTION\nG = 1\n### END SOLUTION\n"
    planted.write_text(json.dumps(nb))
    assert solution_traces(tmp_path / "flexlab-lab", RUBRICS)


def answered(released, source):
    """The released notebook with the instructor's answers in its answer places (cell by cell)."""
    for mine, theirs in zip(released.cells, source.cells):
        if mine.cell_type == "code" and mine.source != theirs.source:
            mine.source = theirs.source  # the solution, as the source has it
    return released


RUN = """
import sys, nbformat
from nbclient import NotebookClient
from flexlab.course.notebooks import ipc_kernel_manager
nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": sys.argv[2]}},
               kernel_manager_class=ipc_kernel_manager()).execute()
nbformat.write(nb, sys.argv[1])
"""


def test_the_edition_works_alone_in_an_empty_folder(edition, tmp_path):
    student = tmp_path / "downloads" / "flexlab-lab"
    shutil.copytree(edition, student)
    done = subprocess.run(["make", "setup"], cwd=student, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    python = student / ".venv" / "bin" / "python"
    found = subprocess.run([str(python), "-c", "import flexlab, sys; print(flexlab.__file__); "
                            "import importlib.util as u; print(u.find_spec('pytest') is None, u.find_spec('papermill') is None)"],
                           capture_output=True, text=True, check=True, cwd=student).stdout.split()
    assert found[0].startswith(str(student)) and found[1:] == ["True", "True"]  # its own package, no test tools
    for name in ("01_transfer_functions.ipynb", "04_poles_and_zeros.ipynb"):
        mine = student / "work" / name
        nb = answered(nbformat.read(mine, as_version=4), nbformat.read(NOTEBOOKS_DIR / name, as_version=4))
        nbformat.write(nb, mine)
        run = subprocess.run([str(python), "-c", RUN, str(mine), str(mine.parent)], capture_output=True, text=True,
                             timeout=600, cwd=student)
        assert run.returncode == 0, run.stderr[-3000:]
        text = "".join(o.get("text", "") for c in nbformat.read(mine, as_version=4).cells if c.cell_type == "code"
                       for o in c.get("outputs", []))
        assert "✔" in text and "✘" not in text, text[-2000:]


def test_a_rebuild_keeps_the_published_repositorys_history(tmp_path):
    folder = build_edition(tmp_path / "course", make_zip=False)
    (folder / ".git").mkdir()
    (folder / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (folder / "notebooks" / "stale.ipynb").write_text("{}")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "thesis.tex").write_text("mine")
    build_edition(folder, make_zip=True)
    assert (folder / ".git" / "HEAD").read_text() == "ref: refs/heads/main\n"
    assert not (folder / "notebooks" / "stale.ipynb").exists()
    assert Path(f"{folder}.zip").is_file() and not [n for n in zipfile.ZipFile(f"{folder}.zip").namelist() if "/.git/" in n]
    with pytest.raises(Exception, match="not a student edition"):
        build_edition(tmp_path / "other")
    assert (tmp_path / "other" / "thesis.tex").read_text() == "mine"
