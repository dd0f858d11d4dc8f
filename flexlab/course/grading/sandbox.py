"""A sandbox per student: the zygote that forks the kernels running their notebooks, inside bubblewrap.

What the sandbox gives the kernels:

* a read-only view of the system (``/usr``, a few files of ``/etc``), of the Python
  installation and environment, and of the ``flexlab`` package (its code and the rig's
  constants); nothing else of the repository (no ``notebooks/``), of the grader's files,
  of the other students' submissions or of the output folder;
* a private writable folder per run (:class:`RunFolder`) that holds only the copy being graded, in the
  student's folder (which, where the grader runs as root, is a size-limited tmpfs of its own), a private
  ``/tmp``; a run's folder is removed before the student's next notebook runs;
* its own PID namespace: no other student's process is visible or can be signalled, and everything a kernel
  starts is killed when it ends (:mod:`flexlab.course.grading.zygote`); its own network namespace: no network
  at all (the grader talks to the kernel over Unix-domain sockets in the run's folder, jupyter_client's
  ``ipc`` transport); its own IPC and UTS namespaces; a cleaned environment;
* limits: memory (``RLIMIT_AS`` for a clean ``MemoryError`` on one large allocation, and a
  memory cgroup where one can be made, which also covers forked children), processes
  (a pids cgroup, and ``RLIMIT_NPROC`` under a uid of its own), file size, open files and
  CPU time; no core file (``RLIMIT_CORE`` 0, hard: a kernel cannot raise it, so no crash writes a run's
  memory anywhere or hands it to a ``core_pattern`` helper);
* a seccomp filter (:mod:`flexlab.course.grading.seccomp`): no new namespaces, mounts, ``ptrace``, keyring, BPF,
  ``perf_event_open``, ``userfaultfd``, modules or clock; without root, bubblewrap's ``--disable-userns`` too;
* as root, bubblewrap drops every capability but the zygote's (to change uid and to signal), and each kernel
  runs under an unprivileged uid of its own (from a range its grader holds alone, 60000 and up) with none, so
  that it cannot remount the read-only views, nor signal, trace or read the zygote.

What it does not protect against: a flaw in the Linux kernel or in bubblewrap itself, and
the use of CPU and memory within the limits (a submission can still be slow). The
submission's kernel can do anything to its own scratch folder, so the grader reads the
answers from there defensively (size-capped, regular files only).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from . import seccomp

__all__ = ["Limits", "SandboxUnavailable", "sandbox_problem", "Sandbox", "RunFolder", "zygote_argv", "remove_stale_runs", "GiB",
           "MiB"]

MiB = 2**20
GiB = 2**30


class SandboxUnavailable(RuntimeError):
    """No sandbox can be made on this machine; the message says how to get one."""


@dataclass(frozen=True)
class Limits:
    """Resource limits of one sandboxed kernel.

    Attributes
    ----------
    memory : int
        Bytes the notebook may use (default 2 GiB).
    processes : int
        Processes and threads (default 256).
    file_size : int
        Largest file it may write, bytes (default 256 MiB).
    disk : int
        Size of its scratch folder and of its /tmp, bytes (default 512 MiB each).
    cpu_seconds : int
        CPU time of the kernel over the whole run, s.
    open_files : int
    """

    memory: int = 2 * GiB
    processes: int = 256
    file_size: int = 256 * MiB
    disk: int = 512 * MiB
    cpu_seconds: int = 3600
    open_files: int = 1024


def _which(name):
    return shutil.which(name)


def sandbox_problem():
    """None if a sandbox can be made here, else what is missing and how to get it."""
    if not sys.platform.startswith("linux"):
        return (f"the grading sandbox needs Linux (bubblewrap); this is {sys.platform}. Grade on a Linux machine, "
                "or pass --no-sandbox if you trust every submission")
    missing = [tool for tool in ("bwrap", "prlimit") if _which(tool) is None]
    if os.geteuid() == 0 and _which("setpriv") is None:
        missing.append("setpriv")
    if missing:
        return (f"the grading sandbox needs {', '.join(missing)}: install bubblewrap and util-linux "
                "(Debian/Ubuntu: apt-get install bubblewrap util-linux), or pass --no-sandbox if you trust every "
                "submission")
    return None


def _ancestors(path):
    out, folder = [], os.path.dirname(path)
    while folder not in ("/", ""):
        out.append(folder)
        folder = os.path.dirname(folder)
    return out


def _package_paths():
    """What the kernel must read: the Python installation, the environment, flexlab and its data."""
    import flexlab

    package = Path(flexlab.__file__).resolve().parent
    paths = {os.path.realpath(sys.base_prefix), os.path.realpath(sys.prefix), str(package)}
    constants = package.parent / "data" / "lab_params.toml"
    if constants.exists():
        paths.add(str(constants))
    # nested paths: bind the outermost only
    ordered = sorted(paths, key=len)
    return [p for i, p in enumerate(ordered) if not any(p.startswith(q + os.sep) for q in ordered[:i])]


def _system_binds():
    args = []
    for name in ("lib", "lib64", "bin", "sbin"):
        path = f"/{name}"
        if os.path.islink(path):
            args += ["--symlink", os.readlink(path), path]
        elif os.path.isdir(path):
            args += ["--ro-bind", path, path]
    args += ["--perms", "0755", "--dir", "/etc"]
    for path in ("/etc/ld.so.cache", "/etc/fonts", "/etc/localtime"):
        if os.path.exists(path):
            args += ["--ro-bind", path, path]
    return ["--ro-bind", "/usr", "/usr"] + args


#: The grader's variables that choose its BLAS kernels and numpy's CPU paths, which a kernel is given as they are:
#: the grader's own process measures the student's sweeps and recordings again, and another kernel (the host's
#: OPENBLAS_CORETYPE dropped, say) moves their last digits, which can flip an encoder count and make a genuine
#: measurement differ from its replay. (The thread counts are set below, one per kernel.)
NUMERIC_VARIABLES = ("OPENBLAS_", "GOTO_", "MKL_", "NPY_")


def _environment(scratch):
    python_bin = os.path.join(os.path.realpath(sys.prefix), "bin")  # the view holds the real path only
    return {
        **{key: value for key, value in os.environ.items() if key.startswith(NUMERIC_VARIABLES)},
        "HOME": scratch, "PATH": f"{python_bin}:/usr/bin:/bin", "LANG": "C.UTF-8", "TMPDIR": "/tmp",
        "MPLCONFIGDIR": f"{scratch}/.config/matplotlib", "IPYTHONDIR": f"{scratch}/.ipython",
        "JUPYTER_RUNTIME_DIR": f"{scratch}/.jupyter", "MPLBACKEND": "module://matplotlib_inline.backend_inline",
        "PYTHONNOUSERSITE": "1", "PYTHONDONTWRITEBYTECODE": "1",
        # one BLAS thread per kernel (the grader runs several), and fewer malloc arenas: both keep the
        # address space, which RLIMIT_AS counts, close to the memory really used
        "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MALLOC_ARENA_MAX": "2",
    }


def zygote_argv(scratch, limits, config, uid=None, cgroup_wrapper=(), environment=None):
    """The command that starts a student's zygote (:mod:`flexlab.course.grading.zygote`) sandboxed in ``scratch``.

    Parameters
    ----------
    scratch : str
        The student's folder (absolute, real path): bound at the same path; its runs' folders lie in it.
    limits : Limits
    config : str
        The zygote's configuration (JSON).
    uid : int, optional
        As root: the unprivileged uid its kernels run under (the zygote keeps uid 0 and the capabilities to
        change uid and to signal, nothing else).
    cgroup_wrapper : sequence of str
        A prefix that moves the process into its cgroups before the rest is executed.
    environment : dict, optional
        Variables of this student's own, besides the sandbox's (the rig variant the kernels measure).
    """
    binds = _package_paths()
    args = ["bwrap"] + _system_binds()
    # the private /tmp first: the environment or the scratch folder may lie below /tmp (a clone in /tmp), and a
    # tmpfs mounted after them would hide them
    args += ["--proc", "/proc", "--dev", "/dev",
             "--perms", "1777", "--size", str(64 * MiB), "--tmpfs", "/dev/shm",
             "--perms", "1777", "--size", str(limits.disk), "--tmpfs", "/tmp"]
    # bubblewrap creates missing parents of its mount points with mode 0700: create them 0755 first
    for folder in sorted({d for p in binds + [scratch] for d in _ancestors(p)} - {"/usr", "/tmp"}, key=len):
        args += ["--perms", "0755", "--dir", folder]
    for path in binds:
        args += ["--ro-bind", path, path]
    # the sandbox's own root (a tmpfs holding the mount points) read-only once they are made: without root the kernels
    # own it (root of their user namespace), and what they wrote there would outlast their run in the student's sandbox
    args += ["--bind", scratch, scratch, "--remount-ro", "/", "--chdir", scratch,
             "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try",
             "--die-with-parent", "--new-session", "--clearenv"]
    for key, value in {**_environment(scratch), **(environment or {})}.items():
        args += ["--setenv", key, value]
    if os.geteuid() == 0:
        # root inside could remount the read-only views: every capability dropped but those the zygote needs to
        # make each kernel an unprivileged uid (which then drops them too) and to kill what a kernel left
        args += ["--cap-drop", "ALL"] + [part for cap in _ZYGOTE_CAPABILITIES for part in ("--cap-add", cap)]
    else:
        args += ["--unshare-user"] + (["--disable-userns"] if _bwrap_knows("--disable-userns") else [])
    loader = []
    program = seccomp.filter_file()
    if program is not None:  # bubblewrap reads the filter from a descriptor, which the shell opens for it
        args += ["--seccomp", "9"]
        loader = ["sh", "-c", 'f=$1; shift; exec "$@" 9<"$f"', "flexlab-seccomp", str(program)]
    # RLIMIT_AS counts address space, not memory: the interpreter and its libraries reserve about half a GiB.
    # No core file, soft or hard: a kernel cannot raise it, so no crash writes the memory of a run anywhere (or
    # hands it to a core_pattern helper running as root). RLIMIT_NPROC counts a uid's processes: the zygote sets
    # it in each kernel, under the kernels' uid (the zygote's uid 0 has the host's processes)
    rlimits = ["prlimit", f"--as={limits.memory + GiB // 2}", f"--fsize={limits.file_size}",
               f"--nofile={limits.open_files}", f"--cpu={limits.cpu_seconds}:{limits.cpu_seconds + 5}", "--core=0:0"]
    python = os.path.join(os.path.realpath(sys.prefix), "bin", "python")
    return (_die_with_grader() + list(cgroup_wrapper) + rlimits + ["--"] + loader + args
            + [python, "-P", _script("zygote.py"), config])


#: What the zygote keeps as root in the sandbox: to make each kernel another uid, and to kill a kernel's leftovers.
_ZYGOTE_CAPABILITIES = ("CAP_SETUID", "CAP_SETGID", "CAP_SETPCAP", "CAP_KILL")


def _script(name):
    """A script of this folder (the zygote, the launcher), run by path: ``-m`` would import the package first."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), name)


