"""QuickLAP's sensitivity to its own parameters: cap, k, p, ε_var and α, one at a time.

    nice -n 10 python benchmarks/bench_sensitivity.py [--workers N] [--out DIR] [--docs]
                                                     [--report-only]

Each knob is swept around the paper's defaults (Appendix A: cap 5, k 1.2, p 2, ε_var 1e-3,
α 1), the others left at them, on the four driving scenarios, with the paper's six
utterances, the scenarios' own seed and the mock backend (offline), one sweep per knob:

    qlap compare scenarios/driving/*.yaml --methods quicklap --utterances paper
        --set learning.KNOB=V1,...,V5 --backend mock --offline --out DIR/KNOB

It prints, and with ``--docs`` writes into docs/experiments.md between its markers (see
readme_tables.py), a table of NMSE (mean ± SEM across utterances) per scenario and value, the
mean over the four scenarios, and a sentence naming the knob that moves that mean most (the
widest range over its values). It draws DIR/sensitivity.png (and, with ``--docs``,
docs/sensitivity.png): NMSE against each knob's value, a line per scenario and their mean.
``--out`` keeps the sweeps (a rerun resumes them); ``--report-only`` rebuilds from their rows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, run_compare

SCENARIOS = [str(ROOT / "scenarios" / "driving" / f"{n}.yaml") for n in ("c", "cp", "cpc3", "cpc4")]
#: Each knob's scenario key, symbol, the paper's default and the values swept (default included).
KNOBS = {
    "cap": ("learning.cap", "cap", 5.0, (1.0, 2.0, 5.0, 10.0, 20.0)),
    "k": ("learning.k", "k", 1.2, (0.5, 0.8, 1.2, 2.0, 3.0)),
    "p": ("learning.p", "p", 2.0, (1.0, 1.5, 2.0, 3.0, 4.0)),
    "eps_var": ("learning.eps_var", "ε_var", 1e-3, (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)),
    "alpha": ("learning.alpha", "α", 1.0, (0.25, 0.5, 1.0, 2.0, 4.0)),
}


def shown_value(value: float) -> str:
    return f"{value:g}"


def curves(sweep: Sweep, knob: str) -> dict[str, list[tuple[float, float, float]]]:
    """Per scenario: (value, NMSE, SEM) for each swept value, from the sweep's cells."""
    key = KNOBS[knob][0]
    by_value: dict[str, dict[float, tuple[float, float]]] = {}
    for c in sweep.summary["by_scenario"]:
        name, _, raw = c["overrides"].partition("=")
        if c["method"] != "quicklap" or name != key or c["nmse"] is None:
            continue
        by_value.setdefault(c["scenario"], {})[float(raw)] = (c["nmse"], c["sem"])
    return {s: [(v, *values[v]) for v in sorted(values)] for s, values in by_value.items()}


def mean_curve(
    per_scenario: dict[str, list[tuple[float, float, float]]],
) -> list[tuple[float, float]]:
    """The mean over scenarios at each value every scenario ran."""
    values = sorted(set.intersection(*({v for v, _, _ in c} for c in per_scenario.values())))
    return [
        (v, float(np.mean([n for c in per_scenario.values() for w, n, _ in c if w == v])))
        for v in values
    ]


def finding(results: dict[str, dict[str, list]]) -> str:
    """The sentence: which knob's range (over its values, of the mean over scenarios) is
    widest, with its ends, and the others in order."""
    spans = []
    for knob, per in results.items():
        mean = mean_curve(per)
        low = min(mean, key=lambda item: item[1])
        high = max(mean, key=lambda item: item[1])
        spans.append((high[1] - low[1], knob, low, high))
    spans.sort(reverse=True)
    span, knob, low, high = spans[0]
    symbol, default = KNOBS[knob][1], KNOBS[knob][2]
    rest = ", ".join(f"{KNOBS[k][1]} {s:.4f}" for s, k, _, _ in spans[1:])
    return (
        f"Of the five knobs, **{symbol}** moves QuickLAP's NMSE most: the mean over the four "
        f"driving scenarios ranges over {span:.4f}, from {low[1]:.4f} at {symbol} = "
        f"{shown_value(low[0])} to {high[1]:.4f} at {symbol} = {shown_value(high[0])} (paper "
        f"default {shown_value(default)}). The ranges of the others: {rest}."
    )


def table(results: dict[str, dict[str, list]], scenarios: list[str]) -> str:
    header = ["knob", "value", *scenarios, "mean"]
    body = []
    for knob, per in results.items():
        symbol, default = KNOBS[knob][1], KNOBS[knob][2]
        means = dict(mean_curve(per))
        for value in sorted(means):
            cells = []
            for s in scenarios:
                point = next((p for p in per.get(s, []) if p[0] == value), None)
                cells.append("—" if point is None else f"{point[1]:.4f} ± {point[2]:.4f}")
            mark = " (paper)" if value == default else ""
            body.append([symbol, f"{shown_value(value)}{mark}", *cells, f"{means[value]:.4f}"])
    return markdown_table(header, body)


def draw(results: dict[str, dict[str, list]], scenarios: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(3.2 * len(results), 3.8), sharey=True)
    for ax, (knob, per) in zip(axes, results.items(), strict=True):
        symbol, default = KNOBS[knob][1], KNOBS[knob][2]
        for s in scenarios:
            pts = np.array(per.get(s, []))
            if len(pts):
                ax.errorbar(
                    pts[:, 0],
                    pts[:, 1],
                    yerr=pts[:, 2],
                    marker="o",
                    ms=3,
                    lw=1,
                    capsize=2,
                    label=s,
                    alpha=0.8,
                )
        mean = np.array(mean_curve(per))
        ax.plot(mean[:, 0], mean[:, 1], color="black", lw=2.2, marker="s", ms=4, label="mean")
        ax.axvline(default, color="grey", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_xticks(mean[:, 0])
        ax.set_xticklabels([shown_value(v) for v in mean[:, 0]], fontsize=8)
        ax.minorticks_off()
        ax.set_xlabel(f"{symbol} (dashed: paper default)")
        ax.set_title(symbol)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("NMSE (mean ± SEM across utterances)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9, frameon=False)
    fig.suptitle("QuickLAP sensitivity, one knob at a time (driving, mock backend)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"drew {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "sensitivity")
    parser.add_argument("--docs", action="store_true", help="write into docs/experiments.md")
    parser.add_argument("--report-only", action="store_true", help="tables from --out's rows")
    args = parser.parse_args()
    workers = ["--workers", str(args.workers)] if args.workers else []
    results: dict[str, dict[str, list]] = {}
    scenarios: list[str] = []
    total = 0.0
    for knob, (key, _, _, values) in KNOBS.items():
        compare = [
            *SCENARIOS,
            *("--methods", "quicklap", "--utterances", "paper", "--backend", "mock", "--offline"),
            *("--set", f"{key}={','.join(shown_value(v) for v in values)}", *workers),
        ]
        sweep = run_compare(compare, args.out / knob, report_only=args.report_only)
        total += sweep.wall_s
        print(f"{knob}: {len(sweep.rows)} result rows in {sweep.wall_s:.1f} s ({sweep.ran})")
        results[knob] = curves(sweep, knob)
        scenarios = sweep.summary["scenarios"]
    print(f"all knobs: {total:.1f} s")
    text = table(results, scenarios)
    sentence = finding(results)
    print(text, end="\n\n")
    print(sentence)
    args.out.mkdir(parents=True, exist_ok=True)
    draw(results, scenarios, args.out / "sensitivity.png")
    if args.docs:
        draw(results, scenarios, ROOT / "docs" / "sensitivity.png")
        replace_table("sensitivity", text)
        replace_table("sensitivity-finding", sentence)


if __name__ == "__main__":
    main()
