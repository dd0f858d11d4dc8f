"""Run one submission in a sandboxed kernel of its own, driven from the grader's process.

The grader (trusted) drives the kernel (untrusted, in its :class:`~flexlab.course.grading.sandbox.Sandbox`)
with nbclient over Unix-domain sockets. The kernel is forked by the student's zygote with the pack's imports
done (:mod:`flexlab.course.grading.launcher` is the process its manager sees), its figures left undrawn
(nothing keeps a graded run's outputs), and with a hook that writes the task's answers to ``answers.json``
after every cell (:func:`flexlab.course.verdicts.capture.install_capture`), so a later crash, hang or flood
keeps what was answered before. Each cell has
``timeout`` seconds: then the kernel is interrupted and the run goes on; a cell that ignores the interrupt is
stopped, kernel and all, ``grace`` seconds later. The whole notebook has ``notebook_timeout`` seconds.

Nothing a run writes is read by another: the kernel's standard output and error go to a pipe of
its own that the grader drains, keeping a few kilobytes and stopping the run past the output
limit. The kernel's messages reach the grader through a relay (:mod:`flexlab.course.grading.relay`), a
process of its own under a memory limit, which passes no message larger than the output limit
(frames together) and no more than ``traffic_limit`` bytes over the run; past either it exits,
the grader sees its connections drop while the kernel lives, and stops the run. The grader's own
sockets refuse any frame above the limit (``ZMQ_MAXMSGSIZE``) and hold at most
``RECEIVE_QUEUE`` messages received and unread.
Text that comes from the submission (an exception's message, the kernel's last words) is quoted as
such in a reason, never presented as the grader's.

Outcomes (:class:`RunOutcome`): ``ok``; ``error`` (a cell raised, the kernel died, a limit was
reached); ``timeout`` (a cell ran longer than ``timeout``).
"""

from __future__ import annotations

import asyncio
import json
import math
import os
from dataclasses import dataclass, field

from ..text import quoted

__all__ = ["RunOutcome", "KernelRun", "ANSWERS_FILE"]

#: Where the kernel writes its answers, in the scratch folder.
ANSWERS_FILE = "answers.json"
#: The inline backend's image formats in a graded kernel: none (a figure shows as its text form, never drawn).
UNDRAWN = "set()"


@dataclass
class RunOutcome:
    """How a run ended: ``status`` (ok, error, timeout) and the ``reason`` in words."""

    status: str = "ok"
    reason: str = ""
    cells_run: int = 0
    notes: list = field(default_factory=list)


class _OutputLimitExceeded(RuntimeError):
    pass


@dataclass(frozen=True)
class _CellRun:
    """One code cell's run: its client (whose ``timeout`` is this cell's), its place, the limits it runs under."""

    client: object
    cell: object
    index: int
    number: int  # the prompt JupyterLab shows beside the cell after a Run All: [number], code cells counted
    timeout: float  # the per-cell timeout of the run (client.timeout is less when the notebook's time runs out)
    whole: str  # how the notebook's own time limit is said ("" when it has none)
    hits_before: int  # the sandbox's memory-limit hits before the cell: a cell stalled there is not merely slow


class _LogPipe(asyncio.Protocol):
    """The kernel's standard output and error: drained as it comes, the last bytes kept, the total counted."""

    def __init__(self, limit, on_flood):
        self.limit, self.on_flood = limit, on_flood
        self.size = 0
        self.tail = b""
        self.flooded = False
        self.transport = None

    # asyncio protocol
    def connection_made(self, transport):
        self.transport = transport

    def data_received(self, data):
        self.size += len(data)
        self.tail = (self.tail + data)[-2000:]
        if self.size > self.limit and not self.flooded:
            self.flooded = True
            self.on_flood()

    def eof_received(self):
        return False

    def connection_lost(self, exc):
        pass

    def last_words(self):
        lines = self.tail.decode("utf-8", "replace").strip().splitlines()
        return lines[-1] if lines else ""

    def close(self):
        if self.transport is not None:
            self.transport.close()
            self.transport = None


def _quiet_logger():
    import logging

    logger = logging.getLogger("flexlab.course.grading.execution.nbclient")
    logger.addHandler(logging.NullHandler())
    logger.propagate = False  # nbclient logs every timeout as an error: the outcome says it once
    return logger


_QUIET = _quiet_logger()


