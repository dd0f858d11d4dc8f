"""Batch grading of submitted notebooks: ``flexlab grade``.

Each submission runs in a fresh kernel of its own, forked in its student's sandbox
(:mod:`flexlab.course.grading.sandbox`) by a zygote that imported the pack once for all their notebooks
(:mod:`flexlab.course.grading.zygote`), which run one after the other, in the order of their tasks; the kernel writes the task's answers after every cell, and
the grader judges them in its own process (:mod:`flexlab.course.verdicts.answers`), so nothing a
notebook prints or does to its own files carries weight. Submissions are only read, and never
through a link: a symbolic link (or anything but a regular file or folder) among them is refused
unread (:mod:`flexlab.course.files`).

=========== ===========================================================================
status      meaning
=========== ===========================================================================
ok          every cell ran; the score is the points of the answers judged right
error       a cell raised, the kernel died, a limit was reached (memory, output, CPU
            time), or the grader could not judge it: answers given before still count
timeout     a cell ran longer than ``--timeout`` seconds, or the notebook longer than
            ``--notebook-timeout`` (interrupted; if it ignored the interrupt, the kernel
            was stopped): answers given before still count
invalid     not a readable notebook, larger than 20 MB, a symbolic link or special file,
            no task number (file name ``NN_name.ipynb`` or ``--task``), or a second
            notebook of a task by one student (not counted: the released name counts)
=========== ===========================================================================

The task comes from the file name's ``NN_`` prefix (or ``--task``), the student from the
folder that holds the file (``submissions/<student>/NN_name.ipynb``). ``grades.csv`` is
rewritten atomically as submissions finish, from a journal that ``--resume`` continues
(both in :mod:`flexlab.course.records.grades`); one HTML feedback page per submission gathers the
verdicts and the written answers with their questions, and ``written.csv`` lists the written
answers for marking by hand (:mod:`flexlab.course.records.gradebook`). What is graded, and whose, is found by
:mod:`.submissions`; ``--shard K/N`` grades a deterministic share, ``--merge`` joins shards (:mod:`.shards`).
Each student's notebooks run on a rig variant of their own (``--rig``). One grader at a time writes into an output
folder, and graders side by side never share a sandbox uid (:mod:`flexlab.course.grading.locks`).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import os
import re
import shutil
import signal
import tempfile
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from ...params import RIG_VARIANT_ENV
from ..records.feedback import feedback_page
from ..files import MAX_NOTEBOOK_BYTES, MAX_RESULTS_BYTES, RESULTS_FILE, FileRefused, kind_of, read_regular
from .. import SOURCE_ROOT
from ..text import printable, quoted
from ..records.grades import CSV_COLUMNS, Grade, append_journal, read_grades, read_journal, write_csv, write_journal
from .shards import BATCH, merge_grades, parse_shard, select_shard
from .submissions import Submission, collect_submissions, row_order

__all__ = ["Submission", "Grade", "collect_submissions", "grade_submissions", "GradingInterrupted", "select_shard",
           "merge_grades", "parse_shard", "read_grades", "CSV_COLUMNS", "MAX_NOTEBOOK_BYTES",
           "MAX_ANSWER_BYTES", "MAX_RESULTS_BYTES", "NOTEBOOK_TIMEOUT", "RESULTS_FILE", "validate_timeout",
           "cleanup"]

#: An answers file larger than this is an error.
MAX_ANSWER_BYTES = 10_000_000
#: Seconds a whole notebook may run by default (notebook 08, the longest, takes well under a minute).
NOTEBOOK_TIMEOUT = 1200.0


class GradingInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or a scheduler's SIGTERM during a batch: ``done`` and ``missing`` say what was and was not
    graded, ``signal`` which signal stopped it."""

    def __init__(self, done, missing, signal_number=signal.SIGINT):
        super().__init__(f"interrupted: {len(done)} graded, {len(missing)} not")
        self.done, self.missing, self.signal = done, missing, signal.Signals(signal_number)


#: The signals that stop a batch cleanly: Ctrl-C, and what a scheduler (Slurm, a CI runner) sends at its time limit.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _seconds(value, option, default):
    """A finite number of seconds > 0 (``None``: the default)."""
    import math

    if value is None:
        return default
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{option} must be a number of seconds > 0, got {value!r}") from None
    if not math.isfinite(seconds) or seconds <= 0:
        raise ValueError(f"{option} must be a finite number of seconds > 0, got {value!r}")
    return seconds


