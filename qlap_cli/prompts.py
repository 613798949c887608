"""Prompt templates (``prompts/*.yaml``) rendered into chat messages for LM_att and LM_pref."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from importlib.resources import files
from string import Template
from typing import Any

import numpy as np
import yaml

from qlap_cli.errors import QlapError
from qlap_cli.interpretation import InterpretationRequest

ATTENTION_PROMPT = "lm_att"
PREFERENCE_PROMPT = "lm_pref"


@cache
def load_template(name: str) -> dict[str, Any]:
    """The parsed ``prompts/<name>.yaml`` shipped with qlap."""
    resource = files("qlap_prompts") / f"{name}.yaml"
    if not resource.is_file():
        raise QlapError(f"prompt template '{name}' is missing from the qlap_prompts package")
    return yaml.safe_load(resource.read_text(encoding="utf-8"))


def _fill(template: str, values: dict[str, str], where: str) -> str:
    try:
        return Template(template).substitute(values)
    except (KeyError, ValueError) as err:
        raise QlapError(f"prompt template {where} has an unknown placeholder: {err}") from None


def _direction(change: float | None) -> str:
    if change is None:
        return "MAY HAVE CHANGED"
    if change > 0:
        return "INCREASED"
    if change < 0:
        return "DECREASED"
    return "DID NOT CHANGE"


def feature_block(template: dict[str, Any], request: InterpretationRequest, where: str) -> str:
    lines = []
    for i, spec in enumerate(request.features):
        change = None if request.dphi is None else float(np.round(request.dphi[i], 3))
        lines.append(
            _fill(
                template["feature_line"],
                {
                    "name": spec.name,
                    "description": spec.description,
                    "change": "not available" if change is None else f"{change:+.3f}",
                    "direction": _direction(change),
                },
                where,
            )
        )
    return "\n".join(lines)


def reply_keys(name: str) -> tuple[str, ...]:
    """The keys template ``name`` asks the model for (``gate``; ``mu``, ``confidence``)."""
    reply = load_template(name).get("reply")
    if not isinstance(reply, dict) or not reply:
        raise QlapError(f"prompt template prompts/{name}.yaml has no 'reply' mapping")
    return tuple(reply)


def reply_format(name: str, names: tuple[str, ...]) -> str:
    """The reply template ``name`` asks for, one entry per feature name, each value a symbol:
    ``{"gate": {"speed_desirability": g1, ...}}``."""
    reply = load_template(name)["reply"]
    parts = []
    for key in reply_keys(name):
        symbol = reply[key]["symbol"]
        entries = ", ".join(f'"{n}": {symbol}{i}' for i, n in enumerate(names, 1))
        parts.append(f'"{key}": {{{entries}}}')
    return "{" + ", ".join(parts) + "}"


def reply_schema(name: str, names: tuple[str, ...]) -> dict[str, Any]:
    """A JSON schema of that reply: exactly these keys, each exactly these feature names with a
    number, one of the key's ``values`` where the template lists them (ranges are checked on
    the reply, as servers' schema support does not enforce them)."""
    reply = load_template(name)["reply"]
    properties = {}
    for key in reply_keys(name):
        number: dict[str, Any] = {"type": "number"}
        if reply[key].get("values"):
            number["enum"] = [float(v) for v in reply[key]["values"]]
        properties[key] = {
            "type": "object",
            "properties": dict.fromkeys(names, number),
            "required": list(names),
            "additionalProperties": False,
        }
    return {
        "type": "object",
        "properties": properties,
        "required": list(properties),
        "additionalProperties": False,
    }


def render(name: str, request: InterpretationRequest) -> list[dict[str, str]]:
    """Chat messages (system, user) for template ``name`` and ``request``."""
    template = load_template(name)
    where = f"prompts/{name}.yaml"
    values = {
        "environment": request.environment or "(not described)",
        "utterance": request.utterance,
        "features": feature_block(template, request, where),
        "reply_format": reply_format(name, request.feature_names),
    }
    if "weight_line" in template:
        shown = (
            ["not available"] * len(request.features)
            if request.weights is None
            else [f"{w:.3f}" for w in request.weights]
        )
        values["weights"] = "\n".join(
            _fill(template["weight_line"], {"name": s.name, "weight": w}, where)
            for s, w in zip(request.features, shown, strict=True)
        )
    if request.gate is not None:
        attended = [s.name for s, g in zip(request.features, request.gate, strict=True) if g >= 0.5]
        values["attended"] = ", ".join(attended) or "none"
    else:
        values["attended"] = "not determined"
    return [
        {"role": "system", "content": _fill(template["system"], values, where)},
        {"role": "user", "content": _fill(template["user"], values, where)},
    ]


def temperature(name: str) -> float:
    return float(load_template(name)["temperature"])


def messages_hash(messages: list[dict[str, str]]) -> str:
    """A short, stable id of rendered messages, recorded in results for reproducibility."""
    blob = json.dumps(messages, sort_keys=True, ensure_ascii=False).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()[:16]
