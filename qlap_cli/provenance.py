"""What a sweep's numbers depend on besides the scenario file: the code that computed them.

A resumed ``qlap compare`` keeps a finished row only while this fingerprint is unchanged, so
editing a domain, a rule or a language backend (built-in or a plugin's), editing qlap's episode
loop, or upgrading a plugin reruns the episodes it touches.
"""

from __future__ import annotations

import hashlib
import importlib.util
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

from qlap_cli import __version__, plugins
from qlap_cli.updaters import Updater

#: qlap's own modules every episode's numbers pass through.
CORE = (
    "qlap_cli.episode",
    "qlap_cli.runner",
    "qlap_cli.boundary",
    "qlap_cli.interpreter",
    "qlap_cli.interpretation",
    "qlap_cli.metrics",
    "qlap_cli.updaters",
    "qlap_cli.scenario",
)
#: What a language rule's interpretation also depends on (chat prompting and the prompts).
LANGUAGE = ("qlap_cli.chat", "qlap_cli.prompts", "qlap_prompts")

_digests: dict[tuple[str, int, int], str] = {}


def code_fingerprint(
    domain: str, updater: Updater, backend: str | None, human: str = "expert"
) -> str:
    """A short hash of the code behind one (domain, rule, backend, simulated person) episode:
    qlap's core, each plugin's distribution and version, and the source of the packages that
    define the domain, the rule (following composed rules to their parts), the human model
    and, for language rules, the backend."""
    digest = hashlib.sha256(f"qlap {__version__}".encode())
    modules = [*CORE, *_entry_modules("register_domains", domain)]
    modules += _entry_modules("register_updaters", updater.name)
    modules += [m for fn in _functions(updater.delta) for m in _modules_of(fn)]
    modules += ["qlap_cli.humans", *_entry_modules("register_humans", human)]
    if backend is not None:
        modules += [*_entry_modules("register_llm_backends", backend), *LANGUAGE]
    for module in dict.fromkeys(modules):
        digest.update(f"\0{module}".encode())
        for path in _source_files(module):
            digest.update(_file_digest(path).encode())
    for owner in dict.fromkeys(_owners(domain, updater.name, backend, human)):
        about = plugins.info(owner)
        digest.update(f"\0{owner} {about.distribution} {about.version}".encode())
    return digest.hexdigest()[:12]


def _owners(domain: str, rule: str, backend: str | None, human: str) -> Iterator[str]:
    for hook, name in (
        ("register_domains", domain),
        ("register_updaters", rule),
        ("register_llm_backends", backend),
        ("register_humans", human),
    ):
        registry = plugins.registry(hook)
        if name is not None and name in registry:
            yield registry.get(name).plugin


def _entry_modules(hook: str, name: str) -> list[str]:
    """The plugin's own module and, for a ``"module:attr"`` target, the target's module."""
    registry = plugins.registry(hook)
    if name not in registry:
        return []
    entry = registry.get(name)
    out = [m for m in (plugins.info(entry.plugin).module,) if m]
    if isinstance(entry.target, str):
        out.append(entry.target.partition(":")[0])
    else:
        out += _modules_of(entry.target)
    return out


def _functions(fn: Any) -> Iterator[Any]:
    """``fn`` or, through ``functools.partial``, every function it is built from."""
    if not isinstance(fn, partial):
        yield fn
    else:
        for part in (fn.func, *fn.args, *fn.keywords.values()):
            if isinstance(part, tuple):
                for item in part:
                    yield from _functions(item)
            elif callable(part):
                yield from _functions(part)


def _modules_of(obj: Any) -> list[str]:
    module = getattr(obj, "__module__", None) or type(obj).__module__
    return [module] if isinstance(module, str) else []


def _source_files(module: str) -> list[Path]:
    """A qlap_cli module's own file; for any other module, every file of its top-level
    package (a domain's planner counts as much as its domain module)."""
    name = module if module.startswith("qlap_cli.") else module.split(".")[0]
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return []
    if spec is None:
        return []
    if spec.submodule_search_locations and not module.startswith("qlap_cli."):
        return sorted(
            p
            for root in spec.submodule_search_locations
            for p in Path(root).rglob("*")
            if p.suffix in (".py", ".yaml") and "__pycache__" not in p.parts
        )
    return [Path(spec.origin)] if spec.origin and Path(spec.origin).is_file() else []


def _file_digest(path: Path) -> str:
    stat = path.stat()
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    if key not in _digests:
        _digests[key] = hashlib.sha256(path.name.encode() + b"\0" + path.read_bytes()).hexdigest()
    return _digests[key]