def _client_class():
    from nbclient import NotebookClient

    class LimitedClient(NotebookClient):
        """A notebook client that stops a run past ``output_limit`` bytes of output."""

        produced = 0
        output_limit = 5_000_000

        def output(self, outs, msg, display_id, cell_index):
            self.produced += len(json.dumps(msg.get("content", {})))
            if self.produced > self.output_limit:
                number = sum(cell.cell_type == "code" for cell in self.nb.cells[:cell_index + 1])  # JupyterLab's
                raise _OutputLimitExceeded(f"the output limit of {self.output_limit / 1e6:g} MB was exceeded in "
                                           f"cell [{number}]")
            return super().output(outs, msg, display_id, cell_index)

    return LimitedClient


#: Messages from a kernel that may wait, received, to be read (ZeroMQ's receive high-water mark).
RECEIVE_QUEUE = 64
#: Address space the relay needs besides the messages it holds (Python, pyzmq, its I/O thread), bytes.
RELAY_BASE_MEMORY = 128 * 2**20


def default_traffic_limit(output_limit):
    """Bytes a kernel may send over a run: twice the output limit (outputs travel once as messages, and
    replies, states and widgets ride beside them) and 10 MB for the protocol's own messages."""
    return 2 * int(output_limit) + 10_000_000


def _bounded_context(max_message):
    """A ZeroMQ context whose sockets refuse any incoming frame larger than ``max_message`` bytes."""
    import zmq
    import zmq.asyncio

    context = zmq.asyncio.Context()
    context.setsockopt(zmq.MAXMSGSIZE, int(max_message))
    context.setsockopt(zmq.RCVHWM, RECEIVE_QUEUE)
    context.setsockopt(zmq.LINGER, 0)
    return context


def _kernel_manager(sandbox, task, context):
    from jupyter_client.kernelspec import KernelSpec
    from jupyter_client.manager import AsyncKernelManager

    scratch = str(sandbox.scratch)
    # the zygote imported matplotlib before this kernel's shell existed: the inline backend's hooks, as a fresh
    # kernel's import would have set them
    inline = "get_ipython().run_line_magic('matplotlib', 'inline')"
    capture = f"__import__('flexlab.course.verdicts.capture').course.verdicts.capture.install_capture({task!r}, {ANSWERS_FILE!r})"
    # the run's outputs are not kept, so its figures are not drawn: plt.show() closes them as ever, unrendered
    arguments = [f"--IPKernelApp.exec_lines={[inline, capture]!r}", f"--InlineBackend.figure_formats={UNDRAWN}"]

    class SandboxKernelManager(AsyncKernelManager):
        def write_connection_file(self, **kwargs):
            super().write_connection_file(**kwargs)
            sandbox.give_to_kernel(self.connection_file)  # the kernel's uid must read its connection file

        @property
        def ipykernel(self):  # nbclient then keeps the history in memory
            return True

    manager = SandboxKernelManager(kernel_name="flexlab-sandboxed", transport="ipc", ip=f"{scratch}/k",
                                   connection_file=f"{scratch}/kernel.json", context=context)
    manager._kernel_spec = KernelSpec(argv=sandbox.argv(), display_name="flexlab (sandboxed)", language="python",
                                      interrupt_mode="message", env={},
                                      metadata={})
    return manager, arguments


