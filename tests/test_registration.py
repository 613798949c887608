"""Registration only ever skips the offender: a plugin whose rule clashes with another's
parameters, uses a reserved or unselectable name, or looks the registries up from inside its
hook is skipped with one warning naming it, and everything else keeps working."""

import json

import pytest

from qlap_cli import plugins, rules
from qlap_cli.api import Param, Updater, hookimpl, invoke, registered


def warnings_in(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("warning: ")]


def plugin_with_rule(rule: Updater, name: str | None = None):
    class Plugin:
        @hookimpl
        def register_updaters(self, register):
            register(name or rule.name, rule)

    return Plugin()


def listed() -> tuple[dict, str]:
    result = invoke(["plugins", "--json"])
    assert result.exit_code == 0, result.output
    return {p["name"]: p for p in json.loads(result.stdout)}, result.stderr


def test_a_rule_declaring_alpha_its_own_way_is_skipped_and_phri_still_runs():
    own_alpha = Updater("greedy", lambda x: x.dphi, params=(Param("alpha", 0.5),))
    with registered(plugin_with_rule(own_alpha), "greedy"):
        data, stderr = listed()
        assert warnings_in(stderr) == [
            "warning: plugin 'greedy' skipped: register_updaters: rule 'greedy' declares "
            "parameter 'alpha' unlike rule 'phri' of built-in plugin 'qlap_updaters' "
            "(float 0.5 vs float 1.0, [0.0, None]); declare it the same way or rename it"
        ]
        assert data["greedy"]["status"] == "skipped"
        result = invoke(["run", "driving/c", "--method", "phri", "--json"])
        assert result.exit_code == 0, result.output
        out = json.loads(result.stdout)
        # pHRI at the scenario's lr.phri 0.5: θ₁ = θ₀ + 0.5·ΔΦ₁, untouched by the skipped rule.
        first = [w0 + 0.5 * d for w0, d in zip(out["weights_initial"].values(),
                                               out["dphi_per_update"][0], strict=True)]  # fmt: skip
        assert out["weights_per_update"][0] == pytest.approx(first, rel=1e-12)
        assert out["status"] == "ok" and "greedy" not in rules.names()
        assert invoke(["scenarios", "--json"]).exit_code == 0


def test_sharing_a_parameter_declared_the_same_way_is_allowed():
    alpha = next(p for p in rules.get("quicklap").params if p.name == "alpha")
    rule = Updater("twice-alpha", lambda x: 2 * x.params.alpha * x.dphi, params=(alpha,))
    with registered(plugin_with_rule(rule), "twice"):
        data, stderr = listed()
        assert warnings_in(stderr) == []
        assert data["twice"]["status"] == "ok" and "twice-alpha" in rules.names()


def test_two_rules_of_one_plugin_declaring_a_parameter_differently_skip_that_plugin():
    class Twice:
        @hookimpl
        def register_updaters(self, register):
            for name, default in (("one", 0.1), ("two", 0.2)):
                register(name, Updater(name, lambda x: x.dphi, params=(Param("gain", default),)))

    with registered(Twice(), "twice"):
        data, stderr = listed()
        assert warnings_in(stderr) == [
            "warning: plugin 'twice' skipped: register_updaters: rule 'two' declares parameter "
            "'gain' unlike rule 'one' of plugin 'twice' (float 0.2 vs float 0.1); declare it "
            "the same way or rename it"
        ]
        assert "one" not in rules.names() and "quicklap" in rules.names()


def test_a_reserved_parameter_name_skips_the_plugin():
    rule = Updater("rated", lambda x: x.dphi, params=(Param("lr", 1.0),))
    with registered(plugin_with_rule(rule), "rated"):
        _, stderr = listed()
        assert warnings_in(stderr) == [
            "warning: plugin 'rated' skipped: register_updaters: rule 'rated' declares "
            "parameter 'lr', which the scenario's learning: block reserves (lr, extra); "
            "rename it"
        ]


@pytest.mark.parametrize("name", ["quicklap ", "my,rule", "two words"])
def test_a_name_no_flag_can_select_is_refused(name):
    with registered(plugin_with_rule(Updater(name, lambda x: x.dphi)), "spaced"):
        data, stderr = listed()
        assert warnings_in(stderr) == [
            f"warning: plugin 'spaced' skipped: register_updaters: register() got the updater "
            f"name {name!r}; a name has no spaces or commas (commas separate names in "
            "--methods and --human)"
        ]
        assert rules.get("quicklap").name == "quicklap"


def test_a_hook_composes_rules_registered_before_it():
    class Composer:
        @hookimpl
        def register_updaters(self, register):
            half = rules.scaled(rules.get("phri"), 0.5, name="half-phri")
            register(half.name, half)

    with registered(Composer(), "composer"):
        data, stderr = listed()
        assert warnings_in(stderr) == []
        assert rules.get("half-phri").description == "phri times 0.5"


def test_a_hook_looking_up_the_registries_skips_only_its_plugin():
    class Lookup:
        @hookimpl
        def register_updaters(self, register):
            for name in plugins.domains().names():  # not yet built: this is a hook
                register(f"{name}-rule", Updater(f"{name}-rule", lambda x: x.dphi))

    with registered(Lookup(), "lookup"):
        data, stderr = listed()
        assert warnings_in(stderr) == [
            "warning: plugin 'lookup' skipped: register_updaters raised PluginError: a "
            "register_* hook looked up qlap's registries, which are being built from those "
            "hooks; inside a hook, compose only rules registered before it (rules.get), and "
            "look anything else up when a command runs"
        ]
        assert all(p["status"] == "ok" for n, p in data.items() if n != "lookup")
