"""``--utterances paraphrases|FILE``: many wordings of the paper's six specificity levels."""

import collections
from importlib.resources import files

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qlap_cli import assemble, paraphrases
from qlap_cli.cli import app
from qlap_cli.errors import QlapError
from qlap_cli.scenario import FeatureSpec
from qlap_cli.sweep import plan

runner = CliRunner()
SHIPPED = ["driving/c", "driving/cp", "driving/cpc3", "driving/cpc4", "robosuite/two_block"]


def test_the_shipped_bank_has_the_papers_six_levels_in_order():
    bank = paraphrases.shipped()
    papers = [level.paper for level in bank.levels]
    assert papers == list(assemble.scenario("driving/c").utterances)
    assert [level.level for level in bank.levels] == [1, 2, 3, 4, 5, 6]
    for level in bank.levels:
        for kind in paraphrases.KINDS:
            assert len(set(level.templates[kind])) >= 10, (level.level, kind)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_gets_ten_fresh_phrases_per_level(name):
    scn = assemble.scenario(name)
    levels = paraphrases.levels_of(paraphrases.shipped(), scn)
    assert collections.Counter(levels.values()) == {k: 10 for k in range(1, 7)}
    assert not set(levels) & set(scn.utterances)  # none is the paper's own
    assert all("{" not in u and "}" not in u for u in levels)
    assert paraphrases.utterances_for(paraphrases.shipped(), scn) == list(levels)


@pytest.mark.parametrize(
    ("name", "feature", "noun"),
    [
        ("driving/c", "cone_distance", "cone"),
        ("driving/cp", "cone_distance", "cone"),
        ("driving/cpc3", "cone_distance", "cone"),
        ("driving/cpc4", "cone_distance", "cone"),
        ("robosuite/two_block", "green_clearance", "green block"),
    ],
)
def test_the_phrases_are_about_the_feature_the_corrections_are_about(name, feature, noun):
    scn = assemble.scenario(name)
    target = paraphrases.target_feature(scn.features, scn.initial_weights, scn.ground_truth)
    assert target.name == feature
    levels = paraphrases.levels_of(paraphrases.shipped(), scn)
    specific = [u for u, level in levels.items() if level == 6]
    assert all(noun in u for u in specific)
    assert not any(noun in u for u, level in levels.items() if level <= 3)


def test_a_feature_the_bank_does_not_know_is_named_from_its_metadata():
    bank = paraphrases.shipped()
    hazard = FeatureSpec("rock_distance", "distance to rocks", ("rock", "boulder field"), True)
    assert paraphrases.nouns_for(bank, hazard) == {
        "object": "rock",
        "concept": "boulder field",
        "category": "obstacle",
    }
    plain = FeatureSpec("grip_force", "how hard it grips", (), False)
    assert paraphrases.nouns_for(bank, plain) == {
        "object": "grip force",
        "concept": "grip force",
        "category": "grip force",
    }
    # a non-hazard target gets the `other` phrases
    features = (hazard, plain)
    target = paraphrases.target_feature(features, np.array([1.0, 1.0]), np.array([2.0, 9.0]))
    assert target is plain


def bank_text(**change):
    data = yaml.safe_load((files("qlap_prompts") / "paraphrases.yaml").read_text())
    for path, value in change.items():
        node = data
        *parents, last = path.split("__")
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(last) if last.isdigit() else last] = value
    return yaml.safe_dump(data)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"levels__0__hazard__2": "Mind the {thing}."}, "levels[0].hazard[2]: uses {thing}"),
        ({"levels__1__other": []}, "levels[1].other: must list at least one phrase"),
        ({"levels__2__hazard__0": "Stay {away"}, "levels[2].hazard[0]: is not a valid template"),
        ({"levels__3__hazard__1": 7}, "levels[3].hazard[1]: must be text"),
        ({"levels__4__tone": "calm"}, "levels[4].tone: unknown key"),
        ({"levels__0__level": 0}, "levels[0].level: must be at least 1"),
        ({"features__cone_distance": {"object": "cone"}}, "features.cone_distance.concept"),
        ({"levels": []}, "levels: must list at least one level"),
    ],
)
def test_a_bad_bank_is_one_line_naming_the_field(change, message):
    with pytest.raises(QlapError) as err:
        paraphrases.read_bank(bank_text(**change), "bank.yaml")
    assert str(err.value).startswith("bank.yaml: ") and message in str(err.value)
    assert "\n" not in str(err.value)


def test_paraphrases_make_the_grid_per_scenario():
    words = plan.read_utterances("paraphrases")
    scns = [assemble.scenario("driving/c"), assemble.scenario("robosuite/two_block")]
    jobs = plan.plan(scns, [assemble.updater("quicklap"), assemble.updater("phri")], words, 1)
    for scn in scns:
        mine = [j for j in jobs if j.scenario == scn.name]
        quick = [j.utterance for j in mine if j.method == "quicklap"]
        assert quick == paraphrases.utterances_for(paraphrases.shipped(), scn)
        (phri,) = [j for j in mine if j.method == "phri"]
        assert list(phri.reported_under) == quick  # the language-free rule runs once
    cone = [j.utterance for j in jobs if j.scenario == "C" and j.method == "quicklap"]
    assert "Stay away from the cone." in cone


@pytest.mark.driving
def test_compare_reads_a_bank_file_and_rejects_a_broken_one(tmp_path):
    from test_compare import read_rows, short_scenario

    bank = tmp_path / "mine.yaml"
    bank.write_text(
        yaml.safe_dump(
            {
                "levels": [
                    {"level": 1, "hazard": ["Careful."], "other": ["Hm."]},
                    {"level": 6, "hazard": ["Mind that {object}!"], "other": ["The {object}."]},
                ],
                "features": {"cone_distance": {"object": "pylon", "concept": "x", "category": "y"}},
            }
        )
    )
    out = tmp_path / "out"
    args = ["compare", short_scenario(tmp_path), "--methods", "quicklap", "--out", str(out)]
    result = runner.invoke(app, [*args, "--utterances", str(bank), "--workers", "2"])
    assert result.exit_code == 0, result.output
    assert {r["utterance"] for r in read_rows(out)} == {"Careful.", "Mind that pylon!"}

    bank.write_text("levels:\n  - {level: 1, hazard: ['Mind the {rock}.'], other: [x]}\n")
    bad = runner.invoke(app, [*args, "--utterances", str(bank), "--out", str(tmp_path / "o2")])
    assert bad.exit_code != 0
    assert f"--utterances {bank}: levels[0].hazard[0]: uses {{rock}}" in bad.output
    assert "Traceback" not in bad.output and not (tmp_path / "o2").exists()
