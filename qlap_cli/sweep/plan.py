"""The grid of a sweep: every (scenario, method, utterance, seed) as one :class:`Job`.

Rules that use no language run once per (scenario, seed) and are reported under every
utterance. Each job carries a fingerprint of what its numbers depend on, so a resumed sweep
re-runs what changed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import QlapError
from qlap_cli.fields import load_yaml

# The authors' seed derivation (numpy legacy generator seeded 859): --seed-list paper gives
# their five.
PAPER_SEED_BASE = 859
PAPER_SEED_COUNT = 5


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
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise QlapError(
            f"--utterances {spec}: is not UTF-8 text (byte 0x{err.object[err.start]:02x} at "
            f"offset {err.start}); save it as UTF-8"
        ) from None
    except OSError as err:
        raise QlapError(f"--utterances {spec}: cannot read the file ({err.strerror})") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            data = load_yaml(text)
        except (yaml.YAMLError, RecursionError) as err:
            detail = getattr(err, "problem", None) or err
            raise QlapError(f"--utterances {spec}: not valid YAML ({detail})") from None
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
    seeds: Sequence[int] | int,
    *,
    backend: str | None = None,
    model: str | None = None,
    api_base: str | None = None,
    regret: bool = False,
) -> list[Job]:
    """All episodes of a sweep, language-free rules once per (scenario, seed).

    ``seeds`` is a list for every scenario, or a count N: each scenario's own seed and the
    N − 1 after it. Each job carries a fingerprint of what its numbers depend on (the
    scenario file's bytes, the code of qlap, the domain, the rule and the backend, the
    plugins' versions, whether regret is computed, and for language rules the backend, model
    and server), so a rerun after a change re-runs the episodes it changed instead of keeping
    stale rows.
    """
    from qlap_cli.provenance import code_fingerprint

    jobs = []
    for scn in scenarios:
        words = utterances if utterances is not None else list(scn.utterances)
        content = Path(scn.path).read_bytes() if scn.path else b""
        chosen = backend or scn.llm.backend
        lm = f"{chosen}:{model or scn.llm.model or ''}@{api_base or scn.llm.api_base or ''}"
        own = [scn.seed + i for i in range(seeds)] if isinstance(seeds, int) else list(seeds)
        for upd in methods:
            code = code_fingerprint(scn.domain, upd, chosen if upd.uses_language else None)
            mark = _fingerprint(content, upd.name, lm if upd.uses_language else "", code, regret)
            for seed in own:
                if upd.uses_language:
                    jobs += [
                        Job(scn.name, str(scn.path), upd.name, u, seed, (u,), mark) for u in words
                    ]
                else:
                    jobs.append(
                        Job(scn.name, str(scn.path), upd.name, None, seed, tuple(words), mark)
                    )
    return jobs


def _fingerprint(content: bytes, method: str, backend: str, code: str, regret: bool) -> str:
    digest = hashlib.sha256(content)
    digest.update(f"\0{method}\0{backend}\0{code}".encode("utf-8", "surrogatepass"))
    if regret:  # without, a sweep's fingerprints stay as they were before regret counted
        digest.update(b"\0regret")
    return digest.hexdigest()[:12]
