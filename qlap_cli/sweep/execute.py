"""Running a sweep: the jobs not yet done, in parallel, each finished one written at once.

A rerun skips jobs whose rows are ``ok`` with the same fingerprint, so an interrupted sweep
resumes where it stopped and rows that were ``degraded`` or ``failed`` are run again.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qlap_cli.sweep.plan import Job, SweepSettings
from qlap_cli.sweep.pool import stop
from qlap_cli.sweep.results import RESULTS, job_keys, read_results, row_key, write_results
from qlap_cli.sweep.worker import run_job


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
    writing after each one.

    ``make_executor(n)`` gives the executor for the ``n`` jobs to run (never called when none
    are left); if the sweep is interrupted, its running workers are stopped at once.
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
        try:
            pending: set[Future] = set()
            by_future: dict[Future, Job] = {}
            for job in todo:
                future = executor.submit(run_job, job, settings)
                by_future[future] = job
                pending.add(future)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    job = by_future.pop(future)
                    new_rows = future.result()
                    rows.update({row_key(r): r for r in new_rows})
                    write_results(path, _ordered(rows, jobs))
                    if on_done is not None:
                        on_done(job, new_rows)
        except BaseException:
            stop(executor)
            raise
        executor.shutdown()
    planned = {k for j in jobs for k in job_keys(j)}
    return SweepOutcome(
        rows=[r for r in _ordered(rows, jobs) if row_key(r) in planned],
        ran=len(todo),
        skipped=len(jobs) - len(todo),
    )


def _ordered(rows: dict[tuple, dict[str, Any]], jobs: list[Job]) -> list[dict[str, Any]]:
    """Rows in plan order; rows of an earlier, different sweep in the same file stay at the end."""
    order = [k for j in jobs for k in job_keys(j)]
    known = set(order)
    return [rows[k] for k in order if k in rows] + [r for k, r in rows.items() if k not in known]


def default_workers() -> int:
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )
