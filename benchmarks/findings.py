"""Every comparative sentence the project publishes, computed: difference, CI, n, verdict.

    python benchmarks/findings.py [--report-only] [--two-block] [--workers N] [--write]

Runs (or with ``--report-only`` reads) the README's grids: the paper's driving grid of
``bench_compare.py`` (``results/bench-driving``) and the robustness suite of
``bench_robustness.py`` (``results/robustness/driving``, and ``two_block`` with
``--two-block``: about ten minutes here). From their rows it builds each claim the README
makes as a paired comparison with the statistics of ``qlap compare``'s pairwise table
(:mod:`qlap_cli.sweep.stats`, the matching of :func:`qlap_cli.sweep.summary.matched_units`),
adjusts every p-value on the page together (Holm), and prints one sentence per claim;
``--write`` puts them into docs/statistics.md between their markers. No sentence is written
by hand: "within noise" is what the interval says when it holds 0.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path

import bench_compare
import bench_robustness
import numpy as np
from readme_tables import ROOT, markdown_table, replace_table
from sweeps import Sweep, run_compare

from qlap_cli.sweep import stats, summary
from qlap_cli.sweep.results import RESULTS, read_results

PAGE = ROOT / "docs" / "statistics.md"
METRICS = {
    "nmse": ("NMSE", 4),
    "replay_regret_direction": ("replay regret (direction at ‖θ*‖)", 1),
}
PHRI = "phri (learning.lr.phri=0.5)"
NAMES = {
    PHRI: "pHRI (rate 0.5)",
    "phri": "pHRI",
    "masked": "Masked",
    "language-only": "Language-only",
    "quicklap": "QuickLAP",
    "no-context": "No-Context",
}
#: The README's comparisons on the paper's grid: (rule, reference).
DRIVING_PAIRS = (
    ("quicklap", PHRI),
    ("quicklap", "masked"),
    ("masked", PHRI),
    ("quicklap", "language-only"),
    ("no-context", "quicklap"),
)
#: Sections whose verdicts docs/results.md shows at a glance (driving-tuned's verdicts are
#: already the paired column of bench_compare's tuned table).
VERDICT_TABLES = ("driving", "robustness-driving", "robustness-two_block")
#: QuickLAP's change with each person set against language-only's.
CONTRAST = ("quicklap", "language-only")


@dataclass(frozen=True)
class Claim:
    """One comparison: ``subject`` against ``reference`` in ``scope``; ``kind`` says how its
    verdict reads (``rule``: one rule against another; ``person``: a rule with a person
    against the same rule with the expert; ``contrast``: one rule's change against
    another's)."""

    section: str
    kind: str
    subject: str
    reference: str
    metric: str
    scope: str
    result: stats.Paired
    p_adjusted: float = float("nan")


def driving_claims(rows: list[dict]) -> list[Claim]:
    units = summary.matched_units(rows)
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    scopes = [*((s, [s]) for s in scenarios), (summary.ALL_SCENARIOS, scenarios)]
    out = []
    for metric in METRICS:
        for rule, reference in DRIVING_PAIRS:
            for scope, members in scopes:
                result = summary.compare_labels(units, rule, reference, metric, members)
                if result.n:
                    out.append(Claim("driving", "rule", rule, reference, metric, scope, result))
    return out


def tuned_claims(sweep: Sweep) -> list[Claim]:
    """QuickLAP against pHRI, each at the setting chosen on the other scenarios."""
    return [
        Claim("driving-tuned", "rule", "quicklap", "phri", metric, scope, result)
        for (scope, metric), result in bench_compare.tuned_comparison(sweep).items()
        if metric in METRICS and result.n
    ]


def per_episode(rows: list[dict], metric: str) -> dict[tuple, float]:
    """(human, method, scenario, seed) → ``metric`` averaged over that episode group's
    utterances (the paper's six, or a person's own words), ok rows only."""
    groups: dict[tuple, list[float]] = defaultdict(list)
    for r in rows:
        value = r.get(metric)
        if r.get("status") == "ok" and isinstance(value, int | float) and np.isfinite(value):
            groups[(r["human"], r["method"], r["scenario"], r["seed"])].append(float(value))
    # The exact mean: an episode reported under six utterances averages to itself.
    return {k: summary.mean_sem(v)[0] for k, v in groups.items()}


def _change(
    means: dict[tuple, float], human: str, method: str, members: list[str], seeds: list
) -> tuple[list[float], list[float]]:
    """``method``'s outcomes with ``human`` and with the expert, on the (scenario, seed)
    units of ``members`` both have."""
    keys = [(s, seed) for s in members for seed in seeds]
    keys = [k for k in keys if (human, method, *k) in means and ("expert", method, *k) in means]
    return (
        [means[(human, method, *k)] for k in keys],
        [means[("expert", method, *k)] for k in keys],
    )


def robustness_claims(rows: list[dict], domain: str) -> list[Claim]:
    """Each rule with each person against the same rule with the expert, paired by
    (scenario, seed), over the domain's scenarios (and, for silence, per scenario); and
    QuickLAP's change against language-only's."""
    section = f"robustness-{domain}"
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    seeds = list(dict.fromkeys(r["seed"] for r in rows))
    out = []
    for metric in METRICS:
        means = per_episode(rows, metric)

        everywhere = f"all {len(scenarios)} scenarios" if len(scenarios) > 1 else scenarios[0]
        for human in bench_robustness.HUMANS[1:]:
            scopes = [(everywhere, scenarios)]
            if human == "silent" and len(scenarios) > 1:
                scopes += [(s, [s]) for s in scenarios]
            for scope, members in scopes:
                for method in bench_robustness.METHODS:
                    x, y = _change(means, human, method, members, seeds)
                    if x:
                        result = stats.paired(x, y)
                        out.append(Claim(section, "person", method, human, metric, scope, result))
            a, b = (_change(means, human, m, scenarios, seeds) for m in CONTRAST)
            if a[0] and len(a[0]) == len(b[0]):
                result = stats.paired(np.subtract(*a), np.subtract(*b))
                out.append(
                    Claim(section, "contrast", CONTRAST[0], human, metric, everywhere, result)
                )
    return out


def with_holm(claims: list[Claim]) -> list[Claim]:
    """The claims with their p-values adjusted together: every comparison on the page is
    one family."""
    adjusted = stats.holm([c.result.p_value for c in claims])
    return [replace(c, p_adjusted=p) for c, p in zip(claims, adjusted, strict=True)]


def _name(label: str) -> str:
    return NAMES.get(label, label)


def _verdict(claim: Claim) -> str:
    r = claim.result
    if r.verdict == stats.UNDETERMINED:
        if r.diff == 0.0 and r.p_value == 1.0 and r.p_improve == 0.5:
            return "no difference: identical on every matched unit"
        if r.n_effective < stats.MIN_UNITS:
            return (
                f"undetermined: {r.n_effective} distinct unit{'' if r.n_effective == 1 else 's'}, "
                f"fewer than the {stats.MIN_UNITS} an interval needs"
            )
        return "undetermined: every matched unit gave the same difference"
    if r.verdict == stats.NOISE:
        return "within noise"
    better = r.verdict == stats.BETTER
    subject = _name(claim.subject)
    if claim.kind == "rule":
        return f"{subject} {'better' if better else 'worse'}"
    if claim.kind == "person":
        return "better than with the expert" if better else "degrades"
    return f"{subject} degrades {'less' if better else 'more'}"


def sentence(claim: Claim) -> str:
    """One claim as a sentence: what was compared, the difference, its interval and n, the
    probability of improvement, the adjusted p and the verdict read from the interval."""
    r = claim.result
    what, digits = METRICS[claim.metric]
    subject, reference = _name(claim.subject), _name(claim.reference)
    if claim.kind == "rule":
        head = f"{subject} − {reference}, {what}, {claim.scope}"
        better = f"P({subject} better)"
    elif claim.kind == "person":
        head = f"{subject} with `{reference}` − with `expert`, {what}, {claim.scope}"
        better = f"P(better with `{reference}`)"
    else:
        other = _name(CONTRAST[1])
        head = f"{subject}'s change − {other}'s with `{reference}`, {what}, {claim.scope}"
        better = f"P({subject} degrades less)"
    ci = (
        "no interval" if r.ci is None else f"95 % CI [{r.ci[0]:+.{digits}f}, {r.ci[1]:+.{digits}f}]"
    )
    n = f"n {r.n}" + (f", {r.n_effective} distinct" if r.n_effective != r.n else "")
    verdict = f"**{_verdict(claim)}**"
    if r.verdict in (stats.BETTER, stats.WORSE) and not claim.p_adjusted < 0.05:
        verdict += " (its interval excludes 0, but not significant after Holm)"
    return (
        f"- {head}: {r.diff:+.{digits}f} ({ci}; {n}; {better} {r.p_improve:.2f}; "
        f"Holm p {claim.p_adjusted:.2g}): {verdict}."
    )


def section_text(claims: list[Claim], section: str) -> str:
    mine = [c for c in claims if c.section == section]
    lines = []
    for metric, (what, _) in METRICS.items():
        chosen = [c for c in mine if c.metric == metric]
        if chosen:
            lines += [f"{what[0].upper()}{what[1:]}:", "", *map(sentence, chosen), ""]
    return "\n".join(lines).rstrip("\n")


def _scopeless_head(claim: Claim) -> str:
    subject, reference = _name(claim.subject), _name(claim.reference)
    if claim.kind == "rule":
        return f"{subject} − {reference}"
    if claim.kind == "person":
        return f"{subject}: `{reference}` − `expert`"
    return f"{subject}'s change − {_name(CONTRAST[1])}'s, `{reference}`"


def verdict_table(claims: list[Claim], section: str) -> str:
    """The section's claims at a glance: one row per comparison and measure, one column per
    scope, each cell the difference, its interval and the verdict (the sentences on
    docs/statistics.md have n, P(better) and Holm's p)."""
    mine = [c for c in claims if c.section == section]
    scopes = list(dict.fromkeys(c.scope for c in mine))
    cells: dict[tuple[str, str], dict[str, str]] = defaultdict(dict)
    for c in mine:
        digits = METRICS[c.metric][1]
        r = c.result
        ci = "" if r.ci is None else f" [{r.ci[0]:+.{digits}f}, {r.ci[1]:+.{digits}f}]"
        cells[(_scopeless_head(c), c.metric)][c.scope] = f"{r.diff:+.{digits}f}{ci}: {r.verdict}"
    header = ["comparison", "measure", *scopes]
    body = [
        [head, METRICS[metric][0], *(row.get(scope, "") for scope in scopes)]
        for (head, metric), row in cells.items()
    ]
    return markdown_table(header, body)


def rows_of(out: Path) -> list[dict]:
    return read_results(out / RESULTS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "results")
    parser.add_argument("--report-only", action="store_true", help="read the rows already there")
    parser.add_argument("--two-block", action="store_true", help="also the two_block suite")
    parser.add_argument("--write", action="store_true", help=f"write into {PAGE.name}")
    args = parser.parse_args()
    workers = ["--workers", str(args.workers)] if args.workers else []
    grids = {
        "driving": (bench_compare.paper_grid(5), args.out / "bench-driving"),
        "driving-tuned": (bench_compare.tuned_grid(5), args.out / "bench-driving-tuned"),
    }
    domains = ["driving", *(["two_block"] if args.two_block else [])]
    for domain in domains:
        grids[f"robustness-{domain}"] = (
            [
                *bench_robustness.DOMAINS[domain],
                *("--methods", ",".join(bench_robustness.METHODS), "--utterances", "paper"),
                *("--human", ",".join(bench_robustness.HUMANS), "--seeds", "2"),
                *("--backend", "mock"),
            ],
            args.out / "robustness" / domain,
        )
    claims: list[Claim] = []
    for section, (compare, out) in grids.items():
        sweep = run_compare([*compare, *workers], out, report_only=args.report_only)
        print(f"{section}: {len(sweep.rows)} rows in {sweep.wall_s:.1f} s ({sweep.ran})")
        rows = rows_of(out)
        if section == "driving":
            claims += driving_claims(rows)
        elif section == "driving-tuned":
            claims += tuned_claims(sweep)
        else:
            claims += robustness_claims(rows, section.removeprefix("robustness-"))
    claims = with_holm(claims)
    for section in grids:
        text = section_text(claims, section)
        print(f"\n## {section}\n\n{text}")
        if args.write:
            replace_table(f"findings-{section}", text, PAGE)
            if section in VERDICT_TABLES:
                replace_table(f"verdicts-{section}", verdict_table(claims, section))
    print(f"\n{len(claims)} comparisons, Holm-adjusted together")


if __name__ == "__main__":
    main()
