"""Tests of flexlab.course.authoring.release: the student version, generated from the sources, and the workspace."""

import json

import nbformat
import pytest

from flexlab.cli import main
from flexlab.course.authoring.notebooks import find_notebooks
from flexlab.course.authoring.release import MANIFEST, STUB, release_notebook, strip_solution_code, update_workspace

NOTEBOOKS = find_notebooks()


def solution_lines(nb):
    """Every substantial line of solution code and of written answers in a source notebook."""
    lines = set()
    for cell in nb.cells:
        if cell.cell_type == "code":
            inside = False
            for line in cell.source.splitlines():
                if line.strip() == "### BEGIN SOLUTION":
                    inside = True
                elif line.strip() == "### END SOLUTION":
                    inside = False
                elif inside and len(line.strip()) > 12:
                    lines.add(line.strip())
        elif "solution" in cell.metadata.get("tags", []):
            lines.update(line.strip() for line in cell.source.splitlines() if len(line.strip()) > 25)
    return lines


def test_strip_solution_code_keeps_the_rest_and_the_indentation():
    source = "x = 1\nif x:\n    ### BEGIN SOLUTION\n    y = 2\n    ### END SOLUTION\nprint(y)"
    assert strip_solution_code(source) == f"x = 1\nif x:\n    {STUB}\nprint(y)"
    for bad in ("### BEGIN SOLUTION\ny = 1", "y = 1\n### END SOLUTION", "### BEGIN PROMPT\n# y\n### END SOLUTION",
                "### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION"):
        with pytest.raises(ValueError, match="without|inside"):
            strip_solution_code(bad)


def test_a_prompt_replaces_the_solution_without_a_stub():
    source = ("if missing:\n    ### BEGIN PROMPT\n    # raise RuntimeError('do task 7 first')\n    ### END PROMPT\n"
              "    ### BEGIN SOLUTION\n    value = 1\n    ### END SOLUTION\nprint(value)")
    assert strip_solution_code(source) == "if missing:\n    raise RuntimeError('do task 7 first')\nprint(value)"
    namespace = {"missing": True}
    exec(source, namespace)  # in the source the prompt is a comment: the instructor's copy runs the solution
    assert namespace["value"] == 1


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_release_leaves_no_solution_anywhere(path):
    source = nbformat.read(path, as_version=4)
    released = release_notebook(source)
    text = nbformat.writes(released)
    for line in solution_lines(source):
        assert line not in text, f"solution text left in the release: {line!r}"
    assert "BEGIN SOLUTION" not in text and "BEGIN PROMPT" not in text and "widgets" not in released.metadata
    assert "rubric" not in text
    assert set(released.metadata) <= {"kernelspec", "language_info", "flexlab"}
    assert released.metadata["flexlab"]["task"] == source.metadata["flexlab"]["task"]
    for cell in released.cells:
        assert "solution" not in cell.metadata.get("tags", [])
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
    answers = [c for c in released.cells if "answer" in c.metadata.get("tags", [])]
    sources = [c for c in source.cells if "solution" in c.metadata.get("tags", [])]
    assert len(answers) == len(sources)
    for answer, original in zip(answers, sources):
        meta = original.metadata["flexlab"]
        assert answer.metadata["flexlab"] == {"question": meta["question"], "points": meta["points"]}
        assert f"({meta['points']:g} point" in answer.source  # the student sees what the question is worth
    # the source is untouched
    assert nbformat.writes(source) == nbformat.writes(nbformat.read(path, as_version=4))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_releasing_a_released_notebook_changes_nothing(path):
    # the edition's own make lab releases its (released) notebooks into work/ again: cell for cell, metadata included
    once = release_notebook(nbformat.read(path, as_version=4))
    twice = release_notebook(once)
    assert nbformat.writes(twice) == nbformat.writes(once)
    assert [c.metadata for c in twice.cells] == [c.metadata for c in once.cells]
    assert any("flexlab" in c.metadata for c in twice.cells) == any(
        "solution" in c.metadata.get("tags", []) for c in nbformat.read(path, as_version=4).cells)


