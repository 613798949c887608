"""A real model on a real llama-cpp-python server, where this machine has both: set
QLAP_TEST_GGUF to an instruct model's .gguf file, and QLAP_TEST_LLAMA_PYTHON to a Python with
``llama-cpp-python[server]`` (default: this one). Skipped otherwise; no test downloads a model.

Takes about a minute on two CPU cores with a 1.5B model (loading it, then two calls).
"""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from qlap_cli.cli import app

httpx = pytest.importorskip("httpx")
pytestmark = [pytest.mark.llm, pytest.mark.slow]

GGUF = os.environ.get("QLAP_TEST_GGUF", "")
PYTHON = os.environ.get("QLAP_TEST_LLAMA_PYTHON", sys.executable)


def _has_llama_server(python: str) -> bool:
    probe = [python, "-c", "import llama_cpp.server"]
    return subprocess.run(probe, capture_output=True, timeout=60).returncode == 0


@pytest.fixture(scope="module")
def llama_server():
    if not GGUF or not Path(GGUF).is_file():
        pytest.skip("set QLAP_TEST_GGUF to a .gguf model file to run a real local model")
    if not _has_llama_server(PYTHON):
        pytest.skip(f"{PYTHON} has no llama-cpp-python server (QLAP_TEST_LLAMA_PYTHON)")
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    command = [PYTHON, "-m", "llama_cpp.server", "--model", GGUF, "--model_alias", "qwen"]
    command += ["--host", "127.0.0.1", "--port", str(port), "--n_ctx", "4096", "--n_threads", "2"]
    # Without PASSIVE, OpenMP spin-waits and decoding crawls on a shared machine.
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"}
    server = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}/v1"
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and server.poll() is None:
            try:
                if httpx.get(f"{url}/models", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(1)
        else:
            pytest.fail(f"llama-cpp-python did not start: {server.stderr.read()[-500:]!r}")
        yield url
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()


def test_a_real_small_model_reads_a_named_feature(llama_server, tmp_path):
    args = ["parse", "Steer clear of the cone.", "-s", "driving/c", "-b", "local"]
    args += ["--model", "qwen", "--api-base", llama_server, "--cache", str(tmp_path), "--json"]
    args += ["--dphi", "cone_distance=0.5", "--dphi", "lane_alignment=-0.3"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert out["backend"]["server"] == "llama-cpp-python"
    assert out["backend"]["reply_format"] == "json_object+schema"
    assert out["gate"]["cone_distance"] == 1.0
    assert out["mu"]["cone_distance"] > 0
