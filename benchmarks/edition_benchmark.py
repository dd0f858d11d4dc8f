"""Benchmark: the student edition's set-up, as a student meets it.

    python benchmarks/edition_benchmark.py [--cold]

The edition is built, copied into an empty folder, and set up with ``make setup`` (a fresh ``.venv``, pip
with the machine's warm cache); then JupyterLab is started there and polled on loopback until its API
answers. Reported: the installed size and the number of packages, and the seconds from ``make setup`` to
a JupyterLab that answers. ``--cold`` repeats the set-up with an empty pip cache (every wheel downloaded),
reported beside it (no goal: it measures the network).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

ROOT = Path(__file__).resolve().parent.parent


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _size_mb(folder):
    total = 0
    for base, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(base, name)
            if not os.path.islink(path):
                total += os.path.getsize(path)
    return total / 2**20


def set_up_and_open(edition, folder, env=None):
    """(seconds to a JupyterLab that answers, installed MB, packages) for a fresh copy of ``edition``."""
    shutil.copytree(edition, folder)
    start = time.perf_counter()
    subprocess.run(["make", "setup"], cwd=folder, check=True, capture_output=True, env=env)
    port = _free_port()
    command = [str(folder / ".venv" / "bin" / "jupyter"), "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
               "--ServerApp.token=bench", "--ServerApp.open_browser=False"] + (["--allow-root"] if os.geteuid() == 0
                                                                                 else [])
    server = subprocess.Popen(command, cwd=folder / "work", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=env)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status?token=bench", timeout=2) as reply:
                    if reply.status == 200:
                        break
            except OSError:
                time.sleep(0.2)
        else:
            raise RuntimeError("JupyterLab did not answer within 300 s")
        seconds = time.perf_counter() - start
    finally:
        server.terminate()
        server.wait(timeout=30)
    listed = subprocess.run([str(folder / ".venv" / "bin" / "python"), "-m", "pip", "list", "--format=json"],
                            capture_output=True, text=True, check=True).stdout
    packages = len(json.loads(listed))
    return seconds, _size_mb(folder / ".venv"), packages


def main(cold=False):
    scratch = Path(tempfile.mkdtemp(prefix="flexlab-edition-bench-"))
    try:
        subprocess.run([sys.executable, "-m", "flexlab", "edition", "--out", str(scratch / "edition"), "--no-zip"],
                       check=True, capture_output=True)
        set_up_and_open(scratch / "edition", scratch / "prime")  # fills the pip cache, as a student's machine
        warm, size, packages = set_up_and_open(scratch / "edition", scratch / "warm")
        figures = {"edition_install_mb": size, "edition_packages": packages, "edition_warm_seconds": warm}
        if cold:
            env = {**os.environ, "PIP_CACHE_DIR": str(scratch / "empty-cache")}
            figures["edition_cold_seconds"] = set_up_and_open(scratch / "edition", scratch / "cold", env)[0]
        return figures
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def lines(f):
    cold = f" (cold, every wheel downloaded: {f['edition_cold_seconds']:.0f} s)" if "edition_cold_seconds" in f else ""
    return [f"  the edition's set-up: {f['edition_install_mb']:.0f} MB in {f['edition_packages']} packages; "
            f"make setup to a JupyterLab that answers: {f['edition_warm_seconds']:.0f} s with a warm pip cache{cold}"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true")
    figures = main(parser.parse_args().cold)
    sys.exit(1 if _common.report("edition", figures, lines(figures)) else 0)
