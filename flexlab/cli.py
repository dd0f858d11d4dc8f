"""The ``flexlab`` console command.

* ``flexlab run [--out DIR]``: execute every notebook headlessly into DIR (with HTML copies), print a summary;
* ``flexlab release [--out DIR]``: write the student version of every notebook;
* ``flexlab grade SUBMISSION... --out DIR [--timeout S] [--jobs N] [--shard K/N]``: grade executed
  submissions; ``flexlab grade --merge DIR... --out DIR`` joins the results of shards;
* ``flexlab refresh [NOTEBOOK ...]``: re-execute the committed notebooks in place (for maintainers).
"""

from __future__ import annotations

import argparse
import sys

from .workflow import find_notebooks, refresh_notebooks, release_notebooks, run_notebooks


def _parser():
    parser = argparse.ArgumentParser(prog="flexlab", description="The flexible-shaft course pack.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="execute every notebook headlessly into a folder, with HTML copies")
    run.add_argument("--out", default="build/run", help="output folder (default: build/run)")
    run.add_argument("--notebooks", default=None, help="folder of the task notebooks (default: the pack's)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    release = sub.add_parser("release", help="write the student version of every notebook")
    release.add_argument("--out", default="build/release", help="output folder (default: build/release)")
    release.add_argument("--notebooks", default=None, help="folder of the task notebooks (default: the pack's)")
    grade = sub.add_parser("grade", help="grade executed submissions; writes DIR/grades.csv and feedback pages")
    grade.add_argument("submissions", nargs="*", help="submitted notebooks (.ipynb)")
    grade.add_argument("--out", required=True, help="output folder")
    grade.add_argument("--timeout", type=float, default=300.0, help="seconds per cell (default 300)")
    grade.add_argument("--jobs", type=int, default=1, help="submissions graded at once (default 1)")
    grade.add_argument("--shard", default=None, help="grade only share K of N, e.g. 2/4 (deterministic)")
    grade.add_argument("--merge", nargs="+", default=None, metavar="DIR",
                       help="instead of grading: join the grades of these shard folders into --out")
    grade.add_argument("--no-progress", action="store_true", help="no progress bar")
    refresh = sub.add_parser("refresh", help="re-execute committed notebooks in place (maintainers)")
    refresh.add_argument("notebook", nargs="*", help="notebooks to refresh (default: all)")
    return parser


def main(argv=None):
    """Entry point; returns the process exit code."""
    args = _parser().parse_args(argv)
    if args.command == "run":
        notebooks = find_notebooks(args.notebooks) if args.notebooks else None
        runs = run_notebooks(args.out, notebooks, progress=not args.no_progress)
        failed = [r for r in runs if not r.ok]
        print(f"{len(runs) - len(failed)} of {len(runs)} notebooks ran; outputs in {args.out}")
        for r in failed:
            print(f"FAILED {r.notebook.name}: {r.reason}")
        return 1 if failed else 0
    if args.command == "release":
        notebooks = find_notebooks(args.notebooks) if args.notebooks else None
        written = release_notebooks(args.out, notebooks)
        print(f"released {len(written)} notebooks into {args.out}")
        return 0
    if args.command == "grade":
        from .grading import grade_submissions, merge_grades, parse_shard, select_shard

        if args.merge:
            rows = merge_grades(args.merge, args.out)
            print(f"merged {len(rows)} grades from {len(args.merge)} shards into {args.out}/grades.csv")
            return 0
        if not args.submissions:
            _parser().error("grade needs SUBMISSION files (or --merge DIR...)")
        if args.jobs < 1:
            _parser().error(f"--jobs must be at least 1, got {args.jobs}")
        submissions = args.submissions
        if args.shard:
            try:
                k, n = parse_shard(args.shard)
            except ValueError as exc:
                _parser().error(str(exc))
            submissions = select_shard(submissions, k, n)
        grades = grade_submissions(submissions, args.out, timeout=args.timeout, jobs=args.jobs,
                                   progress=not args.no_progress)
        counts = {}
        for g in grades:
            counts[g.status] = counts.get(g.status, 0) + 1
        summary = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        print(f"graded {len(grades)} submissions ({summary or 'none'}); results in {args.out}/grades.csv")
        return 0
    if args.command == "refresh":
        for path in refresh_notebooks(args.notebook or None):
            print(f"refreshed {path}")
        return 0
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
