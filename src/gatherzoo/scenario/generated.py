"""The generated family: one mission per seed on a freshly generated map (for the generalist).

The paper plans for one map at a time (Sect. 7); a learned policy that is meant to generalise
is trained on many. :class:`ScenarioFamily` is a frozen, validated spec of such a family:
which map kinds of :mod:`gatherzoo.grid.mapgen` (``rooms``, ``halls``), the range of map sizes, the
rule that places the OC, and the scenario fields every mission shares (team, goals, timing).
:meth:`ScenarioFamily.draw` turns a seed into a :class:`~gatherzoo.scenario.config.Scenario` whose
``map`` is a generator spec (``mapgen:...``): nothing is written to disk, and the scenario
pickles, compares and keys every cache by its text. Same seed, same map, same OC, and (the env
being reset with that seed) the same episode.

**The draw** (all from ``numpy.random.default_rng(seed)``, in this order): the kind, uniform
over ``kinds``; rows and cols, uniform integers in ``rows`` and ``cols`` (inclusive); for
``halls``, the number of halls, uniform in ``n_halls``; then the map is generated with the
seed itself as the generator's seed, and the OC is placed by ``oc_rule``:

* ``"random"`` (default) -- a mission cell drawn uniformly (the generators keep one
  4-connected free region, so every free cell is one);
* ``"corner"`` -- the free cell nearest (Euclidean, ties to the lowest row, then column) the
  top-left corner, the convention of ``envs/tiny.toml`` and ``envs/small-rooms.toml``;
* ``"centre"`` -- the free cell nearest the map's centre.

The generator parameters other than the size are fixed per kind (:data:`ROOMS_PARAMS`,
:data:`HALLS_PARAMS`): those of ``small-rooms`` and ``small-halls``
(:data:`gatherzoo.grid.mapgen.PROJECT_MAPS`), so that the family is sized like the small scenarios
of ``envs/``. Default team and timing (:data:`DEFAULT_FIELDS`): those scenarios' too, 6 agents
(one collector), 30 goals, ``d_com`` = 6, ``t_gather`` = 3 s, a 300 s mission, on maps of 30 to
60 cells a side.

**Seeds.** The family does not split seeds itself; the callers do (``docs/learning.md``, "The
generalist"): training copies draw maps from seeds below :data:`TRAIN_SEED_LIMIT` (100000;
:class:`gatherzoo.learning.redrawn.RedrawnEnv`), the evaluations during training use 100000 ...
and the published evaluation 200000 ..., so a held-out map is one no training episode saw
(the seed fixes the map; maps of different seeds may coincide only by chance).

:func:`load_source` reads ``"generated"`` (:data:`FAMILIES`) or any scenario name or TOML path;
:func:`scenario_for` gives the scenario of an episode seed for either.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, NoReturn, cast, get_args

import numpy as np

from gatherzoo.grid.mapgen import MAP_KINDS, MapKind, from_spec, map_spec
from gatherzoo.scenario.config import (
    FIELD_NAMES,
    Scenario,
    ScenarioError,
    ScenarioFields,
    ScenarioValue,
    load_scenario,
)
from gatherzoo.utils.checks import fail, integer, integer_pair, one_of

if TYPE_CHECKING:  # typing.Unpack is 3.11+; the checker reads typing_extensions for 3.10
    from typing_extensions import Unpack

__all__ = [
    "DEFAULT_FIELDS",
    "FAMILIES",
    "HALLS_PARAMS",
    "OC_RULES",
    "ROOMS_PARAMS",
    "TRAIN_SEED_LIMIT",
    "EpisodeSource",
    "OcRule",
    "ScenarioFamily",
    "load_source",
    "scenario_for",
]

OcRule = Literal["random", "corner", "centre"]
"""Where the OC of a drawn map goes (see the module docstring)."""
OC_RULES: tuple[OcRule, ...] = get_args(OcRule)

#: Training episodes draw their seeds below this; evaluation seeds start at or above it.
TRAIN_SEED_LIMIT = 100_000

#: ``rooms`` parameters of every drawn map: those of ``maps/small-rooms.map``.
ROOMS_PARAMS: dict[str, int | float] = {"min_room": 11, "door": 3, "boxes_per_room": 1.0, "box": 2}
#: ``halls`` parameters besides ``n_halls``: those of ``maps/small-halls.map``.
HALLS_PARAMS: dict[str, int | float] = {"corridor": 2, "pillars_per_hall": 0.5}

#: Scenario fields of every drawn mission by default: those of ``envs/small-rooms.toml``.
DEFAULT_FIELDS: dict[str, ScenarioValue] = {
    "n_agents": 6,
    "n_goals": 30,
    "n_collectors": 1,
    "d_com": 6.0,
    "speed": 2.0,
    "t_gather": 3.0,
    "t_tx": 1.0,
    "t_mission": 300.0,
}

_Fields = tuple[tuple[str, ScenarioValue], ...]

#: Fields the family sets itself, per draw.
_DRAWN = ("map", "oc", "name", "seed", "downsample")
#: The smallest side the generators accept with :data:`ROOMS_PARAMS` and ``halls``.
_MIN_SIDE = 16
_MAX_SIDE = 512


@dataclass(frozen=True, kw_only=True)
class ScenarioFamily:
    """Missions on generated maps, one per seed (see the module docstring)."""

    name: str = "generated"
    """A label for reports (the column of ``docs/learning.md``, the card's ``scenario``)."""
    kinds: tuple[MapKind, ...] = MAP_KINDS
    """Map kinds to draw from, uniformly."""
    rows: tuple[int, int] = (30, 60)
    """Inclusive range of the map's rows."""
    cols: tuple[int, int] = (30, 60)
    """Inclusive range of the map's columns."""
    n_halls: tuple[int, int] = (3, 6)
    """Inclusive range of the number of halls of a ``halls`` map."""
    oc_rule: OcRule = "random"
    """Where the OC goes: ``"random"``, ``"corner"`` or ``"centre"``."""
    fields: _Fields = field(default_factory=lambda: tuple(sorted(DEFAULT_FIELDS.items())))
    """Scenario fields every mission shares (a mapping is accepted and stored sorted)."""

    def __post_init__(self) -> None:
        def label(key: str) -> str:
            return f"scenario family field {key!r} ="

        def bad(key: str, allowed: str) -> NoReturn:
            fail(label(key), getattr(self, key), allowed, ScenarioError)

        if not isinstance(self.name, str) or not self.name:
            bad("name", "a non-empty string")
        kinds: object = self.kinds
        if isinstance(kinds, str) or not isinstance(kinds, tuple | list) or not kinds:
            bad("kinds", f"a non-empty tuple of {list(MAP_KINDS)}")
        if any(k not in MAP_KINDS for k in kinds) or len(set(kinds)) != len(kinds):
            bad("kinds", f"distinct names among {list(MAP_KINDS)}")
        object.__setattr__(self, "kinds", tuple(kinds))
        for key, lo in (("rows", _MIN_SIDE), ("cols", _MIN_SIDE), ("n_halls", 1)):
            pair = integer_pair(getattr(self, key))
            if pair is None or not lo <= pair[0] <= pair[1] <= _MAX_SIDE:
                bad(key, f"a (low, high) pair of integers, {lo} <= low <= high <= {_MAX_SIDE}")
            object.__setattr__(self, key, pair)
        one_of(label("oc_rule"), self.oc_rule, OC_RULES, ScenarioError)
        raw = self.fields
        items = list(raw.items()) if isinstance(raw, Mapping) else list(raw)
        values = dict(items)
        unknown = sorted(set(values) - set(FIELD_NAMES))
        if unknown:
            bad("fields", f"scenario fields, some of {list(FIELD_NAMES)} (not {unknown})")
        drawn = sorted(set(values) & set(_DRAWN))
        if drawn:
            bad("fields", f"no {drawn}: the family sets {list(_DRAWN)} for each draw")
        object.__setattr__(self, "fields", tuple(sorted(values.items())))
        self.draw(0)  # the shared fields are checked by the Scenario they build

    # ------------------------------------------------------------------------------ access
    @property
    def scenario_fields(self) -> ScenarioFields:
        """The shared scenario fields as keyword arguments of :class:`Scenario`."""
        return cast(ScenarioFields, dict(self.fields))

    def value(self, name: str) -> ScenarioValue:
        """A shared scenario field: the family's value, else the :class:`Scenario` default."""
        values = dict(self.fields)
        if name in values:
            return values[name]
        known = {f.name: f.default for f in dataclasses.fields(Scenario)}
        if name not in known or name in _DRAWN:
            raise ScenarioError(f"scenario family: {name!r} is not a shared scenario field")
        default = known[name]
        return None if default is dataclasses.MISSING else cast(ScenarioValue, default)

    def replace(self, **overrides: Unpack[ScenarioFields]) -> ScenarioFamily:
        """A copy with shared scenario fields changed (``n_collectors=0``, ``--set``)."""
        merged: dict[str, object] = {**dict(self.fields), **overrides}
        return dataclasses.replace(self, fields=cast(_Fields, tuple(merged.items())))

    def to_dict(self) -> dict[str, object]:
        """The family's fields, for reports and cards."""
        return {
            "name": self.name,
            "kinds": list(self.kinds),
            "rows": list(self.rows),
            "cols": list(self.cols),
            "n_halls": list(self.n_halls),
            "oc_rule": self.oc_rule,
            "fields": dict(self.fields),
        }

    # -------------------------------------------------------------------------------- draw
    def draw(self, seed: int) -> Scenario:
        """The mission of ``seed``: a generated map, its OC, the shared fields."""
        return _draw(self, seed)

    def _oc(self, free: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
        cells = np.argwhere(free)
        if self.oc_rule == "random":
            r, c = cells[int(rng.integers(len(cells)))]
            return int(r), int(c)
        target = np.zeros(2) if self.oc_rule == "corner" else (np.asarray(free.shape) - 1) / 2.0
        d = np.hypot(*(cells - target).T)
        r, c = cells[int(np.argmin(d))]  # argwhere is row-major: ties to the lowest row, col
        return int(r), int(c)


@functools.lru_cache(maxsize=64)
def _draw(family: ScenarioFamily, seed: int) -> Scenario:
    seed = integer(f"scenario family {family.name!r} seed", seed, low=0, error=ScenarioError)
    rng = np.random.default_rng(seed)
    kind = family.kinds[int(rng.integers(len(family.kinds)))]
    rows = int(rng.integers(family.rows[0], family.rows[1] + 1))
    cols = int(rng.integers(family.cols[0], family.cols[1] + 1))
    params = dict(ROOMS_PARAMS)
    if kind == "halls":
        n_halls = int(rng.integers(family.n_halls[0], family.n_halls[1] + 1))
        params = {**HALLS_PARAMS, "n_halls": n_halls}
    spec = map_spec(kind, rows, cols, seed, **params)
    oc = family._oc(from_spec(spec).free, rng)
    kw = family.scenario_fields  # never map, oc, name or seed (checked by the family)
    kw["map"], kw["oc"], kw["name"], kw["seed"] = spec, oc, f"{family.name}-s{seed}", seed
    return Scenario(**kw)


#: Families by name, for ``--scenario NAME`` (:func:`load_source`).
FAMILIES: dict[str, ScenarioFamily] = {"generated": ScenarioFamily()}

EpisodeSource = Scenario | ScenarioFamily
"""What an evaluation or a training run plays: one scenario, or a family (a map per seed)."""


def load_source(
    name_or_path: str | Path | EpisodeSource, **overrides: Unpack[ScenarioFields]
) -> EpisodeSource:
    """A family by name (:data:`FAMILIES`), else :func:`gatherzoo.scenario.config.load_scenario`."""
    if isinstance(name_or_path, ScenarioFamily):
        return name_or_path.replace(**overrides) if overrides else name_or_path
    if isinstance(name_or_path, str) and name_or_path in FAMILIES:
        family = FAMILIES[name_or_path]
        return family.replace(**overrides) if overrides else family
    return load_scenario(name_or_path, **overrides)


def scenario_for(source: EpisodeSource, seed: int) -> Scenario:
    """The scenario of the episode with reset seed ``seed``: the family's draw, or the one."""
    return source.draw(seed) if isinstance(source, ScenarioFamily) else source
