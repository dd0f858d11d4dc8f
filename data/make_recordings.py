"""Regenerate the example recordings in data/recordings/ from the virtual rig.

    python data/make_recordings.py

The recordings are those that notebook 09 replays when its parameter ``source`` names this folder, and
tests/data_test.py checks that this script still reproduces them bit for bit. A real rig's recordings in
the same format (flexlab.Recording.to_csv) can be put in a folder of their own and replayed the same way.
"""

from pathlib import Path

from flexlab import VirtualLab, record_profile

FOLDER = Path(__file__).resolve().parent / "recordings"
SEED = 0


def make_recordings(folder=FOLDER, seed=SEED):
    """Record the open-loop profiles (default options) on the virtual rig; return the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    rig = VirtualLab(seed=seed)  # one rig, the profiles one after another: as notebook 09 measures them
    for name in ("input_steps", "disturbance_steps"):
        rec = record_profile(name, rig)
        written.append(rec.to_csv(folder / f"{name}.csv.gz"))
    return written


if __name__ == "__main__":
    for path in make_recordings():
        print(f"wrote {path}")
