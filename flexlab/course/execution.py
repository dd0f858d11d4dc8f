"""Run one submission in a sandboxed kernel of its own, driven from the grader's process.

The grader (trusted) drives the kernel (untrusted, in its :class:`~flexlab.course.sandbox.Sandbox`)
with nbclient over Unix-domain sockets. The kernel is started with the pack's imports done and
with a hook that writes the task's answers to ``answers.json`` after every cell
(:func:`flexlab.course.answers.install_capture`), so it can be started ahead of its turn and a
later crash, hang or flood keeps what was answered before. Each cell has ``timeout`` seconds:
then the kernel is interrupted and the run goes on; a cell that ignores the interrupt is stopped,
kernel and all, ``grace`` seconds later.

Outcomes (:class:`RunOutcome`): ``ok``; ``error`` (a cell raised, the kernel died, a limit was
reached); ``timeout`` (a cell ran longer than ``timeout``).
"""

from __future__ import annotations

import asyncio
import json
import os
from dataclasses import dataclass, field

__all__ = ["RunOutcome", "KernelRun", "ANSWERS_FILE", "PRELOAD"]

#: Where the kernel writes its answers, in the scratch folder.
ANSWERS_FILE = "answers.json"
#: Imported when the kernel starts (without binding names in the notebook's namespace).
PRELOAD = ("numpy", "scipy.signal", "control", "matplotlib.pyplot", "flexlab", "flexlab.course.answers")


@dataclass
class RunOutcome:
    """How a run ended: ``status`` (ok, error, timeout) and the ``reason`` in words."""

    status: str = "ok"
    reason: str = ""
    cells_run: int = 0
    notes: list = field(default_factory=list)


class _OutputLimitExceeded(RuntimeError):
    pass


def _quiet_logger():
    import logging

    logger = logging.getLogger("flexlab.course.execution.nbclient")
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
                raise _OutputLimitExceeded(f"the output limit of {self.output_limit / 1e6:g} MB was exceeded in "
                                           f"cell {cell_index + 1}")
            return super().output(outs, msg, display_id, cell_index)

    return LimitedClient


def _kernel_manager(sandbox, task):
    from jupyter_client.kernelspec import KernelSpec
    from jupyter_client.manager import AsyncKernelManager

    scratch = str(sandbox.scratch)
    preload = f"[__import__(m) for m in {PRELOAD!r}];"
    capture = f"__import__('flexlab.course.answers').course.answers.install_capture({task!r}, {ANSWERS_FILE!r})"
    arguments = [f"--IPKernelApp.exec_lines={[preload, capture]!r}"]

    class SandboxKernelManager(AsyncKernelManager):
        def write_connection_file(self, **kwargs):
            super().write_connection_file(**kwargs)
            sandbox.give_to_kernel(self.connection_file)  # the kernel's uid must read its connection file

        @property
        def ipykernel(self):  # nbclient then keeps the history in memory
            return True

    manager = SandboxKernelManager(kernel_name="flexlab-sandboxed", transport="ipc", ip=f"{scratch}/k",
                                   connection_file=f"{scratch}/kernel.json")
    manager._kernel_spec = KernelSpec(argv=sandbox.argv(), display_name="flexlab (sandboxed)", language="python",
                                      interrupt_mode="message", env={} if sandbox.enabled else sandbox.environment(),
                                      metadata={})
    return manager, arguments


