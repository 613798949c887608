"""The scale-free replay: the learned weights' direction, replayed at θ*'s length."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from qlap_cli import assemble, metrics, runner

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def short_c(tmp_path_factory):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["name"] = "C-short"
    raw["episode"] = {"steps": 70, "windows": [[20, 25], [40, 45]]}
    path = tmp_path_factory.mktemp("scn") / "c_short.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    scn = assemble.scenario(str(path))
    return scn, assemble.domain(scn)


def replayed_with(scn, dom, weights):
    """A finished pHRI episode whose final weights are replaced by ``weights``."""
    result = runner.run(scn, dom, assemble.updater("phri"), None)
    result.episode = replace(result.episode, final_weights=np.asarray(weights, dtype=float))
    return runner.with_replay(result, dom).replay


@pytest.mark.parametrize("scale", [0.1, 3.0, 1000.0])
def test_a_positive_multiple_of_theta_star_has_no_direction_regret(short_c, scale):
    scn, dom = short_c
    truth = scn.ground_truth
    assert np.array_equal(metrics.at_truth_scale(scale * truth, truth), truth)
    replay = replayed_with(scn, dom, scale * truth)
    exact = replayed_with(scn, dom, truth)
    assert replay["regret_direction"] == exact["regret_direction"] == 0.0
    assert replay["return_direction"] == exact["oracle_return"]


def test_direction_regret_ignores_the_size_the_raw_regret_depends_on(short_c):
    scn, dom = short_c
    truth = scn.ground_truth
    learned = truth + np.linspace(-0.6, 0.6, truth.size) * np.abs(truth).max()
    small, large = replayed_with(scn, dom, learned), replayed_with(scn, dom, 40 * learned)
    assert small["regret_direction"] == pytest.approx(large["regret_direction"], abs=1e-6)
    assert small["regret_direction"] == pytest.approx(
        small["oracle_return"] - small["return_direction"]
    )
    rescaled = metrics.at_truth_scale(learned, truth)
    assert np.linalg.norm(rescaled) == pytest.approx(np.linalg.norm(truth))
    assert metrics.nmse(rescaled, truth) == pytest.approx(metrics.nmse(learned, truth))


def test_zero_weights_stay_zero():
    assert np.array_equal(metrics.at_truth_scale(np.zeros(3), np.array([1.0, 2.0, 2.0])), [0, 0, 0])
