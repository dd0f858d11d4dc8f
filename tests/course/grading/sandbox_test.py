"""Tests of flexlab.course.grading.sandbox: the bubblewrap command line and the size option (the runs: batch_test)."""

import pytest

from flexlab.course.grading import sandbox
from flexlab.course.grading.sandbox import GiB, MiB, Limits, zygote_argv, parse_size


def test_a_clone_below_tmp_stays_visible(monkeypatch):
    # the private /tmp is mounted before the read-only views: a repository cloned into /tmp stays reachable
    monkeypatch.setattr(sandbox, "_package_paths", lambda: ["/tmp/clone/.venv", "/tmp/clone/flexlab"])
    argv = zygote_argv("/tmp/flexlab-grade-1-x/000", Limits(), "{}", uid=60000)
    tmpfs = next(i for i in range(len(argv) - 1) if argv[i:i + 2] == ["--tmpfs", "/tmp"])
    binds = [i for i in range(len(argv) - 2) if argv[i] in ("--ro-bind", "--bind") and argv[i + 1].startswith("/tmp/")]
    assert binds and all(i > tmpfs for i in binds)
    assert "/tmp/clone/notebooks" not in argv and "--unshare-net" in argv and "--unshare-pid" in argv


def test_the_kernel_computes_with_the_graders_blas_and_one_thread(monkeypatch):
    """The grader measures a student's sweeps again in its own process: the kernel chooses the same BLAS kernels
    (a sandbox that dropped OPENBLAS_CORETYPE=Haswell moved one point of a genuine sweep by 3e-7 and cost it its
    points), and keeps one thread whatever the host says; nothing else of the host's environment passes."""
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "8")
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "AVX512F")
    monkeypatch.setenv("SECRET_TOKEN", "x")
    argv = zygote_argv("/tmp/s", Limits(), "{}", uid=60001)
    given = {argv[i + 1]: argv[i + 2] for i in range(len(argv) - 2) if argv[i] == "--setenv"}
    assert given["OPENBLAS_CORETYPE"] == "Haswell" and given["NPY_DISABLE_CPU_FEATURES"] == "AVX512F"
    assert given["OPENBLAS_NUM_THREADS"] == "1" and "SECRET_TOKEN" not in given and "--clearenv" in argv


def test_limits_reach_the_command():
    argv = zygote_argv("/tmp/s", Limits(memory=1 * GiB, file_size=10 * MiB, cpu_seconds=60), "{}", uid=60001)
    assert f"--as={GiB + GiB // 2}" in argv and f"--fsize={10 * MiB}" in argv and "--cpu=60:65" in argv


@pytest.mark.parametrize("text, value", [("2G", 2 * GiB), ("512M", 512 * MiB), ("1.5GiB", int(1.5 * GiB))])
def test_sizes(text, value):
    assert parse_size(text) == value


@pytest.mark.parametrize("text", ["lots", "10", "-1G", "1X"])
def test_bad_sizes(text):
    with pytest.raises(ValueError, match="--memory must be"):
        parse_size(text)


def test_memory_limit_hits_are_read_from_either_cgroup_version(tmp_path):
    """A kernel that stalls at its memory limit is told from a slow one by the cgroup's own counter."""
    cgroups = sandbox._Cgroups.__new__(sandbox._Cgroups)
    cgroups.dirs, cgroups.v2 = {"memory": tmp_path}, False
    (tmp_path / "memory.failcnt").write_text("17\n")
    assert cgroups.limit_hits() == 17
    cgroups.dirs, cgroups.v2 = {"unified": tmp_path}, True
    (tmp_path / "memory.events").write_text("low 0\nhigh 0\nmax 4\noom 1\noom_kill 1\n")
    assert cgroups.limit_hits() == 4 and cgroups.oom_kills() == 1
    cgroups.dirs = {}
    assert cgroups.limit_hits() == 0


def test_no_core_files_and_the_filter_reach_the_command():
    from flexlab.course.grading import seccomp

    argv = zygote_argv("/tmp/s", Limits(), "{}", uid=60001)
    assert "--core=0:0" in argv
    if seccomp.filter_file() is not None:
        at = argv.index("--seccomp")
        assert argv[at + 1] == "9" and str(seccomp.filter_file()) in argv
        assert argv.index("flexlab-seccomp") < argv.index("bwrap")  # the shell opens the descriptor for bwrap


def test_without_root_bubblewrap_also_forbids_new_user_namespaces(monkeypatch):
    monkeypatch.setattr(sandbox.os, "geteuid", lambda: 1000)
    argv = zygote_argv("/tmp/s", Limits(), "{}")
    assert "--unshare-user" in argv
    if sandbox._bwrap_knows("--disable-userns"):
        assert argv.index("--disable-userns") > argv.index("--unshare-user")