class KernelRun:
    """One fresh kernel for one submission: started, used once, stopped.

    Parameters
    ----------
    sandbox : RunFolder
        Prepared, in its student's started :class:`~flexlab.course.grading.sandbox.Sandbox`: the kernel's folder.
    task : int
        Whose answers the kernel captures.
    output_limit : int
        Bytes: the largest message accepted from the kernel, and the most it may write to its
        standard output and error (a pipe of this run's own).
    startup_timeout : float
        Seconds the kernel may take to start.
    traffic_limit : int, optional
        Bytes the kernel may send the grader over the whole run, every message counted (default:
        :func:`default_traffic_limit`; the outputs themselves stop at ``output_limit``).
    """

    def __init__(self, sandbox, task, output_limit=5_000_000, startup_timeout=120.0, traffic_limit=None):
        self.sandbox, self.task, self.output_limit = sandbox, task, output_limit
        self.traffic_limit = default_traffic_limit(output_limit) if traffic_limit is None else int(traffic_limit)
        self.relay = None  # the relay's process (asyncio)
        self.startup_timeout = startup_timeout
        self.km = self.kc = None
        self.started = None  # a task that starts the kernel
        self.failure = None
        self.log = None
        self.context = None
        self.oversized = False  # the kernel sent a message above the limit
        self.watchers = []  # (socket, its monitor, the task watching it)
        self.kills = []  # background kills (a flood, an overdue cell)

    def start(self):
        """Begin starting the kernel in the background (returns at once)."""
        if self.started is None:
            self.started = asyncio.ensure_future(self._start())
        return self.started

    def _on_flood(self):
        self._killing()

    def _killing(self):
        """Kill the kernel in the background, keeping the task (a task nobody holds may be collected unfinished)."""
        task = asyncio.ensure_future(self._kill())
        self.kills.append(task)
        return task

    async def _start(self):
        loop = asyncio.get_running_loop()
        try:
            # the messages' bound, with room for the envelope of the largest output the limit allows
            self.context = _bounded_context(self.output_limit + 65536)
            self.km, arguments = _kernel_manager(self.sandbox, self.task, self.context)
            read_end, write_end = os.pipe()
            try:
                os.set_blocking(read_end, False)
                _, self.log = await loop.connect_read_pipe(lambda: _LogPipe(self.output_limit, self._on_flood),
                                                           os.fdopen(read_end, "rb", buffering=0))
                await self.km.start_kernel(extra_arguments=arguments, cwd=str(self.sandbox.scratch),
                                           stdout=write_end, stderr=write_end,
                                           stdin=__import__("subprocess").DEVNULL)
            finally:
                os.close(write_end)  # the kernel holds its own copy
            front = await self._start_relay()
            self.kc = self.km.client(context=self.context, ip=front)
            self.kc.start_channels(hb=False)  # whether the kernel lives, its manager says (nbclient asks it)
            self._watch(self.kc.iopub_channel.socket)
            self._watch(self.kc.shell_channel.socket)
            await self.kc.wait_for_ready(timeout=self.startup_timeout)
        except Exception as exc:  # a kernel that cannot start: the run's outcome says why
            if self.log is not None and self.log.flooded:
                self.failure = self._flood_reason("while it started")
            else:
                self.failure = f"the kernel did not start ({type(exc).__name__}: {exc}){self._last_words()}"

    async def _start_relay(self):
        """Start the relay between kernel and grader; the prefix of its endpoints, for the grader's client."""
        import sys

        from .relay import CHANNELS

        info = self.km.get_connection_info()
        front = f"{self.sandbox.outside}r"  # outside the kernel's sandbox
        message = self.output_limit + 65536
        config = {"kernel": {"ip": info["ip"], "ports": {c: info[f"{c}_port"] for c in CHANNELS}},
                  "front": front, "max_message": message, "max_traffic": self.traffic_limit,
                  "memory": RELAY_BASE_MEMORY + self.traffic_limit + 2 * message}
        environment = dict(os.environ, MALLOC_ARENA_MAX="1")  # one malloc arena: address space is memory
        # run as a script (-P: its folder not on the path), not with -m: importing flexlab would import numpy
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "relay.py")
        self.relay = await asyncio.create_subprocess_exec(
            sys.executable, "-P", script, json.dumps(config), stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE, env=environment)
        line = await asyncio.wait_for(self.relay.stdout.readline(), self.startup_timeout)
        if line.strip() != b"ready":
            said = (await self.relay.stderr.read(4000)).decode("utf-8", "replace").strip()
            raise RuntimeError(f"the relay to the kernel did not start: {said or 'no reason given'}")
        return front

    async def _relay_reason(self, number):
        """Why the relay ended, as the run's reason; "" while it runs or if it ended for no bound of its own."""
        if self.relay is None:
            return ""
        try:
            await asyncio.wait_for(self.relay.wait(), 2.0)
        except asyncio.TimeoutError:
            return ""
        said = (await self.relay.stderr.read(4000)).decode("utf-8", "replace").strip()
        kind, _, rest = said.partition(":")
        size = rest.split(":")[0]
        if kind == "traffic":
            return (f"the kernel sent more than {self.traffic_limit / 1e6:g} MB of messages in all by cell "
                    f"[{number}] (the traffic limit): the run was stopped")
        if kind == "message":
            return (f"the kernel sent a message of {int(size) / 1e6:.3g} MB in cell [{number}], larger than the "
                    f"output limit of {self.output_limit / 1e6:g} MB: it was refused, and the run was stopped")
        if kind == "memory" or self.relay.returncode < 0:  # the relay's memory limit (an allocation failed)
            return (f"the kernel sent more in cell [{number}] than the grader's relay may hold at once "
                    f"({(self.traffic_limit + 2 * self.output_limit) / 1e6:g} MB): the run was stopped")
        return ""

    def _watch(self, socket):
        """Stop the run when ZeroMQ drops the kernel's connection while the kernel lives: an oversized message."""
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        monitor = socket.get_monitor_socket(zmq.EVENT_DISCONNECTED)

        async def watch():
            try:
                while True:
                    await recv_monitor_message(monitor)
                    await asyncio.sleep(0.3)  # a kernel that died drops its connections too: let it be reaped
                    provisioner = self.km.provisioner if self.km else None
                    if provisioner is not None and await provisioner.poll() is None:
                        self.oversized = True
                        await self._kill()
                        return
            except (asyncio.CancelledError, zmq.ZMQError):
                pass

        self.watchers.append((socket, monitor, asyncio.ensure_future(watch())))

    def _flood_reason(self, where):
        return (f"the kernel wrote more than {self.output_limit / 1e6:g} MB to its standard output and error "
                f"{where} (the output limit): the run was stopped")

    def _last_words(self):
        words = self.log.last_words() if self.log is not None else ""
        return f"; the last line the kernel wrote (the submission's words, quoted): {quoted(words)}" if words else ""

    async def execute(self, nb, timeout, output_limit, grace=5.0, stopping=lambda: False, notebook_timeout=None):
        """Execute every code cell of ``nb`` (in place); return a :class:`RunOutcome`.

        A cell is interrupted after ``timeout`` s, and stopped (kernel and all) if it is still
        running ``grace`` s later (at most half the timeout: nbclient interrupts again after
        another ``timeout``). The notebook as a whole has ``notebook_timeout`` s (default: no
        bound): the cell running then is interrupted likewise, and no cell after it runs.
        """
        import time

        grace = min(grace, 0.5 * timeout)  # ``stopping()``: the batch is being stopped (Ctrl-C)
        await self.start()
        if self.failure:
            return RunOutcome("error", self.failure)
        client = _client_class()(nb, km=self.km, timeout=timeout, allow_errors=True, interrupt_on_timeout=True,
                                 record_timing=False, iopub_timeout=10, kernel_name="flexlab-sandboxed", log=_QUIET)
        client.output_limit = output_limit
        client.kc = self.kc
        client.reset_execution_trackers()
        outcome = RunOutcome()
        kills_before = self.sandbox.oom_kills()
        deadline = None if notebook_timeout is None else time.monotonic() + notebook_timeout
        whole = f"the notebook ran longer than {notebook_timeout:g} s in all" if notebook_timeout else ""
        number = 0  # the cells are named to the student by JupyterLab's prompt, [number]
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            number += 1
            left = math.inf if deadline is None else deadline - time.monotonic()
            if left <= 0:
                return RunOutcome("timeout", f"{whole}: stopped before cell [{number}]", outcome.cells_run)
            cell_timeout = min(timeout, left)
            client.timeout = max(1, math.ceil(cell_timeout)) if cell_timeout < timeout else timeout
            cell_run = _CellRun(client, cell, index, number, timeout, whole, self.sandbox.memory_limit_hits())
            ended = await self._run_cell(cell_run, grace, stopping, kills_before)
            if ended is not None:
                ended.cells_run = outcome.cells_run
                return ended
            outcome.cells_run += 1
            ended = self._read_errors(cell_run, outcome)
            if ended is not None:
                return ended
        return outcome

    def _stalled(self, run, how):
        return (f"cell [{run.number}] ran into the memory limit of {self.sandbox.limits.memory / 2**30:g} GiB "
                f"and stalled there for more than {run.client.timeout:g} s: {how}")

    async def _run_cell(self, run, grace, stopping, kills_before):
        """Run one cell under its watchdog; None if it ran to its end, else the outcome that ends the notebook."""
        from nbclient.exceptions import DeadKernelError

        client, index, number, timeout = run.client, run.index, run.number, run.timeout
        # nbclient turns any cancellation of a cell into DeadKernelError: so at the deadline the kernel is
        # killed, and the flag tells that death from the others
        overdue = {"hit": False}
        loop = asyncio.get_running_loop()
        running = asyncio.ensure_future(client.async_execute_cell(run.cell, index,
                                                                  execution_count=client.code_cells_executed + 1))
        running.add_done_callback(lambda task: task.cancelled() or task.exception())  # retrieved, if given up

        def stop_overdue():
            overdue["hit"] = True
            # a kernel stopped with SIGSTOP dies only when killed, and nbclient would wait for its reply another
            # whole timeout: the cell is given up a moment after the kill
            self._killing().add_done_callback(lambda _: loop.call_later(1.0, running.cancel))

        watchdog = loop.call_later(client.timeout + grace, stop_overdue)
        try:
            try:
                await asyncio.wait({running})
            except asyncio.CancelledError:
                running.cancel()
                raise
            if running.cancelled():
                raise DeadKernelError("the cell was given up after the kernel was stopped")
            running.result()
        except _OutputLimitExceeded as exc:
            await self.stop()
            return RunOutcome("error", str(exc))
        except DeadKernelError:
            if stopping():  # nbclient reports a cancelled cell as a dead kernel
                raise asyncio.CancelledError() from None
            if overdue["hit"]:
                if self.sandbox.memory_limit_hits() > run.hits_before:
                    return RunOutcome("error", self._stalled(run, "the kernel was stopped"))
                said = (f"{run.whole}: cell [{number}]" if client.timeout < timeout
                        else f"cell [{number}] ran longer than {timeout:g} s and")
                return RunOutcome("timeout", f"{said} ignored the interrupt: the kernel was stopped")
            return RunOutcome("error", await self._death(number, kills_before))
        finally:
            watchdog.cancel()
        return None

    def _read_errors(self, run, outcome):
        """Note the first error a cell showed in ``outcome``; the outcome that ends the notebook, if its time is up."""
        number, timeout = run.number, run.timeout
        errors = [o for o in run.cell.get("outputs", []) if o.get("output_type") == "error"]
        interrupted = any(o.get("ename") == "KeyboardInterrupt" for o in errors)
        if interrupted and run.client.timeout < timeout:  # the notebook's time is up: no cell after this one
            return RunOutcome("timeout", f"{run.whole}: cell [{number}] was interrupted", outcome.cells_run)
        if errors and outcome.status == "ok":
            name, value = str(errors[0].get("ename", "an error")), str(errors[0].get("evalue", ""))
            if interrupted and self.sandbox.memory_limit_hits() > run.hits_before:
                outcome.status, outcome.reason = "error", self._stalled(run, "it was interrupted")
            elif interrupted:  # interrupted at the timeout; the cells after it still run
                outcome.status, outcome.reason = "timeout", f"cell [{number}] ran longer than {timeout:g} s"
            else:
                outcome.status = "error"
                first = (run.cell.source.strip().splitlines() or [""])[0]
                outcome.reason = f"cell [{number}] ({quoted(first, 60)}) raised {quoted(name, 60)}: {quoted(value)}"
                if name == "MemoryError":
                    outcome.reason += f" (the memory limit is {self.sandbox.limits.memory / 2**30:g} GiB)"
        return None

    async def _death(self, number, kills_before):
        code = await self.km.provisioner.poll() if self.km and self.km.provisioner else None
        limits = self.sandbox.limits
        if self.sandbox.oom_kills() > kills_before:
            return f"the kernel was killed in cell [{number}]: it exceeded the memory limit of {limits.memory / 2**30:g} GiB"
        if code in (152, -24):  # SIGXCPU
            return f"the kernel was stopped in cell [{number}]: it used up its {limits.cpu_seconds} s of CPU time"
        if self.log is not None and self.log.flooded:
            return self._flood_reason(f"in cell [{number}]")
        if self.oversized:
            said = await self._relay_reason(number)
            return said or (f"the kernel sent a message larger than the output limit of {self.output_limit / 1e6:g} MB "
                            f"in cell [{number}]: it was refused unread, and the run was stopped")
        return f"the kernel died in cell [{number}]" + (f" (exit code {code})" if code is not None else "")

    async def _stop_relay(self):
        relay, self.relay = self.relay, None
        if relay is None:
            return
        try:
            if relay.returncode is None:
                relay.stdin.close()  # the relay's signal to end
                try:
                    await asyncio.wait_for(relay.wait(), 2.0)
                except asyncio.TimeoutError:
                    relay.kill()
                    await relay.wait()
            for pipe in (relay.stdout, relay.stderr):
                pipe.feed_eof()
        except (ProcessLookupError, OSError):
            pass

    async def _kill(self):
        try:
            await self.km.provisioner.kill()
        except Exception:
            pass

    async def stop(self):
        """Stop the kernel and everything it started (at once: its answers are captured already)."""
        if self.started is not None and not self.started.done():
            self.started.cancel()
            try:
                await self.started
            except BaseException:
                pass
        for task in self.kills:  # kills still under way: stop() kills outright below
            task.cancel()
        self.kills = []
        for socket, monitor, watcher in self.watchers:
            watcher.cancel()
            try:
                socket.disable_monitor()
            except Exception:
                pass
            monitor.close(linger=0)
        self.watchers = []
        if self.kc is not None:
            try:
                self.kc.stop_channels()
            except Exception:
                pass
            self.kc = None
        manager, self.km = self.km, None
        if manager is not None and manager.provisioner is not None:
            try:
                await manager.provisioner.kill()
                await manager.provisioner.wait()
            except Exception:
                pass
            try:
                await manager.cleanup_resources()
            except Exception:
                pass
        await self._stop_relay()
        if self.log is not None:
            self.log.close()
        if self.context is not None:
            self.context.destroy(linger=0)
            self.context = None
