"""`qlap play` with live input: synthetic pygame events under SDL's dummy video driver (the
loop at 50× real time), device mappings with fake hardware, push-to-talk with a fake
microphone. No real keyboard, joystick, SpaceMouse or microphone is touched."""

import json
import re
import sys
import wave

import numpy as np
import pytest
from fake_openai import TRANSCRIPTIONS, FakeOpenAI
from study_helpers import short_scenario
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.errors import QlapError
from qlap_study import devices, speech
from qlap_study.controls import ArmControls, Axes, DrivingControls

pygame = pytest.importorskip("pygame")
runner = CliRunner()
DUMMY_KEY = "sk-test-not-a-real-key"


# -- mappings (pure) ---------------------------------------------------------------------


def test_a_held_key_ramps_from_a_nudge_to_full_in_half_a_second():
    now = [10.0]
    held = {"left": 10.0, "up": 9.0}
    keyboard = devices.KeyboardDevice(lambda: held, clock=lambda: now[0])
    assert keyboard.axes() == Axes(forward=1.0, right=-0.35, up=0.0)
    now[0] = 10.25
    assert keyboard.axes().right == pytest.approx(-0.675)
    held["a"] = 10.25  # left arrow and A together still make full left, not more
    now[0] = 10.5
    assert keyboard.axes().right == -1.0


def test_driving_controls_hold_speed_unless_the_person_accelerates():
    controls = DrivingControls(bound=1.5, friction=0.2)

    class World:
        class ego:
            v = 0.5

    assert list(controls.control(Axes(right=1.0), World)) == [0.2 * 0.5 * 0.5, -1.5]
    assert list(controls.control(Axes(forward=-0.5, right=-0.5), World)) == [-0.75, 0.75]


def test_live_steering_is_gentle_and_stops_thirty_degrees_off_the_road():
    from qlap_cli import assemble

    domain = assemble.domain(assemble.scenario("driving/c"))
    controls = DrivingControls.for_domain(domain)
    road = float(domain.config.ego.heading)

    def world(heading):
        class W:
            class ego:
                v = 0.5

        W.ego.heading = heading
        return W

    assert controls.control(Axes(right=-1.0), world(road))[1] == 0.5  # full left: 0.5 rad/s
    assert controls.control(Axes(right=-1.0), world(road + np.radians(29)))[1] == 0.5
    assert controls.control(Axes(right=-1.0), world(road + np.radians(31)))[1] == 0.0
    # Pointing 31° left, steering right (back towards the road) still works.
    assert controls.control(Axes(right=1.0), world(road + np.radians(31)))[1] == -0.5


class FakeJoystick:
    def __init__(self, axes, buttons=(0,)):
        self.values, self.buttons = list(axes), list(buttons)

    def get_axis(self, i):
        return self.values[i]

    def get_numaxes(self):
        return len(self.values)

    def get_numbuttons(self):
        return len(self.buttons)

    def get_button(self, i):
        return self.buttons[i]

    def get_name(self):
        return "Fake Wheel"


def test_a_gamepad_and_a_wheel_with_pedals_map_to_axes():
    pad = devices.JoystickDevice(
        FakeJoystick([0.5, -0.8]), devices.parse_axes("right=0,forward=-1")
    )
    assert pad.axes() == Axes(forward=0.8, right=0.5)
    pad.joystick.values = [0.1, -0.05]  # inside the deadzone: at rest
    assert pad.axes() == Axes() and not pad.axes().active(pad.deadzone)
    # Pedals released at +1: gas half pressed (0.0 → 0.5), brake released (+1 → 0).
    wheel = devices.JoystickDevice(
        FakeJoystick([-0.25, 0.0, 0.0, 1.0], buttons=[1]),
        devices.parse_axes("right=0,gas=2p,brake=3p"),
    )
    assert wheel.axes() == Axes(forward=0.5, right=-0.25) and wheel.talking()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("steer=0", "'steer=0' should be NAME=[-]INDEX[p]"),
        ("right=x", "'right=x' should be NAME=[-]INDEX[p]"),
        ("forward=1,gas=2p", "give forward, or gas and brake, not both"),
    ],
)
def test_bad_joystick_axes_are_one_line(text, message):
    with pytest.raises(QlapError, match=re.escape(message)):
        devices.parse_axes(text)


