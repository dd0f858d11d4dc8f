"""The golden files (tests/golden/): every verdict as it was when they were written, to refactor against.

A refactoring that changes none of them is a refactoring; a change of a verdict is deliberate, and reviewed
in the file's diff. ``FLEXLAB_GOLDEN=update`` rewrites them.
"""

import json
import os
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden"


def golden(name, found):
    """Assert that ``found`` (JSON-able) is the stored golden file ``name``; FLEXLAB_GOLDEN=update writes it."""
    path = GOLDEN / f"{name}.json"
    text = json.dumps(found, indent=1, ensure_ascii=False, sort_keys=True) + "\n"
    if os.environ.get("FLEXLAB_GOLDEN") == "update":
        path.parent.mkdir(exist_ok=True)
        path.write_text(text, encoding="utf-8")
    stored = json.loads(path.read_text(encoding="utf-8"))
    assert stored == json.loads(text), f"verdicts differ from {path.name} (FLEXLAB_GOLDEN=update rewrites it)"
