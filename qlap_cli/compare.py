"""Sweeps: every (scenario, method, utterance, seed) as one episode, in parallel, resumable.

Results go to ``results.csv`` as each episode finishes; the file is rewritten atomically, so an
interrupted sweep leaves a valid file and a rerun skips what is done. Rules that use no
language run once per (scenario, seed) and are reported under every utterance.
"""

from __future__ import annotations

import csv
import hashlib
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import QlapError

RESULTS = "results.csv"
KEY_COLUMNS = ("scenario", "method", "utterance", "seed")
TEXT_COLUMNS = (*KEY_COLUMNS, "status", "error", "fallback_reasons", "fingerprint")
# The authors' seed derivation (numpy legacy generator seeded 859), so --seeds 5 gives their five.
PAPER_SEED_BASE = 859


def paper_seeds(n: int) -> list[int]:
    """The first ``n`` seeds of the authors' sweep (n = 5 gives 674346514, 471280259, ...)."""
    return [int(s) for s in np.random.RandomState(PAPER_SEED_BASE).randint(0, 10**9, n)]


def read_utterances(spec: str) -> list[str] | None:
    """``paper`` (``None``: each scenario's own list) or a file of utterances (text or YAML)."""
    if spec == "paper":
        return None
    path = Path(spec)
    if not path.is_file():
        raise QlapError(f"--utterances {spec}: no such file; pass 'paper' or a .txt/.yaml file")
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError:
            raise QlapError(f"--utterances {spec}: not valid YAML") from None
        if not isinstance(data, list) or not all(isinstance(u, str) and u.strip() for u in data):
            raise QlapError(f"--utterances {spec}: must be a YAML list of non-empty strings")
        items = [u.strip() for u in data]
    else:
        items = [line.strip() for line in text.splitlines() if line.strip()]
    if not items:
        raise QlapError(f"--utterances {spec}: the file lists no utterances")
    return list(dict.fromkeys(items))


@dataclass(frozen=True)
class Job:
    """One episode to run; ``utterance`` is ``None`` for rules that use no language."""

    scenario: str
    scenario_path: str
    method: str
    utterance: str | None
    seed: int
    reported_under: tuple[str, ...]
    fingerprint: str = ""


@dataclass(frozen=True)
class SweepSettings:
    backend: str | None
    backend_settings: dict[str, Any]
    regret: bool


def plan(
    scenarios: Sequence[Any],
    methods: Sequence[Any],
    utterances: list[str] | None,
    seeds: Sequence[int],
    *,
    backend: str | None = None,
    model: str | None = None,
) -> list[Job]:
    """All episodes of a sweep, language-free rules once per (scenario, seed).

    Each job carries a fingerprint of what its numbers depend on (the scenario file's bytes,
    and for language rules the backend and model), so a rerun after an edit re-runs the
    episodes it changed instead of keeping stale rows.
    """
    jobs = []
    for scn in scenarios:
        words = utterances if utterances is not None else list(scn.utterances)
        content = Path(scn.path).read_bytes() if scn.path else b""
        lm = f"{backend or scn.llm.backend}:{model or scn.llm.model or ''}"
        for upd in methods:
            mark = _fingerprint(content, upd.name, lm if upd.uses_language else "")
            for seed in seeds:
                if upd.uses_language:
                    jobs += [
                        Job(scn.name, str(scn.path), upd.name, u, seed, (u,), mark) for u in words
                    ]
                else:
                    jobs.append(
                        Job(scn.name, str(scn.path), upd.name, None, seed, tuple(words), mark)
                    )
    return jobs


def _fingerprint(content: bytes, method: str, backend: str) -> str:
    digest = hashlib.sha256(content)
    digest.update(f"\0{method}\0{backend}".encode())
    return digest.hexdigest()[:12]


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    return tuple(str(row[k]) for k in KEY_COLUMNS)


def job_keys(job: Job) -> list[tuple[str, ...]]:
    return [(job.scenario, job.method, u, str(job.seed)) for u in job.reported_under]


# --- inside worker processes ----------------------------------------------------------------


@cache
def _scenario_and_domain(path: str) -> tuple[Any, Any]:
    from qlap_cli import assemble

    scn = assemble.scenario(path)
    return scn, assemble.domain(scn)


@cache
def _backend(path: str, name: str | None, settings: tuple[tuple[str, Any], ...]) -> Any:
    from qlap_cli import assemble

    scn, _ = _scenario_and_domain(path)
    return assemble.backend(scn, name, **dict(settings))


@cache
def _oracle(path: str, seed: int) -> Any:
    from qlap_cli import assemble, runner

    scn, dom = _scenario_and_domain(path)
    return runner.run(scn, dom, assemble.updater("oracle"), None, seed=seed)