def validate_timeout(value, option="--timeout"):
    """``--timeout`` (or another option of seconds) as a float; it must be finite and above zero.

    Raises
    ------
    ValueError
    """
    return _seconds(value, option, None)


# ---------------------------------------------------------------------------- one submission


def _pack_digest():
    """A digest of the grader's own code (the flexlab package): a grade made by other code is made again."""
    if not _PACK:
        digest = hashlib.sha256()
        root = SOURCE_ROOT / "flexlab"
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
        _PACK.append(digest.hexdigest())
    return _PACK[0]


_PACK = []


def _feedback_name(submission):
    """``feedback/<student>-<notebook>-<digest>.html``: short (whatever the names' length), unique, plain ASCII."""
    digest = hashlib.sha1(os.fsencode(submission.key)).hexdigest()[:12]  # of the exact name, bytes and all
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", f"{submission.student}-{Path(submission.path).stem}" if submission.student
                  else Path(submission.path).stem)
    return f"feedback/{stem[:80]}-{digest}.html"


def _read_notebook(data):
    import warnings

    import nbformat

    try:
        with warnings.catch_warnings():  # a notebook's cells without ids (older nbformat) are not the grader's news
            warnings.simplefilter("ignore")
            nb = nbformat.reads(data.decode("utf-8"), as_version=4)
            nbformat.validate(nb)
    except Exception as exc:  # corrupt JSON, wrong structure, not UTF-8
        first = (str(exc).splitlines() or [""])[0]
        raise ValueError(f"not a valid notebook: {type(exc).__name__} (the file's words: {quoted(first)})") from None
    return nb


def _claimed_task(nb):
    meta = nb.metadata.get("flexlab", {})
    task = meta.get("task") if isinstance(meta, dict) else None
    return task if isinstance(task, int) and not isinstance(task, bool) else None


def _result_records(results):
    return [{"name": r.answer.name, "points": r.answer.points, "score": r.score, "correct": r.correct,
             "message": r.message, "criterion": r.criterion, "notes": r.notes, "unverified": r.unverified}
            for r in results if r.answer.points]


def _written_records(nb, task):
    from ..authoring.written import excerpt, written_answers

    return [{"question": a.question.id if a.question else None, "text": excerpt(a.text), "answered": a.answered,
             "points": a.question.points if a.question else None, "prompt": a.question.text if a.question else "",
             "rubric": a.question.rubric if a.question else "", "paired": a.paired}
            for a in written_answers(nb, task)]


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


def _parsed_results(data):
    """The student's results file as (dict, note): task 10 reads task 7's design from it.

    Whatever the file holds (not JSON, not an object, nested too deep for the parser), it is that student's
    file: {} and a note naming what is wrong, never the grader's failure.
    """
    if not data:
        return {}, ""
    try:
        parsed = json.loads(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError):
        return {}, f"{RESULTS_FILE} is not valid JSON: nothing in it was read"
    except RecursionError:
        return {}, f"{RESULTS_FILE} is nested too deep to be read: nothing in it was read"
    if not isinstance(parsed, dict):
        return {}, f"{RESULTS_FILE} holds no JSON object: nothing in it was read"
    return parsed, ""


def _results_file(submission):
    """The student's results file for their runs: (bytes or None, note or "") -- never through a link."""
    if not submission.student:
        return None, ""
    path = Path(submission.path).parent / RESULTS_FILE
    try:
        return read_regular(path, MAX_RESULTS_BYTES, RESULTS_FILE), ""
    except FileRefused as exc:
        return None, f"{exc}: the run did not get it"


class _Batch:
    """The state of one grading run: options, journal, CSV and feedback pages."""

    def __init__(self, out_dir, timeout, jobs, output_limit, limits, sandboxed, progress, notebook_timeout,
                 verify_budget, uid_base, allow_real_rig=False, late=None, times=None, rig_secret=None):
        self.out_dir = Path(out_dir)
        self.rig_secret = rig_secret  # bytes: each student's rig a variant drawn from it; None: the shipped rig
        self.timeout, self.jobs, self.output_limit = timeout, jobs, output_limit
        self.limits, self.sandboxed, self.progress = limits, sandboxed, progress
        self.notebook_timeout, self.verify_budget, self.uid_base = notebook_timeout, verify_budget, uid_base
        self.allow_real_rig = allow_real_rig
        self.late, self.times = late, times
        self.grades = {}
        self.scratch_root = None
        self.interrupted = False
        self.stop_signal = None  # the signal that stopped the batch, if one did
        self.runs = set()  # kernels alive now
        self.sandboxes = set()  # students' sandboxes open now (their zygotes)
        self.designs = {}  # student -> the task-7 design their 07 notebook produced in this batch (or None)
        self.awaited = {}  # student -> set once their 07 notebook is graded

    # -------------------------------------------------------------- output files
    def write_csv(self):
        rows = [g.row() for g in sorted(self.grades.values(), key=lambda g: row_order(g.student, g.file))]
        write_csv(rows, self.out_dir / "grades.csv")

    def dated(self, grade):
        """The grade with its submission time, lateness and penalty (when a deadline or a manifest is given)."""
        if self.late is None and self.times is None:
            return grade
        from ..records.roster import shown, submission_time

        when, source = submission_time(grade.file, grade.student, self.times)
        grade.submitted = f"{shown(when)} ({source})" if when else source
        note = f"{source}: not counted late until the instructor resolves it"
        if when is None and source and note not in grade.notes:  # named, and not penalised until resolved
            grade.notes.append(note)
            grade.reason = "; ".join(filter(None, [grade.reason, note]))
        if self.late is not None:
            grade.late_days, grade.penalty = self.late.lateness(when)
        return grade

    def record(self, grade, page=None):
        """Write a grade's page, journal entry and row; a page that cannot be written is that row's error.

        ``page``: the page already rendered (off the event loop: a student's Markdown may take a while).
        """
        try:
            (self.out_dir / grade.feedback).write_text(page if page is not None else feedback_page(grade),
                                                       encoding="utf-8")
        except (OSError, ValueError) as exc:
            grade.status, grade.feedback = "error", ""
            grade.reason = f"the grader could not write the feedback page ({type(exc).__name__}: {exc})"
        self.grades[grade.file] = grade
        append_journal(self.out_dir, grade)
        self.write_csv()
        if grade.task == 7 and grade.student in self.awaited and grade.counted:  # however its run ended
            self.designs.setdefault(grade.student, tuple(grade.design) if grade.design else None)
            self.awaited[grade.student].set()

    def inputs(self, notebook, results, student):
        """The key of a run: a digest of everything its grade depends on (``--resume`` keeps a grade only if equal).

        The notebook, the student's results file (task 10 reads task 7's design there), the rig it runs on,
        the settings that change a verdict (time limits, the verification budget, real-rig recordings allowed,
        the memory) and the grader's own code.
        """
        digest = hashlib.sha256()
        rig = str(self.rig_variant(student)).encode("ascii")
        for part in (notebook, results or b"", rig, self.settings.encode("utf-8")):
            digest.update(hashlib.sha256(part).digest())
        return digest.hexdigest()

    def rig_variant(self, student):
        """The seed of the rig variant ``student``'s notebooks run on (from the run's secret), or None: shipped."""
        if self.rig_secret is None:
            return None
        name = student.encode("utf-8", "surrogateescape")
        return int.from_bytes(hashlib.sha256(self.rig_secret + b"\0" + name).digest()[:4], "big")

    def rig_of(self, student):
        """The constants of the rig ``student``'s notebooks run on."""
        from ...params import rig_constants

        return rig_constants(self.rig_variant(student))

    @property
    def settings(self):
        return json.dumps({"timeout": self.timeout, "notebook_timeout": self.notebook_timeout,
                           "verify_budget": self.verify_budget, "allow_real_rig": self.allow_real_rig,
                           "memory": self.limits.memory, "output_limit": self.output_limit, "pack": _pack_digest()},
                          sort_keys=True)

    def unchanged(self, submission, grade):
        """True if ``grade`` (from the journal) was made from exactly this submission's inputs as they are now."""
        if not grade.sha256:  # refused unread (a link, not counted): looked at again
            return False
        try:
            data = read_regular(submission.path, MAX_NOTEBOOK_BYTES)
        except FileRefused:
            return False
        results, _ = _results_file(submission)
        return data is not None and self.inputs(data, results, submission.student) == grade.sha256

    # -------------------------------------------------------------- grading one
    def invalid(self, submission, reason, sha=""):
        return Grade(submission.student, submission.path, submission.task, 0.0, 0.0, "invalid", reason,
                     _feedback_name(submission), sha256=sha, counted=submission.counted)

    def prepare(self, submission):
        """Read and check a submission. Returns (Grade or None, state): a Grade when it is not run at all."""
        from ..verdicts.answers import ANSWERS

        if submission.problem:  # a link, a special file, no task, not counted: not read at all
            return self.invalid(submission, submission.problem), None
        try:
            data = read_regular(submission.path, MAX_NOTEBOOK_BYTES, "the file")
        except FileRefused as exc:
            return self.invalid(submission, str(exc)), None
        if data is None:
            return self.invalid(submission, "the file disappeared before it was graded"), None
        results, problem = _results_file(submission)
        sha = self.inputs(data, results, submission.student)
        try:
            nb = _read_notebook(data)
        except ValueError as exc:
            return self.invalid(submission, str(exc), sha), None
        notes = list(submission.notes)
        claimed = _claimed_task(nb)
        if claimed is not None and claimed != submission.task:
            notes.append(f"the notebook's metadata says task {claimed}; graded as task {submission.task}, from its name")
        parsed, unreadable = _parsed_results(results)
        notes += [note for note in (problem, unreadable) if note]
        max_score = float(sum(a.points for a in ANSWERS.get(submission.task, ())))
        return None, {"nb": nb, "data": data, "results_bytes": results, "sha": sha, "notes": notes,
                      "max": max_score, "results": parsed}

    def prepare_safely(self, submission):
        """:meth:`prepare`, with a failure of the grader's own becoming that submission's error."""
        try:
            return self.prepare(submission)
        except Exception as exc:  # never lose the batch to one submission
            return Grade(submission.student, submission.path, submission.task, 0.0, 0.0, "error",
                         f"the grader could not prepare its run ({type(exc).__name__}: {exc})",
                         _feedback_name(submission)), None

    async def open_sandbox(self, slot, student):
        """A student's sandbox, its zygote started (its imports done once for all their notebooks)."""
        from .sandbox import Sandbox

        seed = self.rig_variant(student)
        folder = self.scratch_root / f"{slot:03d}"
        shutil.rmtree(folder, ignore_errors=True)
        sandbox = Sandbox(folder, self.limits, slot, self.sandboxed, self.uid_base,
                          {RIG_VARIANT_ENV: None if seed is None else str(seed)})
        self.sandboxes.add(sandbox)
        try:
            sandbox.prepare()
            await sandbox.start()
        except BaseException:
            await self.close_sandbox(sandbox)
            raise
        return sandbox

    async def close_sandbox(self, sandbox):
        await sandbox.stop()
        sandbox.cleanup()
        self.sandboxes.discard(sandbox)

    async def run(self, submission, state, sandbox):
        """Run a prepared submission in a kernel the student's sandbox forks; return (outcome, answers, notes).

        The kernel is stopped and its folder gone when this returns: the sandbox is ready for the next notebook
        while this one is judged (:meth:`judge`).
        """
        from ..verdicts.answers import task7_design
        from .execution import KernelRun

        notes = list(state["notes"])
        folder = sandbox.run_folder()
        run = None
        try:
            import copy

            (folder.scratch / "submission.ipynb").write_bytes(state["data"])
            if state["results_bytes"] is not None:  # the student's own hand-over between tasks
                (folder.scratch / RESULTS_FILE).write_bytes(state["results_bytes"])
            folder.give_to_kernel()
            run = KernelRun(folder, submission.task, self.output_limit)
            self.runs.add(run)
            outcome = await run.execute(copy.deepcopy(state["nb"]), self.timeout, self.output_limit,
                                        stopping=lambda: self.interrupted, notebook_timeout=self.notebook_timeout)
            await run.stop()
            forms, problem = _load_answers(folder)
        finally:
            if run is not None:
                await run.stop()
                self.runs.discard(run)
            folder.cleanup()
        if problem:
            notes.append(problem)
        if submission.task == 7:  # the design this notebook produces, for the student's task 10 in this batch
            self.designs[submission.student] = task7_design(None, forms)
        return outcome, forms, notes

    async def judge(self, submission, state, ran):
        """Judge the answers of a run (in the grader's threads, beside the student's next kernel); its Grade."""
        from ..verdicts.answers import ANSWERS, evaluate

        outcome, forms, notes = ran
        results, design = [], None
        if submission.task == 7:
            design = self.designs.get(submission.student)
        elif submission.task == 10:
            design = await self.task7_design_for(submission.student, state["results"], notes)
        if ANSWERS.get(submission.task):
            loop = asyncio.get_running_loop()
            results = await loop.run_in_executor(None, partial(
                evaluate, submission.task, forms, None, self.verify_budget, state["results"], self.allow_real_rig,
                design=design if submission.task == 10 else None, rig=self.rig_of(submission.student)))
        score = float(sum(r.score for r in results))
        reason = outcome.reason
        if outcome.status == "ok" and results:
            wrong = [r.answer.name for r in results if r.answer.points and r.score < r.answer.points]
            reason = "all answers right" if not wrong else f"not right: {', '.join(wrong)}"
        if notes:
            reason = "; ".join([reason] + notes) if reason else "; ".join(notes)
        return Grade(submission.student, submission.path, submission.task, score, state["max"], outcome.status,
                     reason, _feedback_name(submission), _result_records(results),
                     _written_records(state["nb"], submission.task), notes, state["sha"],
                     design=list(design) if submission.task == 7 and design else None)

    async def task7_design_for(self, student, results, notes):
        """The task-7 design a student's task 10 is judged against, with a note on where it comes from.

        The design their 07 notebook in this batch produces (waited for: the batch grades every 07 before
        any 10); else, saying so, the one in their results file.
        """
        from ..verdicts.answers import same_design, task7_design

        saved = task7_design(results, None)
        if student in self.awaited:
            await self.awaited[student].wait()
            design = self.designs.get(student)
            if design is None:
                notes.append("task 10 is judged against your task-7 design, and your 07 notebook in this hand-in "
                             "produces none (no Kp and Ki): there is no design to verify")
                return ()
            if saved is not None and not same_design(saved, design):
                notes.append(f"your results file holds Kp = {saved[0]:.4g}, Ki = {saved[1]:.4g}, your 07 notebook "
                             f"produces Kp = {design[0]:.4g}, Ki = {design[1]:.4g}: the grader takes the notebook's")
            return design
        notes.append("your 07 notebook is not in this hand-in: task 10 is judged against the task-7 design in your "
                     "results file")
        return None

    async def grade_all(self, submissions, done_keys):
        from tqdm.auto import tqdm

        # a student's notebooks one after the other, in the order of their tasks, in one sandbox: their 07 is
        # graded before their 10, which is judged against the design it produces
        queue = [s for s in submissions if s.key not in done_keys]
        groups = {}
        for submission in queue:
            groups.setdefault(submission.student or ("", submission.key), []).append(submission)
        pending = [(group[0].student, sorted(group, key=lambda s: s.task)) for group in groups.values()]
        for key in done_keys:
            grade = self.grades.get(key)
            if grade is not None and grade.task == 7 and grade.counted:
                self.designs[grade.student] = tuple(grade.design) if grade.design else None
        self.awaited = {s.student: asyncio.Event() for s in submissions
                        if s.task == 7 and s.counted and not s.problem and s.student}
        for student in self.designs:
            if student in self.awaited:
                self.awaited[student].set()
        bar = tqdm(total=len(queue), desc="grading", unit="notebook", disable=not self.progress)
        workers = [asyncio.ensure_future(self.work(k, pending, bar)) for k in range(max(1, min(self.jobs, len(pending))))]
        try:
            await self.until_done_or_stopped(workers)
        finally:
            bar.close()

    async def work(self, slot, pending, bar):
        """One worker: grade students from ``pending`` until none is left, each in a sandbox of their own.

        A student's notebooks run one after the other; each is judged while the next one runs.
        """
        while pending:
            student, group = pending.pop(0)
            sandbox, judging = None, []
            try:
                for submission in group:
                    grade, state = self.prepare_safely(submission)
                    if grade is not None:
                        await self.deliver(grade, bar)
                        continue
                    try:
                        if sandbox is None or not sandbox.alive:  # a kernel may have killed its zygote
                            if sandbox is not None:
                                await self.close_sandbox(sandbox)
                            sandbox = None
                            sandbox = await self.open_sandbox(slot, student)
                        ran = await self.run(submission, state, sandbox)
                    except asyncio.CancelledError:
                        raise
                    except Exception as exc:  # never lose the batch to one submission
                        await self.deliver(self.failed(submission, state, exc), bar)
                        continue
                    judging.append(asyncio.ensure_future(self.judged(submission, state, ran, bar)))
                await asyncio.gather(*judging)
            finally:
                for task in judging:
                    task.cancel()
                if sandbox is not None:
                    await self.close_sandbox(sandbox)

    def failed(self, submission, state, exc):
        return Grade(submission.student, submission.path, submission.task, 0.0, state["max"], "error",
                     f"the grader could not grade it ({type(exc).__name__}: {exc})", _feedback_name(submission),
                     sha256=state["sha"])

    async def judged(self, submission, state, ran, bar):
        try:
            grade = await self.judge(submission, state, ran)
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # never lose the batch to one submission
            grade = self.failed(submission, state, exc)
        await self.deliver(grade, bar)

    async def deliver(self, grade, bar):
        """Date a grade, render its page (in a thread: no student's Markdown holds up the other workers), record it."""
        grade = self.dated(grade)
        try:
            page = await asyncio.get_running_loop().run_in_executor(None, feedback_page, grade)
        except Exception as exc:  # the page is this submission's, never the batch's
            page = None
            grade.notes.append(f"the feedback page could not be rendered ({type(exc).__name__})")
        self.record(grade, page)
        bar.update(1)

    async def until_done_or_stopped(self, workers):
        """Wait for the workers; on Ctrl-C or SIGTERM stop them and every kernel at once, then raise."""
        loop = asyncio.get_running_loop()

        def interrupt(signal_number):  # stop every kernel and worker now; a second signal is not caught
            self.interrupted = True
            self.stop_signal = self.stop_signal or signal_number
            for number in STOP_SIGNALS:
                loop.remove_signal_handler(number)
            for task in workers:
                task.cancel()

        try:
            for number in STOP_SIGNALS:
                loop.add_signal_handler(number, interrupt, number)
        except (RuntimeError, ValueError):  # not in the main thread
            pass
        try:
            await asyncio.gather(*workers)
        except BaseException:
            self.interrupted = True
            for task in workers:
                # once: a worker cancelled again while it closes its sandbox would leave its zygote half-stopped
                if not task.done() and not task.cancelling():
                    task.cancel()
            await asyncio.gather(*workers, return_exceptions=True)
            for run in list(self.runs):  # the kernels that were running, and their folders
                await run.stop()
                run.sandbox.cleanup()
            for sandbox in list(self.sandboxes):  # the students' zygotes, and their folders
                await self.close_sandbox(sandbox)
            raise
        finally:
            try:
                for number in STOP_SIGNALS:
                    loop.remove_signal_handler(number)
            except (RuntimeError, ValueError):
                pass


