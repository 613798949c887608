"""What runs inside a sweep's worker processes: one :class:`Job` in, its result rows out.

Scenarios, domains and backends are built once per process and reused across its jobs.
"""

from __future__ import annotations

import time
from functools import cache
from typing import Any

from qlap_cli.sweep.plan import Job, SweepSettings
from qlap_cli.sweep.results import result_columns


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

    Any exception becomes a ``failed`` row, so one bad episode never ends a sweep; an episode
    whose corrections fell back is ``degraded``, with the fallbacks' count and reasons.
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
        base = result_columns(result.as_dict(), round(time.perf_counter() - started, 4))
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
