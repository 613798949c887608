"""Sweeps under faults: a dead language server gives degraded rows and a non-zero exit, then a
rerun retries them; killing or interrupting a sweep leaves no worker behind and every finished
row saved; two sweeps never write one folder at once; damaged results files are read safely."""

import json
import os
import signal
import sys
import time

import pytest
from fake_openai import FakeOpenAI, Fault
from fake_openai import status as http_status
from faultkit import (
    GOOD,
    alive,
    children,
    local,
    qlap,
    qlap_process,
    rows,
    short_scenario,
    wait_for,
)

from qlap_cli.sweep import pool
from qlap_cli.testing import one_line_error

pytestmark = pytest.mark.driving
linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


@pytest.fixture
def words(tmp_path):
    path = tmp_path / "words.txt"
    path.write_text("Mind the cone.\nAvoid the cone.\nSteer clear of the cone.\n")
    return path


def sweep_args(scenario, words, url, out, methods="phri,quicklap"):
    return [
        *("compare", scenario, "--methods", methods, "--utterances", words),
        *("--seed-list", "1,2", *local(url), "--no-cache", "--out", out),
        *("--max-concurrency", "2"),
    ]


@pytest.mark.llm
def test_a_dead_server_gives_degraded_rows_and_the_rerun_retries_them(tmp_path, words, monkeypatch):
    pytest.importorskip("litellm")
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.5")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "1")
    scenario, out = short_scenario(tmp_path), tmp_path / "out"
    with FakeOpenAI(**GOOD) as server:
        server.always = http_status(500, retry_after=0)
        result = qlap(*sweep_args(scenario, words, server.url, out))
        line = result.stderr.strip().splitlines()[-1]
        assert result.exit_code == 1
        assert line == (
            f"error: 6 degraded and 0 failed of 12 rows in {out / 'results.csv'}; rerun the "
            f"same command to retry them"
        )
        table = rows(out)
        quicklap = [r for r in table if r["method"] == "quicklap"]
        assert {r["status"] for r in quicklap} == {"degraded"}
        assert all(r["fallbacks"] == "2" and "HTTP 500" in r["fallback_reasons"] for r in quicklap)
        assert {r["status"] for r in table if r["method"] == "phri"} == {"ok"}
        # The breaker: each of the 2 workers stops after 5 failed attempts, instead of
        # 6 episodes × 2 corrections × 2 attempts = 24.
        assert server.count() <= 2 * 5
        assert any("stopped calling it" in r["fallback_reasons"] for r in quicklap)
        summary = json.loads((out / "summary.json").read_text())
        assert (summary["ok"], summary["degraded"], summary["failed"]) == (6, 6, 0)
        cell = {(c["scenario"], c["method"]): c for c in summary["by_scenario"]}
        assert cell[("F", "quicklap")]["nmse"] is None and cell[("F", "quicklap")]["degraded"] == 6
        assert cell[("F", "phri")]["episodes"] == 6 and cell[("F", "phri")]["degraded"] == 0
        assert "— (6 degraded)" in result.stdout

        server.always = None  # the server recovers
        again = qlap(*sweep_args(scenario, words, server.url, out))
        assert again.exit_code == 0, again.output
        assert "6 episodes run, 2 already done" in again.stdout
        assert {r["status"] for r in rows(out)} == {"ok"}
        assert json.loads((out / "summary.json").read_text())["degraded"] == 0


@pytest.mark.llm
def test_with_the_breaker_off_every_correction_tries_the_dead_server(tmp_path, words, monkeypatch):
    pytest.importorskip("litellm")
    monkeypatch.setenv("QLAP_LLM_TIMEOUT", "0.5")
    monkeypatch.setenv("QLAP_LLM_RETRIES", "0")
    monkeypatch.setenv("QLAP_LLM_BREAKER", "0")
    with FakeOpenAI(**GOOD) as server:
        server.always = http_status(503)
        args = sweep_args(short_scenario(tmp_path), words, server.url, tmp_path / "o", "quicklap")
        assert qlap(*args).exit_code == 1
        assert server.count() == 6 * 2  # every episode's two corrections, one attempt each