def cleanup(scratch=None):
    """Remove what killed graders left (mounts, cgroups, scratch folders): ``flexlab grade --cleanup``.

    Returns
    -------
    dict
        How many ``mounts``, ``cgroups`` and ``folders`` were removed.
    """
    from .locks import hold_alive_lock
    from .sandbox import remove_stale_runs

    hold_alive_lock()
    return remove_stale_runs(scratch)


def grade_submissions(submissions, out_dir, timeout=300.0, jobs=None, output_limit=5_000_000, progress=True,
                      limits=None, sandbox=True, resume=False, shard=None, scratch=None,
                      notebook_timeout=NOTEBOOK_TIMEOUT, verify_budget=None, allow_real_rig=False, late=None,
                      times=None, rig="variant", rig_secret=None):
    """Grade submissions, ``jobs`` at a time; keep ``grades.csv`` and the feedback pages up to date.

    Parameters
    ----------
    submissions : list of Submission
        From :func:`collect_submissions`.
    out_dir : str or Path
        The output folder (created); held alone while the batch runs.
    timeout : float
        Seconds per cell.
    jobs : int, optional
        Submissions graded at once; default: the number of cores.
    output_limit : int
        Bytes of output a notebook may produce (and the largest message taken from its kernel).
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
    notebook_timeout : float
        Seconds a whole notebook may run (:data:`NOTEBOOK_TIMEOUT`).
    verify_budget : float, optional
        Seconds the grader may spend replaying one submission's recordings and measurements
        (default :data:`flexlab.course.verdicts.policy.VERIFY_BUDGET`).
    allow_real_rig : bool
        Let recordings of a real rig earn points when they are plausible (they cannot be replayed);
        off by default, since the pack's rig is the virtual one.
    late : LatePolicy, optional
        The deadline and the late penalty (:mod:`flexlab.course.records.roster`): each grade records how
        late it came and the fraction of its points taken.
    times : dict, optional
        (student, file name) -> submission time, from an LMS's manifest; else the files' times.
    rig : {"variant", "shipped"}
        The virtual rig each notebook runs on: by default one of its own per student
        (:meth:`flexlab.LabParams.variant`, drawn from a secret of the run), so that what is measured and
        fitted is the student's own work; "shipped": the constants that ship with the pack.
    rig_secret : str or Path, optional
        The file holding that secret; default ``out_dir/rig-secret``, made on the first run and kept (so
        ``--resume`` finds every student's rig again). Give every shard the same file.

    Returns
    -------
    list of Grade
        In the order of ``grades.csv`` (student, then file).

    Raises
    ------
    GradingInterrupted
        On Ctrl-C, after the running kernels were stopped; ``grades.csv`` holds what was finished.
    GraderBusy
        When another grader writes into ``out_dir`` (or holds every uid range).
    """
    from .locks import FIRST_UID, OutputLock, UidRange
    from .sandbox import Limits

    settings = _batch_settings(submissions, out_dir, timeout, jobs, sandbox, scratch, notebook_timeout, verify_budget)
    out_dir = Path(out_dir)
    (out_dir / "feedback").mkdir(parents=True, exist_ok=True)
    with OutputLock(out_dir), (UidRange() if settings.separate_uids else contextlib.nullcontext()) as uids:
        batch = _Batch(out_dir, settings.timeout, settings.jobs, output_limit, limits or Limits(), sandbox, progress,
                       settings.notebook_timeout, settings.verify_budget, uids.base if uids else FIRST_UID,
                       bool(allow_real_rig), late, times, _rig_secret(rig, rig_secret, out_dir))
        done = _open_batch(batch, submissions, resume, shard)
        _run_batch(batch, submissions, done, settings.scratch)
    return sorted(batch.grades.values(), key=lambda g: row_order(g.student, g.file))


