"""Shards of a class: a deterministic share of the submissions (``--shard K/N``), and the join of them (``--merge``).

A share fits a scheduler's job array or a CI matrix (``examples/slurm/``); each shard's folder records which
share it holds (``batch.json``), so that a join refuses an incomplete or mixed set.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..records.grades import read_grades, read_journal, write_csv, write_journal
from .submissions import Submission, row_order

__all__ = ["BATCH", "parse_shard", "select_shard", "merge_grades"]

BATCH = "batch.json"


def parse_shard(text):
    """``"K/N"`` -> (K, N) with 1 <= K <= N.

    Raises
    ------
    ValueError
        For anything else.
    """
    try:
        k, n = (int(part) for part in text.split("/"))
    except (ValueError, AttributeError):
        raise ValueError(f"--shard must be K/N with whole numbers, e.g. 1/4, got {text!r}") from None
    if not 1 <= k <= n:
        raise ValueError(f"--shard K/N needs 1 <= K <= N, got {text!r}")
    return k, n


def select_shard(submissions, k, n):
    """The deterministic share K of N: the submissions whose sorted position is K-1 modulo N."""
    ordered = sorted(submissions, key=lambda s: s.key if isinstance(s, Submission) else str(s))
    return [s for i, s in enumerate(ordered) if i % n == k - 1]


def merge_grades(shard_dirs, out_dir):
    """Join the ``grades.csv`` and feedback pages of shard folders into ``out_dir``; return the rows.

    Raises
    ------
    FileNotFoundError
        A folder that does not exist or has no grades.csv.
    ValueError
        A submission graded in more than one folder, or an incomplete set of shards (some K of N
        missing, or shards of different N).
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"--out {out_dir} is a file; it must be a folder")
    from .locks import OutputLock

    folders = [Path(f) for f in shard_dirs]
    for folder in folders:  # a shard still being graded is not complete: refused, naming its grader
        if folder.is_dir() and (folder / OutputLock.NAME).exists():
            with OutputLock(folder):
                pass
    shards = {}
    rows, seen = [], {}
    for folder in folders:
        for row in read_grades(folder):
            if row["file"] in seen:
                raise ValueError(f"{row['file']} is graded in both {seen[row['file']]} and {folder}")
            seen[row["file"]] = folder
            rows.append(row)
        try:
            shard = json.loads((folder / BATCH).read_text(encoding="utf-8")).get("shard")
        except (OSError, ValueError, AttributeError):
            shard = None
        if shard:
            shards[folder] = tuple(shard)
    if shards:
        totals = {n for _, n in shards.values()}
        if len(totals) > 1:
            raise ValueError(f"the folders hold shards of different splits ({', '.join(f'{k}/{n}' for k, n in shards.values())})")
        total = totals.pop()
        present = sorted(k for k, _ in shards.values())
        missing = sorted(set(range(1, total + 1)) - set(present))
        if missing or len(present) != len(set(present)) or len(shards) != len(folders):
            raise ValueError(f"an incomplete or mixed set of shards: have {', '.join(f'{k}/{total}' for k in present)}"
                             + (f"; missing {', '.join(f'{k}/{total}' for k in missing)}" if missing else ""))
    from ..records.gradebook import write_sheet

    with OutputLock(out_dir):
        (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
        for folder in folders:
            for page in (folder / "feedback").glob("*.html"):
                if page.is_file() and not page.is_symlink():
                    shutil.copy(page, out_dir / "feedback" / page.name)
        grades = {}  # the gradebook reads the details from the journal
        for folder in folders:
            grades.update(read_journal(folder))
        write_journal(out_dir, grades.values())
        rows.sort(key=lambda r: row_order(r["student"], r["file"]))
        write_csv(rows, out_dir / "grades.csv")
        write_sheet(grades.values(), out_dir / "written.csv")
    return rows
