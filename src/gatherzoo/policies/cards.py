"""Model cards of saved policies: the card beside a policy file, its front matter, its hash,
and the one schema every card follows.

A saved policy ``NAME.zip`` (or a policy directory) sits next to ``NAME.md``, a model card in
Hugging Face's form: YAML front matter (``sha256`` of the policy file among its keys), then
prose; ``NAME.eval.json`` holds its evaluation figures. Nothing here unpickles anything: the
loaders of :mod:`gatherzoo.learning` check a file with these functions before they load it.

**The schema** (:func:`card_problems`, plain Python: the base install has no validator):

* Hugging Face's keys: ``library_name``, ``license`` (:data:`LICENSE`, the project's),
  ``pipeline_tag: reinforcement-learning``, ``tags``, and ``model-index``: one entry named
  after the policy, one result per evaluated scenario (task ``reinforcement-learning``, the
  dataset named by the scenario, of type :data:`ENV_ID`) whose metrics are the env return
  (``mean_reward``) with the half-width of its 95% interval, deliveries, ``T_refresh`` (the
  paper's mean upload period) and the mean ``tau`` per episode (:data:`METRICS`), all of
  "this policy" in ``results`` (:func:`model_index` builds it; the schema checks equality).
* The project's keys (:data:`PROJECT_KEYS`): scenario, algorithm, action mode, seed, budget,
  machine, ``sha256``, the training command, the evaluation seeds; ``hyperparameters`` when
  the training script read them from a file of ``train/hyperparams/``.
* ``results``: always ``{SCENARIO: {POLICY: figures}}`` (:data:`FIGURES`), "this policy" among
  the policies of every scenario and the card's own scenario (a family such as ``generated``
  too) among the scenarios.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ENV_ID",
    "FIGURES",
    "LICENSE",
    "METRICS",
    "PIPELINE_TAG",
    "PROJECT_KEYS",
    "UntrustedPolicyError",
    "card_meta",
    "card_path",
    "card_problems",
    "check_card",
    "headline",
    "model_index",
    "read_card",
    "read_card_text",
    "read_evaluations",
    "sha256_of",
    "write_card",
]

#: The project's licence (``LICENSE``), as Hugging Face spells it.
LICENSE = "mit"
PIPELINE_TAG = "reinforcement-learning"
#: The env every card's model-index names as its dataset type.
ENV_ID = "gatherzoo/DataGathering-v0"
#: The figures of one policy on one scenario (:func:`gatherzoo.experiments.evaluation.
#: card_figures`): mean env return, the half-width of its 95% interval, deliveries per
#: episode, mean tau (``refresh_s``) and mean ``T_refresh`` (``t_refresh_s``), seconds; the
#: two times are None when no episode delivered or uploaded. ``t_refresh_s`` is required of
#: "this policy" (its model-index reports it) and may be absent from a comparison row.
FIGURES = ("return", "return_ci95", "deliveries", "refresh_s", "t_refresh_s")
_OPTIONAL_FIGURE = "t_refresh_s"
#: The model-index metrics: type -> (the figure it holds, its name on the card).
METRICS: dict[str, tuple[str, str]] = {
    "mean_reward": ("return", "env return per episode (mean)"),
    "mean_reward_ci95": ("return_ci95", "half-width of the 95% interval of the mean return"),
    "deliveries": ("deliveries", "deliveries per episode (mean)"),
    "t_refresh": ("t_refresh_s", "T_refresh, the mean upload period (s)"),
    "mean_tau": ("refresh_s", "tau, request to delivery (s, mean)"),
}
#: The project's keys of the front matter and the type of each value.
PROJECT_KEYS: dict[str, type | tuple[type, ...]] = {
    "scenario": str,
    "algorithm": str,
    "action_mode": str,
    "roles": str,
    "seed": int,
    "env_steps": int,
    "wall_seconds": (int, float),
    "machine": str,
    "sha256": str,
    "command": str,
    "evaluation_seeds": str,
}
_HUB_KEYS: dict[str, type | tuple[type, ...]] = {
    "library_name": str,
    "license": str,
    "pipeline_tag": str,
    "tags": list,
    "results": dict,
    "model-index": list,
}


class UntrustedPolicyError(RuntimeError):
    """A policy file whose model card is missing or whose sha256 does not match."""


def sha256_of(path: str | Path) -> str:
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def card_path(path: str | Path) -> Path:
    return Path(path).with_suffix(".md")


def read_card_text(path: str | Path) -> tuple[dict[str, Any], str]:
    """The YAML front matter of a model card (``NAME.md``) and the Markdown after it."""
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    if not text.startswith("---\n"):
        raise ValueError(f"model card {str(p)!r}: expected YAML front matter between '---' lines")
    end = text.find("\n---", 4)
    if end < 0:
        raise ValueError(f"model card {str(p)!r}: the front matter has no closing '---'")
    try:
        meta = yaml.safe_load(text[4:end])
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        at = f" at line {where.line + 2}" if where is not None else ""  # 1-based, after '---'
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(
            f"model card {str(p)!r}: invalid YAML front matter{at} ({problem}); expected "
            "'key: value' lines: fix the card, or copy it again with its policy file"
        ) from None
    if not isinstance(meta, dict):
        raise ValueError(f"model card {str(p)!r}: the front matter is not a mapping")
    return meta, text[end + len("\n---") :].lstrip("\n")


def read_card(path: str | Path) -> dict[str, Any]:
    """The YAML front matter of a model card (``NAME.md``)."""
    return read_card_text(path)[0]


def read_evaluations(path: str | Path, scenario: str) -> dict[str, dict[str, Any]]:
    """The figures of a ``NAME.eval.json`` by scenario, then by policy.

    ``train/publish.py`` writes ``{"scenarios": {SCENARIO: {POLICY: figures}}}``; files written
    before it evaluated on several scenarios hold the flat ``{POLICY: figures}`` of the policy's
    own ``scenario`` (its card's), which is returned as ``{scenario: {POLICY: figures}}``.
    """
    saved = json.loads(Path(path).read_text(encoding="utf-8"))
    if not isinstance(saved, dict):
        raise ValueError(f"evaluation file {str(path)!r}: expected a JSON object")
    per_scenario: dict[str, dict[str, Any]] = saved.get("scenarios", {scenario: saved})
    return per_scenario


def write_card(path: str | Path, meta: Mapping[str, Any], body: str) -> Path:
    """Write a model card: ``meta`` as YAML front matter, then ``body`` (Markdown)."""
    p = Path(path)
    front = yaml.safe_dump(dict(meta), sort_keys=False, default_flow_style=None, width=100)
    p.write_text(f"---\n{front}---\n\n{body.strip()}\n", encoding="utf-8")
    return p


def model_index(name: str, results: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> list[Any]:
    """The ``model-index`` of a card: "this policy"'s figures on each scenario of ``results``
    (``{SCENARIO: {POLICY: figures}}``) as Hugging Face's task, dataset and metrics."""
    entries = []
    for scenario, policies in results.items():
        mine = policies["this policy"]
        metrics = [
            {"type": kind, "name": label, "value": mine.get(figure), "verified": False}
            for kind, (figure, label) in METRICS.items()
        ]
        entries.append(
            {
                "task": {"type": PIPELINE_TAG, "name": PIPELINE_TAG},
                "dataset": {"name": str(scenario), "type": ENV_ID},
                "metrics": metrics,
            }
        )
    return [{"name": name, "results": entries}]


def card_meta(
    name: str,
    library_name: str,
    tags: list[str],
    project: Mapping[str, Any],
    results: Mapping[str, Mapping[str, Mapping[str, Any]]],
) -> dict[str, Any]:
    """The front matter of card ``name`` in the schema's order: Hugging Face's keys, the
    project's (``project``, any ``results`` or ``model-index`` in it replaced), ``results``
    (``{SCENARIO: {POLICY: figures}}``) and the ``model-index`` built from them."""
    rest = {k: v for k, v in project.items() if k not in ("results", "model-index", *_HUB_KEYS)}
    return {
        "library_name": library_name,
        "license": LICENSE,
        "pipeline_tag": PIPELINE_TAG,
        "tags": list(tags),
        **rest,
        "results": {sc: dict(policies) for sc, policies in results.items()},
        "model-index": model_index(name, results),
    }


def _figure_problems(where: str, figures: Any, mine: bool) -> list[str]:
    if not isinstance(figures, Mapping):
        return [f"{where}: expected a mapping of {', '.join(FIGURES)}"]
    problems = []
    expected = set(FIGURES) if mine else set(FIGURES) - {_OPTIONAL_FIGURE}
    if not expected <= set(figures) <= set(FIGURES):
        problems.append(f"{where}: figures {sorted(figures)}, expected {sorted(expected)}")
    for key in FIGURES:
        if key not in figures:
            continue
        value = figures[key]
        optional = key in ("refresh_s", "t_refresh_s")
        if value is None and optional:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append(f"{where}: {key} {value!r}, expected a number")
        elif not math.isfinite(value) or (value < 0 and key != "return"):
            problems.append(f"{where}: {key} {value!r}, expected a finite number >= 0")
    return problems


def card_problems(meta: Mapping[str, Any], name: str) -> list[str]:
    """What in the front matter ``meta`` of card ``name`` breaks the schema (the module doc);
    empty when it follows it."""
    problems = []
    for key, kind in {**_HUB_KEYS, **PROJECT_KEYS}.items():
        if key not in meta:
            problems.append(f"{key}: missing")
        elif isinstance(meta[key], bool) or not isinstance(meta[key], kind):
            problems.append(f"{key} {meta[key]!r}: expected {getattr(kind, '__name__', kind)}")
    if problems:
        return problems
    if meta["license"] != LICENSE:
        problems.append(f"license {meta['license']!r}: expected {LICENSE!r} (LICENSE)")
    if meta["pipeline_tag"] != PIPELINE_TAG:
        problems.append(f"pipeline_tag {meta['pipeline_tag']!r}: expected {PIPELINE_TAG!r}")
    if len(meta["sha256"]) != 64 or any(c not in "0123456789abcdef" for c in meta["sha256"]):
        problems.append(f"sha256 {meta['sha256']!r}: expected 64 lower-case hex digits")
    if "hyperparameters" in meta and not isinstance(meta["hyperparameters"], dict):
        problems.append(f"hyperparameters {meta['hyperparameters']!r}: expected a mapping")
    results = meta["results"]
    if not results:
        problems.append("results: no scenario")
    for scenario, policies in results.items():
        if not isinstance(policies, Mapping) or "this policy" not in policies:
            problems.append(f"results.{scenario}: expected {{POLICY: figures}} with 'this policy'")
            continue
        for policy, figures in policies.items():
            mine = policy == "this policy"
            problems += _figure_problems(f"results.{scenario}.{policy}", figures, mine)
    own = meta["scenario"]
    if own not in results:
        problems.append(f"results: no figures on the card's own scenario {own!r}")
    if not problems and meta["model-index"] != model_index(name, results):
        problems.append("model-index: not the figures of 'this policy' in results")
    return problems


def check_card(path: str | Path) -> dict[str, Any]:
    """The front matter of the card at ``path``, once it follows the schema (a ValueError
    naming every problem if not)."""
    p = Path(path)
    meta = read_card(p)
    problems = card_problems(meta, p.stem)
    if problems:
        raise ValueError(f"model card {str(p)!r}: " + "; ".join(problems))
    return meta


def headline(meta: Mapping[str, Any]) -> Mapping[str, Any]:
    """The card's headline: "this policy"'s figures on the scenario it was trained on."""
    figures: Mapping[str, Any] = meta["results"][meta["scenario"]]["this policy"]
    return figures
