"""The plugin boundary: a domain or a rule that breaks its contract (missing methods, wrong
lengths, NaN, a crash) fails its episode with one line naming the plugin, the method and the
fix — never a traceback, never a fallback, never `nmse nan`."""

import csv
import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import qlap_point
from qlap_cli import boundary, hookimpl
from qlap_cli.cli import app
from qlap_cli.errors import ContractError
from qlap_cli.testing import one_line_error, registered
from qlap_cli.updaters import Updater
from qlap_point.domain import PointDomain

runner = CliRunner()


class NanFeatures(PointDomain):
    def features(self, world):
        values = super().features(world)
        return values * np.nan if world.robot.x > 0.45 else values  # from step 5 on


class ShortFeatures(PointDomain):
    def features(self, world):
        return super().features(world)[:3]


class NanPlan(PointDomain):
    def plan(self, world, weights, *, role):
        return (
            np.array([np.nan, 0.0]) if role == "expert" else super().plan(world, weights, role=role)
        )


class CrashingPlan(PointDomain):
    def plan(self, world, weights, *, role):
        return 1 / 0


class Incomplete:
    """Written before reading the guide: no step_ego, no describe."""

    def __init__(self, scenario):
        pass

    reset = plan = step = ego = with_ego = features = lambda self, *a, **k: None


FAULTY_DOMAINS = {
    "nan-features": NanFeatures,
    "short-features": ShortFeatures,
    "nan-plan": NanPlan,
    "crashing-plan": CrashingPlan,
    "incomplete": Incomplete,
}
FAULTY_RULES = {
    "nan-rule": lambda x: np.full(len(x.dphi), np.nan),
    "short-rule": lambda x: x.dphi[:2],
    "huge-rule": lambda x: np.full(len(x.dphi), 1e308),
    "crashing-rule": lambda x: x.params["no_such_parameter"],
}


class Faults:
    """A plugin whose domains and rules each break the contract one way."""

    @hookimpl
    def register_domains(self, register):
        for name, cls in FAULTY_DOMAINS.items():
            register(name, cls, features=qlap_point.FEATURES)

    @hookimpl
    def register_updaters(self, register):
        for name, delta in FAULTY_RULES.items():
            register(name, Updater(name, delta))


@pytest.fixture(autouse=True)
def plugins_installed():
    with registered(qlap_point), registered(Faults(), "faults"):
        yield


def scenario(tmp_path, domain="point", steps=40, windows=((10, 15), (25, 30))):
    with registered(qlap_point):
        from qlap_cli import assemble

        raw = yaml.safe_load(assemble.resolve_scenario_path("point/slow-zone").read_text())
    raw.update(domain=domain, name=domain)
    raw["episode"] = {"steps": steps, "windows": [list(w) for w in windows]}
    path = tmp_path / f"{domain}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def error_message(result):
    """The one ``error:`` line's message, without the prefix."""
    return one_line_error(result).removeprefix("error: ")


@pytest.mark.parametrize(
    ("domain", "message"),
    [
        (
            "nan-features",
            "domain 'nan-features' of plugin 'faults': features() at step 5 is nan for "
            "progress; return one finite number per name in scenario.feature_names, in that "
            "order",
        ),
        (
            "short-features",
            "domain 'short-features' of plugin 'faults': features() at step 0 has 3 values, but "
            "the scenario has 4 features (progress, path, obstacle_clearance, zone_clearance); "
            "return one finite number per name in scenario.feature_names, in that order",
        ),
        (
            "nan-plan",
            "domain 'nan-plan' of plugin 'faults': plan(role='expert') returned [nan, 0.0] at "
            "step 9; return a finite control (check the planner for divisions by zero)",
        ),
        (
            "incomplete",
            "domain 'incomplete' of plugin 'faults': Incomplete has no step_ego(), describe(); "
            "a domain implements reset, plan, step, ego, with_ego, step_ego, features, describe "
            "(see docs/domains.md)",
        ),
    ],
)
def test_a_domain_that_breaks_its_contract_is_one_line(tmp_path, domain, message):
    for extra in ([], ["--json"], ["--out", str(tmp_path / "out")]):
        result = runner.invoke(app, ["run", scenario(tmp_path, domain), "-m", "phri", *extra])
        assert error_message(result) == message
    # The failed result is written, so the folder says what went wrong.
    written = json.loads((tmp_path / "out" / "result.json").read_text())
    assert written["status"] == "failed" and written["error"] == message


