"""The shipped real-model reply set replays the recorded grid offline, to the last digit.

datasets/real-models/ holds the validated replies of a real local model (its header names the
model, its weights' sha256, the server and qlap's commit) and the NMSE each recorded episode
gave. Replaying them needs no server: this is the command docs/local-models.md shows.
"""

import csv
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from qlap_cli.cache import read_packed
from qlap_cli.cli import app

pytestmark = [pytest.mark.driving, pytest.mark.llm]


def unit(row: dict) -> tuple[str, str, str, str]:
    return row["scenario"], row.get("human", "expert"), row["utterance"], str(row["seed"])


SETS = sorted((Path(__file__).parents[1] / "datasets" / "real-models").glob("*.jsonl.gz"))


def test_a_real_model_set_is_shipped():
    assert [p.name for p in SETS] == ["qwen2.5-coder-1.5b.jsonl.gz"]


@pytest.mark.parametrize("dataset", SETS, ids=lambda p: p.name)
def test_the_offline_replay_gives_the_recorded_numbers(dataset, tmp_path):
    header, replies = read_packed(dataset)
    assert header["weights"]["sha256"] and header["grid"], "the set says what it holds"
    for block in header["grid"]:
        out = tmp_path / f"{block['method']}-{'-'.join(block.get('humans', ['expert']))}"
        args = [
            "compare", *block["scenarios"], "--methods", block["method"],
            "--backend", "local", "--model", header["model"],
            "--offline", "--cache", str(dataset), "--out", str(out),
        ]  # fmt: skip
        if "humans" in block:  # the robustness suite's people, on their seeds
            args += ["--human", ",".join(block["humans"]), "--seeds", str(block["seeds"])]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        csv.field_size_limit(sys.maxsize)
        with (out / "results.csv").open(newline="", encoding="utf-8") as f:
            got = {unit(r): r for r in csv.DictReader(f)}
        recorded = {unit(r): r["nmse"] for r in block["results"]}
        assert set(got) == set(recorded)
        for key, nmse in recorded.items():
            assert got[key]["status"] == "ok"
            assert got[key]["model_calls"] == "0", "every reply came from the set"
            assert float(got[key]["nmse"]) == pytest.approx(nmse, abs=1e-12), key
