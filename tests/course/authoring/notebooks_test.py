"""Tests of flexlab.course.authoring.notebooks: headless runs (several at once) and the maintainers' refresh."""

import re

import nbformat
import pytest

from flexlab.cli import main
from flexlab.course.authoring.notebooks import _drop_unused_widget_state, _is_progress_bar, find_notebooks


def notebook(path, *sources):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in sources])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)
    return path


def test_run_executes_notebooks_side_by_side_and_reports_failures(tmp_path, capsys):
    folder = tmp_path / "nbs"
    folder.mkdir()
    notebook(folder / "01_ok.ipynb", "print('fine')")
    notebook(folder / "02_bad.ipynb", "1 / 0")
    notebook(folder / "03_ok.ipynb", "import time\ntime.sleep(0.5)\nprint('also fine')")
    assert main(["run", "--notebooks", str(folder), "--out", str(tmp_path / "out"), "--jobs", "2",
                 "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "2 of 3 notebooks ran" in out
    assert re.search(r"FAILED 02_bad.ipynb: cell \[\d+\] \('1 / 0'\): ZeroDivisionError: division by zero", out)
    for name in ("01_ok", "02_bad", "03_ok"):
        assert (tmp_path / "out" / f"{name}.html").exists()
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--notebooks", str(folder), "--out", str(tmp_path / "o"), "--jobs", "0"])
    assert exit_info.value.code == 2 and "--jobs must be a whole number >= 1" in capsys.readouterr().err


def test_find_notebooks_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_notebooks(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no task notebooks"):
        find_notebooks(tmp_path)


def test_refresh_leaves_progress_bars_and_their_widget_state_out():
    bar = {"output_type": "display_data", "data": {"text/plain": "frequency response: 100%|██████| 40/40 frequencies",
                                                   "application/vnd.jupyter.widget-view+json": {"model_id": "a1"}}}
    kept = {"output_type": "display_data", "data": {"text/plain": "PITuner(...)",
                                                    "application/vnd.jupyter.widget-view+json": {"model_id": "b2"}}}
    assert _is_progress_bar(bar) and not _is_progress_bar(kept)
    assert not _is_progress_bar({"output_type": "stream", "text": "peak |u| = 15.1 V (within ±18 V)"})
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x")])
    nb.cells[0].outputs = [nbformat.from_dict(kept)]
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {
        "a1": {"state": {"layout": "IPY_MODEL_a3"}}, "a3": {}, "b2": {"state": {"children": ["IPY_MODEL_b4"]}},
        "b4": {"state": {"layout": "IPY_MODEL_b5"}}, "b5": {}}}}
    _drop_unused_widget_state(nb)
    assert set(nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]) == {"b2", "b4", "b5"}


def test_refresh_merges_what_a_cell_printed_in_several_flushes(tmp_path):
    """A cell's stdout arrives in as many outputs as the kernel flushed it in (notebook 12's design table came out
    in one or in three, run to run): the refresh keeps one per run of the same stream, so a committed notebook
    changes only where its text does. Streams of another name between them stay where they were."""
    from flexlab.course.authoring.notebooks import refresh_notebooks

    path = notebook(tmp_path / "01_streams.ipynb",
                    "import sys, time\nprint('a', flush=True)\ntime.sleep(0.3)\nprint('b', flush=True)\n"
                    "time.sleep(0.3)\nprint('c')",
                    "import sys, time\nprint('x', flush=True)\ntime.sleep(0.3)\nprint('warned', file=sys.stderr, "
                    "flush=True)\ntime.sleep(0.3)\nprint('y')",
                    # a progress bar (the pack's: tqdm.auto's widget) between two prints: taken out before the merge,
                    # which then joins them
                    "import time\nfrom tqdm.auto import tqdm\nprint('p', flush=True)\ntime.sleep(0.3)\n"
                    "for _ in tqdm(range(3), desc='frequency response', "
                    "bar_format='{l_bar}{bar}| {n_fmt}/{total_fmt} frequencies'):\n    time.sleep(0.1)\n"
                    "time.sleep(0.3)\nprint('q')")
    refresh_notebooks([path])
    first, second, third = nbformat.read(path, as_version=4).cells
    assert [(o.name, o.text) for o in first.outputs] == [("stdout", "a\nb\nc\n")]
    assert [(o.name, o.text) for o in second.outputs] == [("stdout", "x\n"), ("stderr", "warned\n"), ("stdout", "y\n")]
    assert [(o.name, o.text) for o in third.outputs] == [("stdout", "p\nq\n")]