class KernelRun:
    """One fresh kernel for one submission: started (perhaps ahead of its turn), used once, stopped.

    Parameters
    ----------
    sandbox : Sandbox
        Prepared; the kernel's folder.
    task : int
        Whose answers the kernel captures.
    log_path : str or Path
        The kernel's standard error (outside the sandbox).
    startup_timeout : float
        Seconds the kernel may take to start.
    """

    def __init__(self, sandbox, task, log_path, startup_timeout=120.0):
        self.sandbox, self.task, self.log_path = sandbox, task, log_path
        self.startup_timeout = startup_timeout
        self.km = self.kc = None
        self.started = None  # a task that starts the kernel
        self.failure = None

    def start(self):
        """Begin starting the kernel in the background (returns at once)."""
        if self.started is None:
            self.started = asyncio.ensure_future(self._start())
        return self.started

    async def _start(self):
        try:
            self.km, arguments = _kernel_manager(self.sandbox, self.task)
            log = open(self.log_path, "ab")
            try:
                await self.km.start_kernel(extra_arguments=arguments, cwd=str(self.sandbox.scratch),
                                           stdout=log, stderr=log, stdin=__import__("subprocess").DEVNULL)
            finally:
                log.close()
            self.kc = self.km.client()
            self.kc.start_channels()
            await self.kc.wait_for_ready(timeout=self.startup_timeout)
        except Exception as exc:  # a kernel that cannot start: the run's outcome says why
            self.failure = f"the kernel did not start ({type(exc).__name__}: {exc}){self._log_tail()}"

    def _log_tail(self, size=2000):
        try:
            with open(self.log_path, "rb") as fh:
                fh.seek(max(0, os.path.getsize(self.log_path) - size))
                lines = fh.read().decode("utf-8", "replace").strip().splitlines()
        except OSError:
            return ""
        return f"; its last words: {lines[-1][:200]}" if lines else ""

    async def execute(self, nb, timeout, output_limit, grace=5.0, stopping=lambda: False):
        """Execute every code cell of ``nb`` (in place); return a :class:`RunOutcome`.

        A cell is interrupted after ``timeout`` s, and stopped (kernel and all) if it is still
        running ``grace`` s later (at most half the timeout: nbclient interrupts again after
        another ``timeout``).
        """
        grace = min(grace, 0.5 * timeout)  # ``stopping()``: the batch is being stopped (Ctrl-C)
        from nbclient.exceptions import DeadKernelError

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
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            # nbclient turns any cancellation of a cell into DeadKernelError: so at the deadline the kernel is
            # killed, and the flag tells that death from the others
            overdue = {"hit": False}

            def stop_overdue():
                overdue["hit"] = True
                asyncio.ensure_future(self._kill())

            watchdog = asyncio.get_running_loop().call_later(timeout + grace, stop_overdue)
            try:
                await client.async_execute_cell(cell, index, execution_count=client.code_cells_executed + 1)
            except _OutputLimitExceeded as exc:
                await self.stop()
                return RunOutcome("error", str(exc), outcome.cells_run)
            except DeadKernelError:
                if stopping():  # nbclient reports a cancelled cell as a dead kernel
                    raise asyncio.CancelledError() from None
                if overdue["hit"]:
                    return RunOutcome("timeout", f"cell {index + 1} ran longer than {timeout:g} s and ignored the "
                                                 "interrupt: the kernel was stopped", outcome.cells_run)
                return RunOutcome("error", await self._death(index, kills_before), outcome.cells_run)
            finally:
                watchdog.cancel()
            outcome.cells_run += 1
            errors = [o for o in cell.get("outputs", []) if o.get("output_type") == "error"]
            if errors and outcome.status == "ok":
                name, value = errors[0].get("ename", "an error"), str(errors[0].get("evalue", ""))
                if name == "KeyboardInterrupt":  # interrupted at the timeout; the cells after it still run
                    outcome.status, outcome.reason = "timeout", f"cell {index + 1} ran longer than {timeout:g} s"
                else:
                    outcome.status = "error"
                    outcome.reason = f"cell {index + 1} raised {name}: {value}"[:300]
                    if name == "MemoryError":
                        outcome.reason += f" (the memory limit is {self.sandbox.limits.memory / 2**30:g} GiB)"
        return outcome

    async def _death(self, index, kills_before):
        code = await self.km.provisioner.poll() if self.km and self.km.provisioner else None
        limits = self.sandbox.limits
        if self.sandbox.oom_kills() > kills_before:
            return f"the kernel was killed in cell {index + 1}: it exceeded the memory limit of {limits.memory / 2**30:g} GiB"
        if code in (152, -24):  # SIGXCPU
            return f"the kernel was stopped in cell {index + 1}: it used up its {limits.cpu_seconds} s of CPU time"
        return f"the kernel died in cell {index + 1}" + (f" (exit code {code})" if code is not None else "")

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
