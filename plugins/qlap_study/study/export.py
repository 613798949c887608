"""Tidy tables of a study for R or pandas (``qlap study export DIR``), one CSV each:

- ``answers.csv``: one row per questionnaire answer (Likert item, note or ranking place),
  with the raw and the scored answer (negative items reversed), when it was given and how
  long the participant took;
- ``blocks.csv``: one row per block (familiarisation included, marked), with the rule,
  scenario, number of corrections, NMSE, ranking score, construct scores, aborted attempts,
  device and input settings;
- ``corrections.csv``: one row per correction: its steps, words, ΔΦ, what the words were
  read as (gate, confidence, μ per feature), the effective Δθ per feature and one sentence
  saying what changed.

Every row carries the qlap version, the plan's name and SHA-256 and ISO times. The rows of
one session are also written beside it (``corrections.csv`` in each session folder).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from qlap_cli import outputs
from qlap_cli.errors import QlapError
from qlap_study.effects import effective_delta, words_effect
from qlap_study.events import EVENTS, aborted_attempts, read_events
from qlap_study.session import SESSION, read_session
from qlap_study.study.protocol import FAMILIARISATION, PARTICIPANT, QUESTIONNAIRE, block_name
from qlap_study.study.questionnaire import construct_scores, rank_score

ANSWERS, BLOCKS, CORRECTIONS = "answers.csv", "blocks.csv", "corrections.csv"


def correction_rows(data: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> list[dict]:
    """One row per correction of the session ``data`` (``base``: columns every row gets)."""
    names = list(data["features"])
    initial = [data["weights_initial"][n] for n in names]
    weights = [initial, *data["weights_per_update"]]
    fallbacks = {f["update"]: f for f in data.get("fallbacks", [])}
    interps = data.get("interpretations") or [None] * len(data["corrections"])
    rows = []
    for i, corr in enumerate(data["corrections"]):
        delta = effective_delta(weights[i], weights[i + 1])
        dphi = data["dphi_per_update"][i]
        interp = interps[i] if i < len(interps) else None
        fallback = fallbacks.get(i + 1)
        row: dict[str, Any] = {**(base or {}), "correction": i + 1,
                               "start_step": corr["steps"][0], "end_step": corr["steps"][1],
                               "words": corr["words"] or ""}  # fmt: skip
        row["words_effect"] = words_effect(corr["words"], dphi, delta, names, interp, fallback)
        row["fallback"] = fallback["reason"] if fallback else ""
        for j, n in enumerate(names):
            row[f"dphi_{n}"] = dphi[j]
            row[f"dtheta_{n}"] = float(delta[j])
            row[f"theta_{n}"] = weights[i + 1][j]
            for key in ("gate", "confidence", "mu"):
                value = (interp or {}).get(key, {})
                row[f"{key}_{n}"] = value.get(n, "") if isinstance(value, Mapping) else ""
        rows.append(row)
    return rows


def session_base(data: Mapping[str, Any]) -> dict[str, Any]:
    """The provenance columns of a session's rows."""
    about = data.get("provenance", {})
    study = data.get("study", {})
    return {
        "participant": study.get("participant", ""),
        "stage": study.get("stage", ""),
        "block": study.get("block", ""),
        "code": study.get("code", ""),
        "method": data["method"],
        "scenario": data["scenario"],
        "qlap_version": about.get("qlap_version", ""),
        "plan": study.get("plan", ""),
        "plan_sha256": study.get("plan_sha256", ""),
        "session_started": about.get("started", ""),
        "device": about.get("device", ""),
    }


def write_beside(folder: Path, data: Mapping[str, Any]) -> None:
    """``corrections.csv`` in the session folder."""
    rows = _same_columns(correction_rows(data, session_base(data)))
    outputs.atomic_write_text(folder / CORRECTIONS, outputs.csv_text(rows))


def write_answers_beside(folder: Path) -> None:
    """``answers.csv`` beside a participant's ``questionnaire.json``."""
    rows = tables(folder.parent, only=folder.name)[ANSWERS]
    outputs.atomic_write_text(folder / ANSWERS, outputs.csv_text(_same_columns(rows)))


