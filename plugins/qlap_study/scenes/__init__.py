"""Each domain's picture in the play window: ``paint(surface, world, robot_world)``.

A domain brings its own by having a ``live_scene(scenario)`` method (docs/domains.md; qlap's
driving and robosuite domains do). A domain without one gets :class:`FactsScene`, its
``describe()`` facts as text.
"""

from __future__ import annotations

from typing import Any


class FactsScene:
    """The ego's facts (``Domain.describe``) as lines of text, for domains with no picture."""

    def __init__(self, domain: Any, scenario: Any) -> None:
        import pygame

        self.domain = domain
        self.font = pygame.font.Font(None, 26)

    def paint(self, surface: Any, world: Any, robot_world: Any | None) -> None:
        surface.fill((30, 30, 30))
        for i, (key, value) in enumerate(self.domain.describe(world).items()):
            text = f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}"
            surface.blit(self.font.render(text, True, (230, 230, 230)), (20, 20 + 30 * i))


def scene_for(domain: Any, scenario: Any) -> Any:
    """The domain's own scene (``live_scene(scenario)``), else its facts as text."""
    own = getattr(domain, "live_scene", None)
    if own is not None:
        return own(scenario)
    return FactsScene(domain, scenario)
