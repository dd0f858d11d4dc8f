"""The ``flexlab`` console command.

``flexlab run [--out DIR]`` executes every notebook headlessly into DIR (with
HTML copies) and prints a summary; ``flexlab refresh [NOTEBOOK ...]``
re-executes the committed notebooks in place (for maintainers).
"""

from __future__ import annotations

import argparse
import sys

from .workflow import find_notebooks, refresh_notebooks, run_notebooks


def _parser():
    parser = argparse.ArgumentParser(prog="flexlab", description="The flexible-shaft course pack.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="execute every notebook headlessly into a folder, with HTML copies")
    run.add_argument("--out", default="build/run", help="output folder (default: build/run)")
    run.add_argument("--notebooks", default=None, help="folder of the task notebooks (default: the pack's)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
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
    if args.command == "refresh":
        for path in refresh_notebooks(args.notebook or None):
            print(f"refreshed {path}")
        return 0
    return 2  # pragma: no cover - argparse rejects unknown commands


if __name__ == "__main__":
    sys.exit(main())
