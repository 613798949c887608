"""From what a person does with a device to a domain's control.

Every input device reports :class:`Axes` in [-1, 1] from the person's point of view
(``forward``: push/accelerate, ``right``: steer or move right, ``up``: lift); a
:class:`ControlMap` turns them into the control the domain's dynamics take.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from qlap_cli.api import Axes, QlapError

__all__ = ["Axes", "ControlMap", "control_map", "control_size", "live_controls", "step_seconds"]


class ControlMap(Protocol):
    """What a domain's ``live_controls()`` returns: the control's length, the seconds one
    step takes (the window's real-time pace) and the control for the person's axes."""

    size: int
    dt: float

    def control(self, axes: Axes, world: Any) -> np.ndarray:
        """The domain control for ``axes`` in ``world`` (all zero axes: the neutral input)."""


def live_controls(domain: Any) -> ControlMap | None:
    """The domain's control map (its optional ``live_controls()``, see docs/domains.md), or
    ``None`` for a domain that offers none."""
    offer = getattr(domain, "live_controls", None)
    if offer is None:
        return None
    controls = offer()
    size, dt = getattr(controls, "size", None), getattr(controls, "dt", None)
    if not callable(getattr(controls, "control", None)) or not isinstance(size, int) or size < 1:
        raise QlapError(
            f"{_name(domain)}: live_controls() returned {type(controls).__name__}; return an "
            "object with size (the number of controls), dt (seconds per step) and "
            "control(axes, world) (see docs/domains.md)"
        )
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not dt > 0:
        raise QlapError(f"{_name(domain)}: live_controls().dt is {dt!r}; give seconds per step")
    return controls


def step_seconds(domain: Any) -> float | None:
    """Seconds of one step (the real-time pace), ``None`` if the domain does not say."""
    controls = live_controls(domain)
    return None if controls is None else float(controls.dt)


def control_size(domain: Any) -> int | None:
    """How many numbers the domain's control has, ``None`` if it does not say."""
    controls = live_controls(domain)
    return None if controls is None else controls.size


def control_map(domain_name: str, domain: Any) -> ControlMap:
    """The domain's control map, or a one-line error for a domain without one."""
    controls = live_controls(domain)
    if controls is None:
        raise QlapError(
            f"--input: the '{domain_name}' domain offers no live controls (a live_controls() "
            "method, see docs/domains.md); use --input script:FILE"
        )
    return controls


def _name(domain: Any) -> str:
    return getattr(domain, "label", None) or type(domain).__name__
