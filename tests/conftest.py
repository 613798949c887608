import os
import sys

import numpy as np
import pytest


def pytest_configure(config):
    # Entry-point plugins installed on the machine must not leak into the tests.
    sys._called_from_test = True
    # As qlap does before importing litellm (tests import it directly to skip without it):
    # otherwise a background thread retries a price-map download and logs into later tests.
    os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")


@pytest.fixture(autouse=True)
def _isolated_env(monkeypatch, tmp_path):
    # No test sees the developer's keys, reply cache or backend settings.
    monkeypatch.setenv("QLAP_USER_PATH", str(tmp_path / "qlap-user"))
    monkeypatch.setenv("QLAP_CACHE_DIR", str(tmp_path / "default-cache"))
    for var in (
        "OPENAI_API_KEY",
        "QLAP_LOCAL_MODEL",
        "QLAP_LOCAL_API_BASE",
        "QLAP_LOCAL_API_KEY",
        "QLAP_LLM_TIMEOUT",
        "QLAP_LLM_RETRIES",
    ):
        monkeypatch.delenv(var, raising=False)
    from qlap_litellm.backend import forget_endpoints  # litellm itself is imported lazily

    forget_endpoints()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
