"""After `make run`: every task notebook executed into build/run, with its HTML copy, and no cell errored."""

import json
import sys
from pathlib import Path

from flexlab.tasks import LAST_TASK  # the one place the tasks are numbered

root = Path(__file__).resolve().parent.parent
sources = sorted((root / "notebooks").glob("[0-9][0-9]_*.ipynb"))
problems = []
for source in sources:
    executed = root / "build" / "run" / source.name
    if not executed.is_file():
        problems.append(f"{executed} is missing")
        continue
    if not executed.with_suffix(".html").is_file():
        problems.append(f"{executed.with_suffix('.html')} is missing")
    cells = [c for c in json.loads(executed.read_text(encoding="utf-8"))["cells"] if c["cell_type"] == "code"]
    for number, cell in enumerate(cells, start=1):
        if cell.get("execution_count") is None:
            problems.append(f"{executed.name}: code cell {number} was not executed")
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                problems.append(f"{executed.name}: code cell {number} raised {output.get('ename')}: "
                                f"{output.get('evalue')}")
if len(sources) != LAST_TASK:
    problems.append(f"expected the {LAST_TASK} task notebooks (the manual's and the extension), found {len(sources)}")
for problem in problems:
    print(f"make run: {problem}")
failed = {problem.split(":")[0] for problem in problems}
print(f"notebooks: {len(sources) - len(failed)} passed, {len(failed)} failed")
sys.exit(1 if problems else 0)
