"""The paper's driving grid with a real language model, recorded once and replayed anywhere.

Three steps, each resumable:

    # 1. record: run the language rules against a local server (hours on 2 cores; rerun the
    #    same command to resume: answered calls are in the cache, finished episodes in --out)
    python benchmarks/real_model_grid.py record --model qwen2.5-coder-1.5b \
        --cache ~/qlap-grid/cache --out ~/qlap-grid/results
    # 2. pack: the validated replies of every finished (rule, scenario) block into one
    #    self-describing file (model, weights' sha256, server and settings, qlap version, and
    #    the NMSE each recorded episode gave, so a replay can be checked against it)
    python benchmarks/real_model_grid.py pack --model qwen2.5-coder-1.5b \
        --cache ~/qlap-grid/cache --out ~/qlap-grid/results --gguf qwen.gguf \
        --server "llama-cpp-python 0.3.36 ..." --to datasets/real-models/qwen2.5-coder-1.5b.jsonl.gz
    # 3. table: replay the packed set offline (no server), run the mock on the same cells and
    #    write the side-by-side table into docs/local-models.md
    python benchmarks/real_model_grid.py table datasets/real-models/qwen2.5-coder-1.5b.jsonl.gz

The replies are keyed by the request (prompt, model name, seed, schema, the server's URL), so
record against the URL the replay will name: the `local` backend's default,
http://127.0.0.1:11434/v1, lets the replay command leave `--api-base` out.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_compare import PAPER  # noqa: E402
from readme_tables import markdown_table, replace_table  # noqa: E402

SCENARIOS = ["driving/c", "driving/cp", "driving/cpc3", "driving/cpc4"]
LANGUAGE_RULES = ["quicklap", "masked", "language-only", "no-context"]
# The paper's per-scenario NMSE (gpt-4o) for the rules it reports: bench_compare.PAPER.
PAPER_COLUMN = {"phri": 0, "masked": 1, "quicklap": 2}


def qlap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "qlap_cli", *args], capture_output=True, text=True, cwd=ROOT
    )


def rows(folder: Path) -> list[dict[str, str]]:
    path = folder / "results.csv"
    if not path.exists():
        return []
    csv.field_size_limit(sys.maxsize)
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def record(args: argparse.Namespace) -> None:
    for method in args.methods.split(","):
        out = Path(args.out) / method
        print(f"recording {method} into {out}", flush=True)
        command = [
            sys.executable, "-m", "qlap_cli", "compare", *args.scenarios, "--methods", method,
            "--backend", "local", "--model", args.model, "--cache", args.cache,
            "--out", str(out), "--timeout", str(args.timeout), "--retries", "2",
        ]  # fmt: skip
        if args.api_base:
            command += ["--api-base", args.api_base]
        done = subprocess.run(command, cwd=ROOT)
        print(f"{method}: exit {done.returncode}", flush=True)


def complete_blocks(out: Path, methods: list[str]) -> list[dict]:
    """Each rule's scenarios whose six utterances all finished ``ok``, with their rows."""
    blocks = []
    for method in methods:
        by_scenario = defaultdict(list)
        for row in rows(out / method):
            by_scenario[row["scenario"]].append(row)
        done = [
            s
            for s, found in by_scenario.items()
            if len(found) >= 6 and all(r["status"] == "ok" for r in found)
        ]
        if done:
            results = [
                {k: r[k] for k in ("scenario", "utterance", "seed")} | {"nmse": float(r["nmse"])}
                for s in done
                for r in by_scenario[s]
            ]
            blocks.append({"method": method, "scenarios": sorted(done), "results": results})
    return blocks


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def earlier_server(args: argparse.Namespace) -> dict:
    """Which replies another server gave, when a recording moved servers part way."""
    if not args.earlier_server:
        return {}
    keys = sorted(Path(args.earlier_keys).read_text().split())
    return {"earlier_server": {"server": args.earlier_server, "replies": keys}}


def pack(args: argparse.Namespace) -> None:
    from qlap_cli import __version__
    from qlap_cli.cache import pack_replies

    blocks = complete_blocks(Path(args.out), args.methods.split(","))
    names = {"C": "driving/c", "CP": "driving/cp", "CPC-3": "driving/cpc3", "CPC-4": "driving/cpc4"}
    for block in blocks:
        block["scenarios"] = [names.get(s, s) for s in block["scenarios"]]
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    about = {
        "model": args.model,
        "weights": {"file": Path(args.gguf).name, "sha256": sha256(Path(args.gguf))},
        "server": args.server,
        **earlier_server(args),
        "backend": {"name": "local", "api_base": "http://127.0.0.1:11434/v1 (the default)"},
        "qlap": {"version": __version__, "commit": commit},
        "grid": blocks,
    }
    n = pack_replies(Path(args.cache).expanduser(), Path(args.to), about)
    episodes = sum(len(b["results"]) for b in blocks)
    size = Path(args.to).stat().st_size
    print(f"packed {n} replies for {episodes} episodes into {args.to} ({size / 1024:.0f} KiB)")


def replay_command(dataset: Path, block: dict, out: Path) -> list[str]:
    """The `qlap compare` that replays one rule's recorded block offline, with no server."""
    from qlap_cli.cache import read_packed

    model = read_packed(dataset)[0]["model"]
    return [
        "compare", *block["scenarios"], "--methods", block["method"], "--backend", "local",
        "--model", model, "--offline", "--cache", str(dataset), "--out", str(out),
    ]  # fmt: skip


