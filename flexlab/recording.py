"""The one time-series type: a recording of an experiment, with units, metadata and CSV files.

``y[n]`` is measured at ``t[n] = n Ts``; ``u[n]`` and ``z[n]`` are held over
``[t[n], t[n+1])``, so ``u[n]`` may depend on ``y[n]``; ``r`` is the reference
of a closed-loop experiment (NaN in an open-loop one).

The CSV format, readable with ``Recording.from_csv`` and with
``pandas.read_csv(path, comment="#")``::

    # flexlab recording v1
    # units: t [s], r [rad/s], u [V], z [A], y [rad/s]
    # plant: "virtual rig"
    # samples: 40001
    # ... (one metadata item per line, values in JSON)
    t,r,u,z,y
    0,nan,0,0,0
    ...

Numbers are written in Python's shortest exact form, so a round trip is exact. A
path ending in ``.gz`` is written and read gzip-compressed (pandas reads it too).
"""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Recording", "COLUMNS", "UNITS"]

COLUMNS = ("t", "r", "u", "z", "y")
UNITS = {"t": "s", "r": "rad/s", "u": "V", "z": "A", "y": "rad/s"}
_MAGIC = "# flexlab recording v1"


@dataclass
class Recording:
    """A recorded experiment: arrays ``t, r, u, z, y`` of equal length and a metadata dict.

    Parameters
    ----------
    t, r, u, z, y : array_like
        Time (s), reference (rad/s, NaN where there is none), drive voltage
        (V), load current (A) and measured speed (rad/s).
    metadata : dict, optional
        JSON-serialisable facts about the run (plant, profile, seed, clip counts ...).

    Raises
    ------
    ValueError
        If the arrays differ in length, are not one-dimensional, hold NaN or inf
        (``r`` may be NaN), or the time is not uniformly sampled from 0.

    Examples
    --------
    >>> rec = Recording(t=[0, 1e-3], r=[np.nan] * 2, u=[1, 1], z=[0, 0], y=[0, 0.02])
    >>> rec.Ts, len(rec)
    (0.001, 2)
    """

    t: np.ndarray
    r: np.ndarray
    u: np.ndarray
    z: np.ndarray
    y: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        lengths = {}
        for name in COLUMNS:
            try:
                value = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"Recording.{name} must hold numbers") from None
            if value.ndim != 1:
                raise ValueError(f"Recording.{name} must be one-dimensional, got shape {value.shape}")
            bad = np.isinf(value) if name == "r" else ~np.isfinite(value)
            if bad.any():
                first = int(np.flatnonzero(bad)[0])
                raise ValueError(f"Recording.{name} must be finite, got {float(value[first])!r} at sample {first}")
            setattr(self, name, value)
            lengths[name] = value.size
        if len(set(lengths.values())) != 1:
            raise ValueError(f"Recording arrays must have equal lengths, got {lengths}")
        if self.t.size == 0:
            raise ValueError("Recording must hold at least one sample")
        if self.t.size > 1:
            Ts = self.t[1] - self.t[0]
            if not (Ts > 0 and np.allclose(self.t, np.arange(self.t.size) * Ts, rtol=0, atol=1e-9 * max(1.0, self.t[-1]))):
                raise ValueError("Recording.t must be uniformly sampled from 0: t[n] = n Ts")
        if not isinstance(self.metadata, dict):
            raise ValueError(f"Recording.metadata must be a dict, got {type(self.metadata).__name__}")

    def __len__(self):
        return self.t.size

    @property
    def Ts(self):
        """Sample time in s (the metadata's, else from t)."""
        if "Ts" in self.metadata:
            return float(self.metadata["Ts"])
        return float(self.t[1] - self.t[0]) if len(self) > 1 else math.nan

    def to_csv(self, path):
        """Write the recording in the documented CSV format (exact round trip; gzip for ``.gz``)."""
        path = Path(path)
        meta = dict(self.metadata)
        meta["samples"] = len(self)
        header = [_MAGIC, "# units: " + ", ".join(f"{c} [{UNITS[c]}]" for c in COLUMNS)]
        for key, value in meta.items():
            if not isinstance(key, str) or not key.isidentifier():
                raise ValueError(f"metadata keys must be identifiers, got {key!r}")
            header.append(f"# {key}: {json.dumps(value, sort_keys=True)}")
        columns = [getattr(self, c).tolist() for c in COLUMNS]
        body = "\n".join(",".join(map(repr, row)) for row in zip(*columns))  # repr: shortest exact form
        text = "\n".join(header) + "\n" + ",".join(COLUMNS) + "\n" + body + "\n"
        if path.suffix == ".gz":
            # mtime=0: the same recording gives the same bytes, so regenerated data diff cleanly
            with open(path, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as fh:
                fh.write(text.encode("utf-8"))
        else:
            path.write_text(text, encoding="utf-8", newline="\n")
        return path

    @classmethod
    def from_csv(cls, path):
        """Read a recording written by :meth:`to_csv` (or a real rig's export in the same format).

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ValueError
            If it is not a flexlab recording, a metadata line is malformed, the
            columns are not ``t,r,u,z,y``, a row is incomplete or not numeric, or
            the file holds fewer samples than its header declares (truncated).
        """
        path = Path(path)
        opener = gzip.open if path.suffix == ".gz" else open
        try:
            with opener(path, "rt", encoding="utf-8") as fh:
                text = fh.read()
        except (OSError, EOFError, UnicodeDecodeError) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ValueError(f"{path} cannot be read as a recording: {exc}") from None
        lines = text.splitlines()
        if not lines or lines[0].strip() != _MAGIC:
            raise ValueError(f"{path} is not a flexlab recording (its first line must be {_MAGIC!r})")
        metadata = {}
        k = 1
        while k < len(lines) and lines[k].startswith("#"):
            line = lines[k][1:].strip()
            k += 1
            if line.startswith("units:"):
                continue
            key, sep, value = line.partition(":")
            if not sep or not key.strip().isidentifier():
                raise ValueError(f"{path}, line {k}: metadata must read '# key: value', got {lines[k - 1]!r}")
            try:
                metadata[key.strip()] = json.loads(value)
            except json.JSONDecodeError:
                raise ValueError(f"{path}, line {k}: metadata value of {key.strip()!r} is not valid JSON") from None
        if k >= len(lines) or tuple(c.strip() for c in lines[k].split(",")) != COLUMNS:
            raise ValueError(f"{path}, line {k + 1}: the column header must be {','.join(COLUMNS)!r}")
        rows = lines[k + 1 :]
        data = np.empty((len(rows), len(COLUMNS)))
        for n, row in enumerate(rows):
            fields_ = row.split(",")
            if len(fields_) != len(COLUMNS):
                raise ValueError(f"{path}, line {k + 2 + n}: expected {len(COLUMNS)} values, got {len(fields_)} "
                                 "(truncated or malformed file)")
            try:
                data[n] = [float(v) for v in fields_]
            except ValueError:
                raise ValueError(f"{path}, line {k + 2 + n}: values must be numbers, got {row!r}") from None
        declared = metadata.pop("samples", None)
        if declared is not None and declared != len(rows):
            raise ValueError(f"{path} is truncated: its header declares {declared} samples, it holds {len(rows)}")
        columns = {c: data[:, i] for i, c in enumerate(COLUMNS)}
        try:
            return cls(**columns, metadata=metadata)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
