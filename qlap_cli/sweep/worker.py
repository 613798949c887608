"""What runs inside a sweep's worker processes: one :class:`Job` in, its result rows out.

Scenarios, domains and backends are built once per process and reused across its jobs; so
are the oracle's episodes and θ*'s replays, which every rule's job on a seed shares.
"""

from __future__ import annotations

import json
import time
from functools import cache
from typing import Any

from qlap_cli.sweep.plan import Job, Setting, SweepSettings
from qlap_cli.sweep.results import result_columns

_DOMAINS: dict[tuple[str, str], Any] = {}
_REPLAYS: dict[tuple[Any, ...], float] = {}


@cache
def _scenario(path: str, setting: str) -> Any:
    from qlap_cli import assemble

    return assemble.scenario(path, json.loads(setting))


def _world(scn: Any) -> str:
    """What a domain is built from (settings of learning, episode or words do not matter)."""
    return json.dumps([scn.domain, scn.feature_names, scn.simulation], sort_keys=True, default=str)


def _scenario_and_domain(path: str, setting: str) -> tuple[Any, Any]:
    from qlap_cli import assemble

    scn = _scenario(path, setting)
    key = (path, _world(scn))
    if key not in _DOMAINS:
        _DOMAINS[key] = assemble.checked_domain(scn)
    return scn, _DOMAINS[key]


@cache
def _backend(path: str, setting: str, name: str | None, settings: tuple[tuple[str, Any], ...]):
    from qlap_cli import assemble

    return assemble.backend(_scenario(path, setting), name, **dict(settings))


@cache
def _oracle(path: str, setting: str, seed: int) -> Any:
    from qlap_cli import assemble, runner

    scn, dom = _scenario_and_domain(path, setting)
    return runner.run(scn, dom, assemble.updater("oracle"), None, seed=seed)


def _oracle_replay(scn: Any, dom: Any, seed: int) -> float:
    """θ*'s correction-free return on ``seed``: it depends only on the world, the episode's
    length and θ*, so every rule and setting on that world shares it."""
    from qlap_cli import runner

    key = (str(scn.path), _world(scn), scn.episode.steps, tuple(scn.ground_truth), seed)
    if key not in _REPLAYS:
        _REPLAYS[key] = runner.replay_return(scn, dom, scn.ground_truth, seed)
    return _REPLAYS[key]


def _encode(setting: Setting) -> str:
    return json.dumps([list(pair) for pair in setting])


def run_job(job: Job, settings: SweepSettings) -> list[dict[str, Any]]:
    """Run one episode and return its result rows (one per utterance it is reported under).

    Any exception becomes a ``failed`` row, so one bad episode never ends a sweep; an episode
    whose corrections fell back is ``degraded``, with the fallbacks' count and reasons.
    """
    started = time.perf_counter()
    try:
        from qlap_cli import assemble
        from qlap_cli.evaluation import evaluate

        setting = _encode(job.setting)
        scn, dom = _scenario_and_domain(job.scenario_path, setting)
        upd = assemble.updater(job.method)
        lm = None
        if upd.uses_language:
            frozen = tuple(sorted(settings.backend_settings.items()))
            lm = _backend(job.scenario_path, setting, settings.backend, frozen)
        result = evaluate(
            scn,
            upd,
            lm,
            domain=dom,
            utterance=job.utterance,
            seed=job.seed,
            regret=settings.regret,
            replay_seeds=settings.replay_seeds,
            oracle=lambda seed: _oracle(job.scenario_path, setting, seed),
            oracle_return=lambda seed: _oracle_replay(scn, dom, seed),
        )
        base = result_columns(result.as_dict(), round(time.perf_counter() - started, 4))
    except Exception as err:  # noqa: BLE001 - a sweep records any episode failure and goes on
        message = " ".join(f"{type(err).__name__}: {err}".split())
        return failed_rows(job, message, time.perf_counter() - started)
    return _rows(job, base)


def failed_rows(job: Job, message: str, seconds: float) -> list[dict[str, Any]]:
    """The rows of a job that failed with ``message`` after ``seconds``."""
    return _rows(job, {"status": "failed", "error": message, "wall_s": round(seconds, 4)})


def _rows(job: Job, base: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {
            "scenario": job.scenario,
            "method": job.method,
            "human": job.human,
            "overrides": job.overrides,
            "utterance": u,
            "seed": job.seed,
            **base,
            "fingerprint": job.fingerprint,
        }
        for u in job.reported_under
    ]