def test_an_axis_the_joystick_does_not_have_is_named():
    with pytest.raises(QlapError, match="right is axis 5, but Fake Wheel has axes 0-1"):
        devices.JoystickDevice(FakeJoystick([0, 0]), devices.parse_axes("right=5"))


def test_the_spacemouse_maps_like_robosuites_front_view():
    class FakeMouse:
        control = np.array([0.5, -0.2, 0.1, 0.0, 0.0, 0.3])
        single_click_and_hold = True
        started = False

        def start_control(self):
            self.started = True

    mouse = FakeMouse()
    device = devices.SpaceMouseDevice(mouse)
    assert mouse.started and device.talking()
    axes = device.axes()
    assert axes == Axes(forward=0.5, right=0.2, up=0.1)
    # Mirrored as robosuite's demos do for the front camera: world x and y flip.
    u = ArmControls(speed=0.1).control(axes, None)
    assert list(u) == pytest.approx([-0.05, 0.02, 0.01])


# -- the window, driven by synthetic events -------------------------------------------------


def key(name, down=True):
    kind = pygame.KEYDOWN if down else pygame.KEYUP
    return pygame.event.Event(
        kind, key=getattr(pygame, f"K_{name if len(name) == 1 else name.upper()}")
    )


def typed(text):
    return [key("return"), pygame.event.Event(pygame.TEXTINPUT, text=text), key("return")]


@pytest.fixture
def dummy_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")


@pytest.fixture
def schedule(monkeypatch, dummy_display):
    """``schedule({step: [events]})``: post the events right after that step is drawn."""
    from qlap_study.window import Window

    plan = {}
    show = Window.show

    def posting(self, moment):
        show(self, moment)
        for event in plan.get(moment.step, []):
            pygame.event.post(event)

    monkeypatch.setattr(Window, "show", posting)
    return plan.update


def live(tmp_path, *extra, steps=60):
    scenario = short_scenario(tmp_path, steps=steps)
    out = tmp_path / "live"
    args = ["play", str(scenario), "--speed", "50", "--out", str(out), "--words-wait", "0", *extra]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return json.loads((out / "session.json").read_text()), out


def test_keys_take_over_and_typed_words_go_with_the_correction(tmp_path, schedule):
    # Left held from step 11 to 15; after letting go, words typed during the grace period.
    schedule({10: [key("left")], 15: [key("left", down=False), *typed("Steer clear of the cone.")]})
    data, _ = live(tmp_path, "--grace", "0.3")
    steps = [c["step"] for c in data["controls"]]
    assert steps == list(range(11, 19))  # 5 steps held + 3 grace steps (0.3 s at dt 0.1)
    assert all(c["control"][1] > 0 for c in data["controls"][:5])  # steering left
    assert all(c["control"][1] == 0.0 for c in data["controls"][5:])  # let go: straight on
    assert data["corrections"] == [{"steps": [11, 18], "words": "Steer clear of the cone."}]
    assert data["utterances"] == [
        {"step": 16, "text": "Steer clear of the cone.", "source": "typed", "correction": 1}
    ]
    assert data["interpretations"][0]["gate"]["cone_distance"] == 1.0
    assert data["input"] == "keyboard" and data["label"] == "quicklap"


def test_after_a_silent_correction_the_robot_waits_for_words(tmp_path, schedule, monkeypatch):
    from qlap_study.window import Window

    wait = Window.wait_for_words
    asked = []

    def answer(self, seconds, number):
        asked.append((seconds, number))
        for event in typed("Avoid the cones."):
            pygame.event.post(event)
        wait(self, seconds, number)

    monkeypatch.setattr(Window, "wait_for_words", answer)
    schedule({10: [key("right")], 12: [key("right", down=False)]})
    scenario = short_scenario(tmp_path, steps=60)
    out = tmp_path / "waited"
    result = runner.invoke(
        app, ["play", str(scenario), "--speed", "50", "--out", str(out), "--grace", "0"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads((out / "session.json").read_text())
    assert asked == [(3.0, 1)]
    assert data["corrections"] == [{"steps": [11, 12], "words": "Avoid the cones."}]
    assert data["utterances"][0]["step"] == 13  # typed during the wait at the update step


def test_words_before_a_correction_go_with_the_next_one(tmp_path, schedule):
    schedule({5: typed("Keep off the cones."), 20: [key("d")], 22: [key("d", down=False)]})
    data, _ = live(tmp_path, "--grace", "0")
    assert data["corrections"] == [{"steps": [21, 22], "words": "Keep off the cones."}]
    assert data["utterances"][0]["step"] == 6


def test_escape_ends_the_session_and_the_robot_finishes_alone(tmp_path, schedule):
    schedule({10: [key("up")], 12: [key("escape")]})
    data, out = live(tmp_path)
    assert data["events"] == [
        {"step": 13, "event": "the person ended the session; the robot drove on alone"}
    ]
    assert data["corrections"][0]["steps"] == [11, 12] and len(data["weights_per_update"]) == 1
    assert len((out / "trace.csv").read_text().splitlines()) == 61  # every step was run


def test_the_window_draws_the_state_it_shows(tmp_path, dummy_display):
    """A frame from the window as a person sees it: the panel's θ bars and the status."""
    from qlap_cli import assemble
    from qlap_cli.episode import Moment
    from qlap_study.window import Window

    scn = assemble.scenario(short_scenario(tmp_path))
    dom = assemble.domain(scn)
    window = Window("test", speed=1000)
    try:
        window.prepare(scn, "Algorithm 2")
        window.start(scn, dom)
        world = dom.reset(scn.seed)
        window.show(Moment(1, world, scn.initial_weights, True, world))
        window.correction = (1, False)
        window.draw()
        pixels = pygame.surfarray.array3d(window.screen)
        # The ego's green and the counterfactual's red are on the road; the status is green.
        assert (pixels == (50, 200, 0)).all(axis=2).any()
        assert (pixels[740:1260, 100:144] == (40, 140, 60)).all(axis=2).mean() > 0.5
        # While the language model thinks, the status says so in amber.
        window.thinking("Steer clear of the cone.")
        pixels = pygame.surfarray.array3d(window.screen)
        assert (pixels[740:1260, 100:144] == (190, 130, 20)).all(axis=2).mean() > 0.5
    finally:
        window.close()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--input", "joystick"], "error: --input joystick: no joystick or wheel is connected"),
        (["--input", "spacemouse"], "error: --input spacemouse: the SpaceMouse drives robosuite"),
        (["--speech"], "error: --speech: the mock backend cannot transcribe speech"),
    ],
)
def test_missing_devices_are_one_line(tmp_path, dummy_display, args, message):
    result = runner.invoke(app, ["play", str(short_scenario(tmp_path)), *args])
    assert result.exit_code == 1
    assert result.stderr.startswith(message), result.stderr
    assert result.stderr.count("\n") == 1


# -- push-to-talk --------------------------------------------------------------------------


class FakeMicrophone:
    """Hands back half a second of a 220 Hz tone for every recording."""

    def __init__(self):
        self.recordings = 0

    def start(self):
        self.recordings += 1

    def stop(self):
        t = np.arange(speech.RATE // 2) / speech.RATE
        return (3000 * np.sin(2 * np.pi * 220 * t)).astype(np.int16)


def test_push_to_talk_writes_the_clip_and_transcribes_it(tmp_path):
    heard = []

    def transcribe(path):
        with wave.open(str(path)) as clip:
            heard.append((clip.getframerate(), clip.getnframes()))
        return " Watch out for the cone. "

    talk = speech.PushToTalk(FakeMicrophone(), transcribe, tmp_path)
    talk.press()
    spoken = talk.release()
    assert spoken.text == "Watch out for the cone." and spoken.audio == "audio/utterance-1.wav"
    assert heard == [(16_000, 8_000)]
    assert talk.release() is None  # released twice: nothing recorded the second time


def test_spoken_words_reach_the_rule_through_the_backends_transcription(
    tmp_path, schedule, monkeypatch
):
    """Space held while steering; the clip goes to a loopback OpenAI-compatible server."""
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    monkeypatch.setattr(
        speech.PushToTalk,
        "open",
        classmethod(lambda cls, backend, folder: cls(FakeMicrophone(), backend.transcribe, folder)),
    )
    schedule(
        {
            10: [key("left"), key("space")],
            14: [key("left", down=False), key("space", down=False)],
        }
    )
    with FakeOpenAI(gate=[0, 0, 0, 1], confidence=[0.2, 0.2, 0.2, 0.9], mu=[0, 0, 0, 4]) as server:
        server.transcript = "Stay away from the cones."
        data, out = live(
            tmp_path, "--speech", "--backend", "openai", "--api-base", server.url, "--no-cache"
        )
        assert server.count(TRANSCRIPTIONS) == 1
    (entry,) = data["utterances"]
    assert entry["source"] == "spoken" and entry["text"] == "Stay away from the cones."
    assert entry["audio"] == "audio/utterance-1.wav" and (out / entry["audio"]).is_file()
    assert data["corrections"][0]["words"] == "Stay away from the cones."
    assert data["interpretations"][0]["gate"]["cone_distance"] == 1.0


def test_speech_without_sounddevice_names_the_extra(tmp_path, monkeypatch, dummy_display):
    monkeypatch.setenv("OPENAI_API_KEY", DUMMY_KEY)
    monkeypatch.setitem(sys.modules, "sounddevice", None)
    result = runner.invoke(
        app, ["play", str(short_scenario(tmp_path)), "--speech", "--backend", "openai"]
    )
    assert result.exit_code == 1
    assert result.stderr == (
        "error: --speech needs the 'sounddevice' package, which is not installed: "
        'run pip install -e ".[speech]"\n'
    )


@pytest.mark.parametrize(
    ("module", "message"),
    [
        (
            "raise OSError('PortAudio library not found')",
            "--speech: sounddevice needs the PortAudio library; install it",
        ),
        (
            "def check_input_settings(**kw):\n    raise RuntimeError('Error querying device -1')",
            "--speech: no usable microphone (Error querying device -1)",
        ),
    ],
)
def test_speech_without_portaudio_or_a_microphone_is_one_line(
    tmp_path, monkeypatch, module, message
):
    (tmp_path / "sounddevice.py").write_text(module + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "sounddevice", raising=False)

    class Whisper:
        def transcribe(self, path):
            return "unused"

    with pytest.raises(QlapError) as err:
        speech.PushToTalk.open(Whisper(), tmp_path)
    assert str(err.value).startswith(message)


def _study_plan(tmp_path):
    import yaml

    scenario = short_scenario(tmp_path, steps=40)
    plan = tmp_path / "plan.yaml"
    raw = {
        "name": "keys",
        "title": "Keyboard check (QuickLAP)",
        "welcome": "Welcome.",
        "familiarisation": {"scenario": scenario.name, "method": "phri"},
        "conditions": ["phri", "quicklap"],
        "scenarios": [scenario.name, scenario.name],
        "stages": {"demonstration": False, "observation": False},
        "questionnaire": {"items": [{"construct": "u", "text": "It understood me."}]},
    }
    plan.write_text(yaml.safe_dump(raw))
    return plan


@pytest.fixture
def screens(monkeypatch):
    """Every announcement (title, text), answered with Esc and then Enter; whether Enter
    (and not the Esc) ended it."""
    from qlap_study.window import Window

    announce = Window.announce
    shown = []

    def esc_then_enter(self, title, text, footer="Press Enter to begin"):
        pygame.event.post(key("escape"))
        pygame.event.post(key("return"))
        announce(self, title, text, footer)
        shown.append((title, text, self._entered))

    monkeypatch.setattr(Window, "announce", esc_then_enter)
    return shown


def test_a_keyboard_study_says_keyboard_and_esc_never_skips_an_announcement(
    tmp_path, schedule, screens
):
    schedule({5: [key("escape")]})  # every session ends with Esc at step 5
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        ["study", str(_study_plan(tmp_path)), "-p", "P01", "--input", "keyboard",
         "--no-speech", "--out", str(out)],
        input="4\n\n5\n\n1\n",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert [(title, entered) for title, _, entered in screens] == [
        ("Welcome", True),
        ("Familiarisation", True),
        ("Block 1 of 2", True),  # right after the practice ended with Esc
        ("Block 2 of 2", True),
    ]
    practice, corrections = screens[1][1], screens[2][1]
    assert "the arrow keys" in practice and "Space" not in practice
    assert corrections == (
        "Whenever the robot does something you do not want, take over with the arrow keys "
        "(Left and Right steer, Up speeds up, Down slows down), and press Enter, type why, and "
        "press Enter again. It learns from both."
    )
    logged = [json.loads(line) for line in (out / "P01" / "events.jsonl").read_text().splitlines()]
    titles = [e["title"] for e in logged if e["event"] == "screen"]
    assert titles[-1] == "Thank you! Now the questions"  # what the window shows meanwhile
    assert {"key": "escape", "typing": False} in [
        {k: e[k] for k in ("key", "typing")} for e in logged if e["event"] == "key"
    ]


def test_a_missing_joystick_is_reported_before_the_first_screen(tmp_path, dummy_display, screens):
    result = runner.invoke(
        app, ["study", str(_study_plan(tmp_path)), "-p", "P01", "--input", "joystick",
              "--out", str(tmp_path / "out")],
    )  # fmt: skip
    assert result.exit_code == 1
    assert result.stderr.startswith("error: --input joystick: no joystick or wheel is connected")
    assert screens == []


def test_a_pause_that_splits_a_manoeuvre_is_warned_about_and_words_stay_where_typed(
    tmp_path, schedule
):
    schedule({
        10: [key("right")], 12: [key("right", down=False)],
        14: [key("left")], 16: typed("Go round the cone."),  # typing lets go of the key
    })  # fmt: skip
    data, out = live(tmp_path, "--grace", "0")
    assert data["corrections"] == [
        {"steps": [11, 12], "words": None},
        {"steps": [15, 16], "words": "Go round the cone."},
    ]
    logged = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    split = [e for e in logged if e["event"] == "split"]
    assert [(e["step"], e["correction"]) for e in split] == [(15, 2)]
    warned = [e["text"] for e in logged if e["event"] == "warning"]
    assert warned == [
        "You paused, so this is a new correction (2); correction 1 was already learned, "
        "with the words you gave during it"
    ]


def test_the_panel_says_when_words_had_no_effect():
    from qlap_study.effects import words_effect

    names = ["speed", "cone_distance"]
    interp = {"gate": {"speed": 0.0, "cone_distance": 1.0}}
    assert words_effect("Steer clear of the cone.", [0.0, 0.0], [0.0, 0.0], names, interp,
                        None) == (
        "no effect: your correction changed nothing the robot measures (ΔΦ = 0), so your "
        "words had no effect either"
    )  # fmt: skip
    assert words_effect("Steer clear.", [0.0, 2.0], [0.0, 1.5], names, interp, None) == (
        "changed cone distance; the words pointed at cone distance"
    )
    assert words_effect("Slow down.", [1.0, 0.0], [0.5, 0.0], names, interp, None) == (
        "changed speed; the words pointed at cone distance, which did not change"
    )
    fallback = {"reason": "the backend timed out"}
    assert words_effect("Hm.", [1.0, 0.0], [0.5, 0.0], names, None, fallback) == (
        "changed speed from the movement alone: words not used (the backend timed out)"
    )


def test_hidden_weights_are_not_drawn(tmp_path, dummy_display):
    from qlap_cli import assemble
    from qlap_cli.episode import Moment
    from qlap_study.window import Window

    scn = assemble.scenario(short_scenario(tmp_path))
    dom = assemble.domain(scn)
    window = Window("test", speed=1000)
    try:
        window.prepare(scn, "Algorithm 1")
        window.start(scn, dom)
        world = dom.reset(scn.seed)
        window.show(Moment(1, world, scn.initial_weights, False, None))
        bar = (120, 150, 210)  # the θ bars' blue
        window.draw()
        assert (pygame.surfarray.array3d(window.screen) == bar).all(axis=2).any()
        window.show_weights = False
        window.draw()
        assert not (pygame.surfarray.array3d(window.screen) == bar).all(axis=2).any()
    finally:
        window.close()
