"""One participant through a study plan, the paper's protocol (§VI-B):

1. familiarisation: practice with the controls (saved, never analysed);
2. one block per condition, in the participant's counterbalanced order, each: a
   demonstration of the desired behaviour (the scenario's demonstrator weights), the
   corrections (a session with the block's rule, called "Algorithm <block>" so its name
   stays hidden), and the learned behaviour to watch;
3. the closing questionnaire in the terminal.

Folders: ``OUT/<participant>/participant.json`` (plan, order, which code was which rule),
``familiarisation/``, ``block-1/`` … (session folders) and ``questionnaire.json``. A rerun
of the same participant skips what is already saved, so an interrupted session resumes.
Demonstrations and learned-behaviour views need the window; headless they are skipped.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from qlap_cli.api import QlapError, build_domain, get_rule, load_scenario, output_dir, write_json
from qlap_study import play
from qlap_study.session import SESSION, read_session
from qlap_study.study.counterbalance import assign, balanced_latin_square, participant_number
from qlap_study.study.plan import StudyPlan
from qlap_study.study.questionnaire import Ask, ask_all

PARTICIPANT = "participant.json"
QUESTIONNAIRE = "questionnaire.json"
FAMILIARISATION = "familiarisation"


def block_name(block: int) -> str:
    return f"block-{block}"


def assignment(plan: StudyPlan, participant: str) -> dict[str, Any]:
    """What ``participant.json`` holds: the participant's order and the hidden names."""
    number = participant_number(participant)
    n = len(plan.conditions)
    rows = len(balanced_latin_square(n))
    return {
        "plan": plan.name,
        "participant": participant,
        "number": number,
        "latin_square_row": (number - 1) % rows + 1,
        "pairing": plan.pairing,
        "blocks": [
            {
                "block": a.block,
                "code": a.code,
                "method": plan.conditions[a.condition],
                "scenario": str(plan.scenarios[a.scenario]),
            }
            for a in assign(n, number, plan.pairing)
        ],
    }


def run_participant(
    plan: StudyPlan,
    participant: str,
    out_root: Path,
    options: play.Options,
    backend: Any | None,
    *,
    ask: Ask,
    say: Callable[[str], None],
    window: Any | None = None,
) -> Path:
    """Run (or resume) ``participant``; returns their folder."""
    order = assignment(plan, participant)
    folder = output_dir(out_root / participant)
    saved = folder / PARTICIPANT
    if saved.is_file():
        import json

        before = json.loads(saved.read_text(encoding="utf-8"))
        if before.get("blocks") != order["blocks"] or before.get("plan") != plan.name:
            raise QlapError(
                f"{saved}: {participant} was started with another plan or order; "
                "use a new --out folder or another participant ID"
            )
    else:
        write_json(saved, {**order, "plan_path": str(plan.path)})
    scripts = _scripts(options.input, plan)
    steps: list[tuple[str, Any, Any, str, dict[str, Any]]] = []
    if plan.familiarisation is not None:
        fam = plan.familiarisation
        steps.append((FAMILIARISATION, fam.scenario, fam.method, "Practice", {}))
    for block in order["blocks"]:
        label = f"Algorithm {block['code']}"
        steps.append((block_name(block["block"]), block["scenario"], block["method"], label, block))
    total = len(order["blocks"])
    for name, scenario, method, label, block in steps:
        target = folder / name
        if (target / SESSION).is_file():
            read_session(target)
            say(f"{name}: already done, skipped")
            continue
        scn = load_scenario(scenario)
        upd = get_rule(method)
        dom = build_domain(scn)
        heading = "Familiarisation" if not block else f"Block {block['block']} of {total}"
        say(f"{heading} · {label} · {scn.title or scn.name}")

        def tell(text: str, title: str = heading) -> None:
            say(text)
            if window is not None:
                window.announce(title, text)

        if block and window is not None and "demonstration" in plan.stages:
            tell(plan.instructions["demonstration"])
            play.watch(window, scn, dom, scn.demonstrator, "Demonstration")
        tell(plan.familiarisation.instructions if not block else plan.instructions["corrections"])
        block_options = dataclasses.replace(options, input=scripts.get(name, options.input))
        extra = {"study": {"plan": plan.name, "participant": participant, "stage": name, **block}}
        data = play.run_block(
            scn, upd, backend, block_options, output_dir(target),
            label=label, window=window, domain=dom, extra=extra,
        )  # fmt: skip
        if block and window is not None and "observation" in plan.stages:
            tell(plan.instructions["observation"])
            learned = [data["final_weights"][n] for n in scn.feature_names]
            play.watch(window, scn, dom, learned, f"{label}: what it learned")
    answers_path = folder / QUESTIONNAIRE
    if answers_path.is_file():
        say("questionnaire: already answered, skipped")
    else:
        codes = [b["code"] for b in order["blocks"]]
        write_json(answers_path, ask_all(plan.questionnaire, codes, ask, say))
    return folder


def _scripts(spec: play.InputSpec, plan: StudyPlan) -> dict[str, play.InputSpec]:
    """With ``--input script:DIR``, one script per stage: ``DIR/familiarisation.jsonl``,
    ``DIR/block-1.jsonl`` …; with ``script:FILE`` the same script for every block."""
    if spec.live or spec.path is None or not spec.path.is_dir():
        return {}
    names = [block_name(j + 1) for j in range(len(plan.conditions))]
    if plan.familiarisation is not None:
        names.insert(0, FAMILIARISATION)
    found = {n: spec.path / f"{n}.jsonl" for n in names}
    missing = [p.name for p in found.values() if not p.is_file()]
    if missing:
        raise QlapError(f"--input script:{spec.path}: has no {', '.join(missing)}; "
                        "give one script per stage")  # fmt: skip
    return {n: play.InputSpec("script", p) for n, p in found.items()}
