"""Study plans: which conditions (rules) a participant meets, in which scenarios, with which
stages and questionnaire. YAML in, a validated :class:`StudyPlan` out, one-line errors."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from qlap_cli import assemble, plugins
from qlap_cli.errors import QlapError, ScenarioError
from qlap_cli.fields import FieldReader

TOP_KEYS = (
    "schema_version",
    "name",
    "title",
    "description",
    "input",
    "joystick_axes",
    "speech",
    "backend",
    "grace",
    "words_wait",
    "familiarisation",
    "conditions",
    "scenarios",
    "pairing",
    "stages",
    "instructions",
    "questionnaire",
    "welcome",
    "consent",
    "resume",
    "show_weights",
)
FAMILIARISATION_KEYS = ("scenario", "method", "instructions")
STAGES = ("demonstration", "observation")
INSTRUCTION_KEYS = ("demonstration", "corrections", "observation")
QUESTIONNAIRE_KEYS = ("scale", "items", "ranking", "notes")
ITEM_KEYS = ("construct", "text", "negative")
PAIRINGS = ("rotate", "fixed")
RESUMES = ("continue", "restart")

DEFAULT_INSTRUCTIONS = {
    "demonstration": "Watch: this is how the robot should behave. Teach it to do this.",
    "corrections": "Whenever the robot does something you do not want, take over with "
    "{controls}, and {say_why}. It learns from both.",
    "observation": "Watch what the robot learned from you.",
}
FAMILIARISATION_TEXT = (
    "Practice: drive the robot yourself with {controls} to get a feel for them. Nothing here "
    "is scored. Press Esc when you are comfortable."
)
#: What instructions may say about the input, filled in from the session's actual settings.
PLACEHOLDERS = ("controls", "say_why")


def input_phrases(kind: str, speech: bool, domain: str) -> dict[str, str]:
    """``{controls}`` and ``{say_why}`` for an input: what the participant will really use."""
    controls = {
        "keyboard": "the arrow keys (Left and Right steer, Up speeds up, Down slows down)"
        if domain == "driving"
        else "the arrow keys (they move the arm; R and F lift and lower it)",
        "joystick": "the wheel and pedals" if domain == "driving" else "the joystick",
        "spacemouse": "the SpaceMouse (push it the way the arm should move)",
        "script": "the controls",
    }[kind]
    if speech:
        button = " (or the wheel's first button)" if kind == "joystick" else ""
        say_why = f"hold Space{button} while you say out loud why"
    else:
        say_why = "press Enter, type why, and press Enter again"
    return {"controls": controls, "say_why": say_why}


def fill_instructions(text: str, kind: str, speech: bool, domain: str) -> str:
    """``text`` with its placeholders filled in (see :data:`PLACEHOLDERS`)."""
    return text.format_map(input_phrases(kind, speech, domain))


def _check_placeholders(text: str, where: str, error: Any) -> str:
    import string

    try:
        fields = [(name, spec, conv) for _, name, spec, conv in string.Formatter().parse(text)]
    except ValueError as err:
        raise error(where, f"{err}; write {{{{ and }}}} for literal braces") from None
    for name, spec, conv in fields:
        if name is not None and (name not in PLACEHOLDERS or spec or conv):
            raise error(where, f"unknown placeholder {{{name}}}; use {{controls}} or {{say_why}}")
    return text


@dataclass(frozen=True)
class Familiarisation:
    scenario: Path
    method: str
    instructions: str


@dataclass(frozen=True)
class Item:
    construct: str
    text: str
    negative: bool = False


@dataclass(frozen=True)
class Questionnaire:
    scale: int = 7
    items: tuple[Item, ...] = ()
    ranking: bool = True
    notes: bool = True


@dataclass(frozen=True)
class StudyPlan:
    path: Path
    name: str
    title: str
    description: str
    input: str | None
    joystick_axes: str | None
    speech: bool
    backend: str | None
    grace: float
    words_wait: float
    familiarisation: Familiarisation | None
    conditions: tuple[str, ...]
    scenarios: tuple[Path, ...]
    pairing: str
    stages: tuple[str, ...]
    instructions: dict[str, str]
    questionnaire: Questionnaire
    welcome: str = ""
    consent: str = ""
    resume: str = "continue"  # an interrupted block: continue from its last correction
    show_weights: bool = True  # θ and what the robot understood, in the window
    sha256: str = ""  # of the plan file's bytes, in every data file

    @property
    def short_hash(self) -> str:
        return self.sha256[:12]


def resolve_plan_path(spec: str | Path) -> Path:
    """A plan path as given, or a shipped one by name (``driving_nonexpert``)."""
    from importlib.resources import files

    path = Path(spec)
    if path.exists():
        return path
    shipped = files("qlap_studies") / f"{str(spec).removesuffix('.yaml')}.yaml"
    return Path(str(shipped)) if shipped.is_file() else path


def load_plan(spec: str | Path) -> StudyPlan:
    path = resolve_plan_path(spec)

    def error(where: str | None, message: str) -> ScenarioError:
        return ScenarioError(path, where, message)

    if not path.is_file():
        raise QlapError(f"{path}: no such study plan; pass the path of a plan .yaml")
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise error(None, f"not valid YAML ({getattr(err, 'problem', err)})") from None
    r = FieldReader(error)
    top = r.mapping(raw, None, TOP_KEYS)
    if top.get("schema_version", 1) != 1:
        raise error("schema_version", "this qlap reads study plans of version 1")
    rules = plugins.updaters()
    conditions = [r.string(c, f"conditions[{i}]") for i, c in enumerate(
        r.sequence(r.required(top, "conditions"), "conditions"))]  # fmt: skip
    if len(conditions) < 2 or len(set(conditions)) != len(conditions):
        raise error("conditions", "list two or more different learning rules")
    for i, name in enumerate(conditions):
        if name not in rules:
            raise error(f"conditions[{i}]", f"unknown rule '{name}'; see `qlap plugins`")
    scenarios = [
        _scenario(path, r.string(s, f"scenarios[{i}]"), f"scenarios[{i}]", error)
        for i, s in enumerate(r.sequence(r.required(top, "scenarios"), "scenarios"))
    ]
    if len(scenarios) != len(conditions):
        raise error("scenarios", f"give one scenario per condition ({len(conditions)})")
    fam = None
    if top.get("familiarisation") is not None:
        f = r.mapping(top["familiarisation"], "familiarisation", FAMILIARISATION_KEYS)
        method = r.string(f.get("method", "phri"), "familiarisation.method")
        if method not in rules:
            raise error("familiarisation.method", f"unknown rule '{method}'; see `qlap plugins`")
        fam = Familiarisation(
            _scenario(path, r.string(r.required(f, "scenario", "familiarisation"),
                      "familiarisation.scenario"), "familiarisation.scenario", error),
            method,
            _check_placeholders(r.string(f.get("instructions", FAMILIARISATION_TEXT),
                     "familiarisation.instructions"), "familiarisation.instructions", error),
        )  # fmt: skip
    stages = r.mapping(top.get("stages", {}), "stages", STAGES)
    given = r.mapping(top.get("instructions", {}), "instructions", INSTRUCTION_KEYS)
    instructions = {
        k: _check_placeholders(r.string(given.get(k, v), f"instructions.{k}"),
                               f"instructions.{k}", error)
        for k, v in DEFAULT_INSTRUCTIONS.items()
    }  # fmt: skip
    return StudyPlan(
        path=path,
        name=r.string(r.required(top, "name"), "name"),
        title=r.string(top.get("title", top.get("name")), "title"),
        description=r.string(top.get("description", ""), "description"),
        input=None if top.get("input") is None else r.string(top["input"], "input"),
        joystick_axes=None
        if top.get("joystick_axes") is None
        else r.string(top["joystick_axes"], "joystick_axes"),
        speech=r.boolean(top.get("speech", False), "speech"),
        backend=None if top.get("backend") is None else r.string(top["backend"], "backend"),
        grace=r.number(top.get("grace", 0.5), "grace", minimum=0.0),
        words_wait=r.number(top.get("words_wait", 3.0), "words_wait", minimum=0.0),
        familiarisation=fam,
        conditions=tuple(conditions),
        scenarios=tuple(scenarios),
        pairing=r.choice(top.get("pairing", "rotate"), "pairing", PAIRINGS),
        stages=tuple(s for s in STAGES if r.boolean(stages.get(s, True), f"stages.{s}")),
        instructions=instructions,
        questionnaire=_questionnaire(r, top.get("questionnaire", {})),
        welcome=r.string(top.get("welcome", ""), "welcome"),
        consent=r.string(top.get("consent", ""), "consent"),
        resume=r.choice(top.get("resume", "continue"), "resume", RESUMES),
        show_weights=r.boolean(top.get("show_weights", True), "show_weights"),
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
    )


def _scenario(plan: Path, spec: str, where: str, error: Any) -> Path:
    """A scenario next to the plan, or a built-in one; loaded now so mistakes show early."""
    beside = plan.parent / spec
    path = beside if beside.is_file() else assemble.resolve_scenario_path(spec)
    if not path.is_file():
        raise error(where, f"no scenario '{spec}' (a path beside the plan or a built-in name)")
    assemble.scenario(path)
    return path.resolve()


def _questionnaire(r: FieldReader, raw: Any) -> Questionnaire:
    q = r.mapping(raw, "questionnaire", QUESTIONNAIRE_KEYS)
    items = []
    for i, entry in enumerate(r.sequence(q.get("items", []), "questionnaire.items")):
        where = f"questionnaire.items[{i}]"
        e = r.mapping(entry, where, ITEM_KEYS)
        items.append(
            Item(
                r.string(r.required(e, "construct", where), f"{where}.construct"),
                r.string(r.required(e, "text", where), f"{where}.text"),
                r.boolean(e.get("negative", False), f"{where}.negative"),
            )
        )
    scale = r.integer(q.get("scale", 7), "questionnaire.scale", minimum=2)
    return Questionnaire(
        scale=scale,
        items=tuple(items),
        ranking=r.boolean(q.get("ranking", True), "questionnaire.ranking"),
        notes=r.boolean(q.get("notes", True), "questionnaire.notes"),
    )
