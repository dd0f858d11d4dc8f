"""Batch grading of executed submissions: ``flexlab grade``.

Each submission runs in a kernel of its own, in a process of its own, on a copy
(the file handed in is only read). A cell appended to the copy serialises the
task's answer variables (:func:`flexlab.answers.dump_answers`); the grader
reads them back and checks them in its own process against references computed
by flexlab, so nothing the notebook printed carries weight. One bad submission
never stops the batch:

======== ===========================================================================
status   meaning
======== ===========================================================================
ok       every cell ran; the score is the points of the correct answers
error    a cell raised, the kernel died or the output limit was exceeded: answers
         defined before that still count
timeout  a cell ran longer than ``--timeout`` seconds (or the whole run far longer)
invalid  not a notebook (corrupt JSON, not nbformat 4) or no ``metadata.flexlab.task``
======== ===========================================================================

``grades.csv`` (file, task, score, max_score, status, reason) is written
atomically, and one HTML feedback page per submission gathers the verdicts and
the student's written answers. ``--shard K/N`` grades a deterministic share, and
``--merge`` joins the shards' results.
"""

from __future__ import annotations

import csv
import hashlib
import html
import json
import os
import signal
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from . import execute_submission

__all__ = ["Grade", "grade_submission", "grade_submissions", "select_shard", "merge_grades", "parse_shard",
           "CSV_COLUMNS"]

CSV_COLUMNS = ("file", "task", "score", "max_score", "status", "reason")
DUMP_CELL = "import flexlab.answers as _flexlab_answers\n_flexlab_answers.dump_answers(globals(), {task}, {path!r})"


@dataclass
class Grade:
    """The grade of one submission."""

    file: str
    task: int | None
    score: float
    max_score: float
    status: str
    reason: str
    results: list = field(default_factory=list)
    written: list = field(default_factory=list)

    def row(self):
        return {"file": self.file, "task": "" if self.task is None else self.task, "score": f"{self.score:g}",
                "max_score": f"{self.max_score:g}", "status": self.status, "reason": self.reason}


def _read_submission(path):
    """(notebook, task) or raise ValueError with the reason it is invalid."""
    import nbformat

    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot be read: {exc}") from None
    try:
        nb = nbformat.reads(text, as_version=4)
        nbformat.validate(nb)
    except Exception as exc:  # corrupt JSON, wrong structure
        raise ValueError(f"not a valid notebook: {type(exc).__name__}: {str(exc).splitlines()[0][:200]}") from None
    task = nb.metadata.get("flexlab", {}).get("task")
    if isinstance(task, bool) or not isinstance(task, int) or not 1 <= task <= 11:
        raise ValueError("metadata.flexlab.task is missing or not a task number from 1 to 11")
    return nb, task


def _written_answers(nb):
    return [c.source for c in nb.cells if c.cell_type == "markdown" and {"answer", "solution"} & set(c.metadata.get("tags", []))]


def grade_submission(path, workdir, timeout=300.0, output_limit=5_000_000):
    """Grade one submission in ``workdir`` (a fresh folder); the submission itself is only read.

    Parameters
    ----------
    path : str or Path
        The submitted notebook.
    workdir : str or Path
        Scratch folder for the copy, its answers and its results file.
    timeout : float
        Seconds allowed per cell; a run still going after ``4 × timeout + 60`` s is stopped, kernel and all.
    output_limit : int
        Bytes of output the notebook may produce.

    Returns
    -------
    Grade
    """
    import nbformat
    from nbformat.v4 import new_code_cell

    from .answers import ANSWERS, grade_answers, load_value

    name = str(path)
    try:
        nb, task = _read_submission(path)
    except ValueError as exc:
        return Grade(name, None, 0.0, 0.0, "invalid", str(exc))
    answers = ANSWERS.get(task, ())
    max_score = float(sum(a.points for a in answers))
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    copy_path, answers_path, status_path = workdir / "submission.ipynb", workdir / "answers.json", workdir / "status.json"
    if answers:
        nb.cells.append(new_code_cell(DUMP_CELL.format(task=task, path=str(answers_path))))
    nbformat.write(nb, copy_path)
    pid_path = workdir / "kernel.pid"
    child = _processes().Process(target=execute_submission.execute,
                                 args=(str(copy_path), str(status_path), timeout, output_limit, str(pid_path)))
    child.start()
    child.join(4 * timeout + 60)
    if child.is_alive():  # beyond every timeout: stop the run and its kernel (a session of its own)
        _kill_kernel(pid_path)
        child.kill()
        child.join()
        status = {"status": "timeout", "reason": f"the run took longer than {4 * timeout + 60:g} s"}
    else:
        try:
            status = json.loads(status_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            status = {"status": "error", "reason": f"the grading process ended with code {child.exitcode}"}
    values, problems = {}, {}
    if answers_path.exists():
        dumped = json.loads(answers_path.read_text(encoding="utf-8"))
        kinds = {a.name: a.kind for a in answers}
        problems = dumped.get("problems", {})
        for key, value in dumped.get("answers", {}).items():
            try:
                values[key] = load_value(kinds[key], value)
            except (KeyError, ValueError, TypeError) as exc:
                problems[key] = str(exc)
    results = grade_answers(task, values) if answers else []
    score = float(sum(r.score for r in results))
    reason = status["reason"]
    if status["status"] == "ok" and answers:
        wrong = [r.answer.name for r in results if not r.correct and r.answer.points]
        reason = "all answers right" if not wrong else f"not right: {', '.join(wrong)}"
    return Grade(name, task, score, max_score, status["status"], reason, results, _written_answers(nb))


_CONTEXT = []


def _processes():
    """A forkserver context whose server has the slow imports done once (nbclient, nbformat)."""
    if not _CONTEXT:
        import multiprocessing

        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["nbclient", "nbformat", "flexlab.execute_submission"])
        _CONTEXT.append(context)
    return _CONTEXT[0]