def run_job(job: Job, settings: SweepSettings) -> list[dict[str, Any]]:
    """Run one episode and return its result rows (one per utterance it is reported under).

    Any exception becomes a ``failed`` row, so one bad episode never ends a sweep.
    """
    started = time.perf_counter()
    try:
        from qlap_cli import assemble, runner

        scn, dom = _scenario_and_domain(job.scenario_path)
        upd = assemble.updater(job.method)
        lm = None
        if upd.uses_language:
            frozen = tuple(sorted(settings.backend_settings.items()))
            lm = _backend(job.scenario_path, settings.backend, frozen)
        result = runner.run(scn, dom, upd, lm, utterance=job.utterance, seed=job.seed)
        if settings.regret:
            runner.with_regret(result, _oracle(job.scenario_path, job.seed))
        data = result.as_dict()
        base = {
            "status": "ok",
            "error": "",
            "nmse": data["nmse"],
            "nmse_mean": data["nmse_mean"],
            **{f"nmse_after_{i + 1}": x for i, x in enumerate(data["nmse_per_update"])},
            "regret": data.get("regret", ""),
            "fallbacks": len(data["fallbacks"]),
            "fallback_reasons": " | ".join(f["reason"] for f in data["fallbacks"]),
            "wall_s": round(time.perf_counter() - started, 4),
            **{f"w_{k}": v for k, v in data["final_weights"].items()},
        }
    except Exception as err:  # noqa: BLE001 - a sweep records any episode failure and goes on
        message = " ".join(f"{type(err).__name__}: {err}".split())
        base = {
            "status": "failed",
            "error": message,
            "wall_s": round(time.perf_counter() - started, 4),
        }
    return [
        {
            "scenario": job.scenario,
            "method": job.method,
            "utterance": u,
            "seed": job.seed,
            **base,
            "fingerprint": job.fingerprint,
        }
        for u in job.reported_under
    ]


# --- results file ---------------------------------------------------------------------------


def read_results(path: Path) -> list[dict[str, Any]]:
    """Rows of a results.csv (numbers parsed back), or an empty list if there is none yet."""
    if not path.exists():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except (OSError, csv.Error, UnicodeDecodeError) as err:
        raise QlapError(
            f"{path}: cannot read the results ({err}); move it away to start afresh"
        ) from None
    if rows and not set(KEY_COLUMNS) <= set(rows[0]):
        raise QlapError(f"{path}: is not a qlap results file (no {', '.join(KEY_COLUMNS)} columns)")
    # Keys and labels stay text (an utterance or a fingerprint may look like a number).
    return [{k: (v if k in TEXT_COLUMNS else _number(v)) for k, v in row.items()} for row in rows]


def _number(text: str | None) -> Any:
    """A CSV cell back as int or float where it is one; blanks and text stay as they are."""
    if not text:
        return text
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text else value


def write_results(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    from qlap_cli.outputs import atomic_write_text, csv_text

    rows = list(rows)
    columns: dict[str, None] = dict.fromkeys([*KEY_COLUMNS, "status", "error", "nmse", "nmse_mean"])
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = [{c: row.get(c, "") for c in columns} for row in rows]
    atomic_write_text(path, csv_text(table))


# --- the sweep ------------------------------------------------------------------------------


@dataclass
class SweepOutcome:
    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    failed: int


def sweep(
    jobs: list[Job],
    settings: SweepSettings,
    out_dir: Path,
    *,
    executor: Executor,
    on_start: Callable[[int], None] | None = None,
    on_done: Callable[[Job, list[dict[str, Any]]], None] | None = None,
) -> SweepOutcome:
    """Run the jobs not already done in ``out_dir/results.csv``, writing after each one.

    ``on_start(skipped)`` is told how many jobs were already done; ``on_done`` hears each
    finished job with its rows.
    """
    path = out_dir / RESULTS
    existing = {row_key(r): r for r in read_results(path)}

    def done(job: Job) -> bool:
        rows_of = [existing.get(k) for k in job_keys(job)]
        return all(
            r is not None
            and r.get("status") == "ok"
            and str(r.get("fingerprint")) == job.fingerprint
            for r in rows_of
        )

    todo = [j for j in jobs if not done(j)]
    if on_start is not None:
        on_start(len(jobs) - len(todo))
    rows = dict(existing)
    failed = 0
    pending: set[Future] = set()
    by_future: dict[Future, Job] = {}
    try:
        for job in todo:
            future = executor.submit(run_job, job, settings)
            by_future[future] = job
            pending.add(future)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                job = by_future.pop(future)
                new_rows = future.result()
                failed += sum(r["status"] != "ok" for r in new_rows)
                rows.update({row_key(r): r for r in new_rows})
                write_results(path, _ordered(rows, jobs))
                if on_done is not None:
                    on_done(job, new_rows)
    except BaseException:
        for future in pending:
            future.cancel()
        raise
    planned = {k for j in jobs for k in job_keys(j)}
    return SweepOutcome(
        rows=[r for r in _ordered(rows, jobs) if row_key(r) in planned],
        ran=len(todo),
        skipped=len(jobs) - len(todo),
        failed=failed,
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
