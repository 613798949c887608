"""One participant through a study plan, the paper's protocol (§VI-B):

0. the plan's welcome and consent screens (the input device is checked before them);
1. familiarisation: practice with the controls (saved, never analysed);
2. one block per condition, in the participant's counterbalanced order, each: a
   demonstration of the desired behaviour (the scenario's demonstrator weights), the
   corrections (a session with the block's rule, called "Algorithm <block>" so its name
   stays hidden), and the learned behaviour to watch;
3. the closing questionnaire in the terminal, each answer saved as it is given.

Folders: ``OUT/<participant>/participant.json`` (plan, its hash, order, which code was which
rule), ``events.jsonl`` (every screen, key and questionnaire answer, append-only),
``familiarisation/``, ``block-1/`` … (session folders, each with its own ``events.jsonl``)
and ``questionnaire.json``. A rerun of the same participant skips what is saved. An
interrupted block keeps its attempt as ``aborted-N.events.jsonl``; with ``resume: continue``
(the default) the rerun replays it up to its last completed correction and goes on from
there, with ``resume: restart`` (or when no correction was finished) the block starts again.
Demonstrations and learned-behaviour views need the window; headless they are skipped.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from qlap_cli import assemble, outputs
from qlap_cli.errors import QlapError
from qlap_study import play
from qlap_study.events import EVENTS, EventLog, aborted_attempts, keep_aborted, read_events
from qlap_study.session import SESSION, read_session
from qlap_study.study.counterbalance import (
    assign,
    design,
    normalise_participant,
    participant_number,
)
from qlap_study.study.plan import StudyPlan, fill_instructions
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
    cycle = design(n, plan.pairing)
    return {
        "plan": plan.name,
        "participant": participant,
        "number": number,
        "order_row": cycle.row_of(number) + 1,
        "order_rows": cycle.cycle,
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


def participant_folder(plan: StudyPlan, participant: str, out_root: Path) -> tuple[str, Path]:
    """The one spelling of ``participant`` and their folder; another ID with the same
    number in ``out_root`` (``P07`` and ``S07`` would get the same order) is refused."""
    given = participant
    participant = normalise_participant(given)
    number = participant_number(participant)
    for saved in sorted(out_root.glob(f"*/{PARTICIPANT}")):
        try:
            other = json.loads(saved.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        if other.get("number") == number and other.get("participant") != participant:
            raise QlapError(
                f"--participant {given}: {other.get('participant')} in {saved.parent} already "
                f"has number {number}; give each participant their own number"
            )
    return participant, out_root / participant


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
    check_device: Callable[[], None] | None = None,
) -> Path:
    """Run (or resume) ``participant``; returns their folder. ``check_device`` opens the
    input device once before the first screen, so a missing one is reported at once."""
    participant, folder = participant_folder(plan, participant, out_root)
    order = assignment(plan, participant)
    folder = outputs.output_dir(folder)
    saved = folder / PARTICIPANT
    returning = saved.is_file()
    if returning:
        before = json.loads(saved.read_text(encoding="utf-8"))
        if before.get("blocks") != order["blocks"] or before.get("plan") != plan.name:
            raise QlapError(
                f"{saved}: {participant} was started with another plan or order; "
                "use a new --out folder or another participant ID"
            )
    else:
        from qlap_study.events import iso_now

        about = {
            "plan_path": str(plan.path),
            "plan_sha256": plan.sha256,
            "qlap_version": _version(),
            "created": iso_now(),
            "input": str(options.input),
        }
        outputs.write_json(saved, {**order, **about})
    scripts = _scripts(options.input, plan)
    if check_device is not None:
        check_device()
    journal = EventLog(folder / EVENTS, participant=participant)
    if window is not None:
        window.journal = journal
        window.show_weights = plan.show_weights
    journal.write("start", None, plan=plan.name, plan_sha256=plan.sha256,
                  input=str(options.input), returning=returning)  # fmt: skip
    try:
        _run(plan, participant, folder, order, options, backend, scripts, journal,
             ask=ask, say=say, window=window, returning=returning)  # fmt: skip
    except KeyboardInterrupt:
        journal.write("aborted", None)
        raise
    finally:
        journal.close()
    return folder


def _run(
    plan: StudyPlan,
    participant: str,
    folder: Path,
    order: dict[str, Any],
    options: play.Options,
    backend: Any | None,
    scripts: dict[str, play.InputSpec],
    journal: EventLog,
    *,
    ask: Ask,
    say: Callable[[str], None],
    window: Any | None,
    returning: bool,
) -> None:
    from qlap_study import resume as resuming

    def tell(text: str, title: str, footer: str = "Press Enter to begin") -> None:
        say(text)
        if window is not None:
            window.announce(title, text, footer)
        else:
            journal.write("screen", None, title=title, text=text)

    if returning:
        tell("Welcome back: we go on where you stopped.", "Welcome back", "Press Enter to go on")
    else:
        if plan.welcome:
            tell(plan.welcome, "Welcome", "Press Enter to go on")
        if plan.consent:
            tell(plan.consent, "Before we start", "Press Enter to go on")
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
        scn = assemble.scenario(scenario)
        upd = assemble.updater(method)
        dom = assemble.domain(scn)
        heading = "Familiarisation" if not block else f"Block {block['block']} of {total}"
        say(f"{heading} · {label} · {scn.title or scn.name}")
        kept = keep_aborted(target) if target.is_dir() else None
        resume = None
        if kept is not None:
            say(f"{name}: the interrupted attempt is kept as {kept.name}")
            if plan.resume == "continue":
                resume = resuming.from_events(kept, read_events(kept))
        block_options = dataclasses.replace(options, input=scripts.get(name, options.input))

        phrases = (block_options.input.kind, block_options.speech, scn.domain)

        def instructions(text: str, phrases: tuple[str, bool, str] = phrases) -> str:
            return fill_instructions(text, *phrases)

        if resume is not None:
            say(f"{name}: continuing after correction {resume.corrections}")
        elif block and window is not None and "demonstration" in plan.stages:
            tell(instructions(plan.instructions["demonstration"]), heading)
            play.watch(window, scn, dom, scn.demonstrator, "Demonstration")
        practice = plan.familiarisation.instructions if plan.familiarisation else ""
        tell(instructions(practice if not block else plan.instructions["corrections"]), heading)
        study = {"plan": plan.name, "plan_sha256": plan.sha256, "participant": participant,
                 "stage": name, **block,
                 "aborted_attempts": [p.name for p in aborted_attempts(target)]}  # fmt: skip
        data = play.run_block(
            scn, upd, backend, block_options, outputs.output_dir(target),
            label=label, window=window, domain=dom, extra={"study": study}, resume=resume,
        )  # fmt: skip
        if window is not None:
            window.journal = journal
        if block and window is not None and "observation" in plan.stages:
            tell(instructions(plan.instructions["observation"]), heading)
            learned = [data["final_weights"][n] for n in scn.feature_names]
            play.watch(window, scn, dom, learned, f"{label}: what it learned")
    answers_path = folder / QUESTIONNAIRE
    if answers_path.is_file():
        say("questionnaire: already answered, skipped")
        return
    if window is not None:
        window.notice(
            "Thank you! Now the questions",
            "Please answer the questions in the terminal (the text window next to this "
            "one). The robot's part is over.",
        )
    answered = {
        e["key"]: e["answer"]
        for e in read_events(folder / EVENTS)
        if e["event"] == "answer" and "key" in e
    }

    def record(key: str, prompt: str, answer: Any, seconds: float) -> None:
        journal.write("answer", None, key=key, prompt=prompt, answer=answer, response_s=seconds)

    codes = [b["code"] for b in order["blocks"]]
    answers = ask_all(plan.questionnaire, codes, ask, say, answered=answered, record=record)
    answers.update(
        participant=participant,
        plan=plan.name,
        plan_sha256=plan.sha256,
        qlap_version=_version(),
        finished=journal.write("questionnaire_done", None)["time"],
    )
    outputs.write_json(answers_path, answers)
    from qlap_study.study import export

    export.write_answers_beside(folder)


def _version() -> str:
    from qlap_cli import __version__

    return __version__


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


def order_table(plan: StudyPlan, out_root: Path | None) -> list[dict[str, Any]]:
    """The counterbalancing cycle, one entry per order row: its blocks (method, scenario)
    and, from ``out_root``, the participants with that row, which finished and what the
    others still lack."""
    n = len(plan.conditions)
    cycle = design(n, plan.pairing)
    found: dict[int, list[dict[str, Any]]] = {}
    for saved in sorted(out_root.glob(f"*/{PARTICIPANT}")) if out_root is not None else ():
        try:
            person = json.loads(saved.read_text(encoding="utf-8"))
            number = int(person["number"])
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError):
            continue
        missing = [
            block_name(b["block"])
            for b in person.get("blocks", [])
            if not (saved.parent / block_name(b["block"]) / SESSION).is_file()
        ]
        if not (saved.parent / QUESTIONNAIRE).is_file():
            missing.append("questionnaire")
        entry = {"participant": person.get("participant", saved.parent.name), "missing": missing}
        found.setdefault(cycle.row_of(number), []).append(entry)
    rows = []
    for r, pairs in enumerate(cycle.rows):
        people = found.get(r, [])
        rows.append(
            {
                "row": r + 1,
                "blocks": [
                    {"method": plan.conditions[c], "scenario": plan.scenarios[s].stem}
                    for c, s in pairs
                ],
                "participants": [p["participant"] for p in people],
                "complete": sum(not p["missing"] for p in people),
                "incomplete": {p["participant"]: p["missing"] for p in people if p["missing"]},
            }
        )
    return rows
