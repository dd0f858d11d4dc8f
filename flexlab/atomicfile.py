"""Writing a file so that a reader never sees half of it: the one atomic-write helper of the pack.

The text goes to a temporary file beside the target, which then replaces it in one step
(``os.replace``): a crash leaves the old file or the new one, never a mixture. The new file gets the
permissions the old one had, or, for a new file, those any other file of its owner gets (the umask);
a plain ``tempfile.mkstemp`` would leave it readable by its owner alone (0600), so that, say, a
student's results file would differ from the notebooks beside it.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

__all__ = ["write_atomic"]


def _umask():
    """This process's umask, read without changing it where Linux says it (else set and restored)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path, data, encoding="utf-8"):
    """Write ``data`` (str or bytes) to ``path`` atomically; return the path.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> write_atomic(target, "one") and target.read_text()
    'one'
    """
    path = Path(path)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:40]}-", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode(encoding) if isinstance(data, str) else data)
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
