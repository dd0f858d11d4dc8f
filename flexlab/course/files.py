"""Reading files a submission controls: no link followed, regular files only, the size checked before reading.

A submission folder comes from an LMS download or a student's archive, and ``tar -x`` and ``unzip``
recreate symbolic links; the grader runs as root. So every file of a submission, and every file a
sandboxed kernel leaves in its scratch folder, is opened with ``O_NOFOLLOW`` (a link is refused,
not one byte of its target read), checked to be a regular file (not a FIFO that would block, not a
device), and checked for its size on the open file before anything is read.
"""

from __future__ import annotations

import os
import stat

from ..tasks import RESULTS_FILE

__all__ = ["FileRefused", "read_regular", "kind_of", "MAX_NOTEBOOK_BYTES", "MAX_RESULTS_BYTES", "RESULTS_FILE"]

#: A submitted notebook larger than this is not read (invalid).
MAX_NOTEBOOK_BYTES = 20_000_000
#: The student's results file (handed over between tasks), given to their runs up to this size.
MAX_RESULTS_BYTES = 1_000_000


class FileRefused(ValueError):
    """A file that is not read: a link, not a regular file, or too large; ``reason`` says which in a few words."""

    def __init__(self, message, reason):
        super().__init__(message)
        self.reason = reason


def kind_of(path):
    """What ``path`` is, without following it: "file", "folder", "symbolic link", "missing" or "special file"."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return "missing"
    if stat.S_ISLNK(mode):
        return "symbolic link"
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        return "folder"
    return "special file"


def read_regular(path, limit, name=None):
    """The bytes of the regular file ``path``, at most ``limit`` of them; None if it does not exist.

    Parameters
    ----------
    path : str or Path
    limit : int
        The largest size accepted, bytes.
    name : str, optional
        How messages name the file (default: the path).

    Raises
    ------
    FileRefused
        A symbolic link (not followed), anything but a regular file, a file larger than ``limit``
        (checked before reading), or one that cannot be opened.
    """
    name = name or str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return None
    except OSError as exc:
        if kind_of(path) == "symbolic link":
            raise FileRefused(f"{name} is a symbolic link: it is not followed", "symbolic link") from None
        raise FileRefused(f"{name} cannot be read ({exc.strerror})", "cannot be read") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise FileRefused(f"{name} is not a regular file", "not a regular file")
        if info.st_size > limit:
            raise FileRefused(f"{name} is {info.st_size / 1e6:.1f} MB, more than the {limit / 1e6:g} MB allowed",
                              "too large")
        with os.fdopen(fd, "rb") as fh:
            fd = None
            data = fh.read(limit + 1)
        if len(data) > limit:  # it grew while being read
            raise FileRefused(f"{name} is more than the {limit / 1e6:g} MB allowed", "too large")
        return data
    finally:
        if fd is not None:
            os.close(fd)