def test_the_pool_never_has_more_workers_than_jobs(tmp_path, monkeypatch):
    sizes = []
    real = pool.process_pool
    monkeypatch.setattr(pool, "process_pool", lambda n, **kw: sizes.append(n) or real(n, **kw))
    scenario = short_scenario(tmp_path)
    args = ["compare", scenario, "--methods", "phri", "--seed-list", "1,2"]
    args += ["--workers", "1000", "--out", tmp_path / "o"]
    result = qlap(*args)
    assert result.exit_code == 0, result.output
    assert sizes == [2]
    assert qlap(*args).exit_code == 0
    assert sizes == [2]  # nothing left to run: no pool at all


def test_a_damaged_results_file_is_read_safely_and_its_bad_lines_rerun(tmp_path):
    scenario, out = short_scenario(tmp_path), tmp_path / "out"
    args = ["compare", scenario, "--methods", "phri", "--seed-list", "1,2", "--out", out]
    assert qlap(*args).exit_code == 0
    good = (out / "results.csv").read_text().splitlines()
    assert len(good) == 13
    extra = good[1] + ",surplus"
    truncated = good[12][: len(good[12]) // 2]
    (out / "results.csv").write_text("\n".join([good[0], extra, *good[2:12], truncated]) + "\n")
    again = qlap(*args)
    assert again.exit_code == 0, again.output
    warnings = [line for line in again.stderr.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 2
    assert "line 2 has" in warnings[0] and "left out, so its episode runs again" in warnings[0]
    assert "2 episodes run, 0 already done" in again.stdout
    assert len(rows(out)) == 12 and {r["status"] for r in rows(out)} == {"ok"}


@linux
@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "term"])
def test_killing_a_sweep_takes_its_workers_with_it(tmp_path, how):
    scenario = short_scenario(tmp_path, steps=200)
    out = tmp_path / "out"
    proc = qlap_process(
        "compare",
        scenario,
        "--methods",
        "phri,masked,quicklap",
        "--seeds",
        "3",
        "--workers",
        "2",
        "--out",
        out,
    )
    try:
        assert wait_for(lambda: (out / "results.csv").exists() and len(children(proc.pid)) >= 2)
        workers = children(proc.pid)
        os.kill(proc.pid, how)
        proc.wait(timeout=30)
        assert wait_for(lambda: not any(alive(w) for w in workers), timeout=10), workers
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    saved = rows(out)
    assert saved and {r["status"] for r in saved} == {"ok"}
    resumed = qlap(
        "compare",
        scenario,
        "--methods",
        "phri,masked,quicklap",
        "--seeds",
        "3",
        "--workers",
        "2",
        "--out",
        out,
    )
    assert resumed.exit_code == 0, resumed.output
    assert "already done" in resumed.stdout


@linux
def test_a_worker_killed_mid_sweep_fails_its_episode_and_the_sweep_finishes(tmp_path):
    # What the out-of-memory killer does to one worker: its episode becomes failed rows
    # naming the signal, the other episodes run on a fresh pool, and the summary is written.
    scenario, out = short_scenario(tmp_path, steps=2000), tmp_path / "out"
    args = ["compare", scenario, "--methods", "masked,quicklap", "--seeds", "3"]
    args += ["--workers", "2", "--out", out]  # 36 episodes, one row each
    scratch = tmp_path / "scratch"  # where the pool notes which job each worker started
    scratch.mkdir()
    proc = qlap_process(*args, env={**os.environ, "TMPDIR": str(scratch)})

    def busy_worker() -> int | None:
        started = {int(p.name) for p in scratch.glob("qlap-workers-*/*")}
        running = started & children(proc.pid)
        return min(running) if running and (out / "results.csv").exists() else None

    try:
        assert wait_for(lambda: busy_worker() is not None)
        os.kill(busy_worker(), signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1 and "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] == (
        f"error: 0 degraded and 1 failed of 36 rows in {out / 'results.csv'}; rerun the same "
        "command to retry them"
    )
    table = rows(out)
    failed = [r for r in table if r["status"] == "failed"]
    assert len(table) == 36 and len(failed) == 1
    assert {r["error"] for r in failed} == {
        "WorkerDied: the worker process running it was killed by SIGKILL (sent by kill -9 or "
        "the out-of-memory killer)"
    }
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["ok"], summary["failed"]) == (35, 1)
    assert not list(scratch.iterdir())  # the pool's notes are gone with it

    again = qlap(*args)
    assert again.exit_code == 0, again.output
    assert "1 episode run, 35 already done" in again.stdout
    assert {r["status"] for r in rows(out)} == {"ok"}


