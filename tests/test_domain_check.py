"""Every domain is built and stepped before the first episode: numbers that would be silently
wrong (a reset that ignores its seed, a step that changes its input, features scaled by 1e12)
stop `run` and `compare` on one line naming the plugin, a failed `run` still writes its
result, and a malformed control_scale is one warning and ignored."""

import csv
import json

import numpy as np
import pytest
import yaml

import qlap_point
from qlap_cli.api import hookimpl, invoke, registered, resolve_scenario_path
from qlap_point.domain import PointDomain


class SeedIgnoring(PointDomain):
    """Draws its obstacle from an unseeded generator: every reset a different world."""

    def reset(self, seed):
        return super().reset(int(np.random.default_rng().integers(10**9)))


class MutatingStep(PointDomain):
    def step(self, world, control):
        control *= 0.5  # halves the robot's control in place: the loop's copy changes too
        return super().step(world, control)


class HugeFeatures(PointDomain):
    def features(self, world):
        return 1e12 * super().features(world)


class WordScale(PointDomain):
    control_scale = "one metre per second"


class ShortScale(PointDomain):
    @property
    def control_scale(self):
        return np.ones(3)


DOMAINS = {
    "seedless": SeedIgnoring,
    "mutating": MutatingStep,
    "huge": HugeFeatures,
    "wordy": WordScale,
    "short": ShortScale,
}


class Faulty:
    @hookimpl
    def register_domains(self, register):
        for name, cls in DOMAINS.items():
            register(name, cls, features=qlap_point.FEATURES)


@pytest.fixture(autouse=True)
def plugins():
    with registered(qlap_point), registered(Faulty(), "faulty"):
        yield


def scenario(tmp_path, domain):
    raw = yaml.safe_load(resolve_scenario_path("point/slow-zone").read_text())
    raw["domain"] = domain
    path = tmp_path / f"{domain}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def one_error(result):
    assert result.exit_code == 1, result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and "Traceback" not in result.output, result.stderr
    return lines[0]


def test_a_reset_that_ignores_its_seed_is_reported_before_the_first_episode(tmp_path):
    out = tmp_path / "out"
    bad, good = scenario(tmp_path, "seedless"), scenario(tmp_path, "point")
    yaml_good = yaml.safe_load(open(good))
    yaml_good["name"] = "good"
    open(good, "w").write(yaml.safe_dump(yaml_good))
    args = ["compare", bad, good, "--methods", "phri", "--seeds", "2", "--out", str(out)]
    result = invoke([*args, "--workers", "1"])
    one_error(result)
    problem = (
        "domain 'seedless' of plugin 'faulty': reset(7) twice gave different features (from "
        "step 0); draw every random number from the seed reset() is given "
        "(np.random.default_rng(seed)), so an episode can be reproduced (see docs/domains.md)"
    )
    lines = result.stderr.splitlines()
    # Reported first, before any episode ran; then each distinct error once, with its count.
    assert lines[0] == f"warning: scenario slow-zone: {problem}; its episodes will be failed rows"
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    failed = sum(r["status"] == "failed" for r in rows)  # one per seed and utterance
    assert failed == 12 and f"warning: {failed} rows: ContractError: {problem}" in lines
    assert {(r["scenario"], r["seed"]): r["status"] for r in rows} == {
        ("slow-zone", "7"): "failed",
        ("slow-zone", "8"): "failed",
        ("good", "7"): "ok",
        ("good", "8"): "ok",
    }


def test_a_failed_run_writes_its_result(tmp_path):
    out = tmp_path / "out"
    args = ["run", scenario(tmp_path, "mutating"), "--method", "phri", "--json", "--out", str(out)]
    result = invoke(args)
    error = one_error(result)
    expected = (
        "domain 'mutating' of plugin 'faulty': step() at step 1 changed the control it was "
        "given; return a new world (see docs/domains.md)"
    )
    assert error == f"error: {expected}"
    printed = json.loads(result.stdout)
    assert printed == json.loads((out / "result.json").read_text())
    assert (printed["status"], printed["error"], printed["method"]) == ("failed", expected, "phri")
    assert printed["seed"] == 7 and printed["domain"] == "mutating"


def test_features_a_trillion_times_too_large_are_refused(tmp_path):
    error = one_error(invoke(["run", scenario(tmp_path, "huge"), "--method", "phri"]))
    # At the start (y = 0) the path feature is exactly 1, so 1e12 times it.
    assert "features() is 1e+12 for path at step 0; scale features to about [-1, 1]" in error


@pytest.mark.parametrize(
    ("domain", "problem"),
    [
        ("wordy", "control_scale is str, not numbers"),
        ("short", "control_scale has shape (3,); give 2 numbers, one per control"),
    ],
)
def test_a_malformed_control_scale_is_one_warning_and_ignored(tmp_path, domain, problem):
    args = ["run", scenario(tmp_path, domain), "-m", "phri", "--human", "noisy", "--json"]
    result = invoke(args)
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and warnings[0].startswith(
        f"warning: domain '{domain}' of plugin 'faulty': {problem}"
    )
    assert json.loads(result.stdout)["status"] == "ok"


def test_plugins_check_tries_every_domain_that_has_a_scenario():
    result = invoke(["plugins", "--check", "--json"])
    assert result.exit_code == 0, result.output  # the faulty domains have no registered scenario
    checks = {c["domain"]: c for c in json.loads(result.stdout)}
    assert checks["point"] == {
        "domain": "point",
        "scenario": "point/slow-zone",
        "status": "ok",
        "error": "",
    }
    assert checks["seedless"]["status"] == "unchecked"
