"""Plugin discovery: built-ins, a third-party plugin, duplicate names, misspelled hooks."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pluggy
import pytest
from typer.testing import CliRunner

from qlap_cli import hookimpl, plugins
from qlap_cli.cli import app
from qlap_cli.errors import PluginError

EXAMPLE = (
    Path(__file__).resolve().parents[1] / "examples" / "qlap-example-plugin" / "qlap_example.py"
)
runner = CliRunner()


@pytest.fixture
def register_plugin():
    names = []

    def register(obj, name):
        plugins.pm.register(obj, name=name)
        names.append(name)
        return obj

    yield register
    for name in names:
        plugins.pm.unregister(name=name)


@pytest.fixture
def example_plugin(register_plugin):
    spec = importlib.util.spec_from_file_location("qlap_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["qlap_example"] = module
    yield register_plugin(module, "qlap_example")
    sys.modules.pop("qlap_example", None)


def test_plugins_json_lists_builtins_and_their_names():
    result = runner.invoke(app, ["plugins", "--json"])
    assert result.exit_code == 0, result.output
    data = {p["name"]: p for p in json.loads(result.output)}
    assert set(data["qlap_updaters"]["updaters"]) == {
        "phri",
        "masked",
        "language-only",
        "quicklap",
        "no-context",
        "quicklap-reference",
        "language-only-reference",
        "no-context-reference",
        "oracle",
    }
    assert data["qlap_mock"]["backends"] == ["mock"]
    assert data["qlap_driving"]["domains"] == ["driving"]
    assert all(p["builtin"] for p in data.values())


def test_listing_plugins_imports_no_simulator_or_client():
    code = (
        "import sys; from typer.testing import CliRunner; from qlap_cli.cli import app;"
        "assert CliRunner().invoke(app, ['plugins', '--json']).exit_code == 0;"
        "print([m for m in ('highway_env', 'robosuite', 'litellm', 'qlap_driving.domain')"
        " if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_third_party_plugin_is_listed_and_used(example_plugin):
    listed = {p["name"]: p for p in json.loads(runner.invoke(app, ["plugins", "--json"]).output)}
    assert listed["qlap_example"]["updaters"] == ["signed-step"]
    assert listed["qlap_example"]["backends"] == ["everything"]
    assert listed["qlap_example"]["builtin"] is False
    result = runner.invoke(
        app,
        [
            "parse",
            "Be careful.",
            "--scenario",
            "driving/c",
            "--dphi",
            "cone_distance=2",
            "--backend",
            "everything",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    out = json.loads(result.output)
    assert out["gate"] == dict.fromkeys(out["features"], 1.0)
    # m = 0.5, r = 1, μ = 0: quicklap moves the cone weight by w_φ·ΔΦ.
    assert out["delta"]["quicklap"]["cone_distance"] == pytest.approx(
        out["w_phi"]["cone_distance"] * 2
    )
    assert plugins.updaters().get("signed-step").load().delta is example_plugin._signed_step


def test_duplicate_names_name_both_plugins(register_plugin):
    class Clash:
        @hookimpl
        def register_updaters(self, register):
            register("phri", object())

    register_plugin(Clash(), "clash")
    with pytest.raises(
        PluginError, match="'phri' is registered by both plugin 'qlap_updaters' and plugin 'clash'"
    ):
        plugins.updaters()


def test_misspelled_hook_fails_loudly(register_plugin):
    class Typo:
        @hookimpl
        def register_updater(self, register):
            pass

    register_plugin(Typo(), "typo")
    with pytest.raises(pluggy.PluginValidationError, match="register_updater"):
        plugins.pm.check_pending()


def test_unknown_names_list_the_choices():
    with pytest.raises(
        PluginError,
        match="unknown updater 'fancy'; choose from language-only, language-only-reference, masked",
    ):
        plugins.updaters().get("fancy")