@linux
@pytest.mark.parametrize("when", ["starting", "sweeping"])
def test_a_burst_of_ctrl_c_is_one_line_and_exit_130(tmp_path, when):
    # Ten Ctrl-Cs a millisecond apart: the first ends the sweep, the rest must not strike
    # inside its cleanup (the reviewer saw "RuntimeError: release unlocked lock", rc 1).
    scenario, out = short_scenario(tmp_path, steps=200), tmp_path / "out"
    proc = qlap_process(
        "compare", scenario, "--methods", "phri,masked", "--seeds", "3", "--workers", "2",
        "--out", out,
    )  # fmt: skip
    try:
        if when == "sweeping":
            assert wait_for(lambda: (out / "results.csv").exists())
        else:
            time.sleep(0.5)  # still importing
        for _ in range(10):
            os.killpg(proc.pid, signal.SIGINT)
            time.sleep(0.001)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert stderr.startswith("interrupted")


SWALLOWS_THE_FIRST_CTRL_C = """
import signal, time
from qlap_cli import interrupts
signal.signal(signal.SIGINT, interrupts.interrupt_once)
print("ready", flush=True)


def work():  # the interrupt may land anywhere in here, the loop's back-edge included
    while True:
        time.sleep(0.01)


while True:
    try:
        work()
    except KeyboardInterrupt:  # a library that swallows it, as llvmlite's callbacks do
        print("swallowed", flush=True)
"""


def test_ctrl_c_swallowed_by_a_library_is_answered_by_the_next_one(tmp_path):
    # A burst right after the first Ctrl-C is ignored (it would strike the cleanup); a press
    # after the burst means the first was lost, and the program ends at once: one line, 130.
    import subprocess

    proc = subprocess.Popen(
        [sys.executable, "-c", SWALLOWS_THE_FIRST_CTRL_C],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout.readline() == "ready\n"
        proc.send_signal(signal.SIGINT)
        assert proc.stdout.readline() == "swallowed\n"
        proc.send_signal(signal.SIGINT)  # within the burst: ignored
        time.sleep(0.2)
        assert proc.poll() is None
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert (proc.returncode, stdout, stderr) == (130, "", "interrupted\n")


@linux
@pytest.mark.llm
def test_ctrl_c_while_a_request_hangs_is_one_line_and_exit_130(tmp_path, words):
    pytest.importorskip("litellm")
    out = tmp_path / "out"
    with FakeOpenAI(**GOOD) as server:
        server.always = Fault(silent=True)
        args = sweep_args(short_scenario(tmp_path), words, server.url, out, "quicklap")
        proc = qlap_process(*args, env={**os.environ, "QLAP_LLM_TIMEOUT": "60"})
        try:
            assert wait_for(lambda: server.count() >= 2, timeout=120)  # both workers hang
            workers = children(proc.pid)
            os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
            _, stderr = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
        assert proc.returncode == 130
        # Both episodes hang on their first request: nothing finished, no results.csv to name.
        assert not (out / "results.csv").exists()
        assert stderr.strip() == (
            "interrupted: no episode had finished; rerun the same command to resume"
        )
        assert wait_for(lambda: not any(alive(w) for w in workers), timeout=10)


def test_two_sweeps_never_write_one_folder_at_once(tmp_path):
    scenario, out = short_scenario(tmp_path, steps=200), tmp_path / "out"
    first = qlap_process(
        "compare",
        scenario,
        "--methods",
        "phri,masked",
        "--seeds",
        "4",
        "--workers",
        "1",
        "--out",
        out,
    )
    try:
        lock = out / ".qlap.lock"
        assert wait_for(lambda: lock.exists() and lock.read_text().strip() == str(first.pid))
        busy = qlap("compare", scenario, "--methods", "quicklap", "--out", out)
        line = one_line_error(busy)
        assert f"another qlap process (pid {first.pid}) is writing there" in line
        assert "--wait" in line
        queued = qlap("compare", scenario, "--methods", "quicklap", "--out", out, "--wait")
        assert first.poll() is not None  # --wait waited for the first sweep to finish
        assert queued.exit_code == 0, queued.output
        assert f"waiting for qlap (pid {first.pid})" in queued.stderr
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.wait() == 0
    methods = {r["method"] for r in rows(out)}
    assert methods == {"phri", "masked", "quicklap"}  # neither sweep's rows vanished
