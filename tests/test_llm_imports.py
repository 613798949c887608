"""litellm is imported only when a network backend is used (it takes seconds), pygame and
the play window only when a session runs, and a missing litellm is a one-line fix. Each
check runs in a fresh interpreter, so no other test's imports can hide an eager one."""

import json
import subprocess
import sys

import pytest

from qlap_cli import plugins

PROBE = """
import json, sys
from typer.testing import CliRunner
from qlap_cli.cli import app
result = CliRunner().invoke(app, json.loads(sys.argv[1]))
print(json.dumps({"exit": result.exit_code, "stderr": result.stderr,
                  "heavy": sorted(m for m in ("litellm", "openai", "qlap_litellm.backend",
                                              "pygame", "sounddevice", "qlap_study.window",
                                              "qlap_study.play", "highway_env")
                                  if m in sys.modules)}))
"""


def invoke_fresh(*args, block_litellm=False):
    code = ("import sys; sys.modules['litellm'] = None\n" if block_litellm else "") + PROBE
    done = subprocess.run(
        [sys.executable, "-c", code, json.dumps(list(args))],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["play", "--help"],
        ["study", "--help"],
        ["plugins", "--json"],
        ["keys", "path"],
        ["parse", "Steer clear of the cone.", "-s", "driving/c", "--backend", "mock", "--json"],
    ],
)
def test_commands_without_a_network_backend_or_a_window_import_neither(args):
    outcome = invoke_fresh(*args)
    assert outcome["exit"] == 0, outcome["stderr"]
    assert outcome["heavy"] == []


def test_both_backends_are_registered_lazily_with_the_llm_extra():
    registry = plugins.backends()
    for name, target in (("openai", "hosted:OpenAIBackend"), ("local", "local:LocalBackend")):
        entry = registry.get(name)
        assert entry.plugin == "qlap_litellm" and entry.extra == "llm"
        assert entry.target == f"qlap_litellm.{target}"


@pytest.mark.parametrize("backend", ["openai", "local"])
def test_without_litellm_the_error_names_the_extra(backend):
    outcome = invoke_fresh(
        "parse", "Hi.", "-s", "driving/c", "-b", backend, "--model", "m", block_litellm=True
    )
    assert outcome["exit"] == 1
    assert outcome["stderr"].strip() == (
        f"error: language backend '{backend}' needs the 'litellm' package, which is not "
        f'installed: run pip install -e ".[llm]"'
    )


def test_backends_declare_that_they_use_the_network():
    from qlap_litellm.hosted import OpenAIBackend
    from qlap_litellm.local import LocalBackend

    assert OpenAIBackend.network is True and LocalBackend.network is True
