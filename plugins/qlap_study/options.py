"""Flags that ``qlap play`` and ``qlap study`` share."""

from __future__ import annotations

from typing import Annotated

import typer

InputOpt = Annotated[
    str,
    typer.Option(
        "--input",
        "-i",
        help="keyboard (arrows/WASD), joystick (any pygame joystick or wheel), spacemouse "
        "(robosuite), or script:FILE (JSON lines).",
    ),
]
HeadlessOpt = Annotated[
    bool, typer.Option("--headless", help="No window (scripted input only); as fast as it runs.")
]
SpeechOpt = Annotated[
    bool,
    typer.Option(
        "--speech", help="Hold Space (or joystick button 0) to talk; needs --backend openai."
    ),
]
GraceOpt = Annotated[
    float,
    typer.Option("--grace", min=0.0, help="Seconds a correction lasts after the person lets go."),
]
WordsWaitOpt = Annotated[
    float,
    typer.Option(
        "--words-wait",
        min=0.0,
        help="Seconds the robot waits for words after a silent correction (live input).",
    ),
]

JoystickAxesOpt = Annotated[
    str | None,
    typer.Option(
        "--joystick-axes",
        help="Joystick axes, NAME=INDEX (-INDEX inverts, INDEXp is a pedal released at +1): "
        "default right=0,forward=-1 (a gamepad); a wheel with pedals: right=0,gas=2p,brake=3p.",
    ),
]
