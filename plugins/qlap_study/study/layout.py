"""Where a participant's study lives: the file and folder names ``qlap study`` writes and
``qlap study export``/``report`` read."""

from __future__ import annotations

PARTICIPANT = "participant.json"
QUESTIONNAIRE = "questionnaire.json"
FAMILIARISATION = "familiarisation"


def block_name(block: int) -> str:
    return f"block-{block}"
