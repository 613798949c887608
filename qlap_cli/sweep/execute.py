"""Running a sweep: the jobs not yet done, in parallel, their rows written as they finish.

A rerun skips jobs whose rows are ``ok`` with the same fingerprint, so an interrupted sweep
resumes where it stopped and rows that were ``degraded`` or ``failed`` are run again.

A worker process that dies (``kill -9``, the out-of-memory killer) breaks its pool: the job it
was running becomes ``failed`` rows naming the signal, the jobs only caught in the break run
again on a fresh pool, and the sweep goes on to its summary.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import Any

from qlap_cli.sweep.plan import Job, SweepSettings
from qlap_cli.sweep.pool import stop
from qlap_cli.sweep.results import RESULTS, ResultsWriter, job_keys, read_results, row_key
from qlap_cli.sweep.worker import failed_rows, run_job

#: A job caught this many times in the break of a pool (a worker dying beside it) fails, so a
#: sweep always ends even if the dead worker's own job cannot be told apart.
MAX_BREAKS = 3


@dataclass
class SweepOutcome:
    rows: list[dict[str, Any]]
    ran: int
    skipped: int


def sweep(
    jobs: list[Job],
    settings: SweepSettings,
    out_dir: Path,
    *,
    make_executor: Callable[[int], Executor],
    force: bool = False,
    on_start: Callable[[int], None] | None = None,
    on_done: Callable[[Job, list[dict[str, Any]]], None] | None = None,
    warn: Callable[[str], None] | None = None,
) -> SweepOutcome:
    """Run the jobs not already done in ``out_dir/results.csv`` (all of them with ``force``),
    writing as they finish.

    ``make_executor(n)`` gives the executor for the ``n`` jobs to run (never called when none
    are left); if the sweep is interrupted, its running workers are stopped at once. An
    executor with a ``max_in_flight`` (Ray) is handed at most that many jobs at a time.
    ``on_start(skipped)`` is told how many jobs were already done; ``on_done`` hears each
    finished job with its rows; ``warn`` each line of results.csv that had to be ignored.
    """
    path = out_dir / RESULTS
    existing = {row_key(r): r for r in read_results(path, warn=warn)}

    def done(job: Job) -> bool:
        rows_of = [existing.get(k) for k in job_keys(job)]
        return all(
            r is not None
            and r.get("status") == "ok"
            and str(r.get("fingerprint")) == job.fingerprint
            for r in rows_of
        )

    todo = list(jobs) if force else [j for j in jobs if not done(j)]
    if on_start is not None:
        on_start(len(jobs) - len(todo))
    rows = dict(existing)
    if todo:
        executor = make_executor(len(todo))
        writer = ResultsWriter(path, lambda: _ordered(rows, jobs))
        pending: set[Future] = set()
        by_future: dict[Future, tuple[Job, Executor]] = {}
        caught: dict[int, int] = {}  # id(job): how many pool breaks it was caught in
        waiting = iter(todo)
        left = len(todo)  # jobs without rows yet: the size of a replacement pool

        def submit(job: Job) -> None:
            future = executor.submit(run_job, job, settings)
            by_future[future] = (job, executor)
            pending.add(future)

        def record(job: Job, new_rows: list[dict[str, Any]]) -> None:
            nonlocal left
            left -= 1
            rows.update({row_key(r): r for r in new_rows})
            writer.add(new_rows)
            if on_done is not None:
                on_done(job, new_rows)

        try:
            for job in islice(waiting, getattr(executor, "max_in_flight", None) or len(todo)):
                submit(job)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                deaths: dict[Future, str | None] = {}
                if any(isinstance(f.exception(), BrokenProcessPool) for f in finished):
                    # A broken pool fails all its jobs at once: collect them, keep its account
                    # of which one its dead worker ran, then replace it.
                    ours = {f for f in pending if by_future[f][1] is executor}
                    finished |= wait(ours).done
                    pending -= ours
                    deaths = {
                        f: _death_of(executor, f)
                        for f in finished
                        if isinstance(f.exception(), BrokenProcessPool)
                    }
                    stop(executor)
                    executor = make_executor(left)
                retried = 0
                for future in finished:
                    job, _ = by_future.pop(future)
                    if future not in deaths:
                        record(job, future.result())
                        continue
                    reason = deaths[future]
                    caught[id(job)] = caught.get(id(job), 0) + 1
                    if reason is None and caught[id(job)] >= MAX_BREAKS:
                        reason = f"its worker pool broke {MAX_BREAKS} times while it ran"
                    if reason is None:
                        submit(job)
                        retried += 1
                    else:
                        record(job, failed_rows(job, f"WorkerDied: {reason}", 0.0))
                for job in islice(waiting, max(0, len(finished) - retried)):
                    submit(job)
        except BaseException:
            stop(executor)
            raise
        finally:
            writer.close()
        executor.shutdown()
    planned = {k for j in jobs for k in job_keys(j)}
    return SweepOutcome(
        rows=[r for r in _ordered(rows, jobs) if row_key(r) in planned],
        ran=len(todo),
        skipped=len(jobs) - len(todo),
    )


def _death_of(executor: Executor, future: Future) -> str | None:
    """Why ``future``'s worker died (:meth:`~qlap_cli.sweep.pool.WorkerPool.death_of`), or
    ``None`` when its job was only caught in the break and should run again."""
    death_of = getattr(executor, "death_of", None)
    return death_of(future) if death_of is not None else None


def _ordered(rows: dict[tuple, dict[str, Any]], jobs: list[Job]) -> list[dict[str, Any]]:
    """Rows in plan order; rows of an earlier, different sweep in the same file stay at the end."""
    order = [k for j in jobs for k in job_keys(j)]
    known = set(order)
    return [rows[k] for k in order if k in rows] + [r for k, r in rows.items() if k not in known]


def default_workers() -> int:
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )
