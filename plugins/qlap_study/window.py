"""The play window (pygame): the scene on the left; on the right what the robot is doing,
θ per feature as bars with the last update's Δθ, what it understood from the last words
(attended features, confidence, μ), and the box for typed words.

The window also keeps time: :meth:`Window.show` draws a step and then waits until the next
tick of the scenario's ``dt``, handling keys, typing and push-to-talk meanwhile. Typing,
waiting for words and thinking stop the clock (the robot stands still) and it restarts
afterwards without catching up.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from qlap_cli.errors import MissingExtraError, QlapError
from qlap_study.devices import KEY_DIRECTIONS
from qlap_study.effects import words_effect

SIZE = (1280, 720)
SCENE_WIDTH = 720
FPS_MODAL = 30
PACE_WINDOW_S = 3.0  # the real-time factor is measured over this many recent seconds
BG = (24, 26, 30)
FG = (232, 232, 232)
DIM = (150, 150, 150)
STATUS = {
    "robot": ((70, 70, 78), "The robot drives"),
    "person": ((40, 140, 60), "You are driving"),
    "grace": ((60, 110, 60), "You let go"),
    "thinking": ((190, 130, 20), "The robot stops to think about your correction…"),
    "typing": ((40, 90, 170), "Type what you mean, Enter to send, Esc to cancel"),
    "waiting": ((40, 90, 170), "What did you mean? Enter to type"),
    "listening": ((180, 40, 40), "Listening… (release to stop)"),
    "ended": ((90, 60, 60), "Session ended: the robot drives on alone"),
    "watch": ((70, 70, 78), "Watch"),
}
UP, DOWN = (70, 190, 90), (220, 80, 70)
WARN = (250, 210, 90)
WARNING_S = 4.0  # how long a warning stays under the status
HELP = "Arrows/WASD: take over · Enter: type words · Esc: end"


class Window:
    def __init__(self, title: str, size: tuple[int, int] = SIZE, speed: float = 1.0) -> None:
        self.speed = speed  # simulated seconds per wall second (1: real time)
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame
        except ImportError:
            raise MissingExtraError("qlap play's window", "pygame", "play") from None
        self.pg = pygame
        self.journal: Any = None  # the event log of whatever runs now (screens, keys)
        self.show_weights = True  # some protocols must not show the learned weights
        self._warning: tuple[str, float] | None = None
        # Not pygame.init(): the mixer is never used and its audio probing only spams stderr.
        no_display = QlapError(
            "no display to open the window on (DISPLAY is not set); run it on the "
            "lab computer's desktop, or use --headless with --input script:FILE"
        )
        linux_without_display = sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        )
        if linux_without_display and not os.environ.get("SDL_VIDEODRIVER"):
            raise no_display
        pygame.display.init()
        driver = pygame.display.get_driver()
        if driver in ("offscreen", "dummy") and os.environ.get("SDL_VIDEODRIVER") != driver:
            pygame.display.quit()
            raise no_display
        pygame.font.init()
        self.screen = pygame.display.set_mode(size)
        pygame.display.set_caption(title)
        self.fonts = {k: pygame.font.Font(None, s) for k, s in
                      (("big", 34), ("mid", 26), ("small", 21))}  # fmt: skip
        self.held: dict[str, float] = {}
        self.on_words: Callable[[str], None] | None = None
        self.on_talk: Callable[[bool], None] | None = None
        self.device_talking: Callable[[], bool] | None = None
        self.quit_requested = False
        self.fast_forward = False
        self.correction: tuple[int, bool] | None = None
        self._talking = False
        self._typing: str | None = None
        self._words_arrived = False
        self._transient: str | None = None
        self.scene: Any = None
        self.scn: Any = None  # no session yet: the window shows only messages
        self.mode: str | None = None
        self.moment: Any = None
        self.dt = 0.1
        self._next = 0.0
        self._ticks: deque[tuple[float, int]] = deque()  # (wall time, step) since a restart
        self._pace = 1.0
        self._draw_s = 0.0
        self._draw_every = 1

    # -- lifecycle -----------------------------------------------------------------------

    def prepare(self, scn: Any, label: str, *, watching: bool = False) -> None:
        """A new session of ``scn``; ``label`` is what the method is called on screen;
        ``watching``: nobody corrects (a study's demonstration)."""
        self.scn = scn
        self.label = label
        self.names = scn.feature_names
        self.theta = list(scn.initial_weights)
        self.delta: list[float] | None = None
        self.last: Any = None
        self.heard = ""
        self.moment = None
        self.mode = "watch" if watching else None
        self.quit_requested = self.fast_forward = False
        self.on_words = None
        self.on_talk = None
        self.device_talking = None

    def start(self, scn: Any, domain: Any) -> None:
        from qlap_study.controls import step_seconds
        from qlap_study.scenes import scene_for

        self._close_scene()
        self.scene = scene_for(scn.domain, domain, scn)
        self.dt = step_seconds(scn.domain, domain) or 0.1
        self.steps = scn.episode.steps
        self.quit_requested = self.fast_forward = False
        self.held.clear()
        self._clock_restart()
        self._pace = 1.0
        self._draw_s, self._draw_every = 0.0, 1

    def close(self) -> None:
        self._close_scene()
        self.pg.display.quit()
        self.pg.quit()

    def _close_scene(self) -> None:
        close = getattr(self.scene, "close", None)
        if close is not None:
            close()
        self.scene = None

    def joystick(self) -> Any | None:
        pg = self.pg
        pg.joystick.init()
        if pg.joystick.get_count() == 0:
            return None
        stick = pg.joystick.Joystick(0)
        stick.init()
        return stick

    # -- what the loop tells the window --------------------------------------------------

    def show(self, moment: Any) -> None:
        """Draw step ``moment.step``, then wait for the next tick (handling input)."""
        self.moment = moment
        self.theta = list(moment.weights)
        if self.fast_forward:
            if moment.step % 25 == 0:
                self.draw()
            self.pump()
            return
        tick = self.dt / self.speed
        # A scene that takes longer to draw than a step lasts (a software-rendered arm) is
        # drawn every few steps, so that the robot still moves in real time.
        if moment.step % self._draw_every == 0:
            started = time.monotonic()
            self.draw()
            self._draw_s = 0.8 * self._draw_s + 0.2 * (time.monotonic() - started)
            self._draw_every = min(10, max(1, math.ceil(self._draw_s / (0.8 * tick))))
        target = self._next + tick
        while time.monotonic() < target and not self.fast_forward:
            self.pump()
            time.sleep(0.003)
        now = time.monotonic()
        # Never catch up after a pause or a slow step: the robot just goes on from now.
        self._next = target if now - target < tick else now
        # The real-time factor, honestly: simulated seconds over wall seconds across the last
        # few seconds of steps (a pause restarts it), not a per-step average.
        self._ticks.append((now, moment.step))
        while len(self._ticks) > 2 and now - self._ticks[0][0] > PACE_WINDOW_S:
            self._ticks.popleft()
        (then, first), (_, last) = self._ticks[0], self._ticks[-1]
        if last > first and now > then:
            self._pace = (last - first) * self.dt / (now - then)

    def thinking(self, words: str | None) -> None:
        self.heard = words or ""
        self.draw(status="thinking")

    def learned(self, update: Any) -> None:
        self.last = update
        self.theta = list(update.after)
        self.delta = list(update.after - update.before)
        self._clock_restart()

    def warn(self, text: str) -> None:
        """A warning under the status for a few seconds (and in the event log)."""
        self._warning = (text, time.monotonic() + WARNING_S)
        self._log("warning", text=text)

    def status_now(self, text: str) -> None:
        self._transient = text
        self.draw()
        self._transient = None

    # -- modal moments (the robot stands still) -------------------------------------------

    def announce(self, title: str, text: str, footer: str = "Press Enter to begin") -> None:
        """A message over the window until the person presses Enter. Esc never skips it
        (an Esc that ended the session before must not swallow the next message)."""
        self.quit_requested = self.fast_forward = False
        self.held.clear()
        self._log("screen", title=title, text=text)
        self._modal(lambda: self._overlay(title, text, footer), lambda: False,
                    enter_ends=True)  # fmt: skip
        self._clock_restart()

    def notice(self, title: str, text: str) -> None:
        """A message that stays over the window while the person is elsewhere (e.g. the
        questionnaire in the terminal); nothing to press."""
        self._close_scene()
        self.moment = self.scn = None
        self._log("screen", title=title, text=text)
        self.pump()
        self._overlay(title, text, "")

    def wait_for_words(self, seconds: float, number: int) -> None:
        """After correction ``number``: wait up to ``seconds`` for words (typing stops the
        countdown); Esc or a drive key skips."""
        self._words_arrived = False
        until = time.monotonic() + seconds

        def done() -> bool:
            if self._words_arrived or self.quit_requested or self._driving():
                return True
            return self._typing is None and not self._talking and time.monotonic() > until

        def frame() -> None:
            left = max(0.0, until - time.monotonic())
            self.draw(status="waiting", detail=f"after correction {number}: {left:.1f} s left")

        self._modal(frame, done)
        self._clock_restart()

    def _modal(self, frame: Callable[[], None], done: Callable[[], bool], *,
               enter_ends: bool = False) -> None:  # fmt: skip
        clock = self.pg.time.Clock()
        self._enter_ends = enter_ends
        self._entered = False
        while not done() and not self._entered and not self.quit_requested:
            frame()
            self.pump()
            clock.tick(FPS_MODAL)
        self._enter_ends = False

    # -- input ---------------------------------------------------------------------------

    def pump(self) -> None:
        pg = self.pg
        # One event at a time: Enter opens the text box, and the keys after it belong to it.
        while (event := pg.event.poll()).type != pg.NOEVENT:
            if event.type == pg.QUIT:
                self._end()
            elif event.type == pg.KEYDOWN:
                self._key_down(pg.key.name(event.key))
            elif event.type == pg.KEYUP:
                name = pg.key.name(event.key)
                self.held.pop(name, None)
                if name == "space" and self.on_talk is not None:
                    self._talk(False)
            elif event.type == pg.TEXTINPUT and self._typing is not None:
                self._typing += event.text
        if self.device_talking is not None and self.on_talk is not None:
            pressed = bool(self.device_talking())
            if pressed != self._talking:
                self._talk(pressed)

    def _log(self, event: str, **fields: Any) -> None:
        if self.journal is not None:
            step = self.moment.step if self.moment is not None else None
            self.journal.write(event, step, **fields)

    def _key_down(self, name: str) -> None:
        self._log("key", key=name, typing=self._typing is not None)
        if self._typing is not None:
            if name in ("return", "enter"):
                text, self._typing = self._typing, None
                self.pg.key.stop_text_input()
                if text.strip() and self.on_words is not None:
                    self.on_words(text)
                    self.heard = text.strip()
                    self._words_arrived = True
            elif name == "escape":
                self._typing = None
                self.pg.key.stop_text_input()
            elif name == "backspace":
                self._typing = self._typing[:-1]
            return
        if name == "escape":
            if not getattr(self, "_enter_ends", False):
                self._end()
        elif name in ("return", "enter"):
            if getattr(self, "_enter_ends", False):
                self._entered = True
            elif self.on_words is not None:
                self._type()
            elif self.mode == "watch":
                self.fast_forward = True
        elif name == "space" and self.on_talk is not None:
            self._talk(True)
        else:
            self.held.setdefault(name, time.monotonic())

    def _driving(self) -> bool:
        return any(name in KEY_DIRECTIONS for name in self.held)

    def _type(self) -> None:
        """Typing stops the world until Enter (send) or Esc (cancel)."""
        self._typing = ""
        self.held.clear()
        self.pg.key.start_text_input()
        self._modal(lambda: self.draw(status="typing"), lambda: self._typing is None)
        self._clock_restart()

    def _talk(self, pressed: bool) -> None:
        self._talking = pressed
        if pressed:
            self.draw(status="listening")
        self.on_talk(pressed)
        if not pressed:
            self._words_arrived = True
            self._clock_restart()

    def _end(self) -> None:
        self.quit_requested = True
        self.fast_forward = True
        self._typing = None

    def _clock_restart(self) -> None:
        self._next = time.monotonic()
        self._ticks.clear()

    # -- drawing -------------------------------------------------------------------------

    def draw(self, status: str | None = None, detail: str = "", *, flip: bool = True) -> None:
        pg = self.pg
        screen = self.screen
        screen.fill(BG)
        panel = screen.subsurface((0, 0, SCENE_WIDTH, screen.get_height()))
        if self.scene is not None and self.moment is not None:
            self.scene.paint(panel, self.moment.world, self.moment.robot_world)
        if self.scn is not None:
            self._panel(self._status(status), detail)
        if status == "thinking":
            band = pg.Surface((SCENE_WIDTH, 70), pg.SRCALPHA)
            band.fill((190, 130, 20, 200))
            screen.blit(band, (0, 20))
            self._text("Thinking…", (20, 32), "big")
            self._text("the robot is reading your correction and words", (180, 38), "mid")
        if flip:
            pg.display.flip()

    def _status(self, status: str | None) -> str:
        if status is not None:
            return status
        if self.quit_requested and self.mode != "watch":
            return "ended"
        if self.mode == "watch":
            return "watch"
        if self.correction is not None:
            return "grace" if self.correction[1] else "person"
        return "robot"

    def _text(self, text: str, at: tuple[float, float], font: str = "small",
              colour: tuple[int, int, int] = FG) -> int:  # fmt: skip
        surface = self.fonts[font].render(text, True, colour)
        self.screen.blit(surface, at)
        return surface.get_height()

    def _panel(self, status: str, detail: str) -> None:
        pg = self.pg
        x0, width = SCENE_WIDTH + 20, self.screen.get_width() - SCENE_WIDTH - 40
        scn = self.scn
        self._text(scn.title or scn.name, (x0, 16), "big")
        self._text(self.label, (x0, 50), "mid", DIM)
        if self.moment is not None:
            t = self.moment.step * self.dt
            clock = (
                f"step {self.moment.step}/{self.steps} · {t:.1f} s · ×{self._pace:.2f} real time"
            )
            self._text(clock, (x0, 76), "small", DIM)
        colour, words = STATUS[status]
        if self._transient:
            words = self._transient
        elif status in ("person", "grace") and self.correction is not None:
            words = f"{words}: correction {self.correction[0]}"
        elif status == "watch":
            words = f"{self.label} (Enter skips)"
        pg.draw.rect(self.screen, colour, (x0, 100, width, 44), border_radius=6)
        self._text(words, (x0 + 12, 112), "mid")
        if detail:
            self._text(detail, (x0 + 12, 150), "small", DIM)
        elif self._warning is not None and time.monotonic() < self._warning[1]:
            self._text(self._warning[0][:80], (x0 + 12, 150), "small", WARN)
        if self.mode == "watch":
            # Watching shows the behaviour, never the weights behind it (the study's target).
            self._text("Nothing to do: watch the robot. Enter skips ahead.", (x0, 176), "mid")
            return
        if self.show_weights:
            y = self._bars(x0, 176, width)
            self._understood(x0, y + 12, width)
        else:
            self._text("The robot learns from how you drive and what you say.", (x0, 176),
                       "small", DIM)  # fmt: skip
        self._words_box(x0, width)

    def _bars(self, x0: int, y: int, width: int) -> int:
        pg = self.pg
        self._text("What the robot wants (θ), and the last change Δθ", (x0, y), "small", DIM)
        y += 24
        start = [float(v) for v in self.scn.initial_weights]
        scale = max(1.0, *(abs(v) for v in (*self.theta, *start))) * 1.1
        bar_x, bar_w = x0 + 190, width - 190
        zero = bar_x + (0.2 * bar_w if min(self.theta) < 0 else 0)
        span = bar_w - (zero - bar_x)
        for i, name in enumerate(self.names):
            theta = float(self.theta[i])
            self._text(name.replace("_", " "), (x0, y + 6), "small")
            pg.draw.rect(self.screen, (50, 52, 58), (bar_x, y, bar_w, 26))
            end = zero + theta / scale * span
            pg.draw.rect(self.screen, (120, 150, 210), (min(zero, end), y + 4, abs(end - zero), 18))
            label = f"{theta:.2f}"
            if self.delta is not None and abs(self.delta[i]) >= 0.005:
                d = self.delta[i]
                before = zero + (theta - d) / scale * span
                pg.draw.rect(self.screen, UP if d > 0 else DOWN,
                             (min(before, end), y + 4, abs(end - before), 18))  # fmt: skip
                label += f" ({d:+.2f})"
            self._text(label, (bar_x + 6, y + 6), "small")
            y += 32
        return y

    def _understood(self, x0: int, y: int, width: int) -> int:
        self._text("What it understood", (x0, y), "small", DIM)
        y += 24
        update = self.last
        if update is None:
            self._text("nothing yet: correct the robot to teach it", (x0, y), "small")
            return y + 24
        words = update.correction.words
        said = f"“{words}”" if words else "(no words)"
        self._text(f"correction {update.correction.index + 1}: {said}"[:70], (x0, y), "small")
        y += 24
        # What the update really did (Δθ = after − before), before what the words were read as.
        effect = words_effect(words, update.correction.dphi, update.after - update.before,
                              self.names, update.interpretation, update.fallback)  # fmt: skip
        for line in _wrap(effect, 62)[:3]:
            self._text(line, (x0, y), "small", WARN if effect.startswith("no effect") else FG)
            y += 22
        if update.fallback is not None:
            reason = update.fallback["reason"]
            self._text(f"words not used: {reason}"[:70], (x0, y), "small", DOWN)
            return y + 24
        interp = update.interpretation
        if interp is None:
            self._text("learned from the movement alone", (x0, y), "small")
            return y + 24
        attended = [n for n in self.names if interp["gate"][n] >= 0.5]
        if not attended:
            self._text("no feature attended", (x0, y), "small")
            y += 24
        for n in attended:
            gate, conf, mu = (interp[k][n] for k in ("gate", "confidence", "mu"))
            name = n.replace("_", " ")
            line = f"{name}: attended {gate:.2f} · confidence {conf:.2f} · μ {mu:+.2f}"
            self._text(line, (x0, y), "small")
            y += 22
        return y

    def _words_box(self, x0: int, width: int) -> None:
        pg = self.pg
        top = self.screen.get_height() - 110
        typing = self._typing is not None
        pg.draw.rect(self.screen, (40, 90, 170) if typing else (60, 62, 68),
                     (x0, top, width, 40), width=0 if typing else 2, border_radius=5)  # fmt: skip
        if typing:
            caret = "|" if int(time.monotonic() * 2) % 2 else " "
            self._text(self._typing[-48:] + caret, (x0 + 10, top + 10), "mid")
        elif self.on_words is not None:
            hint = "Enter: type what you mean"
            if self.on_talk is not None:
                hint += " · hold Space: talk"
            self._text(hint, (x0 + 10, top + 12), "small", DIM)
        if self.on_words is None:
            help_line = "A script drives the person's part · Esc: end"
        elif self.on_talk is None:
            help_line = HELP
        else:
            help_line = HELP.replace("Esc", "Space: talk · Esc")
        self._text(help_line, (x0, top + 56), "small", DIM)

    def _overlay(self, title: str, text: str, footer: str) -> None:
        self.draw(flip=False)  # one flip per frame, or the message flickers
        pg = self.pg
        shade = pg.Surface(self.screen.get_size(), pg.SRCALPHA)
        shade.fill((0, 0, 0, 200))
        self.screen.blit(shade, (0, 0))
        self._text(title, (80, 140), "big")
        y = 200
        for line in _wrap(text, 80):
            y += self._text(line, (80, y), "mid") + 6
        self._text(footer, (80, y + 30), "mid", (250, 210, 90))
        pg.display.flip()


def _wrap(text: str, width: int) -> list[str]:
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    return [*lines, line] if line else lines
