import sys

import numpy as np
import pytest


def pytest_configure(config):
    # Entry-point plugins installed on the machine must not leak into the tests.
    sys._called_from_test = True


@pytest.fixture(autouse=True)
def _isolated_env(monkeypatch, tmp_path):
    monkeypatch.setenv("QLAP_USER_PATH", str(tmp_path / "qlap-user"))
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)


@pytest.fixture
def rng():
    return np.random.default_rng(0)