def test_release_command_writes_every_notebook(tmp_path, capsys):
    assert main(["release", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.ipynb")) == [p.name for p in NOTEBOOKS]
    assert "released 12 notebooks" in capsys.readouterr().out


def test_the_workspace_is_released_once_and_never_overwritten(tmp_path, capsys):
    sources = tmp_path / "sources"
    sources.mkdir()
    for path in NOTEBOOKS[:3]:
        (sources / path.name).write_bytes(path.read_bytes())
    work = tmp_path / "work"
    first = update_workspace(work, find_notebooks(sources))
    assert [c.action for c in first] == ["added"] * 3
    assert json.loads((work / MANIFEST).read_text()).keys() == {p.name for p in NOTEBOOKS[:3]}
    # the student works on notebook 01 ...
    mine = work / NOTEBOOKS[0].name
    nb = nbformat.read(mine, as_version=4)
    nb.cells.append(nbformat.v4.new_markdown_cell("my notes"))
    nbformat.write(nb, mine)
    edited = mine.read_bytes()
    # ... and nothing changes on the next run, edited or not
    assert [c.action for c in update_workspace(work, find_notebooks(sources))] == ["unchanged"] * 3
    assert mine.read_bytes() == edited
    # a new notebook in the sources is added; a changed one is written beside the student's, never over it
    (sources / NOTEBOOKS[3].name).write_bytes(NOTEBOOKS[3].read_bytes())
    changed = nbformat.read(sources / NOTEBOOKS[0].name, as_version=4)
    changed.cells.insert(1, nbformat.v4.new_markdown_cell("An erratum."))
    nbformat.write(changed, sources / NOTEBOOKS[0].name)
    actions = {c.name: c.action for c in update_workspace(work, find_notebooks(sources))}
    assert actions == {NOTEBOOKS[0].name: "updated", NOTEBOOKS[1].name: "unchanged", NOTEBOOKS[2].name: "unchanged",
                       NOTEBOOKS[3].name: "added"}
    assert mine.read_bytes() == edited
    fresh = work / NOTEBOOKS[0].name.replace(".ipynb", ".update.ipynb")
    assert "An erratum." in fresh.read_text()
    # it opens with what changed against the version the student's copy came from, by heading
    note = nbformat.read(fresh, as_version=4).cells[0]
    assert note.metadata["tags"] == ["flexlab-update-note"]
    heading = nbformat.read(NOTEBOOKS[0], as_version=4).cells[0].source.splitlines()[0].lstrip("# ")
    assert f"- added: a markdown cell under *{heading}*" in note.source
    assert note.source.count("- ") == 1 and "is not" in note.source  # one change; the update copy is not graded
    # announced once: the next run has nothing new to say
    assert {c.action for c in update_workspace(work, find_notebooks(sources))} == {"unchanged"}
    assert mine.read_bytes() == edited


def test_an_update_lists_the_changed_and_removed_cells_and_reads_old_workspaces(tmp_path):
    sources = tmp_path / "sources"
    sources.mkdir()
    (sources / NOTEBOOKS[2].name).write_bytes(NOTEBOOKS[2].read_bytes())
    work = tmp_path / "work"
    update_workspace(work, find_notebooks(sources))
    changed = nbformat.read(sources / NOTEBOOKS[2].name, as_version=4)
    question = next(i for i, c in enumerate(changed.cells) if c.source.startswith("## Question 3.2"))
    changed.cells[question].source += "\n\n(Hint: count the bends.)"
    removed = next(i for i, c in enumerate(changed.cells) if c.source.startswith("## Question 3.3"))
    del changed.cells[removed + 2]  # the answer place of 3.3
    nbformat.write(changed, sources / NOTEBOOKS[2].name)
    update_workspace(work, find_notebooks(sources))
    note = nbformat.read(work / NOTEBOOKS[2].name.replace(".ipynb", ".update.ipynb"), as_version=4).cells[0].source
    assert "- changed: a markdown cell under *Question 3.2" in note
    assert "- removed: a markdown cell under *Question 3.3" in note and note.count("\n- ") == 2
    # a workspace recorded by an older edition (a digest only): compared with the student's copy, answers aside
    manifest = json.loads((work / MANIFEST).read_text())
    manifest[NOTEBOOKS[2].name] = "0" * 64
    (work / MANIFEST).write_text(json.dumps(manifest))
    mine = nbformat.read(work / NOTEBOOKS[2].name, as_version=4)
    for cell in mine.cells:
        if "answer" in cell.metadata.get("tags", []):
            cell.source = "my answer"
    nbformat.write(mine, work / NOTEBOOKS[2].name)
    update_workspace(work, find_notebooks(sources))
    note = nbformat.read(work / NOTEBOOKS[2].name.replace(".ipynb", ".update.ipynb"), as_version=4).cells[0].source
    assert "against your notebook" in note and "- changed: a markdown cell under *Question 3.2" in note
    assert "Question 3.1" not in note  # the student's answers are not the instructor's changes


def test_the_workspace_command(tmp_path, capsys):
    work = tmp_path / "work"
    assert main(["workspace", str(work)]) == 0
    assert "added 12 notebooks" in capsys.readouterr().out
    assert main(["workspace", str(work)]) == 0
    assert "up to date" in capsys.readouterr().out
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit) as exit_info:
        main(["workspace", str(tmp_path / "file")])
    assert exit_info.value.code == 2 and "is a file" in capsys.readouterr().err


def test_hand_in_zips_the_students_notebooks_and_says_what_it_left_out(tmp_path, capsys):
    from flexlab.course.authoring.release import hand_in

    sources = tmp_path / "sources"
    sources.mkdir()
    for path in NOTEBOOKS[:3]:
        (sources / path.name).write_bytes(path.read_bytes())
    work = tmp_path / "work"
    update_workspace(work, find_notebooks(sources))
    mine = nbformat.read(work / NOTEBOOKS[0].name, as_version=4)
    mine.cells.append(nbformat.v4.new_markdown_cell("my notes"))
    nbformat.write(mine, work / NOTEBOOKS[0].name)  # touched, never run
    (work / NOTEBOOKS[1].name.replace(".ipynb", ".update.ipynb")).write_text("{}")
    (work / "flexlab-results.json").write_text("{}")
    (work / "scratch.py").write_text("x = 1")
    zipped, names, notes = hand_in(work)
    assert zipped == tmp_path / "hand-in.zip"
    assert names == [f"work/{NOTEBOOKS[0].name}", "work/flexlab-results.json"]
    import zipfile

    assert zipfile.ZipFile(zipped).namelist() == names
    text = "\n".join(notes)
    assert "update copy is not graded" in text and f"left out {NOTEBOOKS[1].name}: untouched" in text
    assert f"{NOTEBOOKS[0].name}: " in text and "never ran" in text
    assert main(["handin", str(work), "--out", str(tmp_path / "mine.zip")]) == 0
    assert "mine.zip: 2 files" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["handin", str(tmp_path / "nowhere")])
    assert "not a folder: run make lab first" in capsys.readouterr().err