@lru_cache(maxsize=None)
def _bwrap_knows(option):
    """True if this machine's bubblewrap has ``option`` (``--disable-userns`` came with 0.8)."""
    try:
        done = subprocess.run(["bwrap", "--help"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return option in done.stdout + done.stderr


def _die_with_grader():
    """A prefix that kills the kernel's whole chain if the grader itself dies (SIGKILL, a crash)."""
    return ["setpriv", "--pdeathsig", "KILL", "--"] if _which("setpriv") else []


class _Cgroups:
    """Memory and pids cgroups of one run, under the grader's own (cgroup v1 or v2), where they can be made."""

    def __init__(self, name, limits):
        self.dirs = {}
        self.v2 = False
        try:
            own = {}
            for line in Path("/proc/self/cgroup").read_text().splitlines():
                _, controllers, path = line.split(":", 2)
                for controller in controllers.split(",") if controllers else ["unified"]:
                    own[controller] = path
        except OSError:
            return
        wanted = {"memory": {"memory.limit_in_bytes": limits.memory, "memory.memsw.limit_in_bytes": limits.memory},
                  "pids": {"pids.max": limits.processes}}
        for controller, files in wanted.items():
            root = Path("/sys/fs/cgroup") / controller
            if controller not in own or not (root / "cgroup.procs").exists():
                continue
            folder = root / own[controller].lstrip("/") / name
            try:
                folder.mkdir(exist_ok=True)
                for file_name, value in files.items():
                    try:
                        (folder / file_name).write_text(str(value))
                    except OSError:
                        if file_name != "memory.memsw.limit_in_bytes":  # needs swap accounting: optional
                            raise
                self.dirs[controller] = folder
            except OSError:
                try:
                    folder.rmdir()
                except OSError:
                    pass
        if not self.dirs and "unified" in own and own["unified"] != "/":
            folder = Path("/sys/fs/cgroup") / own["unified"].lstrip("/") / name
            try:
                folder.mkdir(exist_ok=True)
                (folder / "memory.max").write_text(str(limits.memory))
                (folder / "pids.max").write_text(str(limits.processes))
                self.dirs["unified"] = folder
                self.v2 = True
            except OSError:
                try:
                    folder.rmdir()
                except OSError:
                    pass

    def wrapper(self):
        if not self.dirs:
            return []
        procs = " ".join(str(d / "cgroup.procs") for d in self.dirs.values())
        return ["sh", "-c", f'for f in {procs}; do echo $$ > "$f" || exit 97; done; exec "$@"', "flexlab-cgroup"]

    def oom_kills(self):
        folder = self.dirs.get("memory") or self.dirs.get("unified")
        if folder is None:
            return 0
        name = "memory.events" if self.v2 else "memory.oom_control"
        try:
            fields = dict(line.split() for line in (folder / name).read_text().splitlines() if line.strip())
            return int(fields.get("oom_kill", 0))
        except (OSError, ValueError):
            return 0

    def limit_hits(self):
        """How often the run's memory reached its limit (v1 ``memory.failcnt``, v2 ``memory.events`` max)."""
        folder = self.dirs.get("memory") or self.dirs.get("unified")
        if folder is None:
            return 0
        try:
            if not self.v2:
                return int((folder / "memory.failcnt").read_text())
            fields = dict(line.split() for line in (folder / "memory.events").read_text().splitlines() if line.strip())
            return int(fields.get("max", 0))
        except (OSError, ValueError):
            return 0

    def remove(self):
        """Remove the cgroups; return those still busy (their last processes are still exiting)."""
        return [folder for folder in self.dirs.values() if not _remove_cgroup(folder)]


def _remove_cgroup(folder, deadline=0.0):
    """Remove an empty cgroup, trying until time.monotonic() reaches ``deadline``; whether it is gone."""
    import time

    while True:
        try:
            folder.rmdir()  # only once every process in it is gone
            return True
        except FileNotFoundError:
            return True
        except OSError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)


#: cgroups of finished runs whose last processes were still exiting: removed later, not waited for
_LEFT_OVER = []


def remove_left_over_cgroups(wait=5.0):
    """Remove the cgroups that runs left behind (at the end of a batch); give them ``wait`` seconds."""
    import time

    deadline = time.monotonic() + wait
    while _LEFT_OVER:
        _remove_cgroup(_LEFT_OVER.pop(), deadline)


_RUN_FOLDER = re.compile(r"/flexlab-grade-(\d+)-[^/]*(/[^/]+)?$")
_CGROUP = re.compile(r"^flexlab-(\d+)-")


def _mount_points():
    """The mount points of this mount namespace (``/proc/self/mountinfo``, octal escapes undone)."""
    points = []
    try:
        lines = Path("/proc/self/mountinfo").read_text().splitlines()
    except OSError:
        return points
    for line in lines:
        fields = line.split()
        if len(fields) > 4:
            points.append(re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), fields[4]))
    return points


