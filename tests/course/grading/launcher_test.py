"""Tests of flexlab.course.grading.launcher against a stand-in zygote: what it hands over, how it ends.

The launcher is the kernel as jupyter_client sees it: it must exit as the kernel did (a signal as that signal,
which the grader reads as a CPU limit or a kill), and its end must be the zygote's cue to kill the kernel.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import threading

import pytest

from flexlab.course.grading import launcher

pytestmark = pytest.mark.skipif(not hasattr(socket, "recv_fds"), reason="needs descriptors over Unix sockets")


class StandIn:
    """A listening socket that takes one request as the zygote does and answers with ``reply``."""

    def __init__(self, path, reply, hold=None):
        self.server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.server.bind(str(path))
        self.server.listen(1)
        self.reply, self.request, self.descriptors, self.closed = reply, None, 0, threading.Event()
        self.hold = hold  # an event the reply waits for, if given
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        try:
            connection, _ = self.server.accept()
            with connection:
                data, descriptors, _, _ = socket.recv_fds(connection, 65536, 3)
                self.descriptors = len(descriptors)
                for descriptor in descriptors:  # the launcher's pipes end with the last copy
                    os.close(descriptor)
                self.request = json.loads(data)
                if self.hold is not None:
                    self.hold.wait(10)
                try:
                    connection.sendall(self.reply)
                    while connection.recv(64):  # until the launcher's side closes
                        pass
                except (ConnectionResetError, BrokenPipeError):  # it ended with the reply unread: closed all the same
                    pass  # (the zygote reads any error on this connection as its close)
                self.closed.set()
        finally:
            self.server.close()


def launch(path, **popen):
    request = json.dumps({"cwd": "/run/k1", "env": {"HOME": "/run/k1"}})
    return subprocess.Popen([sys.executable, "-P", "-S", launcher.__file__, str(path), request, "-f",
                             "/run/k1/kernel.json", "--extra"], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, **popen)


@pytest.mark.parametrize("code", [0, 3, -signal.SIGKILL, -signal.SIGXCPU])
def test_the_launcher_exits_as_its_kernel_did(tmp_path, code):
    zygote = StandIn(tmp_path / "z", f"pid 41\nexit {code}\n".encode())
    done = launch(tmp_path / "z")
    done.communicate(timeout=10)
    assert done.returncode == code
    zygote.thread.join(5)
    assert zygote.request == {"cwd": "/run/k1", "env": {"HOME": "/run/k1"},
                              "argv": ["-f", "/run/k1/kernel.json", "--extra"]}
    assert zygote.descriptors == 3  # its standard input, output and error, for the kernel
    assert not list(tmp_path.glob("core*"))


def test_a_launcher_that_is_terminated_closes_its_connection(tmp_path):
    zygote = StandIn(tmp_path / "z", b"pid 41\n")
    done = launch(tmp_path / "z")
    while zygote.request is None and done.poll() is None:
        threading.Event().wait(0.02)
    done.terminate()
    done.communicate(timeout=10)
    assert zygote.closed.wait(5)  # the zygote's cue to kill the kernel


def test_a_launcher_terminated_before_it_reads_its_reply_closes_its_connection(tmp_path):
    """Its end resets the connection (the reply is sent to no one): that too is the zygote's cue."""
    sent = threading.Event()
    zygote = StandIn(tmp_path / "z", b"pid 41\n", hold=sent)
    done = launch(tmp_path / "z")
    while zygote.request is None and done.poll() is None:
        threading.Event().wait(0.02)
    done.terminate()
    done.communicate(timeout=10)
    sent.set()
    assert zygote.closed.wait(5)
    zygote.thread.join(5)
    assert not zygote.thread.is_alive()


def test_no_zygote_is_said_so(tmp_path):
    done = launch(tmp_path / "nothing-here")
    _, said = done.communicate(timeout=10)
    assert done.returncode == launcher.EXIT_NO_ZYGOTE and b"could not reach the zygote" in said
