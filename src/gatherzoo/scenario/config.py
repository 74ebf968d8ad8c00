"""Scenarios: one frozen, keyword-only, validated mission config (paper Sect. 3.1 and 7).

Defaults are the paper's experiment (Sect. 7): N = 20 agents, M = 100 goals, ``d_com`` = 10
cells, 2 cells/s, 5 s of gathering per goal, 1 s of transmission per package, a 1000 s mission,
``alpha = beta = 0.5``. Scenario files live in ``envs/NAME.toml`` with these field names as
keys; :func:`load_scenario` reads one by name or path and applies keyword overrides. A bad
value raises :class:`ScenarioError`, which names the field, the value and what is allowed.

Every check that depends only on the scenario runs when it is built, so that ``gatherzoo plan``
and the env refuse the same scenarios: types and ranges of the fields, ``alpha + beta = 1``,
``dt <= 1 / speed`` (an agent moves at most one cell a step), the map file (found and
readable), the OC (inside the map, on a free cell, in a region of at least 2 cells), at most
one request per mission cell (``n_goals``) and at most one worker segment per mission cell
(``n_agents``: Alg. 3 always evaluates ``N_c = 0``). A pinned ``n_collectors`` that leaves
Alg. 3 no feasible row (``N_c > (N - 1) / 2``) is allowed: the env can run such a team, and the
planner says so when asked for a plan.

Fields that the paper does not fix, and our defaults:

* ``dt`` -- seconds per env step; ``None`` means ``1 / speed`` (one orthogonal cell a step).
* ``t_ref`` -- the reward's refresh-time normaliser; ``None`` means twice the largest travel
  time from the OC over the mission space (see the env docstring).
* ``obs_radius`` -- radius of the egocentric observation window; ``None`` means ``d_com``.
* ``k_requests`` -- how many nearest open requests the observation lists.
* ``downsample`` -- coarsening factor applied to the map on load (for large real maps); the OC
  is given in coarse cells.
* ``max_mission_cells`` -- a larger mission space is refused at construction, before the env
  or the planner builds anything, with the estimated cost and the two ways out
  (:mod:`gatherzoo.scenario.size`; default 1,000,000).
* ``map`` -- a map file, a name in ``maps/``, or a generator spec ``mapgen:KIND:ROWSxCOLS:SEED
  ?param=value...`` (:mod:`gatherzoo.grid.mapgen`): a map made in memory from its text, so that a
  scenario on a generated map is still a plain value (the generated family of
  :mod:`gatherzoo.scenario.generated` draws such scenarios, one per seed).
* ``tx_mode`` -- how ``t_tx`` reads (Sect. 7: "the time to gather data at one goal is 5
  seconds and to transmit this data is 1 second"; eq. 6: "t_tx is the time to transmit the
  data of already collected information"). ``"package"`` (default): one package crosses per
  ``t_tx`` of unbroken contact. ``"batch"``: everything the sender holds when the
  transmission starts crosses after one ``t_tx``. :func:`transmission_time` is the time
  either reading needs for ``k`` packages; the env, the planner and the expert all use it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Literal, NoReturn, TypedDict, cast, get_args

import numpy as np

from gatherzoo.grid.arrays import BoolArray
from gatherzoo.grid.maps import GridMap, MapFormatError, load_map, mission_space, resolve_map_path
from gatherzoo.scenario.size import DEFAULT_MAX_MISSION_CELLS, coarser_factor, refusal
from gatherzoo.utils.checks import fail, integer, integer_pair, number, one_of
from gatherzoo.utils.project_files import project_folder

if TYPE_CHECKING:  # typing.Unpack is 3.11+; the checker reads typing_extensions for 3.10
    from typing_extensions import Unpack

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "ENVS_DIR",
    "TX_MODES",
    "Scenario",
    "ScenarioError",
    "ScenarioFields",
    "ScenarioValue",
    "TxMode",
    "list_scenarios",
    "load_scenario",
    "transmission_time",
]

TxMode = Literal["package", "batch"]
"""The reading of ``t_tx`` (see the module docstring)."""
TX_MODES: tuple[TxMode, ...] = get_args(TxMode)


def transmission_time(packages: float, t_tx: float, tx_mode: TxMode) -> float:
    """Seconds of unbroken contact that pass ``packages`` packages under ``tx_mode``.

    ``"package"``: ``packages * t_tx``; ``"batch"``: ``t_tx`` when there is anything to pass
    (0 for no package).
    """
    if tx_mode == "batch":
        return float(t_tx) if packages > 0 else 0.0
    return float(packages) * float(t_tx)


#: Scenario files shipped with the project: the top-level ``envs/`` of the repository, or its
#: copy inside an installed package (see :mod:`gatherzoo.utils.project_files`).
ENVS_DIR = project_folder("envs")


#: The prefix of a generator spec in the ``map`` field (:data:`gatherzoo.grid.mapgen.SPEC_PREFIX`;
#: a test keeps the two equal, mapgen is imported only when such a map is read).
MAP_SPEC_PREFIX = "mapgen:"

#: Slack of the checks on sums and products of float fields (alpha + beta, dt * speed).
_TOLERANCE = 1e-9
#: The fields that may be None (their meaning then is in the field's docstring).
_OPTIONAL = frozenset({"n_collectors", "dt", "t_ref", "obs_radius"})
#: The fields without a default: a scenario file must give them.
_REQUIRED = ("map", "oc")


class ScenarioError(ValueError):
    """A scenario field with a bad value; the message names field, value and allowed range."""


@functools.lru_cache(maxsize=32)
def _load_grid(path: str, mtime: float, factor: int) -> GridMap:
    return load_map(path).downsample(factor)


@functools.lru_cache(maxsize=32)
def _spec_grid(spec: str, factor: int) -> GridMap:
    from gatherzoo.grid.mapgen import from_spec

    return from_spec(spec).downsample(factor)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A mission: map, OC, team, and the paper's timing and utility parameters."""

    map: str
    """Path to a map file, the name of one in ``maps/`` (suffix optional), or a generator spec
    ``mapgen:...`` (:func:`gatherzoo.grid.mapgen.map_spec`)."""
    oc: tuple[int, int]
    """The operation centre's cell (row, col); must lie on a free cell."""
    name: str = "custom"
    """A label for reports."""
    n_agents: int = 20
    """N, the team size (workers plus collectors)."""
    n_goals: int = 100
    """M, the number of requests the OC keeps open."""
    n_collectors: int | None = None
    """N_c; None lets the planner decide (the env then uses 0 unless roles are given)."""
    d_com: float = 10.0
    """Communication range in cells (Euclidean, with line of sight)."""
    speed: float = 2.0
    """Robot speed in cells/s."""
    t_gather: float = 5.0
    """Seconds of staying on a goal to gather its data."""
    t_tx: float = 1.0
    """Seconds of unbroken contact to transmit one package (``tx_mode="package"``) or all
    the packages the sender holds (``"batch"``)."""
    tx_mode: TxMode = "package"
    """How ``t_tx`` reads: ``"package"`` (one package per ``t_tx``) or ``"batch"``."""
    t_mission: float = 1000.0
    """Mission length in seconds."""
    dt: float | None = None
    """Seconds per env step; None means 1 / speed."""
    alpha: float = 0.5
    """Weight of the refresh time in eq. (5)."""
    beta: float = 0.5
    """Weight of the deliveries in eq. (5); alpha + beta = 1."""
    seed: int = 0
    """Default seed for reset and planning."""
    t_ref: float | None = None
    """Reward normaliser of the refresh time (s); None: twice the largest OC travel time."""
    obs_radius: int | None = None
    """Observation window radius in cells; None means ceil(d_com)."""
    k_requests: int = 4
    """Number of nearest open requests listed in each observation."""
    downsample: int = 1
    """Factor applied to the map on load."""
    max_mission_cells: int = DEFAULT_MAX_MISSION_CELLS
    """A larger mission space is refused before anything is built (:mod:`.size`)."""
    source: Path | None = field(default=None, compare=False)
    """The TOML file this scenario came from, if any."""

    def __post_init__(self) -> None:
        def label(key: str) -> str:
            return f"scenario field {key!r} ="

        def bad(key: str, allowed: str) -> NoReturn:
            fail(label(key), getattr(self, key), allowed, ScenarioError)

        def whole(key: str, low: int, high: int | None = None) -> None:
            value, optional = getattr(self, key), key in _OPTIONAL
            integer(label(key), value, low=low, high=high, optional=optional, error=ScenarioError)

        def real(key: str, *, positive: bool, high: float | None = None) -> None:
            value, optional = getattr(self, key), key in _OPTIONAL
            number(
                label(key),
                value,
                low=0.0,
                high=high,
                positive=positive,
                optional=optional,
                error=ScenarioError,
            )

        if not isinstance(self.map, str | Path) or str(self.map) == "":
            bad("map", "a path to a map file or the name of a map in maps/")
        object.__setattr__(self, "map", str(self.map))
        if not isinstance(self.name, str) or self.name == "":
            bad("name", "a non-empty string")
        oc = integer_pair(self.oc)
        if oc is None:
            bad("oc", "a (row, col) pair of integers")
        object.__setattr__(self, "oc", oc)
        whole("n_agents", 1)
        whole("n_goals", 1)
        whole("n_collectors", 0, self.n_agents - 1)
        real("d_com", positive=True)
        real("speed", positive=True)
        real("t_gather", positive=False)
        real("t_tx", positive=False)
        one_of(label("tx_mode"), self.tx_mode, TX_MODES, ScenarioError)
        real("t_mission", positive=True)
        real("dt", positive=True)
        real("alpha", positive=False, high=1.0)
        real("beta", positive=False, high=1.0)
        if abs(self.alpha + self.beta - 1.0) > _TOLERANCE:
            raise ScenarioError(
                f"scenario fields 'alpha' = {self.alpha!r} and 'beta' = {self.beta!r}: "
                "expected alpha + beta = 1 (eq. 5)"
            )
        whole("seed", 0)
        real("t_ref", positive=True)
        whole("obs_radius", 1, 64)
        whole("k_requests", 0, 64)
        whole("downsample", 1, 64)
        if self.dt is not None and self.dt * self.speed > 1.0 + _TOLERANCE:
            bad(
                "dt",
                f"at most 1/speed = {1.0 / self.speed:g} s (an agent moves at most one cell "
                f"per step at speed {self.speed:g} cells/s)",
            )
        # The checks against the map: it loads here, so a missing or unreadable file fails
        # at construction, naming the field.
        try:
            grid = self.grid
        except MapFormatError as exc:
            raise ScenarioError(f"scenario field 'map' = {self.map!r}: {exc}") from None
        if not grid.free.any():
            where = grid.source if grid.source is not None else self.map
            bad("map", f"a map with free cells (every cell of {str(where)!r} is an obstacle)")
        r, c = oc
        if not (0 <= r < grid.rows and 0 <= c < grid.cols):
            bad("oc", f"a cell inside the {grid.rows}x{grid.cols} map {self.map!r}")
        if not grid.free[r, c]:
            bad("oc", f"a free cell of map {self.map!r} (this one is an obstacle)")
        whole("max_mission_cells", 2)
        cells = int(self.mission[0].sum())
        if cells > self.max_mission_cells:
            factor = coarser_factor(cells, self.max_mission_cells, self.downsample)
            raise ScenarioError(refusal(self, cells, factor, self._coarse_oc(factor)))
        if cells < 2:
            bad("oc", "a cell whose 4-connected free region has at least 2 cells")
        if self.n_goals > cells:
            bad(
                "n_goals",
                f"at most the {cells} cells of the mission space (one open request per cell)",
            )
        if self.n_agents > cells:
            bad(
                "n_agents",
                f"at most the {cells} cells of the mission space (Alg. 3 always tries "
                "N_c = 0, and Alg. 1 gives each of the N workers a segment of its own)",
            )

    def _coarse_oc(self, factor: int) -> tuple[int, int] | None:
        """The free cell nearest the OC on the map downsampled by ``factor`` (None if that
        map cannot be made: a downsampling that splits the free region is refused)."""
        try:
            if self.map.startswith(MAP_SPEC_PREFIX):
                coarse = _spec_grid(self.map, factor)
            else:
                coarse = _load_grid(str(self.map_path), self.map_path.stat().st_mtime, factor)
        except (MapFormatError, ValueError):
            return None
        free = np.argwhere(coarse.free)
        target = np.array(self.oc) * self.downsample // factor
        r, c = free[np.argmin(np.abs(free - target).sum(axis=1))]
        return int(r), int(c)

    # ---------------------------------------------------------------- derived
    @property
    def map_path(self) -> Path:
        """The map file (a :class:`ScenarioError` for a generator spec, which has none)."""
        if self.map.startswith(MAP_SPEC_PREFIX):
            raise ScenarioError(f"scenario field 'map' = {self.map!r}: a generated map, no file")
        base = self.source.parent if self.source is not None else None
        try:
            return resolve_map_path(self.map, base)
        except FileNotFoundError as exc:
            where = f" (in scenario file {str(self.source)!r})" if self.source is not None else ""
            raise ScenarioError(f"scenario field 'map' = {self.map!r}{where}: {exc}") from None

    @property
    def grid(self) -> GridMap:
        """The (downsampled) map; cached across scenarios that share the file or spec."""
        if self.map.startswith(MAP_SPEC_PREFIX):
            return _spec_grid(self.map, self.downsample)
        p = self.map_path
        return _load_grid(str(p), p.stat().st_mtime, self.downsample)

    @property
    def mission(self) -> tuple[BoolArray, int]:
        """``(mask, dropped)``: the free region 4-connected to the OC, and cells left out."""
        return _mission(self.grid, self.oc)

    @property
    def step_seconds(self) -> float:
        return float(self.dt) if self.dt is not None else 1.0 / float(self.speed)

    def steps(self, seconds: float) -> int:
        """Whole steps of ``dt`` that cover ``seconds`` (rounded up, 0 for 0 s): the env's timing
        rule for gathering, transmission and the mission's end, which plans follow too."""
        return max(0, math.ceil(seconds / self.step_seconds - _TOLERANCE))

    @property
    def window_radius(self) -> int:
        return int(self.obs_radius) if self.obs_radius is not None else math.ceil(self.d_com)

    def replace(self, **overrides: Unpack[ScenarioFields]) -> Scenario:
        """A copy with fields changed (validated again); unknown fields are rejected."""
        _check_names(overrides)
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict[str, ScenarioValue]:
        d: dict[str, ScenarioValue] = {
            f.name: getattr(self, f.name) for f in fields(self) if f.name != "source"
        }
        d["oc"] = list(self.oc)
        return d


