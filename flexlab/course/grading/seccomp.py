"""A seccomp filter for the grading sandbox: the system calls a notebook's kernel never needs, refused.

The sandbox (:mod:`flexlab.course.grading.sandbox`) already leaves a kernel no capability, no network, no other
process and a read-only system; this filter closes what those walls leave to the kernel of Linux itself:
new namespaces (a user namespace is the usual first step of a kernel exploit), mounts, ``ptrace`` and
reading or writing other processes' memory, the kernel keyring, BPF programs, ``perf_event_open``,
``userfaultfd`` (a favourite of exploits for its timing), loading modules or kernels, and the clock. Each
is refused with ``EPERM`` (``clone3``, whose flags a filter cannot read, with ``ENOSYS``, so that the C
library falls back to ``clone``, whose namespace flags it can).

The filter is compiled by libseccomp, the library systemd, Docker and Flatpak use (``libseccomp.so.2``,
Debian's libseccomp2, on every Debian system), through ctypes: no program of the pack's own, and no new
dependency. bubblewrap loads it (``--seccomp FD``) just before it starts the kernel. Where libseccomp is
missing, :func:`filter_file` returns None and :func:`describe` says so.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import hashlib
import os
from functools import lru_cache
from pathlib import Path

from ...atomicfile import write_atomic

__all__ = ["DENIED", "NAMESPACE_FLAGS", "filter_file", "describe"]

#: The system calls refused outright (a name this machine's kernel does not know is skipped).
DENIED = ("unshare", "setns", "mount", "umount2", "pivot_root", "chroot", "mount_setattr", "move_mount", "open_tree",
          "fsopen", "fsconfig", "fsmount", "fspick", "ptrace", "process_vm_readv", "process_vm_writev",
          "kcmp", "keyctl", "add_key", "request_key", "bpf", "perf_event_open", "userfaultfd", "kexec_load",
          "kexec_file_load", "init_module", "finit_module", "delete_module", "reboot", "swapon", "swapoff", "acct",
          "quotactl", "open_by_handle_at", "name_to_handle_at", "lookup_dcookie", "iopl", "ioperm", "syslog",
          "vhangup", "settimeofday", "clock_settime", "clock_adjtime", "adjtimex", "personality")
#: ``clone`` flags that make a new namespace: a ``clone`` with any of them is refused.
NAMESPACE_FLAGS = {"CLONE_NEWNS": 0x00020000, "CLONE_NEWCGROUP": 0x02000000, "CLONE_NEWUTS": 0x04000000,
                   "CLONE_NEWIPC": 0x08000000, "CLONE_NEWUSER": 0x10000000, "CLONE_NEWPID": 0x20000000,
                   "CLONE_NEWNET": 0x40000000}

_ALLOW = 0x7FFF0000
_MASKED_EQ = 7


def _errno(number):
    return 0x00050000 | (number & 0xFFFF)


class _ArgCmp(ctypes.Structure):
    _fields_ = [("arg", ctypes.c_uint), ("op", ctypes.c_int), ("datum_a", ctypes.c_uint64),
                ("datum_b", ctypes.c_uint64)]


@lru_cache(maxsize=1)
def _library():
    name = ctypes.util.find_library("seccomp") or "libseccomp.so.2"
    try:
        lib = ctypes.CDLL(name, use_errno=True)
    except OSError:
        return None
    lib.seccomp_init.restype = ctypes.c_void_p
    lib.seccomp_init.argtypes = [ctypes.c_uint32]
    lib.seccomp_syscall_resolve_name.argtypes = [ctypes.c_char_p]
    lib.seccomp_rule_add_array.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int, ctypes.c_uint,
                                           ctypes.POINTER(_ArgCmp)]
    lib.seccomp_export_bpf.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.seccomp_release.argtypes = [ctypes.c_void_p]
    return lib


def _compile():
    """The filter as a BPF program (bytes), or None without libseccomp."""
    lib = _library()
    if lib is None:
        return None
    context = lib.seccomp_init(_ALLOW)
    if not context:
        return None
    try:
        def refuse(name, number, *comparisons):
            call = lib.seccomp_syscall_resolve_name(name.encode())
            if call < 0:  # not a system call of this architecture
                return
            array = (_ArgCmp * max(1, len(comparisons)))(*comparisons)
            if lib.seccomp_rule_add_array(context, _errno(number), call, len(comparisons), array) != 0:
                raise OSError(f"libseccomp refused a rule for {name}")

        for name in DENIED:
            refuse(name, errno.EPERM)
        for flag in NAMESPACE_FLAGS.values():
            refuse("clone", errno.EPERM, _ArgCmp(0, _MASKED_EQ, flag, flag))
        refuse("clone3", errno.ENOSYS)
        read_end, write_end = os.pipe()
        try:
            if lib.seccomp_export_bpf(context, write_end) != 0:
                return None
            os.close(write_end)
            write_end = None
            with os.fdopen(read_end, "rb") as fh:
                read_end = None
                return fh.read()
        finally:
            for fd in (read_end, write_end):
                if fd is not None:
                    os.close(fd)
    finally:
        lib.seccomp_release(context)


@lru_cache(maxsize=1)
def filter_file():
    """A file holding the compiled filter, in the graders' private state folder; None without libseccomp."""
    from .locks import state_dir

    try:
        program = _compile()
    except OSError:
        return None
    if not program:
        return None
    path = state_dir() / f"seccomp-{hashlib.sha256(program).hexdigest()[:16]}.bpf"
    if not path.is_file() or path.read_bytes() != program:
        write_atomic(path, program)
    return Path(path)


def describe():
    """One phrase for the instructor's summary line."""
    return "a seccomp filter" if filter_file() is not None else "no seccomp filter (libseccomp2 is missing)"
