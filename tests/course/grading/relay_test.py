"""Tests of flexlab.course.grading.relay: messages pass unchanged both ways; past a bound the relay says why and ends.

A stand-in kernel (ROUTER and XPUB sockets, bound as ipykernel binds them) and a stand-in grader (DEALER and
SUB, connected to the relay as jupyter_client connects) talk through a real relay process.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

zmq = pytest.importorskip("zmq")

from flexlab.course.grading import relay  # noqa: E402  (after the importorskip: the relay needs zmq)

PORTS = {"shell": 1, "control": 2, "stdin": 3, "iopub": 4}


@pytest.fixture
def wired():
    folder = Path(tempfile.mkdtemp(dir="/tmp"))  # short: Unix socket paths
    context = zmq.Context()
    kernel = {}
    for channel, port in PORTS.items():
        kernel[channel] = context.socket(zmq.XPUB if channel == "iopub" else zmq.ROUTER)
        kernel[channel].bind(f"ipc://{folder}/k-{port}")
        kernel[channel].linger = 0
    processes, sockets = [], list(kernel.values())

    def start(max_message=1000, max_traffic=10_000):
        config = {"kernel": {"ip": f"{folder}/k", "ports": PORTS}, "front": f"{folder}/r",
                  "max_message": max_message, "max_traffic": max_traffic, "memory": 512 * 2**20}
        process = subprocess.Popen([sys.executable, "-P", relay.__file__, json.dumps(config)], stdin=subprocess.PIPE,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        processes.append(process)
        assert process.stdout.readline() == b"ready\n"
        grader = {}
        for channel, port in PORTS.items():
            grader[channel] = context.socket(zmq.SUB if channel == "iopub" else zmq.DEALER)
            sockets.append(grader[channel])
            grader[channel].linger = 0
            grader[channel].rcvtimeo = 5000
            if channel == "iopub":
                grader[channel].setsockopt(zmq.SUBSCRIBE, b"")
            grader[channel].connect(f"ipc://{folder}/r-{port}")
        return process, grader

    yield kernel, start
    for process in processes:
        if process.poll() is None:
            process.kill()
        process.wait()
        for pipe in (process.stdin, process.stdout, process.stderr):
            pipe.close()
    for socket in sockets:
        socket.close(linger=0)
    context.term()


def test_requests_replies_and_publications_pass_unchanged(wired):
    kernel, start = wired
    process, grader = start()
    for channel in ("shell", "control", "stdin"):
        request = [b"<IDS|MSG>", b"signature", b'{"msg_type": "x"}', b"{}", b"{}", b"{}"]
        grader[channel].send_multipart(request)
        kernel[channel].rcvtimeo = 5000
        envelope, *received = kernel[channel].recv_multipart()
        assert received == request  # the relay's identity in front, the rest as sent
        kernel[channel].send_multipart([envelope, b"<IDS|MSG>", b"reply", channel.encode()])
        assert grader[channel].recv_multipart() == [b"<IDS|MSG>", b"reply", channel.encode()]
    kernel["iopub"].rcvtimeo = 5000
    assert kernel["iopub"].recv() == b"\x01"  # the grader's subscription reached the kernel through the relay
    kernel["iopub"].send_multipart([b"kernel.status", b"<IDS|MSG>", b"busy"])
    assert grader["iopub"].recv_multipart() == [b"kernel.status", b"<IDS|MSG>", b"busy"]
    process.stdin.close()  # the grader is done
    assert process.wait(10) == 0


def test_a_message_of_many_small_frames_is_not_passed(wired):
    kernel, start = wired
    process, grader = start(max_message=1000)
    kernel["iopub"].rcvtimeo = 5000
    kernel["iopub"].recv()
    kernel["iopub"].send_multipart([b"x" * 900] * 20)  # every frame below the limit, 18 kB in all
    assert process.wait(10) == relay.EXIT_LIMIT
    assert process.stderr.read().decode().strip() == "message:18000:iopub"
    with pytest.raises(zmq.Again):
        grader["iopub"].recv()


def test_the_traffic_is_bounded_over_the_run(wired):
    kernel, start = wired
    process, grader = start(max_message=1000, max_traffic=5000)
    kernel["iopub"].rcvtimeo = 5000
    kernel["iopub"].recv()
    for _ in range(5):
        kernel["iopub"].send(b"y" * 900)
    for _ in range(5):
        assert grader["iopub"].recv() == b"y" * 900  # 4500 bytes: passed
    kernel["iopub"].send(b"y" * 900)
    assert process.wait(10) == relay.EXIT_LIMIT
    assert process.stderr.read().decode().strip() == "traffic:5400:iopub"


def test_a_frame_above_the_limit_drops_the_kernels_connection_and_ends_the_relay(wired):
    kernel, start = wired
    process, grader = start(max_message=1000)
    grader["shell"].send_multipart([b"<IDS|MSG>", b"request"])
    kernel["shell"].rcvtimeo = 5000
    envelope, *_ = kernel["shell"].recv_multipart()
    kernel["shell"].send_multipart([envelope, b"z" * 5000])  # refused by ZeroMQ before the relay reads it
    assert process.wait(10) == relay.EXIT_DISCONNECTED
    assert "shell connection dropped" in process.stderr.read().decode()


def test_the_relay_ends_with_the_grader():
    config = {"kernel": {"ip": "/tmp/flexlab-absent/k", "ports": PORTS}, "front": tempfile.mkdtemp(dir="/tmp") + "/r",
              "max_message": 10, "max_traffic": 10, "memory": 512 * 2**20}
    read_end, write_end = os.pipe()
    process = subprocess.Popen([sys.executable, "-P", relay.__file__, json.dumps(config)], stdin=read_end,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.close(read_end)
    assert process.stdout.readline() == b"ready\n"
    os.close(write_end)  # as when the grader is killed: its end of the pipe closes
    assert process.wait(10) == 0
    process.communicate()