def test_every_released_notebook_runs_through_with_its_required_answers(tmp_path):
    """Run All, as a student does it, on every released notebook with its required answers filled in and its
    optional ones left as released (they must not raise: 07's save cell and then notebook 10 depend on it), in
    the order of the tasks, sharing one workspace and its results file."""
    from nbclient import NotebookClient

    from flexlab.course.authoring.notebooks import ipc_kernel_manager

    work = tmp_path / "work"
    update_workspace(work)
    failures = []
    for source_path in NOTEBOOKS:
        mine = work / source_path.name
        nb = nbformat.read(mine, as_version=4)
        source = nbformat.read(source_path, as_version=4)
        for cell, theirs in zip(nb.cells, source.cells):
            optional = cell.source.lstrip().startswith("# Your code here (optional)")
            if cell.cell_type == "code" and STUB in cell.source and not optional:
                cell.source = theirs.source
        assert not any(STUB in c.source for c in nb.cells if c.cell_type == "code"
                       and c.source.lstrip().startswith("# Your code here (optional)")), "an optional stub raises"
        NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
                       resources={"metadata": {"path": str(work)}}, kernel_manager_class=ipc_kernel_manager()).execute()
        errors = [(i + 1, c.source.splitlines()[0], o.get("ename")) for i, c in enumerate(nb.cells)
                  if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
        if errors:
            failures.append((source_path.name, errors))
    assert not failures, failures
