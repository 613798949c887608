"""Helpers of the driving tests: the shipped paper scenarios, the authors' seed and metric."""

from pathlib import Path

import numpy as np

from qlap_cli.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "driving"
SEED = 674346514  # the first of the authors' five seeds (driving spec §3.1)
# The authors' ORACLE_WEIGHTS, the ground truth of their metrics (driving spec §9).
ORACLE = {
    "c": [10.0, 2.5, 20.0, 40.0],
    "cp": [5.0, 1.5, 10.0, 20.0, 1.0],
    "cpc3": [15.0, 2.5, 20.0, 40.0, 50.0, 3.0],
    "cpc4": [15.0, 2.5, 20.0, 40.0, 50.0, 3.0],
}


def scenario(name: str) -> Scenario:
    return load_scenario(SCENARIOS / f"{name}.yaml")


def nmse_sum(theta, truth) -> float:
    """The published metric: the SUM of squared differences of L2-normalised weights."""
    a, b = np.asarray(theta, float), np.asarray(truth, float)
    return float(((a / np.linalg.norm(a) - b / np.linalg.norm(b)) ** 2).sum())
