"""results.csv during a sweep: the first rows at once, later ones batched, all on flush."""

import csv

from qlap_cli.sweep import results
from qlap_cli.sweep.results import ResultsWriter


def rows_in(path):
    with open(path, newline="") as handle:
        return [r["seed"] for r in csv.DictReader(handle)]


def row(seed):
    return {"scenario": "C", "method": "phri", "utterance": "u", "seed": seed, "status": "ok"}


def test_first_rows_are_written_at_once_later_ones_batched_until_flush(tmp_path):
    path = tmp_path / "results.csv"
    writer = ResultsWriter(path, interval=3600)
    done = [row(1)]
    writer.offer(lambda: done)
    assert rows_in(path) == ["1"]
    done.append(row(2))
    writer.offer(lambda: done)
    done.append(row(3))
    writer.offer(lambda: done)
    assert rows_in(path) == ["1"]  # within the interval: not rewritten yet
    writer.flush()
    assert rows_in(path) == ["1", "2", "3"]
    writer.flush()  # nothing new: no rewrite
    assert rows_in(path) == ["1", "2", "3"]


def test_rows_are_rewritten_once_the_interval_has_passed(tmp_path, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(results.time, "monotonic", lambda: clock[0])
    path = tmp_path / "results.csv"
    writer = ResultsWriter(path, interval=1.0)
    for n, now, written in [(1, 100.0, 1), (2, 100.5, 1), (3, 101.2, 3), (4, 101.4, 3)]:
        clock[0] = now
        writer.offer(lambda n=n: [row(s) for s in range(n)])
        assert len(rows_in(path)) == written
