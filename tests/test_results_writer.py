"""results.csv during a sweep: each finished job's rows on disk at once, appended without
rewriting the file, which is rewritten when its columns change and once in plan order at the
end."""

import csv

from qlap_cli.sweep.results import ResultsWriter, read_results


def lines_of(path):
    return path.read_text().splitlines()


def seeds_in(path):
    with open(path, newline="") as handle:
        return [r["seed"] for r in csv.DictReader(handle)]


def row(seed, **extra):
    key = {"scenario": "C", "method": "phri", "utterance": "u", "seed": seed}
    return {**key, "status": "ok", **extra}


def test_rows_are_appended_as_jobs_finish_and_rewritten_in_plan_order_at_the_end(tmp_path):
    path = tmp_path / "results.csv"
    done = {}
    plan = [3, 1, 2]
    writer = ResultsWriter(path, lambda: [done[s] for s in plan if s in done])
    for seed in (1, 2, 3):
        done[seed] = row(seed, nmse=0.5)
        writer.add([done[seed]])
        assert sorted(seeds_in(path)) == sorted(str(s) for s in done)  # on disk at once
    assert seeds_in(path) == ["1", "2", "3"]  # appended in the order they finished
    header = lines_of(path)[0]
    writer.close()
    assert seeds_in(path) == ["3", "1", "2"]
    assert lines_of(path)[0] == header


def test_a_new_column_rewrites_the_file_with_it(tmp_path):
    path = tmp_path / "results.csv"
    done = [row(1, nmse=0.5)]
    writer = ResultsWriter(path, lambda: done)
    writer.add(done[-1:])
    done.append(row(2, nmse=0.4, regret=1.5))
    writer.add(done[-1:])
    rows = read_results(path)
    assert [r["regret"] for r in rows] == ["", 1.5]


def test_a_rerun_row_appended_after_the_old_one_replaces_it_when_read(tmp_path):
    path = tmp_path / "results.csv"
    done = {1: row(1, status="failed", nmse="")}
    writer = ResultsWriter(path, lambda: list(done.values()))
    writer.add([done[1]])
    done[1] = row(1, nmse=0.25)
    writer.add([done[1]])
    assert len(lines_of(path)) == 3  # header, the failed row, the rerun's row
    assert [(r["status"], r["nmse"]) for r in read_results(path)] == [("ok", 0.25)]
    writer.close()
    assert len(lines_of(path)) == 2