@functools.lru_cache(maxsize=32)
def _mission(grid: GridMap, oc: tuple[int, int]) -> tuple[BoolArray, int]:
    mask, dropped = mission_space(grid.free, oc)
    mask.setflags(write=False)
    return mask, dropped


FIELD_NAMES = tuple(f.name for f in fields(Scenario) if f.name != "source")

#: A field's value as ``to_dict`` and ``parse_override`` give it (``oc`` as a list or tuple).
ScenarioValue = str | float | tuple[int, ...] | list[int] | None


class ScenarioFields(TypedDict, total=False):
    """The scenario fields as keyword overrides (``load_scenario(..., n_agents=12)``), typed
    as the fields of :class:`Scenario` (a test keeps the two lists equal)."""

    map: str
    oc: tuple[int, int]
    name: str
    n_agents: int
    n_goals: int
    n_collectors: int | None
    d_com: float
    speed: float
    t_gather: float
    t_tx: float
    tx_mode: TxMode
    t_mission: float
    dt: float | None
    alpha: float
    beta: float
    seed: int
    t_ref: float | None
    obs_radius: int | None
    k_requests: int
    downsample: int
    max_mission_cells: int


def _check_names(values: Mapping[str, object]) -> None:
    unknown = sorted(set(values) - set(FIELD_NAMES))
    if unknown:
        raise ScenarioError(
            f"unknown scenario field(s) {unknown}; expected some of {list(FIELD_NAMES)}"
        )


