"""The plugin boundary stays whole: the import-linter contract forbids every qlap_cli module
but the API, and the examples (plugins written as a stranger writes them, tests included)
import nothing of qlap but qlap_cli.api."""

import ast
import pkgutil
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: import-linter brings tomli
    import tomli as tomllib

import qlap_cli
from qlap_cli import api

ROOT = Path(__file__).resolve().parents[1]


def contract(name: str) -> dict:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return next(c for c in config["contracts"] if c["name"].startswith(name))


def test_the_plugins_contract_forbids_every_module_but_the_api():
    modules = {f"qlap_cli.{m.name}" for m in pkgutil.iter_modules(qlap_cli.__path__)}
    forbidden = set(contract("Plugins import only the API")["forbidden_modules"])
    assert forbidden == modules - {"qlap_cli.api"}


def qlap_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append(node.module)
        elif isinstance(node, ast.Import):
            found.extend(alias.name for alias in node.names)
    return [m for m in found if m.split(".")[0] == "qlap_cli"]


def test_the_examples_import_only_the_api():
    files = sorted((ROOT / "examples").rglob("*.py"))
    assert len(files) > 5
    outside = {
        str(f.relative_to(ROOT)): m for f in files for m in qlap_imports(f) if m != "qlap_cli.api"
    }
    assert outside == {}


def test_every_api_name_resolves():
    for name in api.__all__:
        assert getattr(api, name) is not None, name
