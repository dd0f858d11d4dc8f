"""The student edition: nothing in it gives a solution away, and it works alone in an empty folder."""

import json
import zipfile
from pathlib import Path

import pytest

from flexlab.course.authoring.edition import _rubrics, build_edition, solution_traces
from flexlab.course.authoring.notebooks import find_notebooks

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
    readme = (edition / "README.md").read_text()
    for told in ("make lab", "make setup", "make handin", "hand-in.zip", "flexlab-results.json",
                 "`NN_name.update.ipynb` files are never counted", "unpack it over this folder", "`work/` is not in "
                 "the zip"):
        assert told in readme, told
    assert "hand-in.zip" in (edition / ".gitignore").read_text()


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


# The edition set up in an empty folder with its own make setup, answered, handed in and graded: the whole path,
# in tests/course/course_path_test.py.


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
