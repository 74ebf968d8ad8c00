"""Hyperparameters per scenario and action mode from a YAML file, in the RL Zoo's manner.

The training scripts of ``train/`` read ``train/hyperparams/SCRIPT.yml`` (the RL Zoo keeps one
``hyperparams/ALGO.yml`` with a section per env). A file holds sections, each a mapping of the
script's argument names (``learning_rate``, ``n_copies`` ...) to values:

* ``default`` -- every scenario and mode;
* ``SCENARIO`` -- one scenario (its name in ``envs/``, ``generated``, or the stem of a TOML
  path: ``train/scenarios/unseen-1r5.toml`` is ``unseen-1r5``);
* ``SCENARIO-MODE`` -- one scenario in one action mode (``tiny-macro``, ``tiny-primitive``).

They apply in that order, each over the one before, and the command line over all of them: a
flag given is never overridden. Only the names the script lists as hyperparameters may appear
(a typo is an error, not a silently ignored key), and each value passes the flag's own type
(``1e-4`` as a string is a float). :class:`Hyperparams` is what a run records in ``run.json``
and its model card: the file, the sections applied, and the value of every hyperparameter the
run used, from the file or not.

Nothing here imports SB3 or Ray: the SB3 scripts and the RLlib one share it.
"""

from __future__ import annotations

import argparse
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["Hyperparams", "add_hyperparams_flag", "parse_with_hyperparams", "read_hyperparams"]

DEFAULT_SECTION = "default"


@dataclass(frozen=True)
class Hyperparams:
    """The hyperparameters a run read: ``file``, the ``sections`` applied, their ``values``."""

    file: str
    sections: list[str] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict)

    def record(self, args: Any, names: Collection[str], root: Path | None = None) -> dict[str, Any]:
        """What ``run.json`` and the card keep: the file (relative to ``root`` when inside it,
        as a reader reruns it from the checkout), the sections, and the value ``args`` (the
        parsed arguments) holds for each of ``names``."""
        file = Path(self.file)
        if root is not None and file.is_absolute() and file.is_relative_to(root):
            file = file.relative_to(root)
        return {
            "file": file.as_posix() if self.file else "",
            "sections": list(self.sections),
            "values": {n: getattr(args, n) for n in names},
        }


def scenario_key(scenario: str) -> str:
    """The section name of a ``--scenario`` value: a name as it is, a TOML path by its stem."""
    text = str(scenario)
    return Path(text).stem if text.endswith(".toml") else text


def read_hyperparams(
    path: str | Path, scenario: str, mode: str, names: Collection[str]
) -> Hyperparams:
    """The sections of ``path`` for ``scenario`` in ``mode``, merged (see the module doc); every
    key must be one of ``names``."""
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8")) or {}
    except FileNotFoundError:
        raise FileNotFoundError(f"--hyperparams {str(p)!r}: no such file") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"--hyperparams {str(p)!r}: not YAML ({exc})") from None
    if not isinstance(raw, Mapping):
        raise ValueError(f"--hyperparams {str(p)!r}: expected a mapping of sections")
    key = scenario_key(scenario)
    sections: list[str] = []
    values: dict[str, Any] = {}
    for name in (DEFAULT_SECTION, key, f"{key}-{mode}"):
        section = raw.get(name)
        if section is None:
            continue
        if not isinstance(section, Mapping):
            raise ValueError(f"--hyperparams {str(p)!r}: section {name!r} is not a mapping")
        unknown = sorted(set(section) - set(names))
        if unknown:
            raise ValueError(
                f"--hyperparams {str(p)!r}: section {name!r} key {unknown[0]!r}: expected one "
                f"of {sorted(names)}"
            )
        sections.append(name)
        values.update(section)
    return Hyperparams(str(path), sections, dict(values))


def add_hyperparams_flag(parser: argparse.ArgumentParser, default: str | Path) -> None:
    """``--hyperparams FILE`` (default ``default``; ``''`` reads none)."""
    parser.add_argument(
        "--hyperparams",
        default=str(default),
        metavar="FILE",
        help=f"hyperparameters per scenario and mode, flags win ('' for none; default {default})",
    )


def _checked(
    parser: argparse.ArgumentParser, where: str, values: Mapping[str, Any]
) -> dict[str, Any]:
    """``values`` through each flag's own type and choices (a ValueError naming the key)."""
    actions = {a.dest: a for a in parser._actions}
    out: dict[str, Any] = {}
    for name, value in values.items():
        action = actions[name]
        kind = action.type
        checked: Any
        try:
            if isinstance(action, argparse.BooleanOptionalAction) or action.nargs == 0:
                if not isinstance(value, bool):
                    raise TypeError
                checked = value
            elif callable(kind) and not isinstance(value, bool):
                checked = kind(str(value))
            else:
                checked = value
        except (TypeError, ValueError, argparse.ArgumentTypeError):
            raise ValueError(
                f"{where} {name} {value!r}: expected {getattr(kind, '__name__', 'a flag')}"
            ) from None
        if action.choices is not None and checked not in action.choices:
            raise ValueError(f"{where} {name} {value!r}: expected one of {list(action.choices)}")
        out[name] = checked
    return out


def parse_with_hyperparams(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    names: Collection[str],
    *,
    mode: str | None = None,
) -> tuple[argparse.Namespace, Hyperparams]:
    """Parse ``argv`` with the file of ``--hyperparams`` as defaults (see the module doc).

    The section is chosen by the parsed ``scenario`` and ``action_mode`` (or ``mode`` for a
    script of one mode). A bad file or value is a usage error of ``parser`` (exit 2).
    """
    first = parser.parse_args(argv)
    if not first.hyperparams:
        return first, Hyperparams("")
    run_mode = mode if mode is not None else str(first.action_mode)
    try:
        hp = read_hyperparams(first.hyperparams, first.scenario, run_mode, names)
        values = _checked(parser, f"--hyperparams {first.hyperparams!r}:", hp.values)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    before = {name: parser.get_default(name) for name in values}
    parser.set_defaults(**values)
    try:
        ns = parser.parse_args(argv)
    finally:  # the parser keeps its own defaults for another call
        parser.set_defaults(**before)
    return ns, Hyperparams(hp.file, hp.sections, values)
