"""Batch grading of submitted notebooks: ``flexlab grade``.

Each submission runs in a fresh kernel of its own inside a sandbox
(:mod:`flexlab.course.sandbox`); the kernel writes the task's answers after every cell, and
the grader judges them in its own process (:mod:`flexlab.course.answers`), so nothing a
notebook prints or does to its own files carries weight. Submissions are only read.

======== ===========================================================================
status   meaning
======== ===========================================================================
ok       every cell ran; the score is the points of the answers judged right
error    a cell raised, the kernel died, a limit was reached (memory, output, CPU
         time), or the grader could not judge it: answers given before still count
timeout  a cell ran longer than ``--timeout`` seconds (interrupted; if it ignored
         the interrupt, the kernel was stopped): answers given before still count
invalid  not a readable notebook, larger than 20 MB, or no task number (file name
         ``NN_name.ipynb`` or ``--task``)
======== ===========================================================================

The task comes from the file name's ``NN_`` prefix (or ``--task``), the student from the
folder that holds the file (``submissions/<student>/NN_name.ipynb``). ``grades.csv`` is
rewritten atomically as submissions finish, from a journal that ``--resume`` continues;
one HTML feedback page per submission gathers the verdicts and the written answers with
their questions, and ``written.csv`` lists the written answers for marking by hand
(:mod:`flexlab.course.gradebook`). ``--shard K/N`` grades a deterministic share, ``--merge`` joins shards.
"""

from __future__ import annotations

import asyncio
import csv
import hashlib
import html
import json
import os
import re
import shutil
import signal
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Submission", "Grade", "collect_submissions", "grade_submissions", "GradingInterrupted", "select_shard",
           "merge_grades", "parse_shard", "read_grades", "CSV_COLUMNS", "STATUSES", "MAX_NOTEBOOK_BYTES",
           "MAX_ANSWER_BYTES", "validate_timeout"]

CSV_COLUMNS = ("student", "file", "task", "score", "max_score", "status", "reason", "feedback")
STATUSES = ("ok", "error", "timeout", "invalid")
#: A submission larger than this is invalid.
MAX_NOTEBOOK_BYTES = 20_000_000
#: An answers file larger than this is an error.
MAX_ANSWER_BYTES = 10_000_000
JOURNAL = ".flexlab-journal.jsonl"
BATCH = "batch.json"
_TASK_NAME = re.compile(r"^(\d\d)_[^/\\]*\.ipynb$")


class GradingInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch: ``done`` and ``missing`` say what was and was not graded."""

    def __init__(self, done, missing):
        super().__init__(f"interrupted: {len(done)} graded, {len(missing)} not")
        self.done, self.missing = done, missing


@dataclass(frozen=True)
class Submission:
    """One file to grade: where it is, whose it is, which task it is graded as."""

    path: str
    student: str
    task: int | None
    problem: str = ""

    @property
    def key(self):
        return self.path


@dataclass
class Grade:
    """The grade of one submission, with what its feedback page shows."""

    student: str
    file: str
    task: int | None
    score: float
    max_score: float
    status: str
    reason: str
    feedback: str = ""
    results: list = field(default_factory=list)
    written: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    sha256: str = ""

    def row(self):
        return {"student": self.student, "file": self.file, "task": "" if self.task is None else self.task,
                "score": f"{self.score:g}", "max_score": f"{self.max_score:g}", "status": self.status,
                "reason": self.reason, "feedback": self.feedback}

    def to_journal(self):
        return {"row": self.row(), "sha256": self.sha256, "results": self.results, "written": self.written,
                "notes": self.notes}

    @classmethod
    def from_journal(cls, entry):
        row = entry["row"]
        return cls(row["student"], row["file"], int(row["task"]) if str(row["task"]).strip() else None,
                   float(row["score"]), float(row["max_score"]), row["status"], row["reason"], row["feedback"],
                   entry.get("results", []), entry.get("written", []), entry.get("notes", []), entry.get("sha256", ""))


def validate_timeout(value):
    """``--timeout`` as a float; it must be finite and above zero.

    Raises
    ------
    ValueError
    """
    import math

    try:
        timeout = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"--timeout must be a number of seconds > 0, got {value!r}") from None
    if not math.isfinite(timeout) or timeout <= 0:
        raise ValueError(f"--timeout must be a finite number of seconds > 0, got {value!r}")
    return timeout


def collect_submissions(paths, task=None):
    """The submissions named by ``paths`` (files, or folders searched for ``*.ipynb``), each once.

    Parameters
    ----------
    paths : sequence of str or Path
    task : int, optional
        Grade every file as this task (``--task``); by default the file name's ``NN_`` prefix.

    Returns
    -------
    list of Submission
        Sorted by student, then file; a file without a task number carries its ``problem``.

    Raises
    ------
    FileNotFoundError
        For a path that does not exist.
    """
    found, seen = [], set()
    for given in paths:
        given = Path(given)
        if not given.exists():
            raise FileNotFoundError(f"submission {given} does not exist")
        if given.is_dir():
            files = sorted(p for p in given.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts and p.is_file())
        else:
            files = [given]
        for path in files:
            real = os.path.realpath(path)
            if real in seen:
                continue  # the same file named twice (or through a folder and by name) is graded once
            seen.add(real)
            student = path.parent.name if path.parent != Path(".") else ""
            number, problem = task, ""
            if number is None:
                match = _TASK_NAME.match(path.name)
                if match and 1 <= int(match.group(1)) <= 11:
                    number = int(match.group(1))
                else:
                    problem = (f"the file name {path.name!r} does not start with a task number (NN_name.ipynb, as "
                               "released); give --task N to grade it as task N")
            found.append(Submission(str(path), student, number, problem))
    return sorted(found, key=lambda s: _order(s.student, s.path))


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


# ---------------------------------------------------------------------------- one submission

def _order(student, path):
    """The order of grades.csv: by student, then file name."""
    return student, Path(path).name, str(path)


def _digest(data):
    return hashlib.sha256(data).hexdigest()


def _feedback_name(submission):
    digest = hashlib.sha1(submission.key.encode("utf-8")).hexdigest()[:8]
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", f"{submission.student}-{Path(submission.path).stem}" if submission.student
                  else Path(submission.path).stem)
    return f"feedback/{stem}-{digest}.html"


def _read_notebook(data):
    import nbformat

    if len(data) > MAX_NOTEBOOK_BYTES:
        raise ValueError(f"the file is {len(data) / 1e6:.0f} MB, more than the {MAX_NOTEBOOK_BYTES / 1e6:g} MB allowed")
    try:
        nb = nbformat.reads(data.decode("utf-8"), as_version=4)
        nbformat.validate(nb)
    except Exception as exc:  # corrupt JSON, wrong structure, not UTF-8
        first = (str(exc).splitlines() or [""])[0][:200]
        raise ValueError(f"not a valid notebook: {type(exc).__name__}: {first}") from None
    return nb


def _claimed_task(nb):
    meta = nb.metadata.get("flexlab", {})
    task = meta.get("task") if isinstance(meta, dict) else None
    return task if isinstance(task, int) and not isinstance(task, bool) else None


def _result_records(results):
    return [{"name": r.answer.name, "points": r.answer.points, "score": r.score, "correct": r.correct,
             "message": r.message, "criterion": r.criterion, "notes": r.notes} for r in results if r.answer.points]


def _written_records(nb, task):
    from .written import written_answers

    return [{"question": a.question.id if a.question else None, "text": a.text, "answered": a.answered,
             "points": a.question.points if a.question else None, "prompt": a.question.text if a.question else "",
             "rubric": a.question.rubric if a.question else ""} for a in written_answers(nb, task)]


def _load_answers(sandbox):
    """The answers the kernel captured: (forms, problem)."""
    try:
        data = sandbox.read_file("answers.json", MAX_ANSWER_BYTES)
    except ValueError as exc:
        return {}, f"the answers could not be read: {exc}"
    if data is None:
        return {}, ""
    try:
        dumped = json.loads(data.decode("utf-8"))
        forms = dumped["answers"]
        if not isinstance(forms, dict):
            raise TypeError("not a mapping")
    except Exception as exc:  # the kernel may have written anything there
        return {}, f"the answers file is not valid ({type(exc).__name__})"
    return forms, ""


class _Batch:
    """The state of one grading run: options, journal, CSV and feedback pages."""

    def __init__(self, out_dir, timeout, jobs, output_limit, limits, sandboxed, progress):
        self.out_dir = Path(out_dir)
        self.timeout, self.jobs, self.output_limit = timeout, jobs, output_limit
        self.limits, self.sandboxed, self.progress = limits, sandboxed, progress
        self.grades = {}
        self.scratch_root = None
        self.interrupted = False
        self.runs = set()  # kernels alive now

    # -------------------------------------------------------------- output files
    def write_csv(self):
        rows = [g.row() for g in sorted(self.grades.values(), key=lambda g: _order(g.student, g.file))]
        _write_csv_atomically(rows, self.out_dir / "grades.csv")

    def record(self, grade):
        self.grades[grade.file] = grade
        page = self.out_dir / grade.feedback
        page.write_text(feedback_page(grade), encoding="utf-8")
        with open(self.out_dir / JOURNAL, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(grade.to_journal()) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        self.write_csv()

    # -------------------------------------------------------------- grading one
    def invalid(self, submission, reason, sha=""):
        return Grade(submission.student, submission.path, submission.task, 0.0, 0.0, "invalid", reason,
                     _feedback_name(submission), sha256=sha)

    def prepare(self, submission, slot):
        """Read and check a submission; start its kernel ahead. Returns (Grade or None, state)."""
        from .answers import ANSWERS
        from .execution import KernelRun
        from .sandbox import Sandbox

        try:
            data = Path(submission.path).read_bytes()
        except OSError as exc:
            return self.invalid(submission, f"cannot be read: {exc.strerror}"), None
        sha = _digest(data)
        if submission.problem:
            return self.invalid(submission, submission.problem, sha), None
        try:
            nb = _read_notebook(data)
        except ValueError as exc:
            return self.invalid(submission, str(exc), sha), None
        notes = []
        claimed = _claimed_task(nb)
        if claimed is not None and claimed != submission.task:
            notes.append(f"the notebook's metadata says task {claimed}; graded as task {submission.task}, from its name")
        scratch = self.scratch_root / f"{slot:03d}"
        shutil.rmtree(scratch, ignore_errors=True)
        sandbox = Sandbox(scratch, self.limits, slot, self.sandboxed).prepare()
        (scratch / "submission.ipynb").write_bytes(data)
        results = Path(submission.path).parent / "flexlab-results.json"
        if submission.student and results.is_file() and results.stat().st_size < 1_000_000:
            shutil.copy(results, scratch / "flexlab-results.json")  # the student's own hand-over between tasks
        sandbox.give_to_kernel()
        run = KernelRun(sandbox, submission.task, self.scratch_root / f"{slot:03d}.log")
        self.runs.add(run)
        run.start()
        max_score = float(sum(a.points for a in ANSWERS.get(submission.task, ())))
        return None, {"nb": nb, "sha": sha, "sandbox": sandbox, "run": run, "notes": notes, "max": max_score}

    async def finish(self, submission, state):
        """Run a prepared submission, judge its answers, clean up; return its Grade."""
        from .answers import ANSWERS, evaluate

        run, sandbox, nb = state["run"], state["sandbox"], state["nb"]
        notes = list(state["notes"])
        try:
            import copy

            outcome = await run.execute(copy.deepcopy(nb), self.timeout, self.output_limit,
                                        stopping=lambda: self.interrupted)
            await run.stop()
            forms, problem = _load_answers(sandbox)
            if problem:
                notes.append(problem)
            results = []
            if ANSWERS.get(submission.task):
                loop = asyncio.get_running_loop()
                results = await loop.run_in_executor(None, evaluate, submission.task, forms)
        finally:
            await run.stop()
            self.runs.discard(run)
            sandbox.cleanup()
        score = float(sum(r.score for r in results))
        reason = outcome.reason
        if outcome.status == "ok" and results:
            wrong = [r.answer.name for r in results if r.answer.points and r.score < r.answer.points]
            reason = "all answers right" if not wrong else f"not right: {', '.join(wrong)}"
        if notes:
            reason = "; ".join([reason] + notes) if reason else "; ".join(notes)
        return Grade(submission.student, submission.path, submission.task, score, state["max"], outcome.status,
                     reason, _feedback_name(submission), _result_records(results),
                     _written_records(nb, submission.task), notes, state["sha"])

    async def grade_all(self, submissions, done_keys):
        from tqdm.auto import tqdm

        queue = [s for s in submissions if s.key not in done_keys]
        bar = tqdm(total=len(queue), desc="grading", unit="notebook", disable=not self.progress)
        pending = list(queue)

        async def worker(index):
            slots = [2 * index, 2 * index + 1]
            ahead = None  # (submission, grade or state) prepared while the previous one runs
            while pending or ahead:
                if ahead is None:
                    submission = pending.pop(0)
                    ahead = (submission, *self.prepare(submission, slots[0]))
                submission, grade, state = ahead
                ahead = None
                slots.reverse()
                if pending:  # start the next kernel now, so that it is ready when this run ends
                    following = pending.pop(0)
                    ahead = (following, *self.prepare(following, slots[0]))
                if grade is None:
                    try:
                        grade = await self.finish(submission, state)
                    except asyncio.CancelledError:
                        raise
                    except Exception as exc:  # never lose the batch to one submission
                        grade = Grade(submission.student, submission.path, submission.task, 0.0, state["max"],
                                      "error", f"the grader could not grade it ({type(exc).__name__}: {exc})",
                                      _feedback_name(submission), sha256=state["sha"])
                self.record(grade)
                bar.update(1)

        workers = [asyncio.ensure_future(worker(k)) for k in range(max(1, min(self.jobs, len(queue))))]
        loop = asyncio.get_running_loop()

        def interrupt():  # Ctrl-C: stop every kernel and worker now; a second Ctrl-C is not caught
            self.interrupted = True
            loop.remove_signal_handler(signal.SIGINT)
            for task in workers:
                task.cancel()

        try:
            loop.add_signal_handler(signal.SIGINT, interrupt)
        except (RuntimeError, ValueError):  # not in the main thread
            pass
        try:
            await asyncio.gather(*workers)
        except BaseException:
            self.interrupted = True
            for task in workers:
                if not task.done():
                    task.cancel()
            await asyncio.gather(*workers, return_exceptions=True)
            for run in list(self.runs):  # the kernels that were running or started ahead, and their folders
                await run.stop()
                run.sandbox.cleanup()
            raise
        finally:
            try:
                loop.remove_signal_handler(signal.SIGINT)
            except (RuntimeError, ValueError):
                pass
            bar.close()


def _write_csv_atomically(rows, path, columns=CSV_COLUMNS):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=".grades-", suffix=".csv", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_journal(out_dir):
    entries = {}
    try:
        with open(Path(out_dir) / JOURNAL, encoding="utf-8") as fh:
            for line in fh:
                try:
                    grade = Grade.from_journal(json.loads(line))
                except (ValueError, KeyError, TypeError):
                    continue  # a line cut short by a crash
                entries[grade.file] = grade
    except OSError:
        pass
    return entries


def _remove_stale_scratch(parent):
    """Scratch folders of graders that were killed (no Ctrl-C, no cleanup): unmount and remove them."""
    import subprocess

    for folder in parent.glob("flexlab-grade-*-*"):
        try:
            pid = int(folder.name.split("-")[2])
            os.kill(pid, 0)
            continue  # its grader is still running
        except (ValueError, IndexError):
            continue
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        for run in folder.iterdir():
            if os.path.ismount(run):
                subprocess.run(["umount", "-l", str(run)], capture_output=True)
        shutil.rmtree(folder, ignore_errors=True)


def grade_submissions(submissions, out_dir, timeout=300.0, jobs=None, output_limit=5_000_000, progress=True,
                      limits=None, sandbox=True, resume=False, shard=None, scratch=None):
    """Grade submissions, ``jobs`` at a time; keep ``grades.csv`` and the feedback pages up to date.

    Parameters
    ----------
    submissions : list of Submission, or of paths
        Paths are collected with :func:`collect_submissions`.
    out_dir : str or Path
        The output folder (created).
    timeout : float
        Seconds per cell.
    jobs : int, optional
        Submissions graded at once; default: the number of cores.
    output_limit : int
        Bytes of output a notebook may produce.
    limits : Limits, optional
        The sandbox's resource limits.
    sandbox : bool
        False runs the kernels unsandboxed (trusted code only).
    resume : bool
        Keep the grades of a previous run into ``out_dir`` whose files are unchanged (by checksum).
    shard : tuple (K, N), optional
        Recorded in ``batch.json`` so that :func:`merge_grades` can tell a complete set of shards.
    scratch : str or Path, optional
        Where the runs' scratch folders are made (default: the system's temporary folder).

    Returns
    -------
    list of Grade
        In the order of ``grades.csv`` (student, then file).

    Raises
    ------
    GradingInterrupted
        On Ctrl-C, after the running kernels were stopped; ``grades.csv`` holds what was finished.
    """
    from .sandbox import Limits, SandboxUnavailable, sandbox_problem

    timeout = validate_timeout(timeout)
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if sandbox and sandbox_problem():
        raise SandboxUnavailable(sandbox_problem())
    submissions = [s if isinstance(s, Submission) else None for s in submissions]
    if any(s is None for s in submissions):
        raise TypeError("submissions must be Submission objects (see collect_submissions)")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"--out {out_dir} is a file; it must be a folder")
    (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
    batch = _Batch(out_dir, timeout, jobs, output_limit, limits or Limits(), sandbox, progress)
    keys = {s.key for s in submissions}
    done = set()
    if resume:
        for key, grade in _read_journal(out_dir).items():
            submission = next((s for s in submissions if s.key == key), None)
            if submission is None:
                continue
            try:
                current = _digest(Path(key).read_bytes())
            except OSError:
                continue
            if current == grade.sha256:
                batch.grades[key] = grade
                done.add(key)
    journal = out_dir / JOURNAL
    journal.write_text("".join(json.dumps(g.to_journal()) + "\n" for g in batch.grades.values()), encoding="utf-8")
    (out_dir / BATCH).write_text(json.dumps({"shard": list(shard) if shard else None,
                                             "submissions": sorted(keys)}, indent=1) + "\n", encoding="utf-8")
    batch.write_csv()
    scratch_parent = Path(scratch or tempfile.gettempdir())
    _remove_stale_scratch(scratch_parent)
    batch.scratch_root = Path(tempfile.mkdtemp(prefix=f"flexlab-grade-{os.getpid()}-", dir=scratch_parent))
    os.chmod(batch.scratch_root, 0o711)
    try:
        asyncio.run(batch.grade_all(submissions, done))
    except (KeyboardInterrupt, asyncio.CancelledError):
        finished = sorted(batch.grades)
        raise GradingInterrupted(finished, sorted(keys - set(finished))) from None
    finally:
        from .sandbox import remove_left_over_cgroups

        shutil.rmtree(batch.scratch_root, ignore_errors=True)
        remove_left_over_cgroups()
        from .gradebook import write_sheet

        write_sheet(batch.grades.values(), out_dir / "written.csv")  # it orders its rows by question
    # pages of earlier runs that are not in this grades.csv
    current = {g.feedback for g in batch.grades.values()}
    for page in (out_dir / "feedback").glob("*.html"):
        if f"feedback/{page.name}" not in current:
            page.unlink()
    return sorted(batch.grades.values(), key=lambda g: _order(g.student, g.file))


# ---------------------------------------------------------------------------- feedback pages

def _markdown_text(text):
    return f"<div class='text'>{html.escape(text)}</div>"


def feedback_page(grade, written_points=None):
    """The student's feedback page: the verdicts, the notes, the written answers with their questions.

    Parameters
    ----------
    grade : Grade
    written_points : dict, optional
        Question id -> (points, available, comment), from the gradebook.
    """
    written_points = written_points or {}
    title = f"Task {grade.task if grade.task is not None else '?'}: {Path(grade.file).name}"
    who = f"{html.escape(grade.student)}: " if grade.student else ""
    rows = "".join(
        f"<tr><td>{html.escape(r['name'])}</td><td>{'right' if r['correct'] else ('partly' if r['score'] else 'wrong')}"
        f"</td><td>{r['score']:g} / {r['points']:g}</td><td>{html.escape(r['message'])}"
        + "".join(f"<br><i>note: {html.escape(n)}</i>" for n in r.get("notes", [])) + "</td></tr>"
        for r in grade.results)
    table = (f"<table border='1' cellpadding='4'><tr><th>answer</th><th>verdict</th><th>points</th><th>feedback</th>"
             f"</tr>{rows}</table>" if rows else "<p>(no automatically graded answers)</p>")
    written = []
    for answer in grade.written:
        label = f"Question {html.escape(str(answer['question']))}" if answer.get("question") else "Other answer"
        points = answer.get("points")
        header = label + (f" ({points:g} points)" if points is not None else "")
        marked = written_points.get(answer.get("question"))
        verdict = ""
        if marked is not None:
            given, available, comment = marked
            verdict = (f"<p class='mark'><b>{given:g} of {available:g} points</b>"
                       + (f": {html.escape(comment)}" if comment else "") + "</p>")
        body = _markdown_text(answer["text"]) if answer.get("answered") else "<p><i>(not answered)</i></p>"
        prompt = _markdown_text(answer.get("prompt", "")) if answer.get("prompt") else ""
        written.append(f"<h3>{header}</h3>{prompt}<h4>Answer</h4>{body}{verdict}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            "<style>body{font-family:sans-serif;max-width:60em;margin:auto} .text{white-space:pre-wrap;"
            "border-left:3px solid #ccc;padding-left:0.8em} td{vertical-align:top}</style></head><body>"
            f"<h1>{who}{html.escape(title)}</h1>"
            f"<p><b>{grade.score:g} of {grade.max_score:g}</b> points from the automatic checks; status "
            f"<b>{html.escape(grade.status)}</b> ({html.escape(grade.reason)})</p>"
            f"{table}<h2>Written answers</h2>{''.join(written) or '<p>(none)</p>'}</body></html>")


# ---------------------------------------------------------------------------- shards

def read_grades(folder):
    """The rows of ``folder/grades.csv``.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing folder or file, or a file without the documented columns.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder of grades")
    path = folder / "grades.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{folder} has no grades.csv: is it the --out folder of a grading run?")
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise ValueError(f"{path} does not have the columns {', '.join(CSV_COLUMNS)}")
        return list(reader)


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
    folders = [Path(f) for f in shard_dirs]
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
    (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
    for folder in folders:
        for page in (folder / "feedback").glob("*.html"):
            shutil.copy(page, out_dir / "feedback" / page.name)
    with open(out_dir / JOURNAL, "w", encoding="utf-8") as fh:  # the gradebook reads the details from it
        for folder in folders:
            if (folder / JOURNAL).is_file():
                fh.write((folder / JOURNAL).read_text(encoding="utf-8"))
    rows.sort(key=lambda r: _order(r["student"], r["file"]))
    _write_csv_atomically(rows, out_dir / "grades.csv")
    from .gradebook import write_sheet

    write_sheet(_read_journal(out_dir).values(), out_dir / "written.csv")
    return rows
