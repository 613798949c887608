"""Input devices: each reports :class:`~qlap_study.controls.Axes` from the person's point of
view. The keyboard and joysticks come through pygame (the window pumps their events); the
SpaceMouse through robosuite's own device class. Hardware cannot be tested here: the
mappings below are tested with fake devices.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from qlap_cli.errors import MissingExtraError, QlapError
from qlap_study.controls import Axes

# Keys by name (pygame's key names), so this module imports without pygame.
KEY_DIRECTIONS = {
    "up": ("forward", 1),
    "w": ("forward", 1),
    "down": ("forward", -1),
    "s": ("forward", -1),
    "right": ("right", 1),
    "d": ("right", 1),
    "left": ("right", -1),
    "a": ("right", -1),
    "page up": ("up", 1),
    "r": ("up", 1),
    "page down": ("up", -1),
    "f": ("up", -1),
}
RAMP_START = 0.35  # a tap is a gentle push...
RAMP_SECONDS = 0.5  # ...growing to full over half a second of holding


class KeyboardDevice:
    """Arrows or WASD (R/F or Page Up/Down lift the arm). A held key ramps from 35 % to full
    in half a second, so a tap nudges and a hold steers hard."""

    deadzone = 0.0
    name = "keyboard"

    def __init__(
        self, held: Callable[[], Mapping[str, float]], clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.held = held  # key name -> time it went down
        self.clock = clock

    def axes(self) -> Axes:
        now = self.clock()
        totals = {"forward": 0.0, "right": 0.0, "up": 0.0}
        for name, since in self.held().items():
            if name in KEY_DIRECTIONS:
                axis, sign = KEY_DIRECTIONS[name]
                ramp = RAMP_START + (1 - RAMP_START) * (now - since) / RAMP_SECONDS
                totals[axis] += sign * min(1.0, ramp)
        return Axes(**{k: max(-1.0, min(1.0, v)) for k, v in totals.items()})


@dataclass(frozen=True)
class AxisSource:
    """One joystick axis: its index, a sign, and whether it is a pedal (released at the
    sign's +1 end, so its value runs 0 released → 1 pressed)."""

    index: int
    sign: float = 1.0
    pedal: bool = False

    def read(self, joystick: Any) -> float:
        raw = float(joystick.get_axis(self.index))
        return (1 - self.sign * raw) / 2 if self.pedal else self.sign * raw


DEFAULT_AXES = "right=0,forward=-1"
AXIS_NAMES = ("right", "forward", "up", "gas", "brake")


def parse_axes(text: str) -> dict[str, AxisSource]:
    """``--joystick-axes``: ``NAME=[-]INDEX[p]`` items, e.g. ``right=0,forward=-1`` (a
    gamepad: stick up is negative) or ``right=0,gas=2p,brake=3p`` (a wheel with pedals)."""
    out: dict[str, AxisSource] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        name, sep, spec = item.partition("=")
        spec = spec.strip()
        pedal = spec.endswith("p")
        digits = spec.removesuffix("p")
        if not sep or name.strip() not in AXIS_NAMES or not digits.lstrip("-").isdigit():
            raise QlapError(
                f"--joystick-axes {text!r}: {item!r} should be NAME=[-]INDEX[p] with NAME one "
                f"of {', '.join(AXIS_NAMES)}, e.g. right=0,gas=2p,brake=3p"
            )
        out[name.strip()] = AxisSource(
            abs(int(digits)), -1.0 if digits.startswith("-") else 1.0, pedal
        )
    if "forward" in out and ({"gas", "brake"} & set(out)):
        raise QlapError(f"--joystick-axes {text!r}: give forward, or gas and brake, not both")
    return out


class JoystickDevice:
    """Any pygame joystick: gamepads, and wheels with pedals (``gas`` − ``brake`` is
    forward). Button 0 is push-to-talk with ``--speech``."""

    deadzone = 0.12

    def __init__(self, joystick: Any, mapping: Mapping[str, AxisSource]) -> None:
        self.joystick = joystick
        self.mapping = dict(mapping)
        self.name = f"joystick: {joystick.get_name()}"
        count = joystick.get_numaxes()
        for name, source in self.mapping.items():
            if source.index >= count:
                raise QlapError(
                    f"--joystick-axes: {name} is axis {source.index}, but "
                    f"{joystick.get_name()} has axes 0-{count - 1}"
                )

    def _axis(self, name: str) -> float:
        source = self.mapping.get(name)
        return 0.0 if source is None else source.read(self.joystick)

    def axes(self) -> Axes:
        forward = self._axis("forward") + self._axis("gas") - self._axis("brake")
        values = {"forward": forward, "right": self._axis("right"), "up": self._axis("up")}
        # Below the deadzone an axis is at rest: a worn stick must not start a correction.
        return Axes(**{k: 0.0 if abs(v) <= self.deadzone else max(-1.0, min(1.0, v))
                       for k, v in values.items()})  # fmt: skip

    def talking(self) -> bool:
        return self.joystick.get_numbuttons() > 0 and bool(self.joystick.get_button(0))


class SpaceMouseDevice:
    """A 3Dconnexion SpaceMouse through robosuite's ``SpaceMouse`` driver (robosuite domain).

    Its first three channels are robosuite's end-effector deltas; viewed through the front
    camera they are mirrored in x and y, as robosuite's own demos do for that view. The
    left button held is push-to-talk with ``--speech``.
    """

    deadzone = 0.05
    name = "spacemouse"

    def __init__(self, mouse: Any) -> None:
        self.mouse = mouse
        mouse.start_control()

    def axes(self) -> Axes:
        x, y, z = (float(v) for v in list(self.mouse.control)[:3])
        values = {"forward": x, "right": -y, "up": z}
        return Axes(**{k: 0.0 if abs(v) <= self.deadzone else max(-1.0, min(1.0, v))
                       for k, v in values.items()})  # fmt: skip

    def talking(self) -> bool:
        return bool(getattr(self.mouse, "single_click_and_hold", False))


def open_device(kind: str, domain: Any, window: Any, joystick_axes: str | None = None) -> Any:
    """The device ``--input`` names, opened, or a one-line error saying what is missing."""
    if kind == "keyboard":
        return KeyboardDevice(lambda: window.held)
    if kind == "joystick":
        joystick = window.joystick()
        if joystick is None:
            raise QlapError("--input joystick: no joystick or wheel is connected; plug one in")
        return JoystickDevice(joystick, parse_axes(joystick_axes or DEFAULT_AXES))
    env = getattr(domain, "env", None)
    if env is None or not hasattr(env, "robots"):
        raise QlapError("--input spacemouse: the SpaceMouse drives robosuite arms only")
    try:
        from robosuite.devices.spacemouse import SpaceMouse
    except ImportError as err:
        if (err.name or "hid").split(".")[0] not in ("hid", "pynput", "robosuite"):
            raise
        raise MissingExtraError("--input spacemouse", "hidapi", "spacemouse") from None
    try:
        return SpaceMouseDevice(SpaceMouse(env))
    except OSError as err:
        raise QlapError(f"--input spacemouse: cannot open the SpaceMouse ({err})") from None
