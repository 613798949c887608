"""What one episode will cost, estimated before it starts, so that an absurd scenario (a
planner horizon of a billion steps, an episode of 10¹⁵ steps) is one line in milliseconds
instead of hours of CPU or a machine out of memory.

The estimate is in planner evaluations: ``episode.steps`` times the product of the fields a
domain declares as its cost per step (``cost=`` when it registers; the driving planner's
``horizon`` and ``iterations``). The ceiling, :data:`WORK_CEILING`, is about 45,000 times the
paper's scenario C; ``QLAP_ALLOW_HUGE=1`` lifts it for someone who means it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

from qlap_cli.errors import ScenarioError
from qlap_cli.scenario import EpisodeSpec, Scenario

#: The most planner evaluations one episode may be estimated to take (scenario C: 22,000).
WORK_CEILING = 10**9
#: Set to 1 to run a scenario over the ceiling anyway.
ALLOW_HUGE = "QLAP_ALLOW_HUGE"


def cost_factors(scn: Scenario, declared: Mapping[str, Any]) -> list[tuple[str, int, int]]:
    """``(field, value, default)`` for the episode's length and each field the domain declared
    (``{"simulation.planner.horizon": 5, ...}``), read from the scenario (a missing or
    malformed value counts at its default: the domain's own checks name it)."""
    factors = [("episode.steps", scn.episode.steps, EpisodeSpec().steps)]
    for key, default in declared.items() if isinstance(declared, Mapping) else ():
        if not (isinstance(key, str) and isinstance(default, int) and default >= 1):
            continue  # a plugin's malformed declaration: no estimate from it
        value: Any = {"simulation": scn.simulation}
        for part in key.split("."):
            value = value.get(part) if isinstance(value, Mapping) else None
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            value = default
        factors.append((key, value, default))
    return factors


def check_episode_cost(scn: Scenario, declared: Mapping[str, Any]) -> None:
    """A :class:`~qlap_cli.errors.ScenarioError` naming the field that makes ``scn``'s
    episode cost more than :data:`WORK_CEILING` planner evaluations (unless
    ``QLAP_ALLOW_HUGE=1``)."""
    if os.environ.get(ALLOW_HUGE, "").strip() == "1":
        return
    factors = cost_factors(scn, declared)
    work = math.prod(value for _, value, _ in factors)
    if work <= WORK_CEILING:
        return
    field, value, default = max(factors, key=lambda f: f[1] / f[2])
    others = " × ".join(f"{k.rsplit('.', 1)[-1]} {v:,}" for k, v, _ in factors if k != field)
    raise ScenarioError(
        scn.path,
        field,
        f"{value:,} makes one episode about {work:.1e} planner evaluations ({others} with it), "
        f"over qlap's ceiling of {WORK_CEILING:.0e} (its default is {default:,}); lower it, or "
        f"set {ALLOW_HUGE}=1 to run it anyway",
    )
