"""Tests of flexlab.course.grading.seccomp: the filter refuses what it lists, and only that, inside bubblewrap."""

import shutil
import subprocess

import pytest

from flexlab.course.grading import seccomp

# personality(0xffffffff) only reads the process's persona: harmless, and on the filter's list; getppid is not
PROBE = """import ctypes, os
libc = ctypes.CDLL(None, use_errno=True)
libc.syscall.restype = ctypes.c_long
def call(number, *args):
    result = libc.syscall(number, *args)
    return "EPERM" if result == -1 and ctypes.get_errno() == 1 else "ok"
print(call(135, ctypes.c_ulong(0xffffffff)), call(110), call(272, ctypes.c_int(0x10000000)))
"""  # x86-64: personality 135, getppid 110, unshare 272 (CLONE_NEWUSER)


def run_in_bwrap(program=None):
    loader = ["sh", "-c", 'f=$1; shift; exec "$@" 9<"$f"', "probe", str(program)] if program else []
    bwrap = ["bwrap", "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc", "--unshare-pid"]
    if program:
        bwrap += ["--seccomp", "9"]
    done = subprocess.run(loader + bwrap + ["python3", "-c", PROBE], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


@pytest.mark.skipif(shutil.which("bwrap") is None or seccomp.filter_file() is None
                    or subprocess.run(["uname", "-m"], capture_output=True, text=True).stdout.strip() != "x86_64",
                    reason="needs bubblewrap, libseccomp and x86-64 system-call numbers")
def test_the_filter_refuses_its_calls_and_lets_the_others_through():
    assert run_in_bwrap()[:2] == ["ok", "ok"]  # without the filter, the persona can be read
    assert run_in_bwrap(seccomp.filter_file()) == ["EPERM", "ok", "EPERM"]


def test_the_list_closes_namespaces_mounts_tracing_and_the_keyring():
    assert len(set(seccomp.DENIED)) == len(seccomp.DENIED)
    assert {"unshare", "setns", "mount", "ptrace", "process_vm_readv", "bpf", "userfaultfd", "keyctl",
            "perf_event_open", "init_module", "clock_settime"} <= set(seccomp.DENIED)
    assert set(seccomp.NAMESPACE_FLAGS) == {"CLONE_NEWNS", "CLONE_NEWCGROUP", "CLONE_NEWUTS", "CLONE_NEWIPC",
                                            "CLONE_NEWUSER", "CLONE_NEWPID", "CLONE_NEWNET"}
    flags = list(seccomp.NAMESPACE_FLAGS.values())
    assert all(f & (f - 1) == 0 for f in flags) and len(set(flags)) == len(flags)  # one bit each
