"""Every committed model card follows the one schema of gatherzoo.policies.cards: Hugging Face's
keys, results in one shape with the figures of NAME.eval.json, a model-index built from them,
and a sha256 that still matches its policy file (or its RLlib manifest)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from gatherzoo.policies.cards import (
    LICENSE,
    card_problems,
    check_card,
    model_index,
    read_card,
    read_evaluations,
    sha256_of,
)

ROOT = Path(__file__).resolve().parents[1]
CARDS = sorted(p for p in (ROOT / "policies").glob("*.md") if p.name != "README.md")


def test_the_licence_is_the_projects():
    assert (ROOT / "LICENSE").read_text().startswith("MIT License") and LICENSE == "mit"


@pytest.mark.parametrize("card", CARDS, ids=[c.stem for c in CARDS])
def test_every_card_follows_the_schema(card):
    meta = check_card(card)
    assert meta["pipeline_tag"] == "reinforcement-learning"
    # results: the figures of NAME.eval.json, scenario by scenario
    evals = read_evaluations(card.with_name(f"{card.stem}.eval.json"), meta["scenario"])
    assert meta["results"] == evals
    (entry,) = meta["model-index"]
    assert entry["name"] == card.stem
    assert [r["dataset"]["name"] for r in entry["results"]] == list(evals)
    for result in entry["results"]:
        metrics = {m["type"]: m["value"] for m in result["metrics"]}
        mine = evals[result["dataset"]["name"]]["this policy"]
        assert metrics["mean_reward"] == mine["return"]
        assert metrics["mean_reward_ci95"] == mine["return_ci95"]
        assert metrics["deliveries"] == mine["deliveries"]
        assert metrics["t_refresh"] == mine["t_refresh_s"] is not None


@pytest.mark.parametrize("card", CARDS, ids=[c.stem for c in CARDS])
def test_every_card_hash_still_verifies(card):
    meta = read_card(card)
    if meta["library_name"] == "rllib":
        from gatherzoo.learning.rllib_policy import check_manifest

        assert check_manifest(card.with_suffix("")) == meta["sha256"]
    else:
        assert sha256_of(card.with_suffix(".zip")) == meta["sha256"]


def test_every_eval_file_has_the_one_shape():
    for card in CARDS:
        saved = json.loads(card.with_name(f"{card.stem}.eval.json").read_text())
        assert list(saved) == ["scenarios"], card.stem


GOOD = read_card(ROOT / "policies" / "generalist.md")


def broken(change) -> list[str]:
    meta = copy.deepcopy(GOOD)
    change(meta)
    return card_problems(meta, "generalist")


def test_a_good_card_has_no_problem():
    assert card_problems(GOOD, "generalist") == []


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: m.pop("license"), "license: missing"),
        (lambda m: m.update(license="apache-2.0"), "license 'apache-2.0': expected 'mit'"),
        (lambda m: m.update(pipeline_tag="robotics"), "pipeline_tag 'robotics'"),
        (lambda m: m.pop("model-index"), "model-index: missing"),
        (lambda m: m.update(sha256="abc"), "sha256 'abc': expected 64"),
        (lambda m: m.update(seed="5"), "seed '5': expected int"),
        # the flat results of one scenario: not the one shape
        (lambda m: m.update(results=m["results"]["generated"]), "results.this policy"),
        (lambda m: m["results"].pop("generated"), "no figures on the card's own scenario"),
        (lambda m: m["results"]["tiny"].pop("this policy"), "results.tiny: expected"),
        (lambda m: m["results"]["tiny"]["this policy"].pop("t_refresh_s"), "expected ["),
        (lambda m: m["results"]["tiny"]["expert"].update(deliveries=-1.0), "deliveries -1.0"),
        (lambda m: m["results"]["tiny"]["expert"].update(odd=1), "results.tiny.expert: figures"),
        (lambda m: m["results"]["tiny"]["this policy"].update(refresh_s="x"), "refresh_s 'x'"),
        (lambda m: m["model-index"][0]["results"].pop(), "model-index: not the figures"),
        (lambda m: m.update(hyperparameters=[1]), "hyperparameters [1]: expected a mapping"),
    ],
)
def test_a_broken_card_names_what_breaks_the_schema(change, message):
    problems = broken(change)
    assert any(message in p for p in problems), problems


def test_a_comparison_row_may_lack_t_refresh_but_this_policy_not():
    assert GOOD["results"]["tiny"]["expert"].get("t_refresh_s") is None  # measured before
    results = {"tiny": {"this policy": {"return": 1.0, "return_ci95": 0.1, "deliveries": 3.0,
                                        "refresh_s": None, "t_refresh_s": None}}}  # fmt: skip
    (entry,) = model_index("p", results)
    assert [m["value"] for m in entry["results"][0]["metrics"]] == [1.0, 0.1, 3.0, None, None]


def test_check_card_raises_naming_the_file(tmp_path):
    from gatherzoo.policies.cards import write_card

    path = write_card(tmp_path / "p.md", {"sha256": "0" * 64}, "# p")
    with pytest.raises(ValueError, match=r"model card '.*p\.md': library_name: missing"):
        check_card(path)
