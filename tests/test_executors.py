"""`qlap compare --executor ray`: the rows of the process pool, resume, failures, scenario
files shipped to workers that lack them, and one-line errors for the executor flags."""

import csv
import socket
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.sweep import plan
from qlap_cli.sweep.executors import _run_shipped
from qlap_cli.sweep.worker import run_job

pytestmark = pytest.mark.driving
ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def short_scenario(tmp_path, name="c-short"):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["name"] = name
    raw["episode"] = {"steps": 70, "windows": [[20, 25], [40, 45]]}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def rows_of(out):
    with open(out / "results.csv", newline="") as handle:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(handle)]


@pytest.fixture(scope="module")
def ray_cluster():
    """One local Ray instance for the module, on 127.0.0.1 only (a single-node setting read
    when ray is imported; its processes inherit it)."""
    with pytest.MonkeyPatch.context() as env:
        env.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        env.delenv("RAY_ADDRESS", raising=False)
        ray = pytest.importorskip("ray")
        ray.init(
            address="local",
            num_cpus=2,
            include_dashboard=False,
            log_to_driver=False,
            logging_level="ERROR",
        )
        assert ray.util.get_node_ip_address() == "127.0.0.1"
        yield ray
        ray.shutdown()


@pytest.mark.cluster
def test_ray_gives_the_process_pools_rows_and_resumes(ray_cluster, tmp_path):
    args = ["compare", str(short_scenario(tmp_path)), "--methods", "phri,quicklap", "--seeds", "2"]
    local = runner.invoke(app, [*args, "--out", str(tmp_path / "local")])
    assert local.exit_code == 0, local.output
    remote = runner.invoke(app, [*args, "--out", str(tmp_path / "ray"), "--executor", "ray"])
    assert remote.exit_code == 0, remote.output
    assert "14 episodes run, 0 already done" in remote.output
    assert rows_of(tmp_path / "ray") == rows_of(tmp_path / "local")
    assert len(rows_of(tmp_path / "ray")) == 24

    again = runner.invoke(app, [*args, "--out", str(tmp_path / "ray"), "--executor", "ray"])
    assert again.exit_code == 0, again.output
    assert "0 episodes run, 14 already done" in again.output


@pytest.mark.cluster
def test_a_task_ray_gives_up_on_becomes_the_episodes_failed_rows(ray_cluster, tmp_path):
    from qlap_cli.sweep.executors import RayExecutor

    def lost(job, settings):  # a closure: Ray ships it by value
        raise MemoryError("the node ran out of memory")

    scn = short_scenario(tmp_path)
    job = plan.Job("c-short", str(scn), "phri", None, 1, ("a", "b"), "f00")
    executor = RayExecutor([job], address=None, network=False)
    rows = executor.submit(lost, job, plan.SweepSettings(None, {}, False)).result(timeout=120)
    executor.shutdown()
    assert [r["utterance"] for r in rows] == ["a", "b"]
    assert {r["status"] for r in rows} == {"failed"}
    assert "lost by Ray" in rows[0]["error"] and "ran out of memory" in rows[0]["error"]


def test_scenario_files_travel_with_the_tasks(tmp_path):
    scn = short_scenario(tmp_path)
    text = scn.read_bytes()
    elsewhere = str(tmp_path / "driver-only" / scn.name)  # not on this "worker"
    job = plan.Job("c-short", elsewhere, "phri", None, 1, ("u",), "f00")
    settings = plan.SweepSettings(None, {}, False)
    rows = _run_shipped(run_job, job, settings, {elsewhere: text})
    assert rows[0]["status"] == "ok", rows[0]["error"]
    local = plan.Job("c-short", str(scn), "phri", None, 1, ("u",), "f00")
    assert _run_shipped(run_job, local, settings, {str(scn): text})[0]["nmse"] == rows[0]["nmse"]


def test_executor_flags_are_one_line(tmp_path, monkeypatch):
    base = ["compare", "driving/c", "--methods", "phri", "--out", str(tmp_path / "o")]
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    cases = [
        (["--address", "auto"], "--address names a Ray cluster; add --executor ray"),
        (["--executor", "slurm"], "--executor slurm: unknown; choose from process, ray"),
        (["--executor", "ray"], "pip install 'qlap[cluster]'"),
    ]
    for extra, message in cases:
        result = runner.invoke(app, [*base, *extra])
        assert result.exit_code == 1, result.output
        assert message in result.stderr and result.stderr.count("\n") == 1


def test_an_address_nobody_answers_is_one_line_not_a_hang(tmp_path):
    pytest.importorskip("ray")
    with socket.socket() as probe:  # a port that was free a moment ago: nothing listens there
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    base = ["compare", "driving/c", "--methods", "phri", "--seeds", "1", "--executor", "ray"]
    cases = [
        (f"127.0.0.1:{port}", f"--address 127.0.0.1:{port}: nothing answers at 127.0.0.1:{port}"),
        ("headnode", "--address headnode: give 'auto', HOST:PORT"),
    ]
    for address, message in cases:
        result = runner.invoke(app, [*base, "--address", address, "--out", str(tmp_path / "o")])
        assert result.exit_code == 1, result.output
        assert message in result.stderr and result.stderr.count("\n") == 1
