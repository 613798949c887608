"""Simulated people who are not ideal: each model's defining property, silence in every rule,
reproducibility from the seed, the `human:` block and `--human`, and third-party models."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli import assemble, hookimpl, humans, plugins, runner
from qlap_cli.cli import app
from qlap_cli.episode import SimulatedExpert
from qlap_cli.errors import QlapError
from qlap_cli.humans import HumanModel
from qlap_cli.interpretation import silence
from qlap_cli.interpreter import Interpreter
from qlap_cli.scenario import HumanSpec
from qlap_cli.updaters import Param, UpdateInputs
from qlap_humans import models, phrases
from qlap_mock.interpreter import interpret

ROOT = Path(__file__).resolve().parents[1]
cli = CliRunner()
WORD_MODELS = ("misleading", "contradicting", "indirect", "silent")
BUILTIN_SCENARIOS = assemble.registered_scenarios()


@pytest.fixture(scope="module")
def short_cpc4(tmp_path_factory):
    """CPC-4 cut to its first two corrections (100 steps), so an episode takes ~0.1 s."""
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "cpc4.yaml").read_text())
    raw["episode"] = {"steps": 100, "windows": [[45, 55], [85, 95]]}
    path = tmp_path_factory.mktemp("scn") / "short.yaml"
    path.write_text(yaml.safe_dump(raw))
    scn = assemble.scenario(path)
    return scn, assemble.domain(scn)


def episode(scn_dom, human, method="quicklap", seed=None, **params):
    scn, dom = scn_dom
    upd = assemble.updater(method)
    lm = assemble.backend(scn) if upd.uses_language else None
    return runner.run(scn, dom, upd, lm, seed=seed, human=HumanSpec(human, params)).as_dict()


def test_builtin_models_are_registered_and_listed():
    assert plugins.humans().names() == [
        "expert",
        "noisy",
        "late",
        "brief",
        "inconsistent",
        *WORD_MODELS,
    ]
    listed = {p["name"]: p for p in json.loads(cli.invoke(app, ["plugins", "--json"]).output)}
    assert listed["qlap_humans"]["humans"] == plugins.humans().names()
    assert listed["qlap_humans"]["builtin"] is True


@pytest.mark.driving
def test_expert_is_the_default_and_changes_nothing(short_cpc4):
    scn, dom = short_cpc4
    upd = assemble.updater("quicklap")
    lm = assemble.backend(scn)
    person = SimulatedExpert(
        dom, scn.demonstrator, scn.episode.windows, scn.episode.steps, scn.utterance
    )
    by_hand = runner.run(scn, dom, upd, lm, person=person).as_dict()
    default = runner.run(scn, dom, upd, lm).as_dict()
    assert default["human"] == {"name": "expert"}
    assert default["weights_per_update"] == by_hand["weights_per_update"]
    assert default["dphi_per_update"] == by_hand["dphi_per_update"]


@pytest.mark.driving
@pytest.mark.parametrize("human", WORD_MODELS)
def test_word_models_correct_exactly_like_the_expert(short_cpc4, human):
    # Same hands: pHRI, which reads no words, learns exactly the same ...
    phri = episode(short_cpc4, human, "phri")
    expert = episode(short_cpc4, "expert", "phri")
    assert phri["dphi_per_update"] == expert["dphi_per_update"]
    assert phri["final_weights"] == expert["final_weights"]
    # ... and under a language rule the first correction (same world so far) is the same.
    quick = episode(short_cpc4, human)
    assert quick["dphi_per_update"][0] == expert["dphi_per_update"][0]
    assert quick["utterance"] is None
    assert quick["fallbacks"] == []


@pytest.mark.driving
def test_noisy_changes_dphi_but_not_the_intent(short_cpc4):
    scn, dom = short_cpc4
    expert = episode(short_cpc4, "expert", "phri")
    noisy = episode(short_cpc4, "noisy", "phri")
    cone = scn.feature_names.index("cone_distance")
    assert noisy["dphi_per_update"] != expert["dphi_per_update"]
    # Side effects on features the person did not mean to change ...
    lane = scn.feature_names.index("lane_alignment")
    assert noisy["dphi_per_update"][0][lane] != pytest.approx(expert["dphi_per_update"][0][lane])
    # ... while the corrections still move the car away from the cones, as the expert's do.
    assert all(d[cone] > 0 for d in expert["dphi_per_update"])
    assert all(d[cone] > 0 for d in noisy["dphi_per_update"])
    # The same words, and with no noise exactly the expert.
    assert [c["words"] for c in episode(short_cpc4, "noisy")["corrections"]] == [scn.utterance] * 2
    assert (
        episode(short_cpc4, "noisy", "phri", sigma=0.0)["dphi_per_update"]
        == (expert["dphi_per_update"])
    )


class _Constant:
    """An expert stand-in that always corrects with the same control."""

    def __init__(self, control):
        self.control = np.asarray(control, dtype=float)

    def act(self, step, world):
        return None if step == 3 else self.control

    def says(self, index, dphi):
        return "words"


def test_noisy_hands_add_correlated_noise_sized_by_the_domain():
    hands = models.NoisyHands(
        _Constant([1.0, -2.0]), np.random.default_rng(7), 0.5, 0.6, np.array([2.0, 4.0])
    )
    got = [hands.act(k, None) for k in (1, 2, 3, 4)]
    eps = np.random.default_rng(7).standard_normal((3, 2))
    first = eps[0]
    second = 0.6 * first + math.sqrt(1 - 0.36) * eps[1]
    np.testing.assert_allclose(got[0], [1.0, -2.0] + 0.5 * np.array([2.0, 4.0]) * first)
    np.testing.assert_allclose(got[1], [1.0, -2.0] + 0.5 * np.array([2.0, 4.0]) * second)
    assert got[2] is None
    # A new correction restarts the noise from a fresh draw.
    np.testing.assert_allclose(got[3], [1.0, -2.0] + 0.5 * np.array([2.0, 4.0]) * eps[2])
    # Without a domain scale the noise is signal-dependent: zero control, zero noise.
    quiet = models.NoisyHands(_Constant([0.0, 3.0]), np.random.default_rng(7), 0.5, 0.0, None)
    u = quiet.act(1, None)
    assert u[0] == 0.0 and u[1] == pytest.approx(3.0 + 0.5 * 3.0 * first[1])


@pytest.mark.driving
def test_late_and_brief_shorten_every_window(short_cpc4):
    late = episode(short_cpc4, "late", "phri")
    brief = episode(short_cpc4, "brief", "phri", keep=0.25)
    # 11-step windows: late skips ⌊0.5·11⌋ = 5 steps, brief keeps ⌈0.25·11⌉ = 3.
    assert [c["steps"] for c in late["corrections"]] == [[50, 55], [90, 95]]
    assert [c["steps"] for c in brief["corrections"]] == [[45, 47], [85, 87]]
    assert [c["steps"] for c in episode(short_cpc4, "late", "phri", delay=1.0)["corrections"]] == [
        [55, 55],
        [95, 95],
    ]
    expert = episode(short_cpc4, "expert", "phri")
    cone = short_cpc4[0].feature_names.index("cone_distance")
    weaker = [abs(d[cone]) for d in brief["dphi_per_update"]]
    assert weaker[0] < abs(expert["dphi_per_update"][0][cone])


@pytest.mark.driving
def test_inconsistent_weights_are_drawn_around_theta_star_per_correction(short_cpc4):
    scn, dom = short_cpc4
    ctx = humans.HumanContext(scn, dom, 5, "x", {"spread": 0.3}, humans.rng_for(5, "inconsistent"))
    person = models.inconsistent(ctx)
    eps = humans.rng_for(5, "inconsistent").standard_normal((2, len(scn.features)))
    for k in range(2):
        np.testing.assert_allclose(person.weights[k], scn.demonstrator * np.exp(0.3 * eps[k]))
    assert not np.allclose(person.weights[0], person.weights[1])
    flat = episode(short_cpc4, "inconsistent", "phri", spread=0.0)
    assert flat["dphi_per_update"] == episode(short_cpc4, "expert", "phri")["dphi_per_update"]


@pytest.mark.driving
def test_misleading_names_another_feature_and_contradicting_asks_the_opposite(short_cpc4):
    scn, _ = short_cpc4
    features = tuple(scn.features)
    cone = scn.feature_names.index("cone_distance")
    assert models.intended_feature(scn) == cone
    for human, check in (
        # The mock attends what the words name: never the cone ...
        ("misleading", lambda reading, dphi: reading.gate[cone] == 0.0 and any(reading.gate)),
        # ... or the cone, asked to go the other way from what the hands did.
        ("contradicting", lambda reading, dphi: np.sign(reading.mu[cone]) == -np.sign(dphi[cone])),
    ):
        out = episode(short_cpc4, human)
        for c, dphi in zip(out["corrections"], out["dphi_per_update"], strict=True):
            reading = interpret(c["words"], features, tuple(dphi))
            assert check(reading, dphi), (human, c["words"])


@pytest.mark.driving
def test_silent_says_nothing_and_the_physical_correction_stays_in_charge(short_cpc4):
    scn, _ = short_cpc4
    quick = episode(short_cpc4, "silent")
    assert [c["words"] for c in quick["corrections"]] == [None, None]
    assert quick["fallbacks"] == []
    assert all(i["trace"] == {"silence": True} for i in quick["interpretations"])
    assert all(set(i["gate"].values()) == {1.0} for i in quick["interpretations"])
    # language-only has no physical term: silence leaves every weight where it was.
    lang = episode(short_cpc4, "silent", "language-only")
    assert lang["weights_per_update"][-1] == list(map(float, scn.initial_weights))
    # quicklap takes the physical step α·ΔΦ, up to w_φ = σ²/(Λσ² + 1) ≈ 1 − 7·10⁻⁷.
    first = np.array(quick["weights_per_update"][0]) - scn.initial_weights
    np.testing.assert_allclose(first, quick["dphi_per_update"][0], rtol=1e-6)


def _silent_delta(method, dphi, theta, scn):
    upd = assemble.updater(method)
    interp = silence(len(dphi)) if upd.uses_language else None
    return upd.delta(UpdateInputs(theta, dphi, interp, scn.learning, scn.ground_truth))


def test_what_each_rule_does_with_a_silent_correction():
    scn = assemble.scenario("driving/c")
    p = scn.learning
    dphi = np.array([0.5, -1.0, 0.0, 2.0])
    theta = scn.initial_weights
    sigma2 = p.k**2 * (1 / p.eps_var) ** p.p
    w_phi = sigma2 / (sigma2 / (p.alpha * (1 + p.eps_prior)) + 1)
    expected = {
        "phri": p.rate("phri") * dphi,
        "masked": p.rate("masked") * (1 + p.eps_prior) * dphi,
        "language-only": np.zeros(4),
        "no-context": np.zeros(4),
        "language-only-reference": np.zeros(4),
        "no-context-reference": np.zeros(4),
        "quicklap": w_phi * dphi,
        "quicklap-reference": p.alpha
        * (p.k**2 / p.reference_eps**p.p)
        / (p.alpha + p.k**2 / p.reference_eps**p.p)
        * dphi,
        "oracle": scn.ground_truth - theta,
    }
    assert set(expected) == set(plugins.updaters().names())
    for method, want in expected.items():
        np.testing.assert_allclose(_silent_delta(method, dphi, theta, scn), want, rtol=1e-12)


def test_silence_asks_no_language_model():
    class Refuses:
        def attend(self, request):
            raise AssertionError("silence reached the backend")

        prefer = attend

    interp = Interpreter(Refuses(), assemble.scenario("driving/c").features).interpret(
        None, np.ones(4), np.ones(4)
    )
    np.testing.assert_array_equal(interp.gate, np.ones(4))
    np.testing.assert_array_equal(interp.confidence, np.zeros(4))
    np.testing.assert_array_equal(interp.mu, np.zeros(4))


@pytest.mark.driving
@pytest.mark.parametrize("human", ["noisy", "inconsistent", "misleading", "indirect"])
def test_every_model_is_reproducible_from_the_seed(short_cpc4, human):
    first = episode(short_cpc4, human, seed=11)
    again = episode(short_cpc4, human, seed=11)
    other = episode(short_cpc4, human, seed=12)
    for key in ("weights_per_update", "dphi_per_update", "corrections", "human"):
        assert first[key] == again[key]
    assert (first["dphi_per_update"], first["corrections"]) != (
        other["dphi_per_update"],
        other["corrections"],
    )


def test_rng_is_seeded_per_episode_and_model_never_global():
    np.random.seed(0)
    a = humans.rng_for(3, "noisy").standard_normal(3)
    np.random.seed(1)
    np.testing.assert_array_equal(a, humans.rng_for(3, "noisy").standard_normal(3))
    assert not np.array_equal(a, humans.rng_for(3, "misleading").standard_normal(3))


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_phrase_banks_mean_what_they_say_on_every_shipped_domain(name):
    features = tuple(assemble.scenario(name).features)
    zero = (0.0,) * len(features)
    for model in ("misleading", "contradicting"):
        for direction in (phrases.MORE, phrases.LESS):
            for i, feature in enumerate(features):
                kind = "hazard" if feature.hazard else "other"
                for text in phrases.bank()[model][direction][kind]:
                    said = text.format(word=phrases.word_for(feature))
                    reading = interpret(said, features, zero)
                    attended = [j for j, g in enumerate(reading.gate) if g]
                    assert attended == [i], said
                    assert (reading.mu[i] > 0) == (direction == phrases.MORE), said
    for said in phrases.bank()["indirect"]:
        assert not any(interpret(said, features, zero).gate), said


def test_phrases_are_filled_from_feature_metadata():
    feature = assemble.scenario("driving/c").features[3]
    assert phrases.word_for(feature) == "cone"
    bare = type(feature)(name="zone_c_clearance", description="", hazard=True)
    assert phrases.word_for(bare) == "zone c clearance"
    said = phrases.request("contradicting", phrases.LESS, bare, np.random.default_rng(0))
    assert "zone c clearance" in said


def test_misleading_needs_a_second_feature(tmp_path):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["features"] = raw["features"][3:]
    raw["weights"] = {"initial": [1.0], "ground_truth": [40.0]}
    raw.pop("example_correction", None)
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(raw))
    result = cli.invoke(app, ["run", str(path), "--human", "misleading"])
    assert result.exit_code == 1
    assert result.stderr == (
        "error: the misleading human names another feature than cone_distance, but the "
        "scenario has no other feature\n"
    )


def _with_human(tmp_path, block):
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / "c.yaml").read_text())
    raw["human"] = block
    path = tmp_path / "h.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_human_block_sets_model_and_parameters(tmp_path):
    scn = assemble.scenario(_with_human(tmp_path, {"name": "noisy", "sigma": 0.5}))
    assert scn.human == HumanSpec("noisy", {"sigma": 0.5, "smoothness": 0.8})
    assert assemble.scenario(_with_human(tmp_path, "silent")).human == HumanSpec("silent", {})
    # --human replaces the block: the model at its defaults.
    assert humans.option("noisy", scn).params == {"sigma": 0.2, "smoothness": 0.8}
    assert humans.option("late", scn).params == {"delay": 0.5}
    with pytest.raises(QlapError, match="^--human: unknown human model 'nosy'; choose from"):
        humans.option("nosy", scn)


@pytest.mark.parametrize(
    ("block", "field", "message"),
    [
        ({"name": "noisy", "sigma": -1}, "human.sigma", "must be at least 0.0"),
        ({"name": "noisy", "sgima": 1}, "human.sgima", "is not a parameter of the noisy human"),
        ({"name": "late", "delay": 2}, "human.delay", "must be at most 1.0, not 2"),
        ({"name": "noisy", "sigma": "big"}, "human.sigma", "must be a number, not the text"),
        (
            {"name": "silent", "sigma": 1},
            "human.sigma",
            "is not a parameter of the silent human; it has: none",
        ),
        ({"name": "nosy"}, "human.name", "unknown human model 'nosy'"),
        ({"sigma": 1}, "human.name", "is required but missing"),
        ({"name": "noisy", "sigma": [1]}, "human.sigma", "must be a number or text"),
        ([1], "human", "must be a human model's name"),
    ],
)
def test_bad_human_blocks_are_one_line_errors(tmp_path, block, field, message):
    result = cli.invoke(app, ["run", str(_with_human(tmp_path, block)), "--method", "phri"])
    assert result.exit_code == 1
    assert f"h.yaml: {field}: {message}" in result.stderr
    assert result.stderr.count("\n") == 1


@pytest.mark.driving
def test_run_human_flag(tmp_path):
    out = cli.invoke(app, ["run", "driving/c", "--human", "contradicting", "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert data["human"] == {"name": "contradicting"}
    assert data["utterance"] is None
    assert all("cone" in c["words"] for c in data["corrections"])
    shown = cli.invoke(app, ["run", "driving/c", "--human", "silent"])
    assert "human: silent" in shown.output and "1 (silent)" in shown.output
    several = cli.invoke(app, ["run", "driving/c", "--human", "expert,noisy"])
    assert several.exit_code == 1
    assert several.stderr == (
        "error: --human expert,noisy: run corrects with one person; compare --human takes a list\n"
    )
    bad = cli.invoke(app, ["run", "driving/c", "--human", "silent", "--utterance", "hi"])
    assert bad.exit_code == 1
    assert bad.stderr.startswith("error: --utterance: the silent human chooses its own words")


@pytest.fixture
def third_party_human():
    class Shouter:
        def __init__(self, ctx):
            self.expert = ctx.expert()
            self.volume = ctx.params["volume"]

        def act(self, step, world):
            return self.expert.act(step, world)

        def says(self, index, dphi):
            return "Avoid the cone" + "!" * int(self.volume)

    class Plugin:
        @hookimpl
        def register_humans(self, register):
            register(
                "shouter",
                HumanModel("shouter", Shouter, (Param("volume", 3, type=int, low=0),)),
            )

    plugins.pm.register(Plugin(), name="shouting")
    yield
    plugins.pm.unregister(name="shouting")


def test_a_malformed_human_registration_skips_its_plugin(capsys):
    class Broken:
        @hookimpl
        def register_humans(self, register):
            register("ghost", object())

    plugins.pm.register(Broken(), name="broken-humans")
    try:
        assert "ghost" not in plugins.humans()
        assert "expert" in plugins.humans()
    finally:
        plugins.pm.unregister(name="broken-humans")
    assert (
        "plugin 'broken-humans' skipped: register_humans: registered human model 'ghost' as "
        "object, not a qlap_cli.api.HumanModel" in capsys.readouterr().err
    )


@pytest.mark.driving
def test_a_third_party_human_model_is_used_like_a_builtin(third_party_human):
    out = cli.invoke(app, ["run", "driving/c", "--human", "shouter", "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert data["human"] == {"name": "shouter", "volume": 3}
    assert data["corrections"][0]["words"] == "Avoid the cone!!!"
    # The words reached the interpreter (the scenario's mock), which read the cone in them.
    assert data["interpretations"][0]["gate"]["cone_distance"] == 1.0