def _cgroup_folders(root=Path("/sys/fs/cgroup"), depth=6):
    """Folders named ``flexlab-<pid>-...`` in the cgroup hierarchies, down to ``depth`` levels."""
    found, level = [], [root]
    for _ in range(depth):
        below = []
        for folder in level:
            try:
                entries = list(os.scandir(folder))
            except OSError:
                continue
            for entry in entries:
                if entry.is_dir(follow_symlinks=False):
                    (found if _CGROUP.match(entry.name) else below).append(Path(entry.path))
        level = below
    return found


def _empty_cgroup(folder):
    """Kill what is left in a cgroup (its grader is dead), then remove it."""
    import signal

    if (folder / "cgroup.kill").exists():
        try:
            (folder / "cgroup.kill").write_text("1")
        except OSError:
            pass
    try:
        pids = [int(p) for p in (folder / "cgroup.procs").read_text().split()]
    except (OSError, ValueError):
        pids = []
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    import time

    return _remove_cgroup(folder, time.monotonic() + (2.0 if pids else 0.0))


def remove_stale_runs(scratch_parent=None):
    """Remove what graders that were killed (``kill -9``, a crash) left: mounts, cgroups, scratch folders.

    A grader is known to be alive by the lock it holds (:func:`flexlab.course.grading.locks.grader_alive`);
    nothing of a live grader is touched.

    Parameters
    ----------
    scratch_parent : str or Path, optional
        Where the scratch folders were made (default: the system's temporary folder).

    Returns
    -------
    dict
        How many ``mounts``, ``cgroups`` and ``folders`` were removed.
    """
    import subprocess
    import tempfile

    from .locks import grader_alive

    removed = {"mounts": 0, "cgroups": 0, "folders": 0}
    alive = {}

    def dead(pid):
        if pid not in alive:
            alive[pid] = grader_alive(pid)
        return not alive[pid]

    roots = set()  # scratch roots named by a dead grader's mounts, wherever they were made
    for point in sorted(_mount_points(), key=len, reverse=True):  # the innermost first
        match = _RUN_FOLDER.search(point)
        if match and dead(int(match.group(1))):
            if subprocess.run(["umount", "-l", point], capture_output=True).returncode == 0:
                removed["mounts"] += 1
            roots.add(Path(point).parent if match.group(2) else Path(point))
    for folder in _cgroup_folders():
        if dead(int(_CGROUP.match(folder.name).group(1))) and _empty_cgroup(folder):
            removed["cgroups"] += 1
    parent = Path(scratch_parent or tempfile.gettempdir())
    for folder in sorted(roots | set(parent.glob("flexlab-grade-*-*"))):
        match = _RUN_FOLDER.search("/" + folder.name)
        if match and folder.is_dir() and not folder.is_symlink() and dead(int(match.group(1))):
            shutil.rmtree(folder, ignore_errors=True)
            removed["folders"] += 1
    return removed


