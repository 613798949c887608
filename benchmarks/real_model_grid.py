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
    # 4. robustness (with --robustness at steps 1 and 2: QuickLAP with the misleading,
    #    contradicting and indirect people): their table, real model beside the mock
    python benchmarks/real_model_grid.py robustness datasets/real-models/qwen2.5-coder-1.5b.jsonl.gz

The replies are keyed by the request (prompt, model name, seed, schema, the server's URL), so
record against the URL the replay will name: the `local` backend's default,
http://127.0.0.1:11434/v1, lets the replay command leave `--api-base` out.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_compare import PAPER  # noqa: E402
from readme_tables import markdown_table, replace_table  # noqa: E402

SCENARIOS = ["driving/c", "driving/cp", "driving/cpc3", "driving/cpc4"]
#: A results row's scenario name → the name `qlap` takes.
SCENARIO_FILES = dict(zip(("C", "CP", "CPC-3", "CPC-4"), SCENARIOS, strict=True))
LANGUAGE_RULES = ["quicklap", "masked", "language-only", "no-context"]
#: Each driving scenario file lists the paper's six utterances.
UTTERANCES = 6
#: The robustness suite with a real model: QuickLAP with the people whose words and hands
#: disagree or whose words are vague, each saying their own words on two seeds (as
#: bench_robustness.py runs them), recorded into ``--out``/robustness.
ROBUSTNESS = "robustness"
ROBUSTNESS_RULE = "quicklap"
ROBUSTNESS_HUMANS = ("misleading", "contradicting", "indirect")
ROBUSTNESS_SEEDS = 2
# The paper's per-scenario NMSE (gpt-4o) for the rules it reports: bench_compare.PAPER.
PAPER_COLUMN = {"phri": 0, "masked": 1, "quicklap": 2}


def qlap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "qlap_cli", *args], capture_output=True, text=True, cwd=ROOT
    )


def rows(folder: Path) -> list[dict]:
    """``folder``'s results (numbers parsed; a rerun's row in place of the one it replaced)."""
    from qlap_cli.sweep.results import RESULTS, read_results

    return read_results(folder / RESULTS)


def compare_command(args: argparse.Namespace, method: str, out: Path, people: bool) -> list[str]:
    """The recording ``qlap compare`` of one rule (with the expert, or with the robustness
    suite's people on ``ROBUSTNESS_SEEDS`` seeds)."""
    command = [
        sys.executable, "-m", "qlap_cli", "compare", *args.scenarios, "--methods", method,
        "--utterances", "paper", "--backend", "local", "--model", args.model,
        "--cache", args.cache, "--out", str(out), "--timeout", str(args.timeout),
        "--retries", "2",
    ]  # fmt: skip
    if people:
        command += ["--human", ",".join(ROBUSTNESS_HUMANS), "--seeds", str(ROBUSTNESS_SEEDS)]
    if args.api_base:
        command += ["--api-base", args.api_base]
    return command


def record(args: argparse.Namespace) -> None:
    runs = [(m, Path(args.out) / m, False) for m in args.methods.split(",") if m]
    if args.robustness:
        runs.append((ROBUSTNESS_RULE, Path(args.out) / ROBUSTNESS, True))
    for method, out, people in runs:
        print(f"recording {method} into {out}", flush=True)
        done = subprocess.run(compare_command(args, method, out, people), cwd=ROOT)
        print(f"{method}: exit {done.returncode}", flush=True)


def expected_rows(humans: set[str], seeds: int) -> int:
    """A scenario's episodes: the paper's six utterances for the expert, one per seed for a
    person who says their own words."""
    return sum(UTTERANCES if h == "expert" else seeds for h in humans)


