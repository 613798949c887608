"""The closing questionnaire, asked in the terminal: Likert items per algorithm (by code, the
names stay hidden), optional notes, and a forced-choice ranking without ties."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from qlap_study.study.plan import Questionnaire

#: ``ask(prompt, choices)`` returns the answer; ``choices`` are the allowed answers (``None``:
#: any text, empty allowed).
Ask = Callable[[str, Sequence[str] | None], str]


def terminal_ask(prompt: str, choices: Sequence[str] | None) -> str:
    """Ask on the terminal, asking again until the answer is one of ``choices``."""
    import click

    from qlap_cli.errors import QlapError

    try:
        if choices is None:
            return click.prompt(prompt, default="", show_default=False)
        return click.prompt(prompt, type=click.Choice(list(choices)), show_choices=False)
    except click.exceptions.Abort:
        raise QlapError(
            "the questionnaire was not finished; the blocks and the answers given so far are "
            "saved, so rerun the same command to answer the rest"
        ) from None


#: ``record(key, prompt, answer, seconds)``: one answer, saved the moment it is given.
Record = Callable[[str, str, Any, float], None]


def ask_all(
    q: Questionnaire,
    codes: Sequence[int],
    ask: Ask,
    say: Callable[[str], None],
    *,
    answered: Mapping[str, Any] | None = None,
    record: Record | None = None,
) -> dict[str, Any]:
    """Every answer of one participant, keyed by algorithm code. Each answer goes to
    ``record`` as soon as it is given, with its response time; answers in ``answered``
    (by key: ``likert/CODE/ITEM``, ``notes/CODE``, ``rank/PLACE``, from an interrupted
    attempt) are not asked again."""
    answered = dict(answered or {})
    times: dict[str, float] = {}

    def one(key: str, prompt: str, choices: Sequence[str] | None) -> str:
        if key in answered and (choices is None or str(answered[key]) in choices):
            return str(answered[key])
        started = time.monotonic()
        value = ask(prompt, choices)
        seconds = round(time.monotonic() - started, 3)
        times[key] = seconds
        if record is not None:
            record(key, prompt.strip(), value, seconds)
        return value

    scale = [str(i) for i in range(1, q.scale + 1)]
    answers: dict[str, Any] = {"scale": q.scale, "items": [], "likert": {}, "notes": {}}
    answers["items"] = [
        {"construct": i.construct, "text": i.text, "negative": i.negative} for i in q.items
    ]
    if q.items:
        say(f"For each statement, answer 1 (strongly disagree) to {q.scale} (strongly agree).")
    for code in codes:
        if q.items:
            say(f"Algorithm {code}")
            answers["likert"][str(code)] = [
                int(one(f"likert/{code}/{i}", f"  {item.text} [1-{q.scale}]", scale))
                for i, item in enumerate(q.items)
            ]
        if q.notes:
            answers["notes"][str(code)] = one(
                f"notes/{code}", f"  Notes on algorithm {code} (optional)", None
            )
    if q.ranking:
        say(f"Rank the algorithms by the codes {', '.join(map(str, codes))}; no ties.")
        left = [str(c) for c in codes]
        ranking = []
        for place in range(len(codes) - 1):
            label = _place(place, len(codes))
            pick = one(f"rank/{place}", f"  {label} [{'/'.join(left)}]", left)
            ranking.append(int(pick))
            left.remove(pick)
        ranking.append(int(left[0]))
        say(f"  Least preferred: {left[0]}")
        answers["ranking"] = ranking
    answers["response_s"] = times
    return answers


def _place(i: int, n: int) -> str:
    return "Most preferred" if i == 0 else f"Preferred next ({i + 1} of {n})"


def construct_scores(answers: Mapping[str, Any], code: int) -> dict[str, float]:
    """Mean per construct for one algorithm, negative items reversed (scale + 1 − answer)."""
    given = answers.get("likert", {}).get(str(code))
    if not given:
        return {}
    scale = answers["scale"]
    per: dict[str, list[float]] = {}
    for item, value in zip(answers["items"], given, strict=True):
        score = scale + 1 - value if item["negative"] else value
        per.setdefault(item["construct"], []).append(float(score))
    return {k: float(np.mean(v)) for k, v in per.items()}


def rank_score(answers: Mapping[str, Any], code: int) -> int | None:
    """The paper's ranking score: n for the most preferred algorithm, 1 for the least."""
    ranking = answers.get("ranking")
    if not ranking or code not in ranking:
        return None
    return len(ranking) - ranking.index(code)
