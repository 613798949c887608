"""The worker processes of a sweep: never more than there are jobs, and never outliving it.

Workers ignore Ctrl-C (the terminal sends it to the whole process group): the parent alone
answers it, with one line, and ends them. Each worker also watches its parent and exits as soon
as the parent is gone, so a sweep killed with SIGTERM or SIGKILL leaves no worker running on.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import Executor, ProcessPoolExecutor

PARENT_POLL_S = 0.2


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _start_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def process_pool(workers: int, *, fork: bool = False) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes (forked where ``fork`` and the platform allow)."""
    context = None
    if fork and "fork" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("fork")
    return ProcessPoolExecutor(
        max_workers=max(1, workers), mp_context=context, initializer=_start_worker
    )


def stop(executor: Executor) -> None:
    """End ``executor`` now: queued jobs cancelled, running worker processes killed (a job
    stuck on a silent server would otherwise hold the exit forever)."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        if process.is_alive():
            process.kill()
    executor.shutdown(wait=False, cancel_futures=True)
