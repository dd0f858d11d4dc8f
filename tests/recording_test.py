"""Tests of flexlab.recording: the Recording type and its CSV format."""

import math

import numpy as np
import pytest

from flexlab import LinearPlant, Recording, VirtualLab, input_steps, reference_steps, run_open_loop


def sample_recording(n=500, seed=0):
    rng = np.random.default_rng(seed)
    return Recording(t=np.arange(n) * 1e-3, r=np.full(n, np.nan), u=rng.normal(size=n) * 7,
                     z=rng.normal(size=n) / 3, y=rng.normal(size=n) * 1e3 + 1 / 3,
                     metadata={"plant": "virtual rig", "seed": 3, "Ts": 1e-3, "profile": "input_steps"})


def assert_same(a, b):
    for name in ("t", "r", "u", "z", "y"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.metadata == b.metadata


def test_csv_round_trip_is_exact(tmp_path):
    rec = sample_recording()
    path = rec.to_csv(tmp_path / "rec.csv")
    assert_same(Recording.from_csv(path), rec)


def test_a_rig_recording_round_trips(tmp_path):
    u, z = input_steps(hold=0.5)
    rec = run_open_loop(VirtualLab(), u, z, metadata={"profile": "input_steps"})
    assert_same(Recording.from_csv(rec.to_csv(tmp_path / "rig.csv")), rec)


def test_pandas_reads_the_format(tmp_path):
    pandas = pytest.importorskip("pandas")
    rec = sample_recording()
    frame = pandas.read_csv(rec.to_csv(tmp_path / "rec.csv"), comment="#")
    assert list(frame.columns) == ["t", "r", "u", "z", "y"]
    assert np.array_equal(frame["y"].to_numpy(), rec.y)
    assert frame["r"].isna().all()


def test_header_documents_units_and_metadata(tmp_path):
    text = sample_recording().to_csv(tmp_path / "rec.csv").read_text().splitlines()
    assert text[0] == "# flexlab recording v1"
    assert text[1] == "# units: t [s], r [rad/s], u [V], z [A], y [rad/s]"
    assert '# plant: "virtual rig"' in text and "# samples: 500" in text


def corrupt(tmp_path, edit):
    path = sample_recording(50).to_csv(tmp_path / "rec.csv")
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


@pytest.mark.parametrize("edit, message", [
    (lambda ls: ls[:-5], "truncated: its header declares 50 samples, it holds 45"),
    (lambda ls: ls[:-1] + [ls[-1][: len(ls[-1]) // 2]], "expected 5 values"),
    (lambda ls: ls[:-1] + ["0.049,nan,1,x,2"], "values must be numbers"),
    (lambda ls: ["hello"] + ls[1:], "is not a flexlab recording"),
    (lambda ls: [line.replace("t,r,u,z,y", "t,u,y") for line in ls], "column header must be"),
    (lambda ls: ls[:2] + ["# seed: {oops"] + ls[2:], "not valid JSON"),
    (lambda ls: ls[:2] + ["# no colon here"] + ls[2:], "metadata must read"),
    (lambda ls: ls[:-1] + ["0.049,nan,1,inf,2"], "Recording.z must be finite"),
    (lambda ls: ls[:-1] + ["0.5,nan,1,0,2"], "uniformly sampled"),
])
def test_malformed_files_are_refused_with_a_reason(tmp_path, edit, message):
    with pytest.raises(ValueError, match=message):
        Recording.from_csv(corrupt(tmp_path, edit))


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        Recording.from_csv("/nonexistent/rec.csv")


@pytest.mark.parametrize("change, message", [
    ({"u": [1.0, 2.0]}, "equal lengths"),
    ({"y": [[1.0, 2.0, 3.0]]}, "one-dimensional"),
    ({"y": [0, math.nan, 0]}, "Recording.y must be finite, got nan at sample 1"),
    ({"r": [0, math.inf, 0]}, "Recording.r must be finite"),
    ({"t": [0, 2e-3, 3e-3]}, "uniformly sampled"),
    ({"u": ["a", "b", "c"]}, "must hold numbers"),
])
def test_bad_arrays_are_refused(change, message):
    columns = {"t": [0, 1e-3, 2e-3], "r": [math.nan] * 3, "u": [0, 1, 2], "z": [0, 0, 0], "y": [0, 1, 2]}
    columns.update(change)
    with pytest.raises(ValueError, match=message):
        Recording(**columns)


def test_ts_and_length():
    r, z = reference_steps(hold=0.01)
    rec = Recording(t=np.arange(r.size) * 1e-3, r=r, u=np.zeros_like(r), z=z, y=np.zeros_like(r))
    assert len(rec) == r.size and rec.Ts == pytest.approx(1e-3)
    assert run_open_loop(LinearPlant(), [1.0] * 10, [0.0] * 10).Ts == 1e-3


def test_gzip_round_trip(tmp_path):
    rec = sample_recording()
    path = rec.to_csv(tmp_path / "rec.csv.gz")
    assert path.read_bytes()[:2] == b"\x1f\x8b"
    assert_same(Recording.from_csv(path), rec)
    pandas = pytest.importorskip("pandas")
    assert np.array_equal(pandas.read_csv(path, comment="#")["u"].to_numpy(), rec.u)


def test_corrupt_gzip_is_refused(tmp_path):
    path = tmp_path / "bad.csv.gz"
    path.write_bytes(b"not gzip at all")
    with pytest.raises(ValueError, match="cannot be read as a recording"):
        Recording.from_csv(path)
