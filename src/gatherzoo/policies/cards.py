"""Model cards of saved policies: the card beside a policy file, its front matter, its hash.

A saved policy ``NAME.zip`` (or a policy directory) sits next to ``NAME.md``, a model card in
Hugging Face's form: YAML front matter (``sha256`` of the policy file among its keys), then
prose; ``NAME.eval.json`` holds its evaluation figures. Nothing here unpickles anything: the
loaders of :mod:`gatherzoo.learning` check a file with these functions before they load it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "UntrustedPolicyError",
    "card_path",
    "read_card",
    "read_evaluations",
    "sha256_of",
    "write_card",
]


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


def read_card(path: str | Path) -> dict[str, Any]:
    """The YAML front matter of a model card (``NAME.md``)."""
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
    return meta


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
