"""The worker processes of a sweep: never more than there are jobs, and never outliving it.

Workers ignore Ctrl-C (the terminal sends it to the whole process group): the parent alone
answers it, with one line, and ends them. Each worker also watches its parent and exits as soon
as the parent is gone, so a sweep killed with SIGTERM or SIGKILL leaves no worker running on.

A worker that dies itself (the out-of-memory killer, ``kill -9``, a crash in compiled code)
breaks a :class:`ProcessPoolExecutor`: every job it still held fails with
``BrokenProcessPool`` and the other workers are terminated. :class:`WorkerPool` records which
job each worker last started (a file named by its pid), so the sweep can tell the job that was
running on the dead worker (:meth:`WorkerPool.death_of`) from the ones that were only caught in
the break, and run those again on a fresh pool.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures import process as futures_process
from itertools import count
from pathlib import Path
from typing import Any

PARENT_POLL_S = 0.2


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _block_sigint() -> None:
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _unblock_sigint() -> None:
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _ignore_sigint_then_unblock() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _unblock_sigint()


# A forked worker starts with the parent's Ctrl-C handler; a Ctrl-C arriving before the
# initializer runs would raise inside multiprocessing's start-up code and print a traceback.
# SIGINT is blocked across the fork: the parent receives a pending one right after, the child
# discards it once it ignores SIGINT.
if hasattr(os, "register_at_fork"):
    os.register_at_fork(
        before=_block_sigint,
        after_in_parent=_unblock_sigint,
        after_in_child=_ignore_sigint_then_unblock,
    )


def _start_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _tracked(markers: str, tag: int, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a worker, after noting that this process started job ``tag``."""
    Path(markers, str(os.getpid())).write_text(str(tag))
    return fn(*args)


class WorkerPool(ProcessPoolExecutor):
    """A process pool that can say which of its jobs a dead worker was running."""

    def __init__(self, workers: int, mp_context: Any = None) -> None:
        super().__init__(max_workers=workers, mp_context=mp_context, initializer=_start_worker)
        self._markers = tempfile.mkdtemp(prefix="qlap-workers-")
        self._tags: dict[Future, int] = {}
        self._next = count()
        # The executor's own table of its processes, kept: shutdown() drops its reference.
        self._workers = self._processes

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        tag = next(self._next)
        future = super().submit(_tracked, self._markers, tag, fn, *args, **kwargs)
        self._tags[future] = tag
        return future

    def death_of(self, future: Future) -> str | None:
        """Why the worker that was running ``future``'s job died, or ``None`` when the job was
        only caught in the break (queued, or on a worker the broken pool itself terminated)."""
        tag = self._tags.get(future)
        for pid, process in list(self._workers.items()):
            code = process.exitcode
            if code is None or code == -signal.SIGTERM:  # alive, or ended by the broken pool
                continue
            try:
                started = int(Path(self._markers, str(pid)).read_text())
            except (OSError, ValueError):
                continue
            if started == tag:
                return describe_exit(code)
        return None

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        super().shutdown(wait=wait, cancel_futures=cancel_futures)
        shutil.rmtree(self._markers, ignore_errors=True)


def describe_exit(code: int) -> str:
    """A worker's exit code in words: ``killed by signal 9 (SIGKILL …)`` or ``exit code 1``."""
    if code >= 0:
        return f"the worker process running it exited with code {code}"
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = f"signal {-code}"
    why = " (sent by kill -9 or the out-of-memory killer)" if -code == signal.SIGKILL else ""
    return f"the worker process running it was killed by {name}{why}"


def process_pool(workers: int, *, fork: bool = False) -> WorkerPool:
    """A pool of ``workers`` processes (forked where ``fork`` and the platform allow)."""
    context = None
    if fork and "fork" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("fork")
    return WorkerPool(max(1, workers), mp_context=context)


def stop(executor: Executor) -> None:
    """End ``executor`` now: queued jobs cancelled, running worker processes killed (a job
    stuck on a silent server would otherwise hold the exit forever)."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        if process.is_alive():
            process.kill()
    manager = getattr(executor, "_executor_manager_thread", None)
    executor.shutdown(wait=False, cancel_futures=True)
    if manager is not None:
        # Its workers are dead, so it ends at once. The interpreter's exit hook would still
        # wake it through a pipe its end has closed, printing "Bad file descriptor" at exit.
        manager.join(timeout=5)
        futures_process._threads_wakeups.pop(manager, None)
