"""Helpers for testing qlap and its plugins without a network or a simulator."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from typing import ClassVar

from qlap_cli.chat import ChatBackend, ReplyFormat


class ScriptedChat(ChatBackend):
    """A chat backend that answers with queued replies and records every request in ``history``."""

    name: ClassVar[str] = "scripted"

    def __init__(self, replies: Iterable[str] = (), **_: object) -> None:
        self.replies = deque(replies)
        self.history: list[dict] = []

    def complete(
        self,
        messages: list[dict[str, str]],
        *,
        temperature: float,
        reply: ReplyFormat | None = None,
        seed: int | None = None,
    ) -> str:
        self.history.append(
            {"messages": messages, "temperature": temperature, "reply": reply, "seed": seed}
        )
        if not self.replies:
            raise AssertionError("ScriptedChat ran out of replies")
        return self.replies.popleft()
