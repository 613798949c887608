"""Helpers for testing qlap and its plugins without a network or a simulator."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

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


def one_line_error(result: Any) -> str:
    """The single ``error: …`` line a failed command (a ``CliRunner`` result) printed on
    stderr, asserting exit code 1 and no traceback."""
    assert result.exit_code == 1, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def invoke(args: list[str], **kwargs: Any) -> Any:
    """``qlap ARGS`` run in-process (a ``typer.testing.CliRunner`` result: ``exit_code``,
    ``stdout``, ``stderr``); ``kwargs`` go to ``CliRunner.invoke`` (``input=``, ``env=``)."""
    from typer.testing import CliRunner

    from qlap_cli.cli import app

    return CliRunner().invoke(app, args, **kwargs)


@contextmanager
def registered(plugin: Any, name: str | None = None) -> Iterator[Any]:
    """``plugin`` (a module or object with hooks) registered with qlap for the block, as if it
    were installed; a no-op when it already is (e.g. loaded from its entry point)::

        with registered(my_plugin):
            result = CliRunner().invoke(app, ["run", "my/scenario"])
    """
    from qlap_cli import plugins

    manager = plugins.load_plugins()
    if manager.is_registered(plugin):
        yield plugin
        return
    manager.register(plugin, name=name or getattr(plugin, "__name__", None))
    try:
        yield plugin
    finally:
        manager.unregister(plugin)
