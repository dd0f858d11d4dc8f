"""The zygote: one process per student's sandbox that imports the pack once and forks a kernel per notebook.

A fresh kernel spends a second or two importing numpy, scipy, python-control, matplotlib and the pack before
the first cell runs; twelve notebooks a student, two hundred students, paid it 2400 times. The zygote is
started once in the student's sandbox (:mod:`flexlab.course.grading.sandbox`), imports what a kernel imports
(:data:`PRELOAD` and ipykernel), and then waits on a listening socket that
the grader made outside the sandbox and handed it as a descriptor. For each notebook the grader's launcher
(:mod:`flexlab.course.grading.launcher`, the process jupyter_client manages) connects, sends the run's folder,
environment and ipykernel arguments with its standard input, output and error as descriptors; the zygote
forks, and the child becomes that notebook's kernel: one at a time (a request while a kernel lives ends that
kernel and removes its leftovers first). The zygote tells the launcher the child's exit status,
and kills the child when the launcher's connection closes (the grader killed the kernel).

The walls: as root, the zygote keeps only the capabilities to change uid and to signal, and each child gives
up every capability and becomes the kernels' unprivileged uid before any of the notebook's code runs, so a
kernel can neither signal, trace nor read the zygote (nor replace it: its socket is not in the sandbox). A
kernel's leftovers are removed when it ends: in the sandbox's own PID namespace the zygote kills every process
but itself (a process the kernel started in a session of its own) and empties the sandbox's private ``/tmp`` and
``/dev/shm``, so a student's next notebook starts as in a fresh sandbox. Without root (one uid in a user namespace)
the zygote is not dumpable, so a kernel cannot read its memory, but could still signal it: then that
student's following notebooks get a new zygote (the grader starts one when the old one is gone).

Run as ``python -P .../flexlab/course/grading/zygote.py CONFIG`` (a script: the preloaded modules are
imported by name) with CONFIG a JSON object: ``listener`` (the descriptor), ``kernel_uid`` (None: the children keep the zygote's uid), ``processes`` (the children's ``RLIMIT_NPROC``)
and ``own_pid_namespace`` (whether everything but the zygote may be killed after a kernel). It prints
``ready`` once its imports are done.
"""

import contextlib
import ctypes
import json
import os
import resource
import selectors
import signal
import socket
import sys

__all__ = ["PRELOAD", "PRIVATE_FOLDERS", "REQUEST_LIMIT", "main"]

#: What every kernel imports before its notebook's first cell: imported once, in the zygote.
PRELOAD = ("numpy", "scipy.signal", "control", "matplotlib.pyplot", "flexlab", "flexlab.course.verdicts.capture")

#: The sandbox's own folders that one kernel could leave files in for the next: emptied after each.
PRIVATE_FOLDERS = ("/tmp", "/dev/shm")

#: Bytes of one request (the run's folder, environment and ipykernel arguments).
REQUEST_LIMIT = 1 << 16

_PR_SET_DUMPABLE, _PR_CAPBSET_DROP, _PR_SET_NO_NEW_PRIVS, _PR_SET_CHILD_SUBREAPER = 4, 24, 38, 36


def _prctl(libc, option, value):
    if libc.prctl(option, value, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), f"prctl({option}) failed")


def _become_kernel(libc, config):
    """In the child: the kernels' uid, no capability, no way back (before any of the notebook's code runs)."""
    # under memory pressure a kernel goes first, not the zygote; as root (before the uid changes) only: without root
    # the undumpable zygote's /proc entries, which a child inherits, belong to the namespace's outside owner
    with contextlib.suppress(OSError), open("/proc/self/oom_score_adj", "w") as adj:
        adj.write("500")
    processes = config.get("processes")
    if processes:
        resource.setrlimit(resource.RLIMIT_NPROC, (processes, processes))
    uid = config.get("kernel_uid")
    if uid is not None:
        for capability in range(64):  # the bounding set: empty (needs CAP_SETPCAP, which the zygote keeps)
            if libc.prctl(_PR_CAPBSET_DROP, capability, 0, 0, 0) != 0:
                break
        os.setgroups([])
        os.setresgid(uid, uid, uid)
        os.setresuid(uid, uid, uid)  # every capability goes with uid 0
        _prctl(libc, _PR_SET_DUMPABLE, 1)  # its own /proc entries, as any process of its uid has them
    _prctl(libc, _PR_SET_NO_NEW_PRIVS, 1)


