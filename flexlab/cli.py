"""The ``flexlab`` console command.

* ``flexlab workspace [DIR]``: release the exercises into a student's workspace (``make lab``), never
  overwriting a file in it;
* ``flexlab handin [DIR]``: zip the workspace's notebooks and results to hand in (``make handin``);
* ``flexlab run [--out DIR] [--jobs N]``: execute every notebook headlessly into DIR (with HTML copies);
* ``flexlab release [--out DIR]``: write the student version of every notebook;
* ``flexlab edition [--out DIR]``: write the student edition (and its zip) to hand the class;
* ``flexlab grade SUBMISSION... --out DIR``: grade submissions in sandboxed kernels;
  ``flexlab grade --merge DIR... --out DIR`` joins the results of shards;
* ``flexlab gradebook GRADES_DIR [--written SHEET...] --out DIR``: join automatic and written points;
* ``flexlab refresh [NOTEBOOK ...]``: re-execute the committed notebooks in place (for maintainers).

Only what a command needs is imported, so ``flexlab --help`` and the quick commands start fast.
A mistake in the options is reported in one line naming the option (exit code 2), never with a
traceback.
"""

from __future__ import annotations

import argparse
import signal
import os
import sys

GRADE_HELP = """\
Each submission runs in a fresh kernel of its own inside a sandbox (bubblewrap): it sees the
system and the Python environment read-only, the flexlab package (not the course's notebooks),
a private scratch folder holding only its own copy and a private /tmp; it has its own process
and network namespaces (no other process, no network) and limits on memory (--memory), processes,
file size and CPU time. The answers are read out of the kernel after every cell and judged in
the grader's process; submissions are never modified.

The task is taken from the file name (NN_name.ipynb, as released) or --task; the student from the
folder holding the file: submissions/<student>/NN_name.ipynb. Folders are searched for notebooks.

Statuses in grades.csv:
  ok       every cell ran
  error    a cell raised, the kernel died, or a limit was reached (answers given before count)
  timeout  a cell ran longer than --timeout, or the notebook longer than --notebook-timeout
           (answers given before count)
  invalid  not a readable notebook, a symbolic link or special file, no task number, or a
           second notebook of a task by one student (not counted)

An LMS's download as it comes: --lms canvas|moodle DOWNLOAD (its zip or folder), with the LMS's
class export as --roster (Canvas's gradebook export, Moodle's grading worksheet or participants
list); every file is accounted for in DIR/download.csv.

A course: --roster class.csv (id, name, email, or an LMS export) matches each folder to a student
by id or email and refuses folders on no roster (--allow-unknown grades them too); --deadline with --times (the
LMS's submission times; default: the files' times) records how late each came, and
--late-penalty takes that fraction per day started, up to --late-cap. Nothing late is dropped.

grades.csv (student, file, task, score, max_score, status, reason, feedback, counted, submitted,
late_days, penalty) is rewritten as submissions finish; after Ctrl-C (or a crash) it holds every finished row, and --resume grades
only what is missing or has changed. written.csv lists every written answer for marking by hand
(ordered by question, then student; marks already entered are kept when grading again);
flexlab gradebook joins it with grades.csv.

No link is followed: a symbolic link among the submissions (a notebook, a folder, the results
file) is refused unread. One grader at a time writes into an --out folder; graders side by side
(shards on one machine) each use sandbox uids of their own. After a grader was killed (kill -9),
the next run removes what it left, and so does flexlab grade --cleanup.

Exit codes: 0 every submission graded (whatever its status); 1 the grader itself failed on some;
2 a usage error (an option, a missing sandbox, another grader on --out); 130 interrupted (Ctrl-C), 143
terminated (SIGTERM, as a scheduler sends at its time limit): the finished rows are kept, --resume grades the rest.
"""


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _parser():
    parser = argparse.ArgumentParser(prog="flexlab", description="The flexible-shaft course pack.")
    sub = parser.add_subparsers(dest="command", required=True)

    workspace = sub.add_parser("workspace", help="release the exercises into a student's workspace (make lab)")
    workspace.add_argument("folder", nargs="?", default="work", help="the workspace (default: work)")

    handin = sub.add_parser("handin", help="zip the workspace's notebooks and results to hand in (make handin)")
    handin.add_argument("folder", nargs="?", default="work", help="the workspace (default: work)")
    handin.add_argument("--out", default=None, help="the zip to write (default: hand-in.zip beside the workspace)")

    run = sub.add_parser("run", help="execute every notebook headlessly into a folder, with HTML copies")
    run.add_argument("--out", default="build/run", help="output folder (default: build/run)")
    run.add_argument("--notebooks", default=None, help="folder of the task notebooks (default: the pack's)")
    run.add_argument("--jobs", type=int, default=None, help="notebooks run at once (default: the number of cores)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")

    edition = sub.add_parser("edition", help="write the student edition (notebooks, data, package, README, "
                                             "Makefile) and its zip, to hand the class")
    edition.add_argument("--out", default="build/edition", help="output folder (default: build/edition; also "
                                                                "FOLDER.zip)")
    edition.add_argument("--no-zip", action="store_true", help="do not write the zip")

    release = sub.add_parser("release", help="write the student version of every notebook")
    release.add_argument("--out", default="build/release", help="output folder (default: build/release)")
    release.add_argument("--notebooks", default=None, help="folder of the task notebooks (default: the pack's)")

    grade = sub.add_parser("grade", help="grade submissions in sandboxed kernels; writes DIR/grades.csv",
                           description="Grade submitted notebooks.", epilog=GRADE_HELP,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    grade.add_argument("submissions", nargs="*", help="submitted notebooks, or folders of them")
    grade.add_argument("--out", default=None, help="output folder (grades.csv, written.csv, feedback/); required")
    grade.add_argument("--timeout", default="300", help="seconds per cell (default 300)")
    grade.add_argument("--notebook-timeout", default=None,
                       help="seconds a whole notebook may run (default 1200; then: status timeout, answers kept)")
    grade.add_argument("--verify-budget", default=None,
                       help="seconds the grader may spend replaying one submission's recordings and measurements "
                            "(default 60; beyond it: not verified, no points)")
    grade.add_argument("--jobs", default=None, help=f"submissions graded at once (default: the cores, {_cores()})")
    grade.add_argument("--memory", default="2G", help="memory per submission, e.g. 2G or 512M (default 2G)")
    grade.add_argument("--task", default=None, help="grade every submission as this task (default: from the name)")
    grade.add_argument("--shard", default=None, help="grade only share K of N, e.g. 2/4 (deterministic)")
    grade.add_argument("--resume", action="store_true", help="keep the finished grades in --out; grade the rest")
    grade.add_argument("--merge", nargs="+", default=None, metavar="DIR",
                       help="instead of grading: join the grades of these shard folders into --out")
    grade.add_argument("--allow-real-rig", action="store_true",
                       help="let plausible recordings of a real rig earn points (they cannot be replayed; off by "
                            "default: the pack's rig is the virtual one)")
    grade.add_argument("--rig", default="variant", choices=("variant", "shipped"),
                       help="the virtual rig each notebook runs on: 'variant' (default), one of its own per student, "
                            "its mechanical constants 0.5 to 1.5 %% from the shipped ones, drawn from a secret kept in "
                            "--out/rig-secret; 'shipped': the constants the students' own rig has")
    grade.add_argument("--rig-secret", default=None, metavar="FILE",
                       help="the file with that secret (default --out/rig-secret, made on the first run); give every "
                            "shard the same one")
    grade.add_argument("--lms", default=None, choices=_lms_names(),
                       help="SUBMISSION is this LMS's download as it gives it (its zip, or the folder it unpacks to): "
                            "each file is given to its student by the LMS's file names")
    grade.add_argument("--roster", default=None, metavar="CSV",
                       help="the class: the pack's id, name, email table, or the LMS's own export (Canvas's "
                            "gradebook export, Moodle's grading worksheet or participants list); folders are "
                            "matched by id or email (or the download's name); others refused")
    grade.add_argument("--allow-unknown", action="store_true", help="grade folders that are on no roster too")
    grade.add_argument("--deadline", default=None, metavar="ISO-TIME",
                       help="e.g. 2026-12-20T23:59:00+01:00: later submissions are late by the days started")
    grade.add_argument("--times", default=None, metavar="CSV",
                       help="submission times (columns student, file, time), as an LMS download gives them; "
                            "default: the files' modification times")
    grade.add_argument("--timezone", default=None, metavar="ZONE",
                       help="the course's time zone (an IANA name, e.g. Europe/Zurich; default UTC): times written "
                            "without a zone in --deadline and --times are taken in it, not in this machine's")
    grade.add_argument("--late-penalty", default="0", help="fraction of the points taken per day late (default 0)")
    grade.add_argument("--late-cap", default="1", help="the most the late penalty takes, a fraction (default 1)")
    grade.add_argument("--cleanup", action="store_true",
                       help="instead of grading: remove the mounts, cgroups and scratch folders of killed graders")
    grade.add_argument("--scratch", default=None, metavar="DIR",
                       help="where the sandboxes' scratch folders are made (default: the system's temporary folder; "
                            "on a cluster, the node's local disk, e.g. $TMPDIR or /scratch/$USER)")
    grade.add_argument("--no-sandbox", action="store_true",
                       help="run the kernels without a sandbox (only for code you trust)")
    grade.add_argument("--no-progress", action="store_true", help="no progress bar")

    book = sub.add_parser("gradebook", help="join automatic and written points: gradebook.csv and report.html")
    book.add_argument("grades", help="the --out folder of flexlab grade (or of --merge)")
    book.add_argument("--written", nargs="*", default=None, metavar="SHEET",
                      help="filled-in grading sheets (default: GRADES/written.csv); several are merged")
    book.add_argument("--out", required=True, help="output folder (gradebook.csv, report.html, feedback/)")
    book.add_argument("--roster", default=None, metavar="CSV",
                      help="the class (as for grade: the pack's table or the LMS's export): every rostered student "
                           "gets a row")
    book.add_argument("--allow-unknown", action="store_true", help="keep graded students who are on no roster")
    book.add_argument("--export", default=None, choices=_lms_names(),
                      help="also write the LMS's import file (needs --roster; with the LMS's own export as the "
                           "roster, in the form that LMS re-imports)")
    book.add_argument("--export-columns", default="total", choices=("total", "tasks"),
                      help="the export's grade columns: the total (default) or one per task")
    book.add_argument("--export-extension", action="store_true",
                      help="also a column with the extension's points (task 12; apart from the course's total)")
    book.add_argument("--assignment", default="flexlab", help="the assignment's name in the LMS (default flexlab)")

    refresh = sub.add_parser("refresh", help="re-execute committed notebooks in place (maintainers)")
    refresh.add_argument("notebook", nargs="*", help="notebooks to refresh (default: all)")
    return parser


def _lms_names():
    """The LMSs ``--lms`` and ``--export`` take, from their registry (importing it costs no numerics)."""
    from .course.records.lms import REGISTRY

    return tuple(REGISTRY)


def _whole(value, name, minimum=1):
    try:
        number = int(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}") from None
    if number < minimum or str(value).strip().lstrip("+") != str(number):
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return number


def _shown(text):
    """Text for the terminal: a submission's file name may hold control characters (escaped, not cut)."""
    from .course.text import quoted

    return quoted(text, limit=10_000)[1:-1]


def _fraction(value, name):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a fraction from 0 to 1, got {value!r}") from None
    if not 0 <= number <= 1:
        raise ValueError(f"{name} must be a fraction from 0 to 1, got {value!r}")
    return number


def _grade(args, fail):
    import contextlib

    with contextlib.ExitStack() as held:
        return _grade_held(args, fail, held)


def _grade_held(args, fail, held):
    from .course.grading.batch import (GradingInterrupted, cleanup, collect_submissions, grade_submissions,
                                       merge_grades, parse_shard, select_shard, validate_timeout)
    from .course.grading.locks import GraderBusy
    from .course.records.lms import lms as lms_named
    from .course.records.lms import read_roster
    from .course.records.roster import LatePolicy, course_zone, parse_time, read_times
    from .course.grading.sandbox import Limits, SandboxUnavailable, describe_limits, parse_size

    if args.cleanup:
        removed = cleanup(args.scratch)
        print(f"removed what killed graders left: {removed['mounts']} mounts, {removed['cgroups']} cgroups, "
              f"{removed['folders']} scratch folders")
        return 0
    if args.out is None:
        fail("the following arguments are required: --out")
    if args.merge:
        try:
            rows = merge_grades(args.merge, args.out)
        except (OSError, ValueError, GraderBusy) as exc:
            fail(str(exc))
        print(f"merged {len(rows)} grades from {len(args.merge)} folders into {args.out}/grades.csv")
        return 0
    if not args.submissions:
        fail("grade needs SUBMISSION files or folders (or --merge DIR...)")
    try:
        timeout = validate_timeout(args.timeout)
        notebook_timeout = (None if args.notebook_timeout is None
                            else validate_timeout(args.notebook_timeout, "--notebook-timeout"))
        verify_budget = None if args.verify_budget is None else validate_timeout(args.verify_budget, "--verify-budget")
        jobs = _cores() if args.jobs is None else _whole(args.jobs, "--jobs")
        task = None if args.task is None else _whole(args.task, "--task")
        from .tasks import LAST_TASK

        if task is not None and not 1 <= task <= LAST_TASK:
            raise ValueError(f"--task must be a task number from 1 to {LAST_TASK}, got {args.task!r}")
        limits = Limits(memory=parse_size(args.memory))
        shard = parse_shard(args.shard) if args.shard else None
        roster = read_roster(args.roster) if args.roster else None
        late = times = None
        zone = course_zone(args.timezone)
        if args.deadline:
            late = LatePolicy(parse_time(args.deadline, zone=zone), _fraction(args.late_penalty, "--late-penalty"),
                              _fraction(args.late_cap, "--late-cap"))
        elif _fraction(args.late_penalty, "--late-penalty") or args.late_cap != "1":
            raise ValueError("--late-penalty and --late-cap need --deadline")
        if args.times:
            times = read_times(args.times, zone)
        elif late is not None:
            print("warning: --deadline without --times: the submission times are the files' modification times, "
                  "which an archive carries over from the student's machine; give the LMS's times with --times",
                  file=sys.stderr)
        download = system = None
        if args.lms:
            from .course.records.lms.download import RECORD, stage_download
            from .course.grading.locks import OutputLock

            if len(args.submissions) != 1:
                raise ValueError(f"--lms takes one download (its zip, or the folder it unpacks to), got "
                                 f"{len(args.submissions)}")
            if os.path.exists(args.out) and not os.path.isdir(args.out):
                raise ValueError(f"--out {args.out} is a file; it must be a folder")
            system = lms_named(args.lms)
            held.enter_context(OutputLock(args.out))  # the grading below takes it again, without a gap between
            download = stage_download(args.submissions[0], system, args.out)
            print(f"{system.title} download: {download.summary()}; every file in {args.out}/{RECORD}")
            paths = [download.folder]
        else:
            paths = args.submissions
        submissions = collect_submissions(paths, task, roster, args.allow_unknown, download, system)
    except GraderBusy as exc:
        fail(str(exc))
    except (ValueError, FileNotFoundError) as exc:
        fail(str(exc))
    if not submissions:  # a mistyped folder, or a download not unpacked: say so rather than grade nothing
        archives = sum(name.lower().endswith(".zip") for given in args.submissions
                       for _, _, files in os.walk(given, followlinks=False) for name in files)
        fail(f"no notebooks (*.ipynb) in {', '.join(map(str, args.submissions))}"
             + (f"; {archives} zip file{'s' if archives != 1 else ''} there: unpack the download first" if archives
                else ""))
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        fail(f"--out {args.out} is a file; it must be a folder")
    if shard:
        submissions = select_shard(submissions, *shard)
    if args.no_sandbox:
        print("warning: --no-sandbox: the submissions run as you, with your files and network; grade only code you "
              "trust", file=sys.stderr)
    else:
        print(f"sandboxed runs: {describe_limits(limits)}; {timeout:g} s per cell, {jobs} at a time")
    try:
        options = {k: v for k, v in (("notebook_timeout", notebook_timeout), ("verify_budget", verify_budget))
                   if v is not None}
        options.update(allow_real_rig=args.allow_real_rig, late=late, times=times, rig=args.rig,
                       rig_secret=args.rig_secret)
        grades = grade_submissions(submissions, args.out, timeout=timeout, jobs=jobs, progress=not args.no_progress,
                                   limits=limits, sandbox=not args.no_sandbox, resume=args.resume, shard=shard,
                                   scratch=args.scratch, **options)
    except (SandboxUnavailable, GraderBusy, ValueError) as exc:
        fail(str(exc))
    except GradingInterrupted as exc:
        how = "interrupted" if exc.signal == signal.SIGINT else f"terminated ({exc.signal.name})"
        print(f"\n{how}: {len(exc.done)} submissions graded (in {args.out}/grades.csv), {len(exc.missing)} not:",
              file=sys.stderr)
        for key in exc.missing[:20]:
            print(f"  not graded: {_shown(key)}", file=sys.stderr)
        if len(exc.missing) > 20:
            print(f"  ... and {len(exc.missing) - 20} more", file=sys.stderr)
        print("run the same command with --resume to grade the rest", file=sys.stderr)
        return 128 + exc.signal
    counts = {}
    for g in grades:
        counts[g.status] = counts.get(g.status, 0) + 1
    summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    print(f"graded {len(grades)} submission{'' if len(grades) == 1 else 's'} ({summary or 'none'}); "
          f"results in {args.out}/grades.csv")
    unnamed = sorted({f"{_shown(g.student)}/{_shown(os.path.basename(g.file))}" for g in grades
                      if g.submitted == "not in the times manifest"})
    if unnamed:
        print(f"warning: {len(unnamed)} submission{'s are' if len(unnamed) != 1 else ' is'} not in the times manifest "
              f"(not counted late until you resolve it): {', '.join(unnamed[:20])}" + (" ..." if len(unnamed) > 20 else ""),
              file=sys.stderr)
    failures = [g for g in grades if g.reason.startswith("the grader could not")]
    for g in failures:
        print(f"could not grade {_shown(g.file)}: {_shown(g.reason)}", file=sys.stderr)
    return 1 if failures else 0


def main(argv=None):
    """Entry point; returns the process exit code."""
    # nbformat's validation imports jsonschema, whose format checkers build a grammar for IRIs at import
    # (rfc3987_syntax, about a second) that no notebook's schema uses; jupyter-events needs the package in the
    # environment, this process does not, so it is kept out
    sys.modules.setdefault("rfc3987_syntax", None)
    parser = _parser()
    args = parser.parse_args(argv)
    command = parser._subparsers._group_actions[0].choices[args.command]

    def fail(message):
        command.exit(2, f"{command.prog}: error: {message}\n")

    if args.command == "workspace":
        from .course.authoring.release import update_workspace

        try:
            changes = update_workspace(args.folder)
        except OSError as exc:
            fail(str(exc))
        added = [c for c in changes if c.action == "added"]
        updated = [c for c in changes if c.action == "updated"]
        if added:
            print(f"added {len(added)} notebooks to {args.folder}/: {', '.join(c.name for c in added)}")
        for c in updated:
            print(f"{c.name} has a new version; your copy is unchanged, the new one is {c.path}")
        if not added and not updated:
            print(f"your workspace {args.folder}/ is up to date")
        return 0
    if args.command == "handin":
        from .course.authoring.release import hand_in

        try:
            zipped, names, notes = hand_in(args.folder, args.out)
        except OSError as exc:
            fail(str(exc))
        print(f"{zipped}: {len(names)} files ({', '.join(n.split('/', 1)[1] for n in names)})")
        for note in notes:
            print(f"  {note}")
        print(f"hand in {zipped} as your course asks (its LMS assignment, say)")
        return 0
    if args.command == "run":
        from .course.authoring.notebooks import find_notebooks, run_notebooks

        try:
            jobs = _cores() if args.jobs is None else _whole(args.jobs, "--jobs")
            notebooks = find_notebooks(args.notebooks) if args.notebooks else None
        except (ValueError, FileNotFoundError) as exc:
            fail(str(exc))
        import importlib.util

        if importlib.util.find_spec("papermill") is None:  # the instructor's tool: not in the student edition
            fail("flexlab run needs papermill, an instructor's tool: pip install 'flexlab[course]'")
        runs = run_notebooks(args.out, notebooks, progress=not args.no_progress, jobs=jobs)
        failed = [r for r in runs if not r.ok]
        print(f"{len(runs) - len(failed)} of {len(runs)} notebooks ran; outputs in {args.out}")
        for r in failed:
            print(f"FAILED {r.notebook.name}: {r.reason}")
        return 1 if failed else 0
    if args.command == "edition":
        from .course.authoring.edition import EditionError, build_edition

        try:
            folder = build_edition(args.out, make_zip=not args.no_zip)
        except (EditionError, OSError) as exc:
            fail(str(exc))
        print(f"student edition in {folder}/" + ("" if args.no_zip else f" and {folder}.zip")
              + ": hand it to the class (git, zip, or a JupyterHub through nbgitpuller; see the README)")
        return 0
    if args.command == "release":
        from .course.authoring.notebooks import find_notebooks
        from .course.authoring.release import release_notebooks

        try:
            notebooks = find_notebooks(args.notebooks) if args.notebooks else None
        except FileNotFoundError as exc:
            fail(str(exc))
        written = release_notebooks(args.out, notebooks)
        print(f"released {len(written)} notebooks into {args.out}")
        return 0
    if args.command == "grade":
        return _grade(args, fail)
    if args.command == "gradebook":
        from .course.records.gradebook import GradebookError, make_gradebook

        from .course.grading.locks import GraderBusy, OutputLock

        from .course.records.lms import read_roster

        if os.path.exists(args.out) and not os.path.isdir(args.out):
            fail(f"--out {args.out} is a file; it must be a folder")
        try:
            roster = read_roster(args.roster) if args.roster else None
            with OutputLock(args.out):
                book = make_gradebook(args.grades, args.written, args.out, roster, args.allow_unknown, args.export,
                                      args.export_columns, args.assignment, args.export_extension)
        except (GradebookError, GraderBusy, OSError, ValueError) as exc:
            fail(str(exc))
        print(book.summary())
        return 0
    if args.command == "refresh":
        from .course.authoring.notebooks import refresh_notebooks

        for path in refresh_notebooks(args.notebook or None):
            print(f"refreshed {path}")
        return 0
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