def _kill_kernel(pid_path):
    try:
        os.killpg(int(Path(pid_path).read_text()), signal.SIGKILL)
    except (OSError, ValueError):
        pass  # no kernel started, or it is gone already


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
    ordered = sorted(str(s) for s in submissions)
    return [s for i, s in enumerate(ordered) if i % n == k - 1]


def _feedback_name(path):
    digest = hashlib.sha1(str(Path(path).resolve()).encode()).hexdigest()[:8]
    return f"{Path(path).stem}-{digest}.html"


def _feedback_page(grade):
    rows = "".join(
        f"<tr><td>{html.escape(r.answer.name)}</td><td>{'right' if r.correct else 'wrong'}</td>"
        f"<td>{r.score:g} / {r.answer.points:g}</td><td>{html.escape(r.message)}</td></tr>"
        for r in grade.results if r.answer.points)
    written = "".join(f"<pre>{html.escape(text)}</pre>" for text in grade.written) or "<p>(none)</p>"
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(grade.file)}</title></head><body>"
            f"<h1>{html.escape(Path(grade.file).name)}</h1>"
            f"<p>task {grade.task if grade.task is not None else '?'}: <b>{grade.score:g} of {grade.max_score:g}</b> "
            f"points; status <b>{grade.status}</b> ({html.escape(grade.reason)})</p>"
            f"<table border='1' cellpadding='4'><tr><th>answer</th><th>verdict</th><th>points</th><th>feedback</th></tr>"
            f"{rows}</table><h2>Written answers</h2>{written}</body></html>")


def _write_csv_atomically(rows, path):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=".grades-", suffix=".csv", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def grade_submissions(submissions, out_dir, timeout=300.0, jobs=1, output_limit=5_000_000, progress=True):
    """Grade many submissions, ``jobs`` at a time; write ``grades.csv`` and the feedback pages.

    Returns
    -------
    list of Grade
        In the order of the sorted submission paths (the order of ``grades.csv``).
    """
    from tqdm.auto import tqdm

    out_dir = Path(out_dir)
    (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
    submissions = sorted(str(s) for s in submissions)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number >= 1, got {jobs!r}")
    grades = {}
    with tempfile.TemporaryDirectory(prefix="flexlab-grade-") as scratch, ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(grade_submission, s, Path(scratch) / f"{i:05d}", timeout, output_limit): s
                   for i, s in enumerate(submissions)}
        for future in tqdm(as_completed(futures), total=len(futures), desc="grading", unit="submission",
                           disable=not progress):
            grade = future.result()
            grades[futures[future]] = grade
            (out_dir / "feedback" / _feedback_name(grade.file)).write_text(_feedback_page(grade), encoding="utf-8")
    ordered = [grades[s] for s in submissions]
    _write_csv_atomically([g.row() for g in ordered], out_dir / "grades.csv")
    return ordered


def merge_grades(shard_dirs, out_dir):
    """Join the ``grades.csv`` (and feedback pages) of shard folders into ``out_dir``; return the rows.

    Raises
    ------
    FileNotFoundError
        If a shard folder has no grades.csv.
    ValueError
        If a submission appears in more than one shard.
    """
    import shutil

    out_dir = Path(out_dir)
    (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
    rows, seen = [], set()
    for folder in map(Path, shard_dirs):
        with open(folder / "grades.csv", newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                if row["file"] in seen:
                    raise ValueError(f"{row['file']} is graded in more than one shard")
                seen.add(row["file"])
                rows.append(row)
        for page in (folder / "feedback").glob("*.html"):
            shutil.copy(page, out_dir / "feedback" / page.name)
    rows.sort(key=lambda r: r["file"])
    _write_csv_atomically(rows, out_dir / "grades.csv")
    return rows