#: The secret the rig variants are drawn from, in the output folder unless ``--rig-secret`` names another file.
RIG_SECRET = "rig-secret"


def _rig_secret(rig, path, out_dir):
    """The secret bytes of a run's rig variants (made in ``out_dir`` on its first run), or None: the shipped rig."""
    import secrets

    from ...atomicfile import write_atomic

    if rig == "shipped":
        if path is not None:
            raise ValueError("--rig-secret is for --rig variant; --rig shipped grades on the shipped rig")
        return None
    if rig != "variant":
        raise ValueError(f"--rig must be 'variant' or 'shipped', got {rig!r}")
    given = path is not None
    path = Path(path) if given else Path(out_dir) / RIG_SECRET
    if kind_of(path) == "missing":
        if given:
            raise ValueError(f"--rig-secret {path} does not exist (leave it out, and the first run makes one in --out)")
        write_atomic(path, secrets.token_hex(32) + "\n")
        os.chmod(path, 0o600)
    try:
        text = read_regular(path, 4096, "--rig-secret").decode("ascii").strip()
    except (FileRefused, UnicodeDecodeError) as exc:
        raise ValueError(f"--rig-secret {path} cannot be read: {exc}") from None
    if len(text) < 16:
        raise ValueError(f"--rig-secret {path} holds {len(text)} characters: a secret needs at least 16")
    return text.encode("ascii")