@dataclass(eq=False)  # kept in sets: one per student, equal only to itself
class Sandbox:
    """One student's sandbox: its folder, cgroups and zygote, in which each of their notebooks gets a kernel.

    The zygote (:mod:`flexlab.course.grading.zygote`) is started once and forks a kernel per notebook, each in a
    :class:`RunFolder` of its own in the student's folder, one after the other. The folder itself is the
    grader's (a kernel cannot create anything beside its own run folder).

    Parameters
    ----------
    scratch : Path
        A fresh, empty folder (short path: the sockets' names must stay below 108 bytes).
    limits : Limits
    slot : int
        Distinguishes concurrent sandboxes (their kernels' uids and cgroups).
    enabled : bool
        False: the zygote and its kernels run unsandboxed (``--no-sandbox``), with the same folder layout.
    uid_base : int
        As root, the kernels run as ``uid_base + slot``: a grader takes a range of its own
        (:class:`flexlab.course.grading.locks.UidRange`), so that graders side by side never share a uid
        (``RLIMIT_NPROC`` counts per uid).
    run_environment : dict
        Variables of this student's own (the rig variant their kernels measure); a variable set to None is removed.
    """

    scratch: Path
    limits: Limits = field(default_factory=Limits)
    slot: int = 0
    enabled: bool = True
    uid_base: int = 60000
    run_environment: dict = field(default_factory=dict)

    def __post_init__(self):
        self.scratch = Path(os.path.realpath(self.scratch))
        self.uid = self.uid_base + self.slot if os.geteuid() == 0 else os.geteuid()
        self._mounted = False
        self._cgroups = None
        self._zygote = None  # its process (asyncio)
        self._listener = None
        self._runs = 0

    @property
    def zygote_socket(self):
        """Where the zygote listens: beside the student's folder, outside the sandbox."""
        return f"{self.scratch}z"

    def prepare(self):
        """Make the folder (a tmpfs of its own where possible), its cgroups and the zygote's config folders."""
        self.scratch.mkdir(parents=True, exist_ok=True)
        if self.enabled and os.geteuid() == 0:
            import subprocess

            done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={self.limits.disk},mode=0755", "tmpfs",
                                   str(self.scratch)], capture_output=True)
            self._mounted = done.returncode == 0
        _config_folders(self.scratch)
        if self.enabled:
            self._cgroups = _Cgroups(f"flexlab-{os.getpid()}-{self.slot}-{self.scratch.name}", self.limits)
        os.chmod(self.scratch, 0o755)
        return self

    async def start(self, timeout=120.0):
        """Start the zygote and wait until its imports are done.

        Raises
        ------
        RuntimeError
            If it does not start, with what it said.
        """
        import asyncio
        import fcntl
        import json
        import socket

        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.zygote_socket)
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        with listener:  # handed over above descriptor 9, which the seccomp filter's loader takes
            self._listener = socket.socket(fileno=fcntl.fcntl(listener.fileno(), fcntl.F_DUPFD_CLOEXEC, 10))
        self._listener.bind(self.zygote_socket)
        self._listener.listen(8)
        config = json.dumps({"listener": self._listener.fileno(),
                             "kernel_uid": self.uid if self.enabled and os.geteuid() == 0 else None,
                             # a uid's processes: without root the kernels' uid is the grader's own
                             "processes": self.limits.processes if self.enabled and os.geteuid() == 0 else None,
                             "own_pid_namespace": self.enabled})
        if self.enabled:
            wrapper = self._cgroups.wrapper() if self._cgroups else []
            own = {k: v for k, v in self.run_environment.items() if v is not None}
            argv, environment = zygote_argv(str(self.scratch), self.limits, config, self.uid, wrapper, own), None
        else:
            argv = _die_with_grader() + [sys.executable, "-P", _script("zygote.py"), config]
            environment = self.environment()
        # its standard error to a file beside the folder (a pipe nobody drains could fill and stop it)
        with open(f"{self.scratch}z.log", "wb") as log:
            self._zygote = await asyncio.create_subprocess_exec(
                *argv, stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, stderr=log,
                pass_fds=(self._listener.fileno(),), env=environment, cwd=str(self.scratch))
        try:
            line = await asyncio.wait_for(self._zygote.stdout.readline(), timeout)
        except asyncio.TimeoutError:
            line = b""
        if line.strip() != b"ready":
            with contextlib.suppress(ProcessLookupError, OSError):
                self._zygote.kill()
            await self._zygote.wait()  # then all it wrote is in its log
            with open(f"{self.scratch}z.log", "rb") as log:
                said = log.read()[-4000:].decode("utf-8", "replace").strip().splitlines()
            await self.stop()
            raise RuntimeError("the sandbox's zygote did not start" + (f": {said[-1]}" if said else ""))
        return self

    @property
    def alive(self):
        """Whether the zygote runs (a kernel without root's separate uid could have killed it)."""
        return self._zygote is not None and self._zygote.returncode is None

    def run_folder(self):
        """A fresh folder for one notebook's kernel, given to the kernels' uid."""
        self._runs += 1
        return RunFolder(self, self.scratch / f"k{self._runs}").prepare()

    def environment(self):
        """Environment of an unsandboxed zygote (the sandbox sets its own)."""
        env = {k: v for k, v in os.environ.items() if not k.startswith("JPY_")}
        env.update({k: v for k, v in _environment(str(self.scratch)).items() if k not in ("PATH", "HOME")})
        for key, value in self.run_environment.items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        return env

    def oom_kills(self):
        return self._cgroups.oom_kills() if self._cgroups else 0

    def memory_limit_hits(self):
        """How often a kernel reached its memory limit: one stalled there (reclaiming) is not merely slow."""
        return self._cgroups.limit_hits() if self._cgroups else 0

    async def stop(self):
        """Stop the zygote and everything in the sandbox."""
        import asyncio

        zygote, self._zygote = self._zygote, None
        try:
            if zygote is not None:
                with contextlib.suppress(ProcessLookupError, OSError):
                    zygote.kill()  # the sandbox's first process dies with it, and every process in it
                try:
                    await _reaped(zygote)
                except asyncio.CancelledError:  # cancelled again while it stops: finish (a moment), then go on
                    await _reaped(zygote)  # else its pipes outlive the event loop and fail on the closed loop
                    raise
        finally:
            self._close_listener()

    def _close_listener(self):
        if self._listener is not None:
            self._listener.close()
            self._listener = None
        for path in (self.zygote_socket, f"{self.scratch}z.log"):
            with contextlib.suppress(OSError):
                os.unlink(path)

    def cleanup(self):
        """Remove the cgroups (those still emptying later: :func:`remove_left_over_cgroups`) and the folder."""
        if self._zygote is not None and self._zygote.returncode is None:
            with contextlib.suppress(ProcessLookupError, OSError):
                self._zygote.kill()
        self._close_listener()
        if self._cgroups:
            _LEFT_OVER.extend(self._cgroups.remove())
            self._cgroups = None
        if self._mounted:
            import subprocess

            subprocess.run(["umount", "-l", str(self.scratch)], capture_output=True)
            self._mounted = False
        shutil.rmtree(self.scratch, ignore_errors=True)


