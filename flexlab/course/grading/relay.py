"""A relay between a sandboxed kernel and the grader: what the kernel can make the grader receive is bounded.

ZeroMQ's ``MAXMSGSIZE`` bounds each frame a socket receives, not each message: a message of many
frames (a comm message with many buffers), each below the limit, is received whole before the
program sees any of it. So the grader does not talk to the kernel directly. This relay, a process
of its own under an address-space limit, connects to the kernel's sockets, binds the same
channels on endpoints of its own (outside the kernel's sandbox) and forwards every message
unchanged (frames and their signature as they are). Towards the grader it lets through:

* no message larger than ``max_message`` bytes in all, frames together;
* no more than ``max_traffic`` bytes in all over the run.

Past either, or when the kernel's connection drops, the relay says why on its standard error and
exits; its sockets close, the grader's client sees the disconnection and stops the run
(:mod:`flexlab.course.grading.execution`). A message too large for the relay's memory kills the relay
itself, to the same effect. The relay ends when the grader closes its standard input (or dies).

Run as ``python -P .../flexlab/course/grading/relay.py CONFIG`` (a script: ``-m`` would import the
package, and numpy with it) with CONFIG a JSON object: ``kernel`` (the
kernel's ``ip`` prefix and ``ports`` by channel, transport ipc), ``front`` (the prefix of the
relay's own endpoints, same port numbers), ``max_message``, ``max_traffic`` and ``memory`` (bytes
of address space). Only the standard library and pyzmq are imported.
"""

import json
import os
import resource
import sys

__all__ = ["CHANNELS", "EXIT_LIMIT", "EXIT_DISCONNECTED", "main"]

#: The kernel's channels (jupyter's messaging protocol) that are relayed. Not the heartbeat: the grader
#: asks the kernel's manager whether the kernel lives (a heartbeat thread blocks on a relay that is gone).
CHANNELS = ("shell", "control", "stdin", "iopub")
#: Exit statuses: a bound was passed; the kernel's connection dropped.
EXIT_LIMIT, EXIT_DISCONNECTED = 3, 4


def _say(text, status):
    sys.stderr.write(text + "\n")
    sys.stderr.flush()
    return status


def _sockets(zmq, context, config):
    """(channel, towards the kernel, towards the grader) for every channel, connected and bound."""
    kernel, front = config["kernel"], config["front"]
    pairs = []
    for channel in CHANNELS:
        port = int(kernel["ports"][channel])
        # iopub: the kernel publishes; subscriptions travel back (XSUB/XPUB, as zmq.proxy does). The others are
        # request-reply through two DEALERs: the kernel's ROUTER keeps the envelope, so replies find their way.
        back = context.socket(zmq.XSUB if channel == "iopub" else zmq.DEALER)
        towards = context.socket(zmq.XPUB if channel == "iopub" else zmq.DEALER)
        back.setsockopt(zmq.MAXMSGSIZE, int(config["max_message"]))
        back.setsockopt(zmq.RCVHWM, 16)
        for socket in (back, towards):
            socket.setsockopt(zmq.LINGER, 0)
            socket.setsockopt(zmq.SNDHWM, 0)  # nothing dropped on the way: the traffic bound bounds the queues
        endpoint = f"{front}-{port}"
        if os.path.exists(endpoint):  # left by a relay that was killed
            os.unlink(endpoint)
        towards.bind(f"ipc://{endpoint}")
        back.connect(f"ipc://{kernel['ip']}-{port}")
        pairs.append((channel, back, towards))
    return pairs


def relay(config, stdin=0):
    """Forward messages between kernel and grader until a bound is passed or ``stdin`` closes; the exit status."""
    import zmq
    from zmq.utils.monitor import recv_monitor_message

    max_message, max_traffic = int(config["max_message"]), int(config["max_traffic"])
    context = zmq.Context(io_threads=1)
    pairs = _sockets(zmq, context, config)
    poller = zmq.Poller()
    route = {}
    monitors = {}
    for channel, back, towards in pairs:
        poller.register(back, zmq.POLLIN)
        poller.register(towards, zmq.POLLIN)
        route[back] = (channel, towards, True)
        route[towards] = (channel, back, False)
        monitor = back.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        poller.register(monitor, zmq.POLLIN)
        monitors[monitor] = channel
    poller.register(stdin, zmq.POLLIN)
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    traffic = 0
    while True:
        for socket, _ in poller.poll():
            if socket == stdin:
                if not os.read(stdin, 4096):
                    return 0  # the grader is done (or gone)
                continue
            if socket in monitors:
                recv_monitor_message(socket)
                return _say(f"the kernel's {monitors[socket]} connection dropped", EXIT_DISCONNECTED)
            channel, target, from_kernel = route[socket]
            frames = socket.recv_multipart(copy=False)
            if from_kernel:
                size = sum(len(frame) for frame in frames)
                if size > max_message:
                    return _say(f"message:{size}:{channel}", EXIT_LIMIT)
                traffic += size
                if traffic > max_traffic:
                    return _say(f"traffic:{traffic}:{channel}", EXIT_LIMIT)
            try:
                target.send_multipart(frames, copy=False, flags=zmq.NOBLOCK)
            except zmq.Again:  # nobody connected on that side yet: there is no one to deliver it to
                pass


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        return _say("usage: python -P relay.py CONFIG-JSON", 2)
    config = json.loads(argv[0])
    memory = int(config["memory"])
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    try:
        return relay(config)
    except MemoryError:
        return _say("memory:the relay's memory limit was reached", EXIT_LIMIT)


if __name__ == "__main__":
    sys.exit(main())