@dataclass(frozen=True)
class _Settings:
    timeout: float
    notebook_timeout: float
    verify_budget: float
    jobs: int
    separate_uids: bool
    scratch: Path


def _batch_settings(submissions, out_dir, timeout, jobs, sandbox, scratch, notebook_timeout, verify_budget):
    """A batch's settings, each checked (:class:`ValueError` naming the option) before any work starts."""
    from ..verdicts.policy import VERIFY_BUDGET
    from .locks import UIDS_PER_GRADER
    from .sandbox import SandboxUnavailable, sandbox_problem

    timeout = validate_timeout(timeout)
    notebook_timeout = _seconds(notebook_timeout, "--notebook-timeout", NOTEBOOK_TIMEOUT)
    verify_budget = _seconds(verify_budget, "--verify-budget", VERIFY_BUDGET)
    separate_uids = sandbox and os.geteuid() == 0
    if jobs is None:  # the cores, as many as the uid range has room for
        jobs = min(os.cpu_count() or 1, UIDS_PER_GRADER // 2) if separate_uids else (os.cpu_count() or 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if separate_uids and 2 * jobs > UIDS_PER_GRADER:
        raise ValueError(f"--jobs must be at most {UIDS_PER_GRADER // 2} for sandboxed grading, got {jobs}")
    if sandbox and sandbox_problem():
        raise SandboxUnavailable(sandbox_problem())
    if not all(isinstance(s, Submission) for s in submissions):
        raise TypeError("submissions must be Submission objects (see collect_submissions)")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"--out {out_dir} is a file; it must be a folder")
    scratch = Path(scratch or tempfile.gettempdir())
    if not scratch.is_dir():
        raise ValueError(f"--scratch {scratch} is not a folder")
    if len(os.fsencode(os.path.realpath(scratch))) > 60:  # + /flexlab-grade-PID-xxxxxxxx/NNN/k-N < 108
        raise ValueError(f"the scratch folder {scratch} has too long a path for the kernels' Unix sockets "
                         "(at most 60 bytes): choose a shorter one")
    return _Settings(timeout, notebook_timeout, verify_budget, jobs, separate_uids, scratch)


