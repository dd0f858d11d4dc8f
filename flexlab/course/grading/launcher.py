"""The kernel process as jupyter_client sees it: it has the student's zygote fork the kernel and stands for it.

The grader's kernel manager starts this script (outside the sandbox, with the run's standard output and error)
in place of ``python -m ipykernel_launcher``. It connects to the zygote's socket
(:mod:`flexlab.course.grading.zygote`), hands over the run's folder, environment and ipykernel arguments with
its standard input, output and error, and then waits: it exits with the kernel's own exit status (a kernel
killed by a signal kills the launcher with the same signal), and when the manager kills or terminates the
launcher its connection closes, which makes the zygote kill the kernel at once.

Run as ``python -P -S .../flexlab/course/grading/launcher.py SOCKET REQUEST -f CONNECTION_FILE ARGS...``:
REQUEST a JSON object with ``cwd`` and ``env``; what follows it is the kernel's command line. Only the standard
library is imported.
"""

import json
import os
import resource
import signal
import socket
import sys

__all__ = ["EXIT_NO_ZYGOTE", "main"]

#: Exit status when the zygote cannot be reached or ends without saying how the kernel ended.
EXIT_NO_ZYGOTE = 70


def _exit_as(code):
    if code >= 0:
        sys.exit(code)
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # the signal's default action, without a core file
    if -code not in (signal.SIGKILL, signal.SIGSTOP):  # those two have no handler to reset
        signal.signal(-code, signal.SIG_DFL)
    os.kill(os.getpid(), -code)
    sys.exit(128 - code)


def main():
    path, request, argv = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3:]
    for number in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):  # ends this process, and so the kernel
        signal.signal(number, lambda *_: os._exit(128 + signal.SIGTERM))
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        connection.connect(path)
        data = json.dumps({"cwd": request["cwd"], "env": request["env"], "argv": argv}).encode() + b"\n"
        socket.send_fds(connection, [data], [0, 1, 2])
    except OSError as exc:
        sys.stderr.write(f"the grader's launcher could not reach the zygote: {exc}\n")
        sys.exit(EXIT_NO_ZYGOTE)
    for descriptor in (0, 1, 2):  # the kernel holds them now: the run's pipe ends when the kernel does
        os.close(descriptor)
    said = b""
    while True:
        chunk = connection.recv(256)
        if not chunk:
            break
        said += chunk
        *lines, said = said.split(b"\n")
        for line in lines:
            if line.startswith(b"exit "):
                _exit_as(int(line.split()[1]))
        said = said[-256:]
    sys.exit(EXIT_NO_ZYGOTE)


if __name__ == "__main__":
    main()