def test_a_domain_crash_names_the_method_and_the_line(tmp_path):
    line = error_message(runner.invoke(app, ["run", scenario(tmp_path, "crashing-plan")]))
    assert line.startswith(
        "domain 'crashing-plan' of plugin 'faults': plan() raised ZeroDivisionError: division "
        "by zero (at "
    )
    crash_line = CrashingPlan.plan.__code__.co_firstlineno + 1
    assert line.endswith(f"test_plugin_boundary.py:{crash_line}); fix the domain")


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")  # huge-rule's, in the planner
@pytest.mark.parametrize(
    ("rule", "message"),
    [
        (
            "nan-rule",
            "updater 'nan-rule' of plugin 'faults': delta() at correction 1 is nan for "
            "progress; return one finite Δθ per feature (guard divisions by zero)",
        ),
        (
            "short-rule",
            "updater 'short-rule' of plugin 'faults': delta() at correction 1 has 2 values, but "
            "the scenario has 4 features (progress, path, obstacle_clearance, zone_clearance); "
            "return one finite Δθ per feature (guard divisions by zero)",
        ),
        (
            "huge-rule",
            "updater 'huge-rule' of plugin 'faults': the weights after correction 2 is inf for "
            "progress; its Δθ grew without bound; bound the rule's step",
        ),
    ],
)
def test_a_rule_that_breaks_its_contract_fails_the_episode_not_a_fallback(tmp_path, rule, message):
    assert error_message(runner.invoke(app, ["run", scenario(tmp_path), "-m", rule])) == message


def test_a_rule_crash_is_one_line(tmp_path):
    line = error_message(runner.invoke(app, ["run", scenario(tmp_path), "-m", "crashing-rule"]))
    assert line.startswith(
        "updater 'crashing-rule' of plugin 'faults': delta() raised KeyError: \"learning "
        "parameter 'no_such_parameter' is not declared by any installed rule;"
    )


def test_parse_checks_plugin_rules_too():
    result = runner.invoke(app, ["parse", "Mind the cone.", "--methods", "phri,nan-rule"])
    assert error_message(result).startswith(
        "updater 'nan-rule' of plugin 'faults': delta() at correction 1 is nan for "
        "speed_desirability"
    )


def test_in_a_sweep_the_broken_episode_fails_and_the_others_finish(tmp_path):
    out = tmp_path / "out"
    args = ["compare", scenario(tmp_path), scenario(tmp_path, "nan-features")]
    args += ["--methods", "phri,nan-rule", "--out", str(out), "--workers", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    statuses = {}
    for r in rows:  # language-free rules: one episode reported under each of six utterances
        statuses.setdefault((r["scenario"], r["method"]), set()).add(r["status"])
    assert statuses == {
        ("point", "phri"): {"ok"},
        ("point", "nan-rule"): {"failed"},
        ("nan-features", "phri"): {"failed"},
        ("nan-features", "nan-rule"): {"failed"},
    }
    failed = next(r for r in rows if (r["scenario"], r["method"]) == ("point", "nan-rule"))
    assert failed["error"].startswith("ContractError: updater 'nan-rule' of plugin 'faults'")
    assert failed["nmse"] == "" and failed.get("fallbacks", "") == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"]


def test_a_domain_written_against_the_old_contract_still_runs(tmp_path):
    # No feature_names attribute, no render: only the eight methods the loop calls.
    class Minimal:
        def __init__(self, inner):
            self._inner = inner

        def __getattr__(self, name):
            if name in boundary.DOMAIN_METHODS:
                return getattr(self._inner, name)
            raise AttributeError(name)

    class Old:
        @hookimpl
        def register_domains(self, register):
            register(
                "old",
                lambda scn: Minimal(PointDomain.from_scenario(scn)),
                features=qlap_point.FEATURES,
            )

    with registered(Old(), "old"):
        result = runner.invoke(app, ["run", scenario(tmp_path, "old"), "-m", "phri", "--json"])
    assert result.exit_code == 0, result.output
    assert len(json.loads(result.stdout)["corrections"]) == 2


def test_check_vector_accepts_what_numpy_reads_as_numbers():
    got = boundary.check_vector([1, 2.5], ("a", "b"), who="w", what="x", fix="f")
    np.testing.assert_array_equal(got, [1.0, 2.5])
    with pytest.raises(ContractError, match="w: x is None, not a list of 1 numbers; f"):
        boundary.check_vector(None, ("a",), who="w", what="x", fix="f")
    with pytest.raises(ContractError, match="w: x is -inf for b; f"):
        boundary.check_vector([0, -np.inf], ("a", "b"), who="w", what="x", fix="f")
