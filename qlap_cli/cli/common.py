"""What every command shares: the typer app, one-line errors, shared options, output."""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable, Sequence
from typing import Annotated, Any, TypeVar

import typer
from typer.core import TyperGroup

from qlap_cli.errors import QlapError
from qlap_cli.terminal import inert

#: The longest error line printed (a message quoting a huge value is cut, not printed whole).
ERROR_CHARS = 2_000


def print_error(message: Any) -> None:
    """``error: message`` as one inert line on stderr, known keys scrubbed."""
    from qlap_cli import keys

    typer.echo(f"error: {inert(keys.scrub(str(message)), ERROR_CHARS)}", err=True)


def print_warning(message: Any) -> None:
    """``warning: message`` as one inert line on stderr."""
    typer.echo(f"warning: {inert(message, ERROR_CHARS)}", err=True)


# typer parses with its own copy of click; its exceptions share click's base class.
_CLICK_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


class OneLineErrors(TyperGroup):
    """Bad flags (a value out of range, a missing option) end in one ``error:`` line naming the
    flag and pointing at ``--help``, like every other bad input, instead of a usage box."""

    def main(self, args: Sequence[str] | None = None, **kwargs: Any) -> Any:
        standalone = kwargs.pop("standalone_mode", True)
        try:
            result = super().main(args, standalone_mode=False, **kwargs)
            if not standalone:
                return result
            code = result if isinstance(result, int) else 0  # typer.Exit(n) comes back as n
        except _CLICK_ERROR as err:
            if not standalone:
                raise
            if type(err).__name__ == "NoArgsIsHelpError":  # bare `qlap`: the help, as before
                err.show()
                sys.exit(err.exit_code)
            where = err.ctx.command_path if getattr(err, "ctx", None) else "qlap"
            message = " ".join(err.format_message().split())
            print_error(f"{message[:1].lower()}{message[1:]} (see `{where} --help`)")
            code = err.exit_code
        except typer.Abort:
            if not standalone:
                raise
            print_error("aborted")
            code = 1
        if standalone:
            sys.exit(code)
        return code


app = typer.Typer(
    name="qlap",
    cls=OneLineErrors,
    help="QuickLAP: learn a robot's reward weights from physical corrections and language.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


def user_errors(func: F) -> F:
    """Print a :class:`QlapError` as one ``error:`` line on stderr and exit 1 (Ctrl-C: 130),
    never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except QlapError as err:
            print_error(err)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def echo_json(data: Any) -> None:
    """``data`` as standard JSON on stdout (NaN as null, known keys scrubbed)."""
    from qlap_cli import keys
    from qlap_cli.outputs import json_text

    typer.echo(keys.scrub(json_text(data)))


def text_argument(value: str, flag: str) -> str:
    """``value`` from the command line, or a one-line error if its bytes were not UTF-8."""
    bad = next((c for c in value if "\udc80" <= c <= "\udcff"), None)
    if bad is not None:
        raise QlapError(
            f"{flag}: is not UTF-8 text (byte 0x{ord(bad) - 0xDC00:02x}); "
            f"pass the words in UTF-8 (check the terminal's locale)"
        )
    return value


def utterance_argument(value: str, flag: str) -> str:
    """Words from the command line: UTF-8 (:func:`text_argument`) and within the utterance
    length limit, or a one-line error."""
    from qlap_cli.scenario import utterance_problem

    value = text_argument(value, flag)
    if (problem := utterance_problem(value)) is not None:
        raise QlapError(f"{flag}: {problem}")
    return value


def parse_assignments(items: list[str], names: tuple[str, ...], flag: str) -> dict[str, float]:
    """``NAME=VALUE`` flags as a mapping, each name a known feature and each value a number."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise QlapError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} {names[0]}=1.5")
        if name not in names:
            raise QlapError(
                f"{flag} {item!r}: unknown feature '{name}'; choose from {', '.join(names)}"
            )
        try:
            value = float(raw)
        except ValueError:
            raise QlapError(f"{flag} {item!r}: {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise QlapError(f"{flag} {item!r}: the value must be a finite number")
        out[name] = value
    return out


BackendOpt = Annotated[
    str | None,
    typer.Option("--backend", "-b", help="Language backend (default: the scenario's llm.backend)."),
]
ModelOpt = Annotated[str | None, typer.Option("--model", help="Model name for the backend.")]
ApiBaseOpt = Annotated[
    str | None, typer.Option("--api-base", help="OpenAI-compatible server URL for the backend.")
]
CacheOpt = Annotated[
    str | None,
    typer.Option("--cache", help="Directory of cached model replies (default: user cache dir)."),
]
NoCacheOpt = Annotated[bool, typer.Option("--no-cache", help="Neither read nor write the cache.")]
RegretOpt = Annotated[
    bool,
    typer.Option(
        "--regret", help="Also run the oracle's episode and report the in-episode regret."
    ),
]
TuneByOpt = Annotated[
    str,
    typer.Option("--tune-by", help="What 'best setting' minimises: nmse or replay_regret."),
]
TuneOnOpt = Annotated[
    str,
    typer.Option(
        "--tune-on",
        help="Where the tuned table's settings are chosen: 'seeds:K' (each scenario's K "
        "smallest seeds choose, the others are reported), 'scenarios' (leave one scenario "
        "out) or 'reported' (in-sample: the reported rows themselves).",
    ),
]
ReplaySeedsOpt = Annotated[
    int,
    typer.Option(
        "--replay-seeds",
        min=0,
        help="Also replay the final weights, without corrections, on N held-out seeds.",
    ),
]
OfflineOpt = Annotated[
    bool, typer.Option("--offline", help="Answer only from the cache; a miss is an error.")
]
TimeoutOpt = Annotated[
    float | None,
    typer.Option(
        "--timeout",
        min=0.001,
        help="Seconds to wait for one model reply (default: QLAP_LLM_TIMEOUT, else 60; local 120).",
    ),
]
RetriesOpt = Annotated[
    int | None,
    typer.Option(
        "--retries",
        min=0,
        help="Retries of a failed model request: 429, 5xx, lost connection, timeout "
        "(default: QLAP_LLM_RETRIES, else 3; local retries a timeout once).",
    ),
]


def backend_settings(
    model: str | None,
    api_base: str | None,
    cache: str | None,
    no_cache: bool,
    offline: bool,
    timeout: float | None = None,
    retries: int | None = None,
) -> dict[str, Any]:
    """Backend settings from the shared flags; unset ones fall back to scenario or defaults."""
    if no_cache and offline:
        raise QlapError("--offline replays the cache, so it cannot be combined with --no-cache")
    settings: dict[str, Any] = {
        "model": model,
        "api_base": api_base,
        "cache_dir": cache,
        "timeout": timeout,
        "max_retries": retries,
    }
    if no_cache:
        settings["use_cache"] = False
    if offline:
        settings["offline"] = True
    return settings


def make_console(stderr: bool = False):
    """A console for tables (see :func:`qlap_cli.terminal.console`): prints text literally."""
    from qlap_cli.terminal import console

    return console(stderr)
