"""A person in the loop: ``qlap play`` (live corrections with words), ``qlap replay``
(re-apply other rules to a recorded session) and ``qlap study`` (a user-study protocol).

Where things live: ``play.py`` runs a session, ``script.py`` is the scripted person,
``persons.py`` the live one, ``devices.py`` the keyboard, joystick and SpaceMouse,
``controls.py`` how their axes become a domain's controls, ``window.py`` the pygame window,
``scenes/`` each domain's picture in it, ``speech.py`` push-to-talk, ``session.py`` the
session folders, ``replay.py`` open-loop replay and ``study/`` the study protocol and its
report. pygame, the simulators and the microphone are imported only when a command runs.
"""

from __future__ import annotations

from qlap_cli.api import hookimpl


@hookimpl
def register_commands(app):
    from qlap_study import cli

    cli.add_commands(app)