def tables(root: Path, only: str | None = None) -> dict[str, list[dict[str, Any]]]:
    """The three tables of the study folder ``root`` (``only``: one participant's folder)."""
    found = sorted(root.glob(f"{only or '*'}/{PARTICIPANT}"))
    if not found:
        raise QlapError(
            f"{root}: holds no participants (no */{PARTICIPANT}); pass the --out folder of "
            "qlap study"
        )
    answers: list[dict[str, Any]] = []
    blocks: list[dict[str, Any]] = []
    corrections: list[dict[str, Any]] = []
    for path in found:
        person = json.loads(path.read_text(encoding="utf-8"))
        folder = path.parent
        q_path = folder / QUESTIONNAIRE
        given = json.loads(q_path.read_text(encoding="utf-8")) if q_path.is_file() else {}
        events = read_events(folder / EVENTS) if (folder / EVENTS).is_file() else []
        answered = {e["key"]: e for e in events if e["event"] == "answer" and "key" in e}
        who = person["participant"]
        common = {"participant": who, "number": person["number"],
                  "order_row": person.get("order_row", person.get("latin_square_row", "")),
                  "plan": person["plan"], "plan_sha256": person.get("plan_sha256", "")}  # fmt: skip
        methods = {b["code"]: b["method"] for b in person["blocks"]}
        answers += _answer_rows(given, answered, methods, common)
        stages = [(FAMILIARISATION, None), *((block_name(b["block"]), b) for b in person["blocks"])]
        for name, block in stages:
            session_dir = folder / name
            if not (session_dir / SESSION).is_file():
                continue
            data = read_session(session_dir)
            base = session_base(data)
            corrections += correction_rows(data, {**common, **base})
            blocks.append(_block_row(data, block, given, session_dir, {**common, **base}))
    return {ANSWERS: answers, BLOCKS: blocks, CORRECTIONS: corrections}


def _answer_rows(
    given: Mapping[str, Any],
    answered: Mapping[str, Mapping[str, Any]],
    methods: Mapping[int, str],
    common: Mapping[str, Any],
) -> list[dict[str, Any]]:
    if not given:
        return []
    rows = []
    version = given.get("qlap_version", "")

    def row(key: str, kind: str, code: Any, **fields: Any) -> dict[str, Any]:
        event = answered.get(key, {})
        return {**common, "qlap_version": version, "kind": kind, "code": code,
                "method": methods.get(code, "") if code != "" else "", **fields,
                "answered_at": event.get("time", ""),
                "response_s": event.get("response_s", "")}  # fmt: skip

    scale = given.get("scale")
    for code_text, values in given.get("likert", {}).items():
        code = int(code_text)
        for i, (item, value) in enumerate(zip(given["items"], values, strict=True)):
            scored = scale + 1 - value if item["negative"] else value
            facts = {"item": i + 1, "construct": item["construct"],
                     "negative": item["negative"], "text": item["text"]}  # fmt: skip
            rows.append(row(f"likert/{code}/{i}", "likert", code, **facts, answer=value,
                            scored=scored, scale=scale))  # fmt: skip
    for code_text, note in given.get("notes", {}).items():
        rows.append(row(f"notes/{code_text}", "note", int(code_text), text=note))
    for place, code in enumerate(given.get("ranking", []) or []):
        rows.append(row(f"rank/{place}", "rank", code, place=place + 1,
                        answer=len(given["ranking"]) - place))  # fmt: skip
    return rows


def _block_row(
    data: Mapping[str, Any],
    block: Mapping[str, Any] | None,
    given: Mapping[str, Any],
    folder: Path,
    base: Mapping[str, Any],
) -> dict[str, Any]:
    settings = data.get("provenance", {}).get("input", {})
    events = read_events(folder / EVENTS) if (folder / EVENTS).is_file() else []
    finished = next((e["time"] for e in reversed(events) if e["event"] == "finished"), "")
    row: dict[str, Any] = {
        **base,
        "familiarisation": block is None,
        "corrections": len(data["corrections"]),
        "words_given": sum(1 for c in data["corrections"] if c["words"]),
        "nmse": data["nmse"],
        "status": data["status"],
        "session_finished": finished,
        "aborted_attempts": len(aborted_attempts(folder)),
        "resumed_after_corrections": (data.get("resumed_from") or {}).get("corrections", 0),
        **{k: settings.get(k, "") for k in ("input", "speech", "grace_s", "words_wait_s")},
    }
    if block is not None and given:
        row["rank_score"] = rank_score(given, block["code"])
        for construct, score in construct_scores(given, block["code"]).items():
            row[f"construct_{construct}"] = score
    return row


def write(root: Path, dest: Path) -> dict[str, int]:
    """Write the three CSVs into ``dest``; returns the row count of each."""
    out = outputs.output_dir(dest)
    counts = {}
    for name, rows in tables(root).items():
        outputs.atomic_write_text(out / name, outputs.csv_text(_same_columns(rows)))
        counts[name] = len(rows)
    return counts


def _same_columns(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every row with the union of the columns (scenarios differ in their features), in
    first-seen order; a missing cell is empty."""
    columns = list(dict.fromkeys(k for r in rows for k in r))
    return [{c: r.get(c, "") for c in columns} for r in rows]
