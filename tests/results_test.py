"""Tests of flexlab.results: the results file that notebooks hand on."""

import json

import control
import numpy as np
import pytest

from flexlab import get_result, load_results, save_results, transfer_functions
from flexlab.results import to_jsonable


def test_round_trip_and_merge(tmp_path):
    path = tmp_path / "results.json"
    G, _ = transfer_functions()
    save_results(1, {"G": G, "gain": np.float64(22.7)}, path)
    save_results(1, {"other": 3}, path)
    save_results(7, {"Kp": 0.256}, path)
    data = load_results(path)
    assert set(data) == {"task01", "task07"}
    assert data["task01"]["gain"] == 22.7 and data["task01"]["other"] == 3
    np.testing.assert_allclose(data["task01"]["G"]["num"], G.num[0][0])
    np.testing.assert_allclose(data["task01"]["G"]["den"], G.den[0][0])
    assert get_result(7, "Kp", path=path) == 0.256
    assert not [p for p in tmp_path.iterdir() if p.name != "results.json"], "temporary file left behind"


def test_the_results_file_gets_the_permissions_of_the_students_other_files(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        notebook = tmp_path / "01_transfer_functions.ipynb"
        notebook.write_text("{}")
        path = tmp_path / "flexlab-results.json"
        save_results(7, {"Kp": 0.256}, path)
        assert stat.S_IMODE(path.stat().st_mode) == stat.S_IMODE(notebook.stat().st_mode) == 0o644
        path.chmod(0o640)  # a mode the student chose is kept when the file is written again
        save_results(7, {"Ki": 2.1}, path)
        assert stat.S_IMODE(path.stat().st_mode) == 0o640 and get_result(7, "Kp", path=path) == 0.256
    finally:
        os.umask(old)


def test_complex_values_become_pairs():
    assert to_jsonable(np.array([1 + 2j, 3 - 1j])) == [[1.0, 2.0], [3.0, -1.0]]
    assert to_jsonable((np.int32(2), True, None, "x")) == [2, True, None, "x"]


def test_defaults_when_absent(tmp_path):
    path = tmp_path / "none.json"
    assert load_results(path) == {}
    assert get_result(7, "Kp", default=0.3, path=path) == 0.3


def test_unsaveable_values_are_refused(tmp_path):
    with pytest.raises(TypeError, match="cannot save a result of type object"):
        save_results(1, {"x": object()}, tmp_path / "r.json")
    with pytest.raises(TypeError, match="only single-input single-output systems can be saved"):
        to_jsonable(control.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]))


def test_any_lti_form_is_saved_as_its_transfer_function(tmp_path):
    from flexlab import state_space

    G, _ = transfer_functions()
    saved = save_results(1, {"G": state_space()[0, 0], "H": control.zpk([], [-1], 2)}, tmp_path / "r.json")
    assert np.allclose(np.polyval(saved["G"]["num"], 2j) / np.polyval(saved["G"]["den"], 2j), G(2j))
    assert len(saved["G"]["num"]) == 3  # clean: no round-off debris in front of s^3
    assert saved["H"] == {"num": [2.0], "den": [1.0, 1.0]}


@pytest.mark.parametrize("task", [0, 13, "1", 1.0, True])
def test_task_number_is_checked(tmp_path, task):
    with pytest.raises(ValueError, match="task must be a task number from 1 to 12"):
        save_results(task, {}, tmp_path / "r.json")


def test_corrupt_file_is_reported_not_overwritten(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="is not valid JSON"):
        save_results(1, {"x": 1}, path)
    assert path.read_text() == "{not json"
    path.write_text(json.dumps([1, 2]))
    with pytest.raises(ValueError, match="must hold a JSON object"):
        load_results(path)


def test_summarise_fills_in_what_is_missing(tmp_path):
    from flexlab import summarise

    rows = {r["quantity"]: r for r in summarise({})}
    assert rows["antiresonance [rad/s]"]["model"] == "4.99" and rows["antiresonance [rad/s]"]["rig"] == "—"
    results = {"task08": {"antiresonance": 5.05, "resonance": 7.19}, "task07": {"Kp": 0.25, "Ki": 2.0},
               "task09": {"input_step_ratios": [0.96, 0.98]}}
    rows = {r["quantity"]: r for r in summarise(results)}
    assert rows["resonance [rad/s]"]["rig"] == "7.19"
    assert rows["PI design Kp [V s/rad], Ki [1/s]"]["model"] == "0.2500, 2.0000"
    assert rows["steady speed, rig / model"]["rig"] == "0.960 to 0.980"