def _kernel(libc, config, request, descriptors):
    """The child: become the notebook's kernel; never returns."""
    code = 1
    try:
        for number, descriptor in enumerate(descriptors):
            os.dup2(descriptor, number)
        os.closerange(3, os.sysconf("SC_OPEN_MAX") if hasattr(os, "sysconf") else 65536)
        signal.set_wakeup_fd(-1)
        for number in (signal.SIGCHLD, signal.SIGTERM, signal.SIGHUP, signal.SIGPIPE):
            signal.signal(number, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        os.setsid()
        _become_kernel(libc, config)
        os.chdir(request["cwd"])
        os.environ.update(request["env"])
        import numpy

        numpy.random.seed()  # the legacy global generator fresh from the system, as in a new process
        sys.argv = ["ipykernel_launcher"] + list(request["argv"])
        from ipykernel.kernelapp import IPKernelApp

        IPKernelApp.launch_instance(argv=list(request["argv"]))
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException as exc:  # said on the run's own standard error, which the grader reads
        try:
            os.write(2, f"the kernel could not start in the zygote: {type(exc).__name__}: {exc}\n".encode())
        except OSError:
            pass
    os._exit(code)


def _empty(folder, device):
    """Remove what ``folder`` holds, never crossing into another file system (the student's folder is bound below
    /tmp when the grader's folder is there) and never following a link."""
    with contextlib.suppress(OSError), os.scandir(folder) as entries:
        for entry in entries:
            with contextlib.suppress(OSError):
                if entry.is_dir(follow_symlinks=False):
                    if entry.stat(follow_symlinks=False).st_dev != device:
                        continue
                    _empty(entry.path, device)
                    os.rmdir(entry.path)
                else:
                    os.unlink(entry.path)


def _read_request(connection):
    """(request, descriptors) of one connection, or None for a request that is not one."""
    connection.settimeout(10.0)
    data, descriptors, _, _ = socket.recv_fds(connection, REQUEST_LIMIT, 3)
    while not data.endswith(b"\n") and len(data) < REQUEST_LIMIT:
        more = connection.recv(REQUEST_LIMIT - len(data))
        if not more:
            break
        data += more
    if len(descriptors) != 3 or not data.endswith(b"\n"):
        for descriptor in descriptors:
            os.close(descriptor)
        return None
    return json.loads(data), descriptors


class _Zygote:
    def __init__(self, config):
        self.config = config
        self.libc = ctypes.CDLL(None, use_errno=True)
        self.listener = socket.socket(fileno=config["listener"])
        self.selector = selectors.DefaultSelector()
        self.kernels = {}  # pid -> the launcher's connection
        self.wakeup_read, wakeup_write = socket.socketpair()
        for end in (self.wakeup_read, wakeup_write):
            end.setblocking(False)
        self.wakeup_write = wakeup_write
        signal.set_wakeup_fd(wakeup_write.fileno())
        signal.signal(signal.SIGCHLD, lambda *_: None)
        self.selector.register(self.listener, selectors.EVENT_READ, "listener")
        self.selector.register(self.wakeup_read, selectors.EVENT_READ, "child")
        self.selector.register(sys.stdin, selectors.EVENT_READ, "grader")

    def serve(self):
        while True:
            events = self.selector.select()
            for key, _ in sorted(events, key=lambda event: event[0].data != "child"):  # deaths first
                if key.data == "child":
                    self.wakeup_read.recv(4096)
                    self.reap()
                elif key.data == "listener":
                    self.accept()
                elif key.data == "grader":
                    if not os.read(sys.stdin.fileno(), 4096):  # the grader closed our input: end
                        self.end()
                        return
                else:
                    self.launcher_spoke(key)

    def accept(self):
        connection, _ = self.listener.accept()
        try:
            read = _read_request(connection)
        except (OSError, ValueError):
            read = None
        if read is None:
            connection.close()
            return
        request, descriptors = read
        for previous in list(self.kernels):  # one kernel at a time: the grader has moved on from the one before, and
            self.end_kernel(previous)  # its leftovers go before the next notebook starts (its launcher's end may come later)
        pid = os.fork()
        if pid == 0:
            _kernel(self.libc, self.config, request, descriptors)
        for descriptor in descriptors:
            os.close(descriptor)
        connection.setblocking(True)
        try:
            connection.sendall(f"pid {pid}\n".encode())
        except OSError:
            pass
        self.kernels[pid] = connection
        self.selector.register(connection, selectors.EVENT_READ, pid)

    def launcher_spoke(self, key):
        """The launcher closed its connection (it was killed): so is its kernel, and at once."""
        try:
            data = key.fileobj.recv(64)
        except OSError:
            data = b""
        if data:
            return
        self.selector.unregister(key.fileobj)
        self.end_kernel(key.data)

    def end_kernel(self, pid):
        """Kill a kernel now, reap it and end it (:meth:`ended`)."""
        self._kill(pid)
        try:
            _, status = os.waitpid(pid, 0)
        except ChildProcessError:
            status = None
        self.ended(pid, status)

    def reap(self):
        while True:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                return
            if pid in self.kernels:
                self.ended(pid, status)

    def ended(self, pid, status):
        """A kernel ended: its leftovers killed, then its launcher told how (it exits with the same status)."""
        connection = self.kernels.pop(pid, None)
        if not self.kernels:
            self.sweep()
        if connection is None:
            return
        try:
            self.selector.unregister(connection)
        except (KeyError, ValueError):
            pass
        code = os.waitstatus_to_exitcode(status) if status is not None else -signal.SIGKILL
        try:
            connection.sendall(f"exit {code}\n".encode())
        except OSError:
            pass
        connection.close()

    def _kill(self, pid):
        for kill in (os.killpg, os.kill):
            try:
                kill(pid, signal.SIGKILL)
            except OSError:
                pass

    def sweep(self):
        """Remove what the kernels left: every process here but the zygote, and the private /tmp's files."""
        if self.config.get("own_pid_namespace"):
            try:
                os.kill(-1, signal.SIGKILL)  # not the caller, not the namespace's first process
            except OSError:
                pass
            self.reap_all()
            self.empty_private_folders()
        self.reap_all()

    def empty_private_folders(self):
        """Empty the sandbox's own /tmp and /dev/shm, as the kernels' uid (so no link leads it anywhere else)."""
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                _become_kernel(self.libc, self.config)
                for folder in PRIVATE_FOLDERS:
                    _empty(folder, os.lstat(folder).st_dev)
                code = 0
            finally:
                os._exit(code)
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)

    def reap_all(self):
        while True:
            try:
                if os.waitpid(-1, os.WNOHANG)[0] == 0:
                    return
            except ChildProcessError:
                return

    def end(self):
        for pid in list(self.kernels):
            self._kill(pid)
        self.sweep()


def main():
    config = json.loads(sys.argv[1])
    libc = ctypes.CDLL(None, use_errno=True)
    _prctl(libc, _PR_SET_DUMPABLE, 0)  # a process of the same uid can then neither read nor trace it
    for module in PRELOAD:
        __import__(module)
    import ipykernel.kernelapp  # noqa: F401  (what the children start)

    try:
        _prctl(libc, _PR_SET_CHILD_SUBREAPER, 1)  # a kernel's orphans come back here, to be reaped
    except OSError:
        pass
    zygote = _Zygote(config)
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    zygote.serve()


if __name__ == "__main__":
    main()
