"""Graders side by side on one machine: one per output folder, a range of sandbox uids each, and who is alive.

* :class:`OutputLock`: a grader, a merge, or ``flexlab gradebook`` holds its ``--out`` folder alone; a second
  one is refused at once, naming the first one's PID (two writers would interleave the journal and
  delete each other's feedback pages).
* :class:`UidRange`: as root, every sandboxed kernel runs under a uid of its own, and ``RLIMIT_NPROC``
  counts processes per uid; a grader therefore claims a range of :data:`UIDS_PER_GRADER` uids that no
  other grader on the machine uses while it runs (the shards of a class graded at once).
* :func:`grader_alive`: every grader holds a lock named after its PID for as long as it lives, so that a
  later run (or ``flexlab grade --cleanup``) can tell the mounts, cgroups and scratch folders of a
  grader that was killed (``kill -9``) from those of one still at work, PID reuse or not.

The locks are ``flock`` locks, which the kernel releases when their holder dies, however it dies.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

__all__ = ["GraderBusy", "OutputLock", "UidRange", "UIDS_PER_GRADER", "FIRST_UID", "state_dir", "hold_alive_lock",
           "grader_alive"]

#: The first uid of the sandboxes' ranges.
FIRST_UID = 60000
#: The uids one grader may use (two slots per job: so at most half as many jobs).
UIDS_PER_GRADER = 64
#: The ranges there are (graders at once on one machine).
RANGES = 64


class GraderBusy(RuntimeError):
    """Another grader holds the folder (or every uid range); the message names it."""


def state_dir():
    """Where the graders of this machine keep their locks (created, owned by this user, mode 0700).

    One fixed place per user, whatever ``TMPDIR`` says: root's graders use ``/run/flexlab``, everyone
    else ``/tmp/flexlab-<uid>``.

    Raises
    ------
    GraderBusy
        If that folder exists but belongs to someone else or others may write to it.
    """
    import stat

    base = Path("/run/flexlab") if os.geteuid() == 0 and os.access("/run", os.W_OK) else (
        Path("/tmp") / f"flexlab-{os.geteuid()}")
    base.mkdir(mode=0o700, parents=True, exist_ok=True)
    info = os.lstat(base)
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.geteuid() or info.st_mode & 0o022:
        raise GraderBusy(f"{base} is not a private folder of this user (a link, another owner, or writable by "
                         "others): remove it, then grade again")
    return base


def _try_lock(path):
    """An open, exclusively locked file descriptor for ``path``, or None if another process holds it."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0) | os.O_NOFOLLOW, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def _write_pid(fd):
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)


def _holder(path):
    try:
        return Path(path).read_text(encoding="utf-8").strip() or "unknown"
    except OSError:
        return "unknown"


class OutputLock:
    """Hold ``folder`` alone for the life of a grading run (a context manager).

    Raises
    ------
    GraderBusy
        When another process holds it: "another grader (PID N) is writing into FOLDER".
    """

    NAME = ".flexlab-lock"
    #: The folders this process holds, and how many times: a holder may take its own folder again (the grader
    #: unpacks an LMS download into its --out folder, then grades there, without a gap another grader could use).
    _held = {}

    def __init__(self, folder):
        self.path = Path(folder) / self.NAME
        self.fd = None

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        key = os.path.realpath(self.path)
        if key in OutputLock._held:
            fd, count = OutputLock._held[key]
            OutputLock._held[key] = (fd, count + 1)
            return self
        fd = _try_lock(self.path)
        if fd is None:
            raise GraderBusy(f"another grader (PID {_holder(self.path)}) is writing into {self.path.parent}: wait "
                             "for it to finish, or choose another --out")
        _write_pid(fd)
        OutputLock._held[key] = (fd, 1)
        self.fd = key
        return self

    def __exit__(self, *exc):
        key = os.path.realpath(self.path)
        fd, count = OutputLock._held.get(key, (None, 0))
        if count > 1:
            OutputLock._held[key] = (fd, count - 1)
        elif fd is not None:
            del OutputLock._held[key]
            os.close(fd)  # the file stays: removing it would let a third process lock another inode
        self.fd = None


class UidRange:
    """Claim a range of :data:`UIDS_PER_GRADER` sandbox uids no other grader on the machine holds.

    ``base`` is its first uid while the range is held (a context manager).
    """

    def __init__(self):
        self.fd = None
        self.base = None

    def __enter__(self):
        folder = state_dir()
        for k in range(RANGES):
            fd = _try_lock(folder / f"uids-{k:02d}.lock")
            if fd is not None:
                _write_pid(fd)
                self.fd, self.base = fd, FIRST_UID + k * UIDS_PER_GRADER
                return self
        raise GraderBusy(f"all {RANGES} ranges of sandbox uids are held by graders running now: wait for one")

    def __exit__(self, *exc):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = self.base = None


_ALIVE = {}


def hold_alive_lock():
    """Hold this process's "alive" lock (once; released by the kernel when the process dies, removed at exit).

    Raises
    ------
    GraderBusy
        If the lock cannot be taken (then other graders could not tell that this one lives).
    """
    import atexit

    pid = os.getpid()
    if pid in _ALIVE:  # a forked child has its own PID and takes its own lock
        return
    path = state_dir() / f"grader-{pid}.lock"
    fd = _try_lock(path)
    if fd is None:
        raise GraderBusy(f"the lock {path} is held by another process: cannot mark this grader as running")
    _ALIVE[pid] = fd

    def release():
        if _ALIVE.pop(pid, None) is not None and os.getpid() == pid:
            path.unlink(missing_ok=True)
            os.close(fd)

    atexit.register(release)


def grader_alive(pid):
    """Whether the grader with this PID is still running.

    It is when it holds its "alive" lock; without a lock file to ask (a grader of another user, or of
    an older version), whether a process with that PID exists (so nothing is taken from a live one).
    """
    if pid == os.getpid():
        return True
    path = state_dir() / f"grader-{pid}.lock"
    if path.exists():
        fd = _try_lock(path)
        if fd is None:
            return True
        try:
            path.unlink()  # its holder is gone
        except OSError:
            pass
        os.close(fd)
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