def _open_batch(batch, submissions, resume, shard):
    """Write the batch's files before its first run; return the keys of the grades kept from a previous run."""
    from ..records.gradebook import entered_marks
    from .locks import hold_alive_lock

    out_dir = batch.out_dir
    entered_marks(out_dir / "written.csv")  # a sheet that cannot be read stops the run before any work
    hold_alive_lock()
    done = set()
    if resume:
        by_key = {s.key: s for s in submissions}
        for key, grade in read_journal(out_dir).items():
            if key in by_key and batch.unchanged(by_key[key], grade):
                batch.grades[key] = batch.dated(grade)  # this run's deadline and times
                done.add(key)
    write_journal(out_dir, batch.grades.values())
    (out_dir / BATCH).write_text(json.dumps({"shard": list(shard) if shard else None,
                                             "submissions": sorted(printable(s.key) for s in submissions)},
                                            indent=1) + "\n", encoding="utf-8")
    batch.write_csv()
    return done


def _run_batch(batch, submissions, done, scratch):
    """Grade what is not ``done``, in a scratch folder of its own; write the sheet, drop stale pages."""
    from ..records.gradebook import GradebookError, write_sheet
    from .sandbox import remove_left_over_cgroups, remove_stale_runs

    remove_stale_runs(scratch)
    batch.scratch_root = Path(tempfile.mkdtemp(prefix=f"flexlab-grade-{os.getpid()}-", dir=scratch))
    os.chmod(batch.scratch_root, 0o711)
    try:
        asyncio.run(batch.grade_all(submissions, done))
    except (KeyboardInterrupt, asyncio.CancelledError):
        finished = sorted(batch.grades)
        keys = {s.key for s in submissions}
        raise GradingInterrupted(finished, sorted(keys - set(finished)), batch.stop_signal or signal.SIGINT) from None
    finally:
        shutil.rmtree(batch.scratch_root, ignore_errors=True)
        remove_left_over_cgroups()
        try:
            write_sheet(batch.grades.values(), batch.out_dir / "written.csv")  # it orders its rows by question
            sheet_problem = None
        except GradebookError as exc:  # the sheet broke during the run: grades.csv is whole, the sheet kept
            sheet_problem = exc
    if sheet_problem is not None:
        raise sheet_problem
    current = {g.feedback for g in batch.grades.values()}  # pages of earlier runs that are not in grades.csv
    for page in (batch.out_dir / "feedback").glob("*.html"):
        if f"feedback/{page.name}" not in current:
            page.unlink()



