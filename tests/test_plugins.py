"""Plugin discovery: built-ins, a third-party plugin, and registration that cannot break qlap
(a broken plugin is skipped with one warning line; every other command still works)."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from qlap_cli import hookimpl, plugins
from qlap_cli.cli import app
from qlap_cli.errors import PluginError
from qlap_cli.updaters import Updater

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "qlap-example-plugin" / "qlap_example.py"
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


def listed():
    result = runner.invoke(app, ["plugins", "--json"])
    assert result.exit_code == 0, result.output
    return {p["name"]: p for p in json.loads(result.stdout)}, result.stderr


def warnings_in(stderr):
    return [line for line in stderr.splitlines() if line.startswith("warning: ")]


def test_plugins_json_lists_builtins_and_their_names():
    data, stderr = listed()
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
    assert "driving/c" in data["qlap_scenarios"]["scenarios"]
    assert all(p["builtin"] and p["status"] == "ok" for p in data.values())
    assert {(p["distribution"], p["version"]) for p in data.values()} == {("qlap", "0.1.0")}
    assert data["qlap_driving"]["description"].startswith("The driving domain")
    phri = next(e for e in data["qlap_updaters"]["registered"] if e["name"] == "phri")
    assert phri == {"kind": "updater", "name": "phri", "description": phri["description"]}
    assert "lr·ΔΦ" in phri["description"]
    assert warnings_in(stderr) == []


def test_the_plugins_table_shows_where_each_plugin_comes_from(example_plugin):
    result = runner.invoke(app, ["plugins"])
    assert result.exit_code == 0, result.output
    for text in ("distribution", "version", "description", "qlap_example", "damped-quicklap"):
        assert text in result.stdout
    assert "QuickLAP's Δθ times learning.damping" in result.stdout


def test_listing_plugins_imports_no_simulator_or_client():
    code = (
        "import sys; from typer.testing import CliRunner; from qlap_cli.cli import app;"
        "assert CliRunner().invoke(app, ['plugins', '--json']).exit_code == 0;"
        "print([m for m in ('highway_env', 'robosuite', 'litellm', 'numba', 'qlap_driving.domain')"
        " if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_third_party_plugin_is_listed_and_used(example_plugin):
    data, _ = listed()
    assert data["qlap_example"]["updaters"] == ["signed-step", "damped-quicklap"]
    assert data["qlap_example"]["backends"] == ["everything"]
    assert data["qlap_example"]["builtin"] is False
    assert data["qlap_example"]["description"].startswith("A minimal third-party qlap plugin")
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
        out["terms"]["quicklap"]["w_phi"]["cone_distance"] * 2
    )
    # Plugin rules are shown by default; damped-quicklap is quicklap times learning.damping 0.5.
    assert out["delta"]["signed-step"]["cone_distance"] == 1.0
    assert out["delta"]["damped-quicklap"]["cone_distance"] == pytest.approx(
        0.5 * out["delta"]["quicklap"]["cone_distance"], rel=1e-15
    )
    assert plugins.updaters().load("signed-step").delta is example_plugin._signed_step


def test_a_name_taken_by_another_plugin_skips_the_newcomer(register_plugin):
    class Clash:
        @hookimpl
        def register_updaters(self, register):
            register("phri", Updater("phri", lambda x: x.dphi))

    register_plugin(Clash(), "clash")
    data, stderr = listed()
    assert warnings_in(stderr) == [
        "warning: plugin 'clash' skipped: its updater 'phri' is already registered by "
        "built-in plugin 'qlap_updaters'; rename it"
    ]
    assert data["clash"]["status"] == "skipped" and data["clash"]["updaters"] == []
    assert plugins.updaters().get("phri").plugin == "qlap_updaters"


class Raises:
    @hookimpl
    def register_updaters(self, register):
        raise RuntimeError("boom")


class NameMismatch:
    @hookimpl
    def register_updaters(self, register):
        register("half", Updater("half-quicklap", lambda x: x.dphi))


class BadKeyword:
    @hookimpl
    def register_domains(self, register):
        register("flat", "flat:Flat", feature=("a",))


class UnknownHook:
    @hookimpl
    def register_updater(self, register):
        pass


class MissingScenario:
    @hookimpl
    def register_scenarios(self, register):
        register("mine/x", "/no/such.yaml")


BROKEN = {
    Raises: "register_updaters raised RuntimeError: boom",
    NameMismatch: "register_updaters: registered updater 'half', but its Updater is named "
    "'half-quicklap'; give register() and Updater() the same name",
    BadKeyword: "register_domains: register() got unknown keyword feature; it takes features, "
    "extra, cost, description",
    UnknownHook: "it implements register_updater, which is not a qlap hook; the hooks are "
    "register_commands, register_domains, register_humans, register_llm_backends, "
    "register_scenarios, register_updaters",
    MissingScenario: "register_scenarios: registered scenario 'mine/x' as /no/such.yaml, which "
    "is not a file; ship the YAML as package data",
}


@pytest.mark.parametrize("plugin", list(BROKEN), ids=lambda cls: cls.__name__)
def test_a_broken_plugin_is_skipped_with_one_warning_and_qlap_still_works(register_plugin, plugin):
    register_plugin(plugin(), "broken")
    data, stderr = listed()
    assert warnings_in(stderr) == [f"warning: plugin 'broken' skipped: {BROKEN[plugin]}"]
    assert data["broken"]["status"] == "skipped" and data["broken"]["problem"] == BROKEN[plugin]
    run = runner.invoke(app, ["parse", "Mind the cone.", "--json"])
    assert run.exit_code == 0, run.output
    # Asking for what the plugin would have registered says where it went.
    with pytest.raises(PluginError, match="skipped plugin broken: see qlap plugins"):
        plugins.updaters().get("half")


def test_hooks_without_hookimpl_are_warned_about(register_plugin):
    class Forgetful:
        def register_updaters(self, register):
            register("forgotten", Updater("forgotten", lambda x: x.dphi))

    register_plugin(Forgetful(), "forgetful")
    _, stderr = listed()
    assert warnings_in(stderr) == [
        "warning: plugin 'forgetful': register_updaters() has no @hookimpl, so qlap never "
        "calls it; decorate it with @qlap_cli.hookimpl"
    ]
    assert "forgotten" not in plugins.updaters()


def test_a_target_that_does_not_import_is_one_line_when_used(register_plugin, tmp_path):
    class Lazy:
        @hookimpl
        def register_updaters(self, register):
            register("ghost", "qlap_no_such_module.rules:GHOST")

    register_plugin(Lazy(), "lazy")
    result = runner.invoke(app, ["run", "driving/c", "--method", "ghost"])
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        "error: --method: plugin 'lazy' registered updater 'ghost' as "
        "'qlap_no_such_module.rules:GHOST', which does not import (No module named "
        "'qlap_no_such_module'); fix the target given to register() or reinstall the plugin"
    )


def test_unknown_names_list_the_choices():
    with pytest.raises(
        PluginError,
        match="unknown updater 'fancy'; choose from language-only, language-only-reference, masked",
    ):
        plugins.updaters().get("fancy")


# --- the real entry-point path, in fresh interpreters ----------------------------------------


def install(site: Path, dist: str, version: str, summary: str, entry: str, module=None):
    """Make ``dist`` look pip-installed on ``site`` (a dist-info with its qlap entry point)."""
    info = site / f"{dist.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    info.joinpath("METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\nSummary: {summary}\n"
    )
    info.joinpath("entry_points.txt").write_text(f"[qlap]\n{entry}\n")
    if module is not None:
        name, source = module
        site.joinpath(f"{name}.py").write_text(source)


def qlap(site: Path, *args, load=None):
    import os

    env = {k: v for k, v in os.environ.items() if k != "QLAP_LOAD_PLUGINS"}
    paths = [str(site), str(ROOT / "examples" / "qlap-point-robot")]
    env["PYTHONPATH"] = os.pathsep.join([*paths, env.get("PYTHONPATH", "")])
    if load is not None:
        env["QLAP_LOAD_PLUGINS"] = load
    return subprocess.run(
        [sys.executable, "-m", "qlap_cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=site,
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    install(site, "qlap-point-demo", "2.3.4", "the point robot, installed", "point = qlap_point")
    install(site, "qlap-missing", "1.0", "points at nothing", "missing = qlap_not_there")
    raising = "from qlap_cli import hookimpl\n\n@hookimpl\ndef register_domains(register):\n"
    raising += "    raise ValueError('no licence')\n"
    install(
        site, "qlap-raising", "0.9", "raises", "raising = qlap_raising", ("qlap_raising", raising)
    )
    return site


def test_installed_plugins_show_distribution_version_and_description(site):
    done = qlap(site, "plugins", "--json", load="qlap-point-demo")
    assert done.returncode == 0, done.stderr
    data = {p["name"]: p for p in json.loads(done.stdout)}
    assert {k: data["point"][k] for k in ("distribution", "version", "description")} == {
        "distribution": "qlap-point-demo",
        "version": "2.3.4",
        "description": "the point robot, installed",
    }
    assert data["point"]["scenarios"] == ["point/slow-zone"] and "missing" not in data
    # What `qlap plugins` shows is what QLAP_LOAD_PLUGINS takes: the plugin's name too.
    by_name = qlap(site, "scenarios", "--json", load="point")
    assert by_name.returncode == 0, by_name.stderr
    assert "point/slow-zone" in {s["name"] for s in json.loads(by_name.stdout)}


def test_broken_installed_plugins_never_break_help(site):
    done = qlap(site, "--help", load="qlap-missing,raising,qlap-point-demo")
    assert done.returncode == 0, done.stderr
    assert warnings_in(done.stderr) == [
        "warning: plugin 'missing' (qlap-missing 1.0) skipped: it does not import "
        "(ModuleNotFoundError: No module named 'qlap_not_there')",
        "warning: plugin 'raising' (qlap-raising 0.9) skipped: register_domains raised "
        "ValueError: no licence",
    ]
    assert "Usage" in done.stdout


def test_an_unknown_qlap_load_plugins_name_is_one_line(site):
    done = qlap(site, "--help", load="nonexistent")
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr.startswith(
        "error: QLAP_LOAD_PLUGINS names nonexistent, which is no installed qlap plugin"
    )
    assert "point (qlap-point-demo)" in done.stderr


def test_the_installed_point_robot_runs(site):
    done = qlap(site, "run", "point/slow-zone", "--method", "phri", "--json", load="point")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["domain"] == "point"
