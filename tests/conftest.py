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


@pytest.fixture(autouse=True)
def _fresh_litellm_state():
    # Each test starts on its own port, which the system may hand out again: nothing learnt
    # about an earlier server (reply dialect, probe, failures) carries over.
    from qlap_litellm.state import STATE  # litellm itself is imported lazily

    STATE.reset()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