async def _reaped(process):
    """Wait until an asyncio subprocess has exited and its pipes are closed (at most 10 s)."""
    import asyncio

    with contextlib.suppress(ProcessLookupError, OSError, asyncio.TimeoutError):
        await asyncio.wait_for(process.communicate(), 10.0)


def _config_folders(folder):
    for sub in (".config/matplotlib", ".ipython", ".jupyter"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    cache = Path(os.path.expanduser("~/.cache/matplotlib"))
    for font_list in cache.glob("fontlist-*.json") if cache.is_dir() else []:
        shutil.copy(font_list, folder / ".config/matplotlib" / font_list.name)  # no font scan per run


@dataclass(eq=False)
class RunFolder:
    """One notebook's run in a student's :class:`Sandbox`: its folder, and the kernel command that forks it there.

    The kernel's answers, its connection file and its sockets are here; the grader's own sockets for the run
    (:attr:`outside`) lie beside the student's folder, outside the sandbox.
    """

    sandbox: Sandbox
    scratch: Path

    @property
    def limits(self):
        return self.sandbox.limits

    @property
    def enabled(self):
        return self.sandbox.enabled

    @property
    def outside(self):
        """A path prefix of this run's own, outside the sandbox (for the grader's sockets)."""
        return f"{self.sandbox.scratch}-{self.scratch.name}"

    def prepare(self):
        self.scratch.mkdir()  # a fresh one: never a path a kernel made
        _config_folders(self.scratch)
        self.give_to_kernel()
        return self

    def give_to_kernel(self, *paths):
        """Let the kernels' uid own the run's folder (and ``paths`` in it)."""
        if not (self.sandbox.enabled and os.geteuid() == 0):
            return
        targets = list(paths) or [Path(root) / name for root, dirs, files in os.walk(self.scratch)
                                  for name in dirs + files] + [self.scratch]
        for path in targets:
            os.chown(path, self.sandbox.uid, self.sandbox.uid, follow_symlinks=False)

    def argv(self):
        """The kernel command (with ``{connection_file}``): the launcher, which has the zygote fork the kernel."""
        import json

        scratch = str(self.scratch)
        env = {key: value for key, value in _environment(scratch).items()
               if key in ("HOME", "MPLCONFIGDIR", "IPYTHONDIR", "JUPYTER_RUNTIME_DIR")}
        request = json.dumps({"cwd": scratch, "env": env})
        return [sys.executable, "-P", "-S", _script("launcher.py"), self.sandbox.zygote_socket, request,
                "-f", "{connection_file}"]

    def oom_kills(self):
        return self.sandbox.oom_kills()

    def memory_limit_hits(self):
        return self.sandbox.memory_limit_hits()

    def read_file(self, name, limit):
        """Bytes of a regular file in the run's folder, at most ``limit``; None if absent.

        Raises
        ------
        ValueError
            If it is a link, not a regular file, or larger than ``limit``
            (:class:`~flexlab.course.files.FileRefused`).
        """
        from ..files import read_regular

        return read_regular(self.scratch / name, limit, name)

    def cleanup(self):
        """Remove the run's folder."""
        shutil.rmtree(self.scratch, ignore_errors=True)


def describe_limits(limits):
    """One line for the instructor: what each run may use."""
    return (f"memory {limits.memory / GiB:g} GiB, {limits.processes} processes, files up to "
            f"{limits.file_size / MiB:g} MiB, {limits.disk / MiB:g} MiB of scratch space, "
            f"{limits.cpu_seconds} s of CPU time, no core files, {seccomp.describe()}")


def parse_size(text, name="--memory"):
    """``"2G"``, ``"512M"``, ``"1.5GiB"`` -> bytes.

    Raises
    ------
    ValueError
        Naming the option and what is allowed.
    """
    import re

    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([KMGT]?)(i?B)?\s*", str(text), re.IGNORECASE)
    if not match:
        raise ValueError(f"{name} must be a size such as 2G or 512M, got {text!r}")
    value = float(match.group(1)) * {"": 1, "K": 2**10, "M": MiB, "G": GiB, "T": 2**40}[match.group(2).upper()]
    if not math.isfinite(value) or value < 64 * MiB:
        raise ValueError(f"{name} must be at least 64M, got {text!r}")
    return int(value)
