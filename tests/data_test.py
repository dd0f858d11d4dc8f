"""The committed data: rig constants and example recordings stay in step with the code."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from flexlab import LabParams, Recording

DATA = Path(__file__).resolve().parent.parent / "data"


def test_lab_params_file_holds_the_defaults():
    assert LabParams.from_toml(DATA / "lab_params.toml") == LabParams()


def test_example_recordings_are_reproduced_by_the_script(tmp_path):
    spec = importlib.util.spec_from_file_location("make_recordings", DATA / "make_recordings.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for fresh in script.make_recordings(tmp_path):
        committed = Recording.from_csv(DATA / "recordings" / fresh.name)
        regenerated = Recording.from_csv(fresh)
        for column in ("t", "u", "z", "y"):
            assert np.array_equal(getattr(committed, column), getattr(regenerated, column)), (fresh.name, column)
        assert committed.metadata == regenerated.metadata
        assert fresh.read_bytes() == (DATA / "recordings" / fresh.name).read_bytes()


@pytest.mark.parametrize("text, message", [
    ("[rig]\nJ1 = -1\n", "LabParams.J1 must be"),
    ("[rig]\nspeed = 3\n", "unknown rig constants \\['speed'\\]"),
    ("J1 = 1\n", "must have a \\[rig\\] table"),
    ("[rig\n", "is not valid TOML"),
    ("[rig]\nMs = 1e-4\n", "Ms .* must be >= LabParams.Mc"),
    ("[rig]\nencoder_counts = 0.5\n", "encoder_counts must be a whole number"),
])
def test_bad_constant_files(tmp_path, text, message):
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        LabParams.from_toml(path)