def complete_blocks(out: Path, folders: list[str]) -> list[dict]:
    """Each recorded folder's scenarios whose episodes all finished ``ok``, with their rows
    (a folder is one rule, with the expert or with the robustness suite's people)."""
    blocks = []
    for folder in folders:
        by_scenario = defaultdict(list)
        for row in rows(out / folder):
            by_scenario[row["scenario"]].append(row)
        found_rows = [r for found in by_scenario.values() for r in found]
        if not found_rows:
            continue
        humans = {r["human"] for r in found_rows}
        seeds = ROBUSTNESS_SEEDS if humans != {"expert"} else 1
        expected = expected_rows(humans, seeds)
        done = [
            s
            for s, found in by_scenario.items()
            if len(found) >= expected and all(r["status"] == "ok" for r in found)
        ]
        if done:
            results = [
                {k: r[k] for k in ("scenario", "human", "utterance", "seed")}
                | {"nmse": float(r["nmse"])}
                for s in done
                for r in by_scenario[s]
            ]
            block = {"method": found_rows[0]["method"], "scenarios": sorted(done)}
            if humans != {"expert"}:
                block |= {"humans": sorted(humans), "seeds": seeds}
            blocks.append(block | {"results": results})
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

    folders = [*args.methods.split(","), *([ROBUSTNESS] if args.robustness else [])]
    blocks = complete_blocks(Path(args.out), folders)
    for block in blocks:
        block["scenarios"] = [SCENARIO_FILES.get(s, s) for s in block["scenarios"]]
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
    people = []
    if "humans" in block:
        people = ["--human", ",".join(block["humans"]), "--seeds", str(block["seeds"])]
    return [
        "compare", *block["scenarios"], "--methods", block["method"], "--backend", "local",
        "--model", model, "--offline", "--cache", str(dataset), "--out", str(out),
        *people,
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
        expert_blocks = [block for block in header["grid"] if "humans" not in block]
        scenarios = list(dict.fromkeys(s for block in expert_blocks for s in block["scenarios"]))
        phri_out = Path(tmp) / "phri"
        phri = qlap(
            "compare", *scenarios, "--methods", "phri", "--backend", "mock",
            "--out", str(phri_out),
        )  # fmt: skip
        if phri.returncode != 0:
            raise SystemExit(f"pHRI run failed:\n{phri.stderr}")
        physical = {(r["scenario"], r["utterance"]): float(r["nmse"]) for r in rows(phri_out)}
        for block in expert_blocks:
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


def run_json(*args: str) -> dict:
    """``qlap run ARGS --json``'s result (an episode that did not finish ok stops the script)."""
    done = qlap("run", *args, "--json")
    if done.returncode != 0:
        raise SystemExit(f"qlap run {' '.join(args)} failed:\n{done.stderr}")
    return json.loads(done.stdout)


#: A feature the correction moved: |ΔΦ_i| at least this share of the largest |ΔΦ_j|
#: (smaller changes are side effects whose sign says nothing about what the hands meant).
MOVED = 0.1


#: How a shifted feature's reading relates to the correction, in the table's column order.
RELATIONS = ("agrees", "against", "unmoved")


def confidences(result: dict) -> dict[str, list[float]]:
    """The model's confidence on every feature it attended (gate ≥ 0.5) and shifted (μ ≠ 0),
    by how the correction moved that feature: ``agrees`` (ΔΦ's sign is μ's), ``against``
    (the opposite sign), ``unmoved`` (the hands did not move it, :data:`MOVED`)."""
    found: dict[str, list[float]] = {relation: [] for relation in RELATIONS}
    for reading, dphi in zip(result["interpretations"], result["dphi_per_update"], strict=False):
        if not reading:
            continue
        largest = max(abs(x) for x in dphi)  # 0: a correction that moved nothing
        for name, change in zip(result["features"], dphi, strict=True):
            mu = reading["mu"].get(name, 0.0)
            if reading["gate"].get(name, 0.0) < 0.5 or mu == 0:
                continue
            if largest == 0 or abs(change) < MOVED * largest:
                relation = "unmoved"
            else:
                relation = "agrees" if (mu > 0) == (change > 0) else "against"
            found[relation].append(reading["confidence"][name])
    return found


def episodes(block: dict, backend: list[str]) -> dict[tuple[str, str], list[dict]]:
    """(scenario, person) → the block's episodes, each replayed by its own ``qlap run`` with
    ``backend`` (two at a time)."""

    def replay(r: dict) -> dict:
        human = r.get("human", "expert")
        person = ["--human", human, "--seed", str(r["seed"])]
        words = ["--utterance", r["utterance"]] if human == "expert" else []
        scenario = SCENARIO_FILES[r["scenario"]]
        return run_json(scenario, "--method", block["method"], *person, *words, *backend)

    out = defaultdict(list)
    with ThreadPoolExecutor(max_workers=2) as pool:
        for r, result in zip(block["results"], pool.map(replay, block["results"]), strict=True):
            out[(r["scenario"], r.get("human", "expert"))].append(result)
    return out


def mean_text(values: list[float], digits: int = 2) -> str:
    return f"{np.mean(values):.{digits}f} (n={len(values)})" if values else "—"


def robustness(args: argparse.Namespace) -> None:
    """Replay the recorded people, and QuickLAP's expert block, offline and with the mock, and
    write into docs/local-models.md each person's NMSE, its change from the expert and the
    model's confidence when words and hands agree and disagree. Each of a person's episodes
    (scenario × seed) is paired with the expert's mean over the six paper utterances in that
    scenario: the expert was recorded on the scenario's seed, and the paper layouts make the
    next seed a copy of it in the corrected stretch."""
    from qlap_cli.cache import read_packed
    from qlap_cli.sweep.stats import paired

    dataset = Path(args.dataset)
    header = read_packed(dataset)[0]
    people = next((b for b in header["grid"] if "humans" in b), None)
    expert = next(
        (b for b in header["grid"] if b["method"] == ROBUSTNESS_RULE and "humans" not in b), None
    )
    if people is None or expert is None:
        raise SystemExit(f"{dataset}: holds no robustness block and expert {ROBUSTNESS_RULE}")
    backends = {
        header["model"]: [
            "--backend", "local", "--model", header["model"], "--offline", "--cache", str(dataset),
        ],
        "mock": ["--backend", "mock"],
    }  # fmt: skip
    found = {
        name: {**episodes(expert, backend), **episodes(people, backend)}
        for name, backend in backends.items()
    }
    expert_mean = {
        name: {
            sc: float(np.mean([e["nmse"] for e in group]))
            for (sc, h), group in by_person.items()
            if h == "expert"
        }
        for name, by_person in found.items()
    }
    lines = []
    for human in ["expert", *people["humans"]]:
        row = [f"`{human}`"]
        for name, by_person in found.items():
            mine = [(sc, e) for (sc, h), group in by_person.items() if h == human for e in group]
            values = [e["nmse"] for _, e in mine]
            baseline = [expert_mean[name][sc] for sc, _ in mine]
            change = "" if human == "expert" else f" ({paired_cell(paired(values, baseline))})"
            readings = [confidences(e) for _, e in mine]
            row += [
                f"{np.mean(values):.4f}{change}",
                *(mean_text(sum((r[k] for r in readings), [])) for k in RELATIONS),
            ]
        lines.append(row)
    header_row = ["person"]
    for name in backends:
        header_row += [
            f"{name} NMSE (− expert)",
            f"{name} confidence: μ agrees with ΔΦ",
            f"{name}: μ against ΔΦ",
            f"{name}: feature ΔΦ did not move",
        ]
    replace_table("real-model-robustness", markdown_table(header_row, lines))
    print(f"replayed {sum(len(g) for g in found[header['model']].values())} episodes offline")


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
    rec.add_argument(
        "--robustness", action="store_true", help="also QuickLAP with the suite's people"
    )
    pk = steps.add_parser("pack", help="pack the recorded replies into one file")
    pk.add_argument("--model", required=True)
    pk.add_argument("--cache", required=True)
    pk.add_argument("--out", required=True)
    pk.add_argument("--methods", default=",".join(LANGUAGE_RULES))
    pk.add_argument("--robustness", action="store_true", help="also the people's block")
    pk.add_argument("--gguf", required=True, help="the model file (its sha256 is recorded)")
    pk.add_argument("--server", required=True, help="the server and its settings, as text")
    pk.add_argument("--to", required=True)
    pk.add_argument("--earlier-server", help="the server that answered --earlier-keys' replies")
    pk.add_argument("--earlier-keys", help="a file of reply keys (one a line) it answered")
    tb = steps.add_parser("table", help="replay a packed set offline and write the docs table")
    tb.add_argument("dataset")
    rb = steps.add_parser(
        "robustness", help="replay the recorded people offline and write the docs table"
    )
    rb.add_argument("dataset")
    args = parser.parse_args()
    steps = {"record": record, "pack": pack, "table": table, "robustness": robustness}
    steps[args.step](args)


if __name__ == "__main__":
    main()
