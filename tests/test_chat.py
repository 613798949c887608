"""Chat backends: prompts carry the context, replies are repaired or retried, never trusted."""

import json

import numpy as np
import pytest

from qlap_cli import assemble
from qlap_cli.chat import parse_reply
from qlap_cli.errors import InterpretationError
from qlap_cli.interpreter import Interpreter
from qlap_cli.testing import ScriptedChat

C = assemble.scenario("driving/c")
DPHI = np.array([0.0, -0.8, -0.05, 2.1])
GOOD_GATE = json.dumps({"gate": [0, 0, 0, 1]})
GOOD_PREF = json.dumps({"mu": [0, 0, 0, 4.5], "confidence": [0.2, 0.2, 0.2, 0.9]})


def interpret(chat, dphi=DPHI, **kw):
    return Interpreter(chat, C.features, C.environment).interpret(
        "Steer clear of the cone.", dphi, C.initial_weights, **kw
    )


def test_prompts_follow_the_paper_and_pass_the_gate_to_lm_pref():
    chat = ScriptedChat([GOOD_GATE, GOOD_PREF])
    out = interpret(chat)
    np.testing.assert_array_equal(out.gate, [0, 0, 0, 1])
    np.testing.assert_array_equal(out.mu, [0, 0, 0, 4.5])
    att, pref = chat.history
    assert (att["temperature"], pref["temperature"]) == (0.1, 0.3)
    user = att["messages"][1]["content"]
    assert "Steer clear of the cone." in user
    assert "- cone_distance (Safe distance from traffic cones" in user
    assert "feature change after intervention: +2.100, the human INCREASED this feature" in user
    assert "lane_alignment" in user and "-0.800, the human DECREASED" in user
    pref_user = pref["messages"][1]["content"]
    assert "Features the explanation attends to: cone_distance" in pref_user
    assert "- off_road: 20.000" in pref_user
    assert out.trace["attention"]["prompt_hash"] != out.trace["preference"]["prompt_hash"]


def test_no_context_shows_no_feature_change():
    chat = ScriptedChat([GOOD_GATE, GOOD_PREF])
    interpret(chat, dphi=None)
    user = chat.history[0]["messages"][1]["content"]
    assert "+2.100" not in user
    assert "not available, the human MAY HAVE CHANGED this feature" in user


@pytest.mark.parametrize(
    ("reply", "repair"),
    [
        ('```json\n{"gate": [0, 0, 0, 1]}\n```', "code fence"),
        ("{'gate': [0, 0, 0, 1]}", "single quotes"),
        ('{"gate": [0, 0, 0, +1.0]}', "leading +"),
        ('Sure! Here it is: {"gate": [0, 0, 0, 1]} Hope that helps.', "text around the object"),
    ],
)
def test_safe_repairs(reply, repair):
    value, repairs = parse_reply(reply)
    assert value == {"gate": [0, 0, 0, 1.0]} and repair in repairs


def test_reply_keyed_by_feature_name_is_accepted():
    keyed = json.dumps(
        {"gate": {"speed_desirability": 0, "lane_alignment": 0, "off_road": 0, "cone_distance": 1}}
    )
    out = interpret(ScriptedChat([keyed, GOOD_PREF]))
    np.testing.assert_array_equal(out.gate, [0, 0, 0, 1])


def test_a_bad_reply_is_retried_with_the_error_shown():
    chat = ScriptedChat([json.dumps({"gate": [1, 0]}), GOOD_GATE, GOOD_PREF])
    out = interpret(chat)
    np.testing.assert_array_equal(out.gate, [0, 0, 0, 1])
    retry = chat.history[1]["messages"]
    assert retry[-1]["role"] == "user"
    assert "'gate' has 2 values but there are 4 features" in retry[-1]["content"]
    assert len(out.trace["attention"]["replies"]) == 2


@pytest.mark.parametrize(
    "bad",
    [
        "not json at all",
        json.dumps({"gate": [0, 0, 0, 7]}),
        json.dumps({"gate": [0, 0, 0, "yes"]}),
        '{"gate": [0, 0, 0, NaN]}',
        json.dumps({"mask": [0, 0, 0, 1]}),
    ],
)
def test_two_bad_replies_raise_a_clear_error(bad):
    with pytest.raises(InterpretationError, match=r"lm_att: .* \(after 2 replies\)"):
        interpret(ScriptedChat([bad, bad]))


def test_out_of_range_confidence_is_rejected():
    bad_pref = json.dumps({"mu": [0, 0, 0, 4.5], "confidence": [0.2, 0.2, 0.2, 1.5]})
    with pytest.raises(InterpretationError, match="confidence' for cone_distance is 1.5"):
        interpret(ScriptedChat([GOOD_GATE, bad_pref, bad_pref]))


def test_each_stage_asks_for_an_object_keyed_by_feature_name_with_the_seed():
    chat = ScriptedChat([GOOD_GATE, GOOD_PREF])
    Interpreter(chat, C.features, C.environment, seed=11).interpret(
        "Steer clear of the cone.", DPHI, C.initial_weights
    )
    att, pref = chat.history
    assert att["seed"] == pref["seed"] == 11
    assert att["reply"].name == "lm_att" and att["reply"].schema["required"] == ["gate"]
    assert pref["reply"].schema["required"] == ["mu", "confidence"]
    names = ", ".join(f'"{n}": g{i}' for i, n in enumerate(C.feature_names, 1))
    assert f'{{"gate": {{{names}}}}}' in att["messages"][0]["content"]


def test_a_failed_preference_keeps_the_attention_stage_and_its_gate():
    bad = json.dumps({"mu": [1]})
    with pytest.raises(InterpretationError, match=r"^lm_pref: ") as failure:
        interpret(ScriptedChat([GOOD_GATE, bad, bad]))
    trace = failure.value.trace
    assert trace["attention"]["gate"] == dict(
        zip(C.feature_names, [0.0, 0.0, 0.0, 1.0], strict=True)
    )
    assert trace["attention"]["replies"] == [GOOD_GATE]
    assert trace["preference"]["replies"] == [bad, bad]
