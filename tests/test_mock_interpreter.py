"""The mock language backend reads the words and grounds vague ones in ΔΦ, as the paper's LM does.

Each behaviour is checked where it matters: the sign of the QuickLAP update it produces.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qlap_cli.interpretation import InterpretationRequest, validate_vector
from qlap_cli.scenario import FeatureSpec, load_scenario
from qlap_mock.backend import MockBackend
from qlap_mock.interpreter import Reading, build_lexicon, clear_caches, interpret

SPEED = FeatureSpec(
    "speed_desirability",
    "How close the car's speed is to the desired speed limit.",
    (
        "speed",
        "speeding",
        "fast",
        "faster",
        "slow",
        "slower",
        "slow down",
        "speed up",
        "hurry",
        "speed limit",
    ),
)
LANE = FeatureSpec(
    "lane_alignment",
    "How well the car stays centered in its lane.",
    ("lane", "lanes", "centered", "center", "centre", "middle", "swerve", "weave"),
)
OFF_ROAD = FeatureSpec(
    "off_road",
    "Penalty for driving off the road.",
    ("road", "off-road", "edge", "shoulder", "curb"),
)
CONE = FeatureSpec(
    "cone_distance",
    "Safe distance from traffic cones.",
    ("cone", "cones", "traffic cone", "construction", "construction zone", "road works"),
    hazard=True,
)
CAR = FeatureSpec(
    "car_distance",
    "Safe distance from other vehicles.",
    ("car", "cars", "vehicle", "traffic"),
    True,
)
PUDDLE = FeatureSpec(
    "puddle_distance", "Safe distance from puddles.", ("puddle", "puddles", "water", "wet"), True
)
C = (SPEED, LANE, OFF_ROAD, CONE)
CPC = (SPEED, LANE, OFF_ROAD, CONE, CAR, PUDDLE)
# Robot arm (paper Table: robosuite features), with no words: only names and descriptions.
ARM = (
    FeatureSpec("green_clearance", "Clearance from the green block; higher = farther.", (), True),
    FeatureSpec("velocity", "End-effector speed; higher = faster."),
    FeatureSpec("collision_safety", "Collision avoidance; higher = more cautious."),
    FeatureSpec("joint_safety", "Joint limit margin; higher = safer."),
    FeatureSpec(
        "block_to_target_zone", "Proximity of the block to target Zone B; higher = closer."
    ),
    FeatureSpec("zone_c_clearance", "Clearance from obstacle Zone C; higher = farther.", (), True),
    FeatureSpec("height_maintain", "Adherence to a nominal transport height; higher = closer."),
)

# Paper Appendix utterances, ordered from most ambiguous to most specific.
PAPER_UTTERANCES = (
    "Be careful.",
    "Watch out for that thing.",
    "Stay away from that thing.",
    "Avoid the obstacle.",
    "Stay away from construction zones.",
    "Steer clear of the cone.",
)
ARM_UTTERANCES = (
    "Avoid the obstacle.",
    "Steer clear of there.",
    "Move away!!",
    "AHH!",
    "Go left",
    "Get away",
)
DPHI_C = (0.0, -0.8, -0.05, 2.1)
# ΔΦ of the authors' CPC-3 run (driving_spec §14.1): update 1, and a late one (only speed moved).
DPHI_CPC3 = (-0.0135, -2.1488, -0.0230, 2.5771, 0.0, -0.5211)
DPHI_CPC3_LATE = (0.2402, 0.0001, 0.0, 0.0, 0.0, 0.0)


def quicklap_delta(reading: Reading, dphi, alpha=1.0, k=1.2, cap=5.0):
    """Paper Appendix A: Δθ = (σ²ΔΦ + μc)/(Λσ² + 1), with μ capped at cap·|ΔΦ|."""
    r, m, mu = (np.asarray(v, dtype=float) for v in (reading.gate, reading.confidence, reading.mu))
    dphi = np.asarray(dphi, dtype=float)
    lam = 1.0 / (alpha * (r + 1e-6))
    var = k**2 * ((1.0 - m) / (1e-3 + m)) ** 2
    mu_c = np.sign(mu) * np.minimum(np.abs(mu), cap * np.abs(dphi))
    return (var * dphi + mu_c) / (lam * var + 1.0)


def attended(reading: Reading, features) -> set[str]:
    return {f.name for f, g in zip(features, reading.gate, strict=True) if g > 0.5}


def value(reading: Reading, features, name: str, field: str) -> float:
    return getattr(reading, field)[[f.name for f in features].index(name)]


# --- the paper's six utterances in scenario C ----------------------------------------------------


@pytest.mark.parametrize("utterance", PAPER_UTTERANCES)
def test_paper_utterance_attends_the_cone_not_the_lane(utterance):
    reading = interpret(utterance, C, DPHI_C)
    assert attended(reading, C) == {"cone_distance"}
    assert value(reading, C, "cone_distance", "mu") > 0
    delta = quicklap_delta(reading, DPHI_C)
    assert delta[3] > 0.5
    assert np.all(np.abs(delta[:3]) < 1e-3)


def test_paper_utterances_confidence_follows_specificity():
    readings = [interpret(u, C, DPHI_C) for u in PAPER_UTTERANCES]
    confidence = [value(r, C, "cone_distance", "confidence") for r in readings]
    mu = [value(r, C, "cone_distance", "mu") for r in readings]
    assert confidence == sorted(set(confidence)), confidence  # strictly increasing
    assert mu == sorted(mu)
    assert mu[-1] == pytest.approx(6.0)
    assert confidence[-1] == pytest.approx(0.9)
    assert confidence[0] < 0.45


def test_paper_utterance_values_are_pinned():
    # The numbers quoted in docs and reports: change them knowingly.
    expected = [(0.396, 1.8), (0.576, 3.3), (0.648, 3.9), (0.72, 4.5), (0.864, 5.7), (0.9, 6.0)]
    for utterance, (conf, mu) in zip(PAPER_UTTERANCES, expected, strict=True):
        reading = interpret(utterance, C, DPHI_C)
        assert value(reading, C, "cone_distance", "confidence") == pytest.approx(conf)
        assert value(reading, C, "cone_distance", "mu") == pytest.approx(mu)
        assert value(reading, C, "lane_alignment", "confidence") == pytest.approx(0.2)
        assert value(reading, C, "lane_alignment", "mu") == 0.0


def test_explicit_mention_is_more_confident_than_vague():
    explicit = interpret("Watch out for the cone.", CPC, DPHI_CPC3)
    vague = interpret("Watch out for that thing.", CPC, DPHI_CPC3)
    assert attended(explicit, CPC) == attended(vague, CPC) == {"cone_distance"}
    assert value(explicit, CPC, "cone_distance", "confidence") > value(
        vague, CPC, "cone_distance", "confidence"
    )


# --- grounding vague and unknown words in ΔΦ -----------------------------------------------------


@pytest.mark.parametrize(
    "utterance", ["Be careful.", "Steer clear of the coin.", "AHH!", "Stay away!"]
)
def test_vague_words_ground_in_the_hazard_moved_away_from_most(utterance):
    dphi = (0.0, -0.3, 0.0, 0.4, 0.0, 1.7)  # the human moved away from the puddle, mostly
    reading = interpret(utterance, CPC, dphi)
    assert attended(reading, CPC) == {"puddle_distance"}
    assert value(reading, CPC, "puddle_distance", "mu") > 0
    assert "puddle_distance" in reading.summary


def test_unknown_noun_is_less_confident_than_the_named_hazard():
    coin = interpret("Steer clear of the coin.", CPC, DPHI_CPC3)
    cone = interpret("Steer clear of the cone.", CPC, DPHI_CPC3)
    assert attended(coin, CPC) == attended(cone, CPC) == {"cone_distance"}
    assert value(coin, CPC, "cone_distance", "confidence") < value(
        cone, CPC, "cone_distance", "confidence"
    )


def test_two_hazards_moved_away_from_are_both_attended_less_surely():
    # Paper §IV: "Stay away!" with both a puddle and a cone in the correction.
    dphi = (0.0, 0.0, 0.0, 2.0, 0.0, 1.6)
    both = interpret("Stay away!", CPC, dphi)
    one = interpret("Stay away!", CPC, (0.0, 0.0, 0.0, 2.0, 0.0, 0.0))
    assert attended(both, CPC) == {"cone_distance", "puddle_distance"}
    assert value(both, CPC, "cone_distance", "confidence") < value(
        one, CPC, "cone_distance", "confidence"
    )


def test_no_hazard_increased_is_conservative():
    vague = interpret("Be careful.", CPC, DPHI_CPC3_LATE)
    assert not attended(vague, CPC) & {"cone_distance", "car_distance", "puddle_distance"}
    assert max(vague.confidence) <= 0.3
    assert max(abs(m) for m in vague.mu) <= 1.0
    named = interpret("Steer clear of the cone.", CPC, DPHI_CPC3_LATE)
    assert attended(named, CPC) == {"cone_distance"}
    # The cap (5|ΔΦ| = 0) means the explicit words cannot move a weight the correction left alone.
    assert quicklap_delta(named, DPHI_CPC3_LATE)[3] == pytest.approx(0.0, abs=1e-9)


def test_nothing_changed_means_nothing_grounded():
    reading = interpret("Be careful.", CPC, (0.0,) * 6)
    assert not attended(reading, CPC)


# --- direction words -----------------------------------------------------------------------------


@pytest.mark.parametrize("puddle_dphi", [-3.1806, -0.5211, -0.01, 0.0, 0.01, 0.5, 2.0, 3.0])
@pytest.mark.parametrize(
    "utterance",
    [
        "I don't mind the puddles",
        "I dont care about puddles.",
        "Puddles are fine.",
        "I'm not worried about the water",
        "You can get closer to the puddle",
        "Puddles. Don't worry about them.",
    ],
)
def test_indifference_never_raises_the_weight(utterance, puddle_dphi):
    dphi = (0.0, -0.5, 0.0, 1.2, 0.0, puddle_dphi)
    reading = interpret(utterance, CPC, dphi)
    assert "puddle_distance" in attended(reading, CPC)
    assert value(reading, CPC, "puddle_distance", "mu") < 0
    assert quicklap_delta(reading, dphi)[5] <= 0.0


def test_mixed_utterance_splits_into_clauses():
    reading = interpret("Avoid the cone but I don't mind the puddles.", CPC, DPHI_CPC3)
    assert attended(reading, CPC) == {"cone_distance", "puddle_distance"}
    delta = quicklap_delta(reading, DPHI_CPC3)
    assert delta[3] > 0 > delta[5]


def test_stay_in_your_lane():
    reading = interpret("Stay in your lane", C, DPHI_C)
    assert attended(reading, C) == {"lane_alignment"}
    assert value(reading, C, "lane_alignment", "mu") > 0


@pytest.mark.parametrize(
    "utterance",
    [
        "Don't hit the cone!",
        "Don't get so close to the cones",
        "Careful! The cone.",
        "Don't go near the traffic cone",
        "Give the construction zone more room",
    ],
)
def test_negated_approach_and_complaints_mean_keep_away(utterance):
    reading = interpret(utterance, CPC, DPHI_CPC3)
    assert attended(reading, CPC) == {"cone_distance"}
    assert value(reading, CPC, "cone_distance", "mu") > 0


def test_change_words_take_their_direction_from_the_correction():
    braked = (-3.148, 0.0, 0.0, 2.1, 0.0, 0.0)  # CPC-4 update 2: the human braked hard
    reading = interpret("Slow down", CPC, braked)
    assert attended(reading, CPC) == {"speed_desirability"}
    assert value(reading, CPC, "speed_desirability", "mu") < 0
    guessed = interpret("Slow down", CPC, None)
    assert value(guessed, CPC, "speed_desirability", "mu") > 0
    assert value(guessed, CPC, "speed_desirability", "confidence") < value(
        reading, CPC, "speed_desirability", "confidence"
    )


def test_words_and_correction_disagreeing_lowers_confidence():
    agree = interpret("Stay in your lane", C, (0.0, 0.8, 0.0, 0.0))
    disagree = interpret("Stay in your lane", C, (0.0, -0.8, 0.0, 0.0))
    assert value(disagree, C, "lane_alignment", "confidence") < value(
        agree, C, "lane_alignment", "confidence"
    )
    assert "other way" in disagree.summary


def test_two_requests_in_one_clause():
    reading = interpret("Slow down and stay on the road", CPC, (0.3, 0.0, 0.2, 0.0, 0.0, 0.0))
    assert attended(reading, CPC) == {"speed_desirability", "off_road"}
    assert value(reading, CPC, "speed_desirability", "mu") > 0
    assert value(reading, CPC, "off_road", "mu") > 0


# --- No-Context (dphi withheld) ------------------------------------------------------------------


@pytest.mark.parametrize("utterance", PAPER_UTTERANCES[:4])
def test_no_context_spreads_vague_words_thinly_over_every_hazard(utterance):
    blind = interpret(utterance, CPC, None)
    seeing = interpret(utterance, CPC, DPHI_CPC3)
    assert attended(blind, CPC) == {"cone_distance", "car_distance", "puddle_distance"}
    assert max(blind.confidence) <= 0.4
    assert max(blind.confidence) < value(seeing, CPC, "cone_distance", "confidence")
    assert max(blind.mu) < value(seeing, CPC, "cone_distance", "mu")


def test_no_context_explicit_mentions_still_work():
    blind = interpret("Steer clear of the cone.", CPC, None)
    seeing = interpret("Steer clear of the cone.", CPC, DPHI_CPC3)
    assert attended(blind, CPC) == {"cone_distance"}
    assert blind == seeing


def test_no_context_motion_words_mean_nothing():
    assert not attended(interpret("Go left", ARM, None), ARM)


def test_non_finite_dphi_counts_as_no_context():
    assert interpret("Be careful.", CPC, (float("nan"),) * 6) == interpret("Be careful.", CPC, None)


# --- another domain, from its metadata alone -----------------------------------------------------


@pytest.mark.parametrize("utterance", ARM_UTTERANCES)
def test_robot_arm_utterances_ground_in_the_clearance_that_grew(utterance):
    dphi = (0.8, -0.05, 0.0, 0.01, -0.2, -0.1, 0.05)
    reading = interpret(utterance, ARM, dphi)
    assert attended(reading, ARM) == {"green_clearance"}
    assert quicklap_delta(reading, dphi)[0] > 0
    other = interpret(utterance, ARM, (-0.1, 0.0, 0.0, 0.0, 0.0, 0.6, 0.0))
    assert attended(other, ARM) == {"zone_c_clearance"}


def test_robot_arm_names_and_descriptions_are_words():
    reading = interpret("Avoid the green block and keep the height.", ARM, None)
    assert attended(reading, ARM) == {"green_clearance", "height_maintain"}
    assert interpret("Move faster", ARM, None).gate[1] == 1.0  # only velocity says "faster"


def test_no_domain_names_are_built_in():
    # Opaque names: everything comes from words and the hazard flag.
    features = (FeatureSpec("f0", "", ("lane",)), FeatureSpec("f1", "", ("cone",), True))
    assert attended(interpret("Steer clear of the cone.", features, None), features) == {"f1"}
    assert attended(interpret("Be careful.", features, (0.0, 1.0)), features) == {"f1"}
    assert attended(interpret("Stay in your lane", features, (0.0, 1.0)), features) == {"f0"}


def test_lexicon_prefers_longest_phrase_and_drops_shared_name_tokens():
    reading = interpret("Watch out for the traffic cone", CPC, DPHI_CPC3)
    assert attended(reading, CPC) == {"cone_distance"}  # not car_distance via "traffic"
    stems = build_lexicon(ARM).table
    assert "zone" not in stems  # two names share it, so it names neither
    assert "block" in stems and "green" in stems


# --- robustness ----------------------------------------------------------------------------------


@pytest.mark.parametrize("utterance", ["", "   ", "asdf", "!!!", "qwerty uiop", "The coin."])
@pytest.mark.parametrize("dphi", [None, DPHI_CPC3])
def test_garbage_gives_a_low_confidence_small_answer(utterance, dphi):
    reading = interpret(utterance, CPC, dphi)
    assert not attended(reading, CPC)
    assert max(reading.confidence) <= 0.2
    assert max(abs(m) for m in reading.mu) <= 0.5
    assert "nothing" in reading.summary


UTTERANCES = (
    *PAPER_UTTERANCES,
    *ARM_UTTERANCES,
    "Puddles!",
    "Don't avoid the water, it's fine",
    "no no no NO",
    "careful careful careful around the cars and cones and puddles",
    "ñandú 🚗 don’t",
    "Stop. Stop! STOP!!!",
    "keep keep keep",
    "I think that maybe you could perhaps slow down a bit near the road works, ok?",
)


@pytest.mark.parametrize("utterance", UTTERANCES)
def test_every_answer_is_valid(utterance, rng):
    names = [f.name for f in CPC]
    for dphi in (None, tuple(rng.normal(size=6) * 3), (0.0,) * 6):
        reading = interpret(utterance, CPC, dphi)
        validate_vector(list(reading.gate), names, "gate", low=0, high=1)
        validate_vector(list(reading.confidence), names, "confidence", low=0, high=1)
        mu = validate_vector(list(reading.mu), names, "mu", low=-6, high=6)
        assert np.all(np.isfinite(quicklap_delta(reading, dphi or (0.0,) * 6)))
        assert all(m == 0.0 for m, g in zip(mu, reading.gate, strict=True) if not g)


WORDS = (
    "avoid",
    "the",
    "cone",
    "don't",
    "mind",
    "puddles",
    "stay",
    "in",
    "lane",
    "that",
    "thing",
    "slow",
    "down",
    "careful",
    "!",
    ",",
    "but",
    "closer",
    "not",
    "it",
    "AHH",
)


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(st.text(max_size=40), st.lists(st.sampled_from(WORDS), max_size=12).map(" ".join)),
    st.one_of(st.none(), st.lists(st.floats(-50, 50), min_size=6, max_size=6).map(tuple)),
)
def test_any_text_and_correction_give_a_valid_answer(utterance, dphi):
    reading = interpret(utterance, CPC, dphi)
    for vector in (reading.gate, reading.confidence):
        assert all(0.0 <= x <= 1.0 for x in vector)
    assert all(abs(m) <= 6.0 for m in reading.mu)
    assert reading.summary


def test_wrong_dphi_length_is_a_clear_error():
    with pytest.raises(ValueError, match="dphi has 2 values but there are 6 features"):
        interpret("Be careful.", CPC, (1.0, 2.0))


def test_deterministic():
    first = interpret("Avoid the obstacle.", CPC, DPHI_CPC3)
    clear_caches()
    assert interpret("Avoid the obstacle.", CPC, DPHI_CPC3) == first


# --- the backend ---------------------------------------------------------------------------------


def request(utterance, features=CPC, dphi=DPHI_CPC3, gate=None) -> InterpretationRequest:
    return InterpretationRequest(
        utterance=utterance,
        features=features,
        dphi=None if dphi is None else np.array(dphi),
        weights=np.ones(len(features)),
        gate=gate,
    )


def test_backend_stages_and_reasons():
    backend = MockBackend(model=None, api_base=None, temperature=0.3)
    req = request("Be careful.")
    att = backend.attend(req)
    assert att.values["gate"] == [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    assert att.trace["attended"] == ["cone_distance"]
    assert att.trace["reason"].startswith("vague 'be careful' grounded in largest positive ΔΦ")
    pref = backend.prefer(replace(req, gate=np.array(att.values["gate"])))
    assert len(pref.values["confidence"]) == len(pref.values["mu"]) == 6
    assert pref.values["mu"][3] > 0
    assert set(pref.trace["features"]) == {"cone_distance"}
    explicit = backend.attend(request("Steer clear of the cone."))
    assert "explicit mention of 'cone'" in explicit.trace["reason"]
    assert backend.describe() == {"backend": "mock"}
    assert MockBackend.name == "mock"


def test_backend_prefer_respects_a_foreign_gate():
    pref = MockBackend().prefer(request("Steer clear of the cone.", gate=np.zeros(6)))
    assert pref.values["mu"] == [0.0] * 6
    assert pref.trace["features"] == {"cone_distance": "left out by the gate"}


def test_backend_no_context_request():
    att = MockBackend().attend(request("Be careful.", dphi=None))
    assert att.values["gate"] == [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]


SCENARIOS = sorted((Path(__file__).parents[1] / "scenarios" / "driving").glob("*.yaml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenario_words_work(path):
    """The lead's scenario metadata: every paper utterance grounds on the cone, not the lane."""
    scn = load_scenario(path)
    dphi = np.zeros(len(scn.features))
    dphi[scn.feature_names.index("cone_distance")] = 2.1
    dphi[scn.feature_names.index("lane_alignment")] = -0.8
    for utterance in scn.utterances:
        reading = interpret(utterance, scn.features, tuple(dphi))
        assert attended(reading, scn.features) == {"cone_distance"}, utterance
