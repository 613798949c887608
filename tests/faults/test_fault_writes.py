"""Writes that cannot half-happen (issue 24, row 5): a folder qlap cannot write is one line
before the episode, and a full disk while writing results, the summary, a figure or the reply
cache is one line naming the path, leaving the old file whole (or none) and no partial row,
so the rerun picks up where the sweep stopped."""

import csv
import errno
import json
import os
import sys

import pytest
from faultkit import qlap, rows, short_scenario

from qlap_cli import outputs
from qlap_cli.cache import ReplyCache
from qlap_cli.errors import QlapError
from qlap_cli.sweep import results
from qlap_cli.sweep.results import ResultsWriter, read_results
from qlap_cli.testing import one_line_error

pytestmark = pytest.mark.driving
FULL = "cannot write it (No space left on device); free some disk space and rerun"


def disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /sys")
def test_render_into_a_folder_nobody_may_write_is_refused_before_the_episode(monkeypatch):
    from qlap_cli import runner

    monkeypatch.setattr(runner, "run", lambda *a, **k: pytest.fail("the episode ran"))
    # Root may write in a chmod 555 folder; nobody may create a file in /sys.
    line = one_line_error(qlap("run", "driving/c", "-m", "phri", "--render", "/sys/ep.png"))
    assert line == (
        "error: --render /sys/ep.png: cannot write in the folder /sys; choose one you can write to"
    )


def test_a_full_disk_leaves_the_old_file_whole_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "summary.json"
    outputs.write_json(path, {"old": 1})
    monkeypatch.setattr(outputs.os, "fsync", disk_full)
    with pytest.raises(QlapError) as caught:
        outputs.write_json(path, {"new": 2})
    assert str(caught.value) == f"{path}: {FULL}"
    assert json.loads(path.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_the_reply_cache_on_a_full_disk_is_one_line_naming_the_entry(tmp_path, monkeypatch):
    cache = ReplyCache(tmp_path / "cache")
    monkeypatch.setattr(outputs.os, "fsync", disk_full)
    key = "ab" + "0" * 62
    with pytest.raises(QlapError) as caught:
        cache.put(key, {"prompt": "p"}, "reply")
    assert str(caught.value) == f"{cache.path(key)}: {FULL}"
    assert cache.get(key) is None


def test_a_row_cut_short_by_a_full_disk_is_taken_back(tmp_path, monkeypatch):
    path = tmp_path / "results.csv"
    done = [{"scenario": "F", "method": "phri", "utterance": "u", "seed": s} for s in (1, 2)]
    table = [{**r, "status": "ok", "nmse": 0.5} for r in done]
    writer = ResultsWriter(path, lambda: table)
    writer.add(table[:1])
    writer.add(table[1:])  # appended
    before = path.read_bytes()
    real_open = results.Path.open

    class HalfWritten:
        """A file on a disk that fills up halfway through the row."""

        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, text):
            self.handle.write(text[: len(text) // 2])
            self.handle.flush()
            disk_full()

    def opened(self, mode="r", *args, **kwargs):
        handle = real_open(self, mode, *args, **kwargs)
        return HalfWritten(handle) if mode == "a" else handle

    monkeypatch.setattr(results.Path, "open", opened)
    third = {**table[0], "seed": 3}
    table.append(third)
    with pytest.raises(QlapError) as caught:
        writer.add([third])
    assert str(caught.value) == f"{path}: {FULL}"
    assert path.read_bytes() == before  # no row with 29 of 32 fields
    warnings: list[str] = []
    assert [r["seed"] for r in read_results(path, warn=warnings.append)] == ["1", "2"]
    assert warnings == []


@pytest.mark.parametrize("what", ["summary", "figure"])
def test_a_sweep_whose_disk_fills_at_the_end_is_one_line_and_the_rerun_finishes(
    tmp_path, monkeypatch, what
):
    import matplotlib.figure

    out = tmp_path / "out"
    args = ["compare", short_scenario(tmp_path), "--methods", "phri", "--out", out]
    with monkeypatch.context() as patch:
        if what == "summary":
            real = outputs.tempfile.mkstemp

            def temporary(*args, prefix="", **kwargs):
                if prefix.startswith(".summary.json"):
                    disk_full()
                return real(*args, prefix=prefix, **kwargs)

            patch.setattr(outputs.tempfile, "mkstemp", temporary)
            target = out / "summary.json"
        else:
            patch.setattr(matplotlib.figure.Figure, "savefig", disk_full)
            target = out / "nmse_by_scenario.png"
        line = one_line_error(qlap(*args))
    assert line == f"error: {target}: {FULL}"
    assert not target.exists() and not [p for p in out.iterdir() if ".tmp" in p.name]
    assert {r["status"] for r in rows(out)} == {"ok"}  # every finished episode kept
    again = qlap(*args)
    assert again.exit_code == 0, again.output
    assert "0 episodes run, 1 already done" in again.stdout
    assert target.exists()


def test_cells_a_spreadsheet_would_run_are_written_inert_and_read_back_exactly(tmp_path):
    said = ['=HYPERLINK("http://x","y")', "+Mind the cone.", "-Avoid it.", "@cone", "'quoted"]
    words = tmp_path / "words.txt"
    words.write_text("\n".join(said) + "\n")
    out = tmp_path / "out"
    args = ["compare", short_scenario(tmp_path), "--methods", "masked", "--utterances", words]
    args += ["-b", "mock", "--out", out]
    first = qlap(*args)
    assert first.exit_code == 0, first.output
    with open(out / "results.csv", newline="") as handle:
        raw = list(csv.DictReader(handle))
    assert [r["utterance"] for r in raw] == [f"'{u}" for u in said]  # the leading-quote rule
    numbers = [v for r in raw for k, v in r.items() if k.startswith(("w_", "err_", "nmse"))]
    assert all(float(v) == float(v) for v in numbers if v)  # no quote before a number
    assert any(v.startswith("-") for v in numbers)  # negative numbers among them, as written
    assert [r["utterance"] for r in read_results(out / "results.csv")] == said
    again = qlap(*args)
    assert "0 episodes run, 5 already done" in again.stdout  # the keys read back exactly
    report = qlap("report", out)
    assert (
        report.exit_code == 0
        and "=HYPERLINK" in report.stdout
        and "'=HYPERLINK" not in (report.stdout)
    )