def ci_cell(values: list[float]) -> str:
    """Mean, its 95 % interval (none from fewer than six distinct outcomes) and n."""
    from qlap_cli.sweep.stats import bootstrap_ci, effective_n

    ci = bootstrap_ci(values)
    interval = f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else ""
    distinct = effective_n(values)
    n = f"n={len(values)}" + (f", {distinct} distinct" if distinct < len(values) else "")
    return f"{sum(values) / len(values):.4f}{interval} ({n})"


def paired_cell(comparison) -> str:
    """``+0.2361 [+0.168, +0.302], n=6: worse`` (the verdict read from the interval)."""
    ci = comparison.ci
    interval = f" [{ci[0]:+.3f}, {ci[1]:+.3f}]" if ci else ""
    return f"{comparison.diff:+.4f}{interval}, n={comparison.n_effective}: {comparison.verdict}"


def table(args: argparse.Namespace) -> None:
    from qlap_cli.cache import read_packed
    from qlap_cli.sweep.stats import paired

    dataset = Path(args.dataset)
    header = read_packed(dataset)[0]
    lines, replayed = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        # pHRI reads no words: one run over every scenario the set covers serves each rule.
        scenarios = list(dict.fromkeys(s for block in header["grid"] for s in block["scenarios"]))
        phri_out = Path(tmp) / "phri"
        phri = qlap(
            "compare", *scenarios, "--methods", "phri", "--backend", "mock",
            "--out", str(phri_out),
        )  # fmt: skip
        if phri.returncode != 0:
            raise SystemExit(f"pHRI run failed:\n{phri.stderr}")
        physical = {(r["scenario"], r["utterance"]): float(r["nmse"]) for r in rows(phri_out)}
        for block in header["grid"]:
            real_out, mock_out = Path(tmp) / f"real-{block['method']}", Path(tmp) / "mock"
            done = qlap(*replay_command(dataset, block, real_out))
            if done.returncode != 0:
                raise SystemExit(f"offline replay of {block['method']} failed:\n{done.stderr}")
            mock = qlap(
                "compare", *block["scenarios"], "--methods", block["method"], "--backend",
                "mock", "--out", str(mock_out / block["method"]),
            )  # fmt: skip
            if mock.returncode != 0:
                raise SystemExit(f"mock run of {block['method']} failed:\n{mock.stderr}")
            real = rows(real_out)
            replayed += len(real)
            mocked = {
                (r["scenario"], r["utterance"]): float(r["nmse"])
                for r in rows(mock_out / block["method"])
            }
            by_scenario = defaultdict(list)
            for r in real:
                by_scenario[r["scenario"]].append(r)
            for scenario, found in sorted(by_scenario.items()):
                real_nmse = [float(r["nmse"]) for r in found]
                mock_nmse = [mocked[(scenario, r["utterance"])] for r in found]
                phri_nmse = [physical[(scenario, r["utterance"])] for r in found]
                column = PAPER_COLUMN.get(block["method"])
                paper = None if column is None else PAPER[scenario][column]
                lines.append(
                    [
                        scenario,
                        block["method"],
                        ci_cell(mock_nmse),
                        ci_cell(real_nmse),
                        paired_cell(paired(real_nmse, mock_nmse)),
                        f"{phri_nmse[0]:.4f}",
                        paired_cell(paired(real_nmse, phri_nmse)),
                        f"{paper:.4f}" if paper is not None else "—",
                    ]
                )
    header_row = [
        "scenario", "rule", "mock NMSE, mean [95 % CI] (n)", f"{header['model']} NMSE",
        f"{header['model']} − mock (paired over utterances)", "pHRI (no words)",
        f"{header['model']} − pHRI", "paper (gpt-4o)",
    ]  # fmt: skip
    replace_table("real-model-driving", markdown_table(header_row, lines))
    print(f"replayed {replayed} episodes offline from {dataset}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    steps = parser.add_subparsers(dest="step", required=True)
    rec = steps.add_parser("record", help="run the grid against a local server")
    rec.add_argument("--model", required=True)
    rec.add_argument("--api-base")
    rec.add_argument("--cache", required=True)
    rec.add_argument("--out", required=True)
    rec.add_argument("--methods", default=",".join(LANGUAGE_RULES))
    rec.add_argument("--scenarios", nargs="+", default=SCENARIOS)
    rec.add_argument("--timeout", type=float, default=900)
    pk = steps.add_parser("pack", help="pack the recorded replies into one file")
    pk.add_argument("--model", required=True)
    pk.add_argument("--cache", required=True)
    pk.add_argument("--out", required=True)
    pk.add_argument("--methods", default=",".join(LANGUAGE_RULES))
    pk.add_argument("--gguf", required=True, help="the model file (its sha256 is recorded)")
    pk.add_argument("--server", required=True, help="the server and its settings, as text")
    pk.add_argument("--to", required=True)
    pk.add_argument("--earlier-server", help="the server that answered --earlier-keys' replies")
    pk.add_argument("--earlier-keys", help="a file of reply keys (one a line) it answered")
    tb = steps.add_parser("table", help="replay a packed set offline and write the docs table")
    tb.add_argument("dataset")
    args = parser.parse_args()
    {"record": record, "pack": pack, "table": table}[args.step](args)


if __name__ == "__main__":
    main()
