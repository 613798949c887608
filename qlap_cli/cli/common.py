"""What every command shares: the typer app, one-line errors, shared options, output."""

from __future__ import annotations

import functools
import inspect
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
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


@dataclass(frozen=True)
class LazyCommand:
    """A command imported only when it runs: ``module:function`` and the one paragraph
    ``qlap --help`` lists it with (tests/test_startup.py keeps it equal to the docstring's)."""

    target: str
    summary: str


class OneLineErrors(TyperGroup):
    """Bad flags (a value out of range, a missing option) end in one ``error:`` line naming the
    flag and pointing at ``--help``, like every other bad input, instead of a usage box.

    Commands load lazily, so ``qlap --help`` imports no numpy, simulator or sweep code:
    qlap's own from :attr:`lazy` when one is run, plugins' (``register_commands``) when a
    command that is not qlap's is asked for or the commands are listed.
    """

    #: qlap's own commands, in ``--help`` order (filled in by :mod:`qlap_cli.cli`).
    lazy: dict[str, LazyCommand] = {}
    #: The plugins' commands, by name (set by :mod:`qlap_cli.cli`; it loads the plugins).
    plugin_commands: Callable[[], dict[str, Any]] | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._listing = False
        self._with_plugins = False
        super().__init__(*args, **kwargs)

    @property
    def commands(self) -> dict[str, Any]:
        """Every command, loaded (what a walk of the command tree sees, e.g. the docs test);
        running one command loads only that one."""
        for name in self.lazy:
            self.get_command(None, name)
        self._add_plugin_commands()
        return self._commands

    @commands.setter
    def commands(self, value: dict[str, Any]) -> None:
        self._commands = dict(value)

    def add_command(self, cmd: Any, name: str | None = None) -> None:
        self._commands[name or cmd.name] = cmd

    def list_commands(self, ctx: Any) -> list[str]:
        self._add_plugin_commands()
        return [*self.lazy, *(n for n in self._commands if n not in self.lazy)]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in self._commands:
            return self._commands[cmd_name]
        lazy = self.lazy.get(cmd_name)
        if lazy is not None:
            if self._listing:  # the listing needs only the summary
                return typer.core.TyperCommand(cmd_name, help=lazy.summary)
            self._commands[cmd_name] = _typer_command(cmd_name, lazy.target)
            return self._commands[cmd_name]
        self._add_plugin_commands()
        return self._commands.get(cmd_name)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False

    def _add_plugin_commands(self) -> None:
        if self._with_plugins or self.plugin_commands is None:
            return
        self._with_plugins = True
        try:
            found = self.plugin_commands()
        except QlapError as err:  # only a bad QLAP_LOAD_PLUGINS gets here
            print_error(err)
            raise typer.Exit(1) from None
        for name, command in found.items():
            if name not in self.lazy:
                self._commands.setdefault(name, command)

    # typer turns a Ctrl-C that lands while it parses the command line or imports a command
    # into a silent exit 130; a command's own Ctrl-C has been reported by the time it gets here.
    def make_context(self, *args: Any, **kwargs: Any) -> Any:
        try:
            return super().make_context(*args, **kwargs)
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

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


def _typer_command(name: str, target: str) -> Any:
    """The click command typer makes of the function ``target`` (``module:function``)."""
    import importlib

    from typer.main import get_command_from_info
    from typer.models import CommandInfo

    module, _, attr = target.partition(":")
    function = getattr(importlib.import_module(module), attr)
    return get_command_from_info(
        CommandInfo(name=name, callback=function),
        pretty_exceptions_short=app.pretty_exceptions_short,
        rich_markup_mode=app.rich_markup_mode,
    )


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


@dataclass(frozen=True)
class BackendChoice:
    """What a command's shared backend flags chose (see :func:`backend_options`)."""

    name: str | None = None
    model: str | None = None
    api_base: str | None = None
    cache: str | None = None
    no_cache: bool = False
    offline: bool = False
    timeout: float | None = None
    retries: int | None = None

    def settings(self) -> dict[str, Any]:
        """The backend's settings; unset ones fall back to the scenario or the defaults."""
        return backend_settings(
            self.model,
            self.api_base,
            self.cache,
            self.no_cache,
            self.offline,
            self.timeout,
            self.retries,
        )

    def build(self, scn: Any, default: str | None = None) -> Any:
        """The language backend chosen, else ``default`` (a session's or a plan's), else the
        scenario's ``llm.backend``."""
        from qlap_cli import assemble

        return assemble.backend(scn, self.name or default, **self.settings())


#: A command's ``backend`` parameter before :func:`backend_options` fills it in.
DEFAULT_BACKEND = BackendChoice()

#: The backend flags every command that asks a language model takes, in ``--help`` order.
_BACKEND_FLAGS: tuple[tuple[str, Any, Any], ...] = (
    ("backend", BackendOpt, None),
    ("model", ModelOpt, None),
    ("api_base", ApiBaseOpt, None),
    ("cache", CacheOpt, None),
    ("no_cache", NoCacheOpt, False),
    ("offline", OfflineOpt, False),
    ("timeout", TimeoutOpt, None),
    ("retries", RetriesOpt, None),
)


def backend_options(func: F) -> F:
    """Give a command the shared backend flags (``--backend``, ``--model``, ``--api-base``,
    ``--cache``, ``--no-cache``, ``--offline``, ``--timeout``, ``--retries``) in place of its
    ``backend`` parameter, which receives them as one :class:`BackendChoice`."""
    signature = inspect.signature(func, eval_str=True)
    if "backend" not in signature.parameters:
        raise TypeError(f"{func.__name__}: backend_options needs a parameter named 'backend'")
    flags = [
        inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=kind)
        for name, kind, default in _BACKEND_FLAGS
    ]
    params: list[inspect.Parameter] = []
    for param in signature.parameters.values():
        if param.name == "backend":
            params.extend(flags)
        elif param.name in dict.fromkeys(n for n, _, _ in _BACKEND_FLAGS):
            raise TypeError(f"{func.__name__}: '{param.name}' is one of the backend flags")
        else:
            params.append(param.replace(kind=inspect.Parameter.KEYWORD_ONLY))

    @functools.wraps(func)
    def wrapper(**kwargs: Any) -> Any:
        chosen = {name: kwargs.pop(name, default) for name, _, default in _BACKEND_FLAGS}
        chosen["name"] = chosen.pop("backend")
        return func(**kwargs, backend=BackendChoice(**chosen))

    wrapper.__signature__ = signature.replace(parameters=params)  # type: ignore[attr-defined]
    wrapper.__annotations__ = {p.name: p.annotation for p in params}
    return wrapper  # type: ignore[return-value]


def make_console(stderr: bool = False):
    """A console for tables (see :func:`qlap_cli.terminal.console`): prints text literally."""
    from qlap_cli.terminal import console

    return console(stderr)