def list_scenarios() -> list[str]:
    """Names of the scenarios in ``envs/``."""
    return sorted(p.stem for p in ENVS_DIR.glob("*.toml"))


def load_scenario(
    name_or_path: str | Path | Scenario = "tiny", **overrides: Unpack[ScenarioFields]
) -> Scenario:
    """A scenario by name (``envs/NAME.toml``) or TOML path, with fields overridden.

    ``map`` paths in a TOML file are relative to that file, else names in ``maps/``.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path.replace(**overrides) if overrides else name_or_path
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_file():
            what = "is not a file" if p.exists() else "not found"
            raise ScenarioError(f"scenario file {str(p)!r} {what} (looked at {p.absolute()})")
    else:
        p = ENVS_DIR / f"{name_or_path}.toml"
        if not p.is_file():
            raise ScenarioError(
                f"scenario {str(name_or_path)!r} not found: expected a .toml path or one of "
                f"{list_scenarios()} (the scenarios in {ENVS_DIR})"
            )
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"scenario file {str(p)!r}: byte {exc.start} is not UTF-8 text; expected a TOML "
            "file of 'field = value' lines"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario file {str(p)!r}: invalid TOML ({exc})") from None
    data.setdefault("name", p.stem)
    _check_names(data)
    _check_names(overrides)
    if "map" in overrides:
        overrides["map"] = _override_map(overrides["map"], p.parent)
    data.update(overrides)
    missing = [key for key in _REQUIRED if key not in data]
    if missing:
        raise ScenarioError(
            f"scenario file {str(p)!r}: no {' and no '.join(repr(k) for k in missing)} field; "
            'expected a map and the OC\'s cell, e.g. map = "tiny" and oc = [2, 2]'
        )
    return Scenario(**data, source=p.resolve())


def _override_map(value: object, base: Path) -> str:
    """An overriding ``map`` for a scenario file in ``base``: looked up from the working folder
    and ``maps/`` (as typed on a command line), not from the file's folder; the value as
    given when both lookups agree (names in ``maps/``), else the path it names."""
    if (
        not isinstance(value, str | Path)
        or str(value) in ("", ".")
        or str(value).startswith(MAP_SPEC_PREFIX)
    ):
        return value  # type: ignore[return-value]  # the field's own check reports a bad one
    try:
        found = resolve_map_path(value)
    except (FileNotFoundError, MapFormatError) as exc:
        raise ScenarioError(f"scenario field 'map' = {str(value)!r} (an override): {exc}") from None
    try:
        same = resolve_map_path(value, base) == found
    except (FileNotFoundError, MapFormatError):
        same = False
    return str(value) if same else str(found)


def parse_override(text: str) -> tuple[str, ScenarioValue]:
    """Parse a command-line ``FIELD=VALUE`` (``oc=120,80``, ``n_collectors=none``)."""
    if "=" not in text:
        raise ScenarioError(f"--set {text!r}: expected FIELD=VALUE")
    key, raw = (s.strip() for s in text.split("=", 1))
    _check_names({key: None})
    kind = {f.name: str(f.type) for f in fields(Scenario)}[key]
    value: ScenarioValue
    if raw.lower() in ("none", "null") and "None" in kind:
        value = None
    elif key == "oc":
        try:
            value = tuple(int(v) for v in raw.split(","))
        except ValueError:
            raise ScenarioError(f"--set oc={raw!r}: expected ROW,COL integers") from None
    elif kind.startswith("int"):
        try:
            value = int(raw)
        except ValueError:
            raise ScenarioError(f"--set {key}={raw!r}: expected an integer") from None
    elif kind.startswith("float"):
        try:
            value = float(raw)
        except ValueError:
            raise ScenarioError(f"--set {key}={raw!r}: expected a number") from None
    else:
        value = raw
    return key, value


def parse_overrides(texts: Iterable[str]) -> ScenarioFields:
    """Repeated command-line ``FIELD=VALUE`` (:func:`parse_override`) as keyword overrides."""
    values = dict(parse_override(t) for t in texts)
    # Names are checked by parse_override and values when the scenario is built.
    return cast(ScenarioFields, values)
