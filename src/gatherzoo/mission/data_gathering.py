"""``gatherzoo/DataGathering-v0``: multi-robot on-demand data gathering with periodic upload.

A PettingZoo ``ParallelEnv`` of the mission of Marchukov and Montano (PAAMS 2019), Sect. 3.1,
6.2 and 7: an operation centre (OC) keeps M data requests open at goal cells of a grid map; N
robots, workers and collectors, gather the data and bring it to the OC within a limited
communication range. The paper's planner runs in it as an expert policy and learned policies
are scored under the same reward.

=====================  ==================================================================
Import                 ``gatherzoo.data_gathering_v0.parallel_env(scenario="tiny", **kw)``
                       (``env()`` AEC, ``raw_env``), ``gatherzoo.parallel_env(...)``,
                       ``pettingzoo.make("parallel", "gatherzoo/DataGathering-v0")``
Agents                 ``agent_0`` ... ``agent_{N-1}`` (N = ``n_agents``), all act every step
Actions                ``Discrete(9)``: 0 stay, 1..8 moves N, NE, E, SE, S, SW, W, NW
Observation            ``Dict(observation=Box(-1, 1, (5*(2r+1)^2 + 19 + 5K,), float32),
                       action_mask=Box(0, 1, (9,), int8))``
State                  ``Box(0, 1, (9N + 5M + 1,), float32)``
Reward                 shared by the team, paid at each delivery (see "Reward")
Episode end            truncation (never termination) at ``t_mission``
=====================  ==================================================================

Rules
-----
**Time and motion.** All agents start on the OC cell at t = 0. A step lasts ``dt`` seconds
(scenario field; default ``1 / speed``, one orthogonal cell per step; ``dt > 1 / speed`` is
refused because an agent moves at most one cell per step). A move lasts ``length / speed``
seconds: 1 cell orthogonally, sqrt(2) diagonally. The agent stays on its cell, *in transit*,
until the move is complete and then appears on the new cell at the end of that step; time left
in the step of arrival carries into an immediately following move (not into a stay), so an
agent that follows an FMM path of length L arrives at a time in ``[L / speed, L / speed +
dt)``. While in transit only action 0 is allowed. A move is masked when it ends on an
obstacle, off the map or off the mission space (the free region 4-connected to the OC), and a
diagonal when both cells beside the corner it cuts are blocked. Agents do not collide: any
number of them may share a cell.

**Roles.** Each agent is a worker or a collector, set at reset (option ``roles`` or
``n_collectors``; default the scenario's ``n_collectors``, else 0; the *last* ``n_collectors``
agents are collectors). Roles are observed (feature ``role``) and never rename agents. At
least one agent must be a worker. Only workers gather (the paper's collectors only relay).

**Requests.** The OC keeps exactly M (``n_goals``) requests outstanding. Each is issued at a
mission cell drawn uniformly, with the episode's request stream, among the cells that hold no
other open request (so a cell holds at most one), and stamped with its request time. When the
OC receives the data of m requests it issues m new ones at that instant. A request is *open*
until gathered, then *taken* (its package is held by an agent) until delivered.

**Gathering.** A resting (not in transit) enabled worker on an open request claims it if no
one else does (lowest agent index first) and holds the request's data package once it has
rested on that cell for ``ceil(t_gather / dt)`` steps, counted from the latest of its
arrival, the request's issue and the moment the previous claimant left (so ``t_gather = 0``
gathers on arrival). Starting a move or being disabled resets the progress and frees the
claim.

**Links.** Two parties (agent-agent, agent-OC) can communicate when the Euclidean distance
between their cell centres is at most ``d_com`` and :func:`gatherzoo.grid.links.line_of_sight`
between the centres is clear on the map's obstacles. Disabled agents have no links. Links are
sampled at step ends (after motion).

**Transmission.** Scenario field ``tx_mode`` says how ``t_tx`` reads. Under ``"package"``
(default) a sender passes one package at a time, the oldest it holds (earliest request time,
then lowest slot). Under ``"batch"`` a transmission carries every package the sender holds
when it starts: all cross together after one ``t_tx`` of unbroken contact, a broken link
loses none of them (they all stay with the sender), and packages the sender gets while its
batch is in flight wait for the next batch. Receiver choice when a transmission starts: the
OC if linked, else (workers only, and not those of reset option ``direct``) the nearest
linked enabled collector (Euclidean, ties to the lowest index). Workers send to a collector
or the OC, collectors to the OC only, so a package is relayed at most once (as in the
paper); workers never send to workers. The package (or batch) crosses after
``ceil(t_tx / dt)`` further steps in which the same link holds at every step end; a broken
link resets the transmission and the packages stay with their sender, which picks a receiver
again at the same instant. A transmission in progress is not switched to a better receiver.
A sender that completes a transmission may start the next at the same instant; with
``t_tx = 0`` each sender passes at most one package (one batch) per step.

**Delivery.** When the OC receives a package its ``tau = t_delivery - t_request`` is recorded
in the ledger and a new request replaces it.

**Faults.** Option ``faults`` disables an agent from a time on: from the first step end at
or after that time it stops (a move in progress is abandoned; it stays on its cell), does
not gather and has no links; its packages stay counted as held (and are never delivered).
It stays in ``agents`` (a live agent whose only allowed action is stay, feature
``disabled`` = 1) and the episode goes on.

**End.** All agents are truncated at the first step end ``t >= t_mission`` (or after
``max_cycles`` steps when that argument is given); ``agents`` is then empty and a further
``step`` raises :class:`EpisodeEndedError`.

Reward
------
Each delivery with ``tau = t_delivery - t_request`` pays every agent ``(1/M) * (beta + alpha
* max(0, 1 - tau / T_ref))``; ``T_ref`` is the scenario field ``t_ref`` (default twice the
largest FMM travel time from the OC). The episode return is ``beta * M_d / M + alpha * (M_d /
M) * (1 - mean tau / T_ref)`` whenever no ``tau`` exceeds ``T_ref``. Eq. (5) normalises ``T_c`` and
``M_d`` by their maxima over the *compared plans*; we use the fixed ``T_ref`` and ``M``
instead so that an episode has a return of its own; :func:`gatherzoo.mission.reward.eq5_utilities`
recomputes eq. (5) over a set of episode summaries (:mod:`gatherzoo.mission.reward`).

Observations, state, actions
----------------------------
See :mod:`gatherzoo.mission.observation` for every channel and feature (an egocentric window of
radius ``r`` = ``obs_radius`` or ``ceil(d_com)`` with planes blocked / open requests / other
workers / other collectors / OC, then role, disabled, in transit, packages held, gathering and
transmission progress, links, time left, own position, direction and FMM travel time to the
OC, the K = ``k_requests`` nearest open requests and the nearest collector) and for the global
``state()``. ``observation_space(agent)`` and ``action_space(agent)`` return the same object
on every call.

**Masked actions** (``masked_action`` argument). ``"stay"`` (default): a masked action is a
no-op, the agent stays (action 0) and the count in its info ``masked_actions`` (and in the
episode summary) goes up by one; nothing is printed, so a policy that ignores the mask (plain
PPO, PettingZoo's test utilities, which sample without it) can still run. ``"warn"``: the same,
plus a ``UserWarning`` naming every masked action of the step (for debugging; it floods a
training run). ``"raise"``: :class:`ActionError` naming the agent, the action and why it is
masked, the state left as it was (the strict option for checking a policy). An action is an
``int`` or numpy integer in ``[0, 8]``, or an integer array of size 1 (shape ``()`` or
``(1,)``, as AgileRL sends); anything else (bool, float, string, a longer array) raises
:class:`ActionError` whatever ``masked_action`` says.

Reset options
-------------
``roles``
    a sequence of N role names (``"worker"``/``"collector"``, or :class:`Role`), or a mapping
    ``{agent: role}`` (agents not named are workers).
``n_collectors``
    an int in ``[0, N-1]``: the last ones are collectors (not together with ``roles``).
``direct``
    N bools or ``{agent: bool}`` (default all False): workers that send to the OC only, never
    to a collector they pass: the workers that a plan's ``P_cw`` pairs with the OC (Sect.
    3.1). Without it a worker hands its packages to any collector it is linked with; the
    expert sets it from its plan, learned policies leave it off.
``positions``
    N cells ``(row, col)`` or ``{agent: cell}`` (others start on the OC); mission cells only.
``requests``
    cells for the requests in issue order: the first M are the initial requests (distinct),
    later ones are used for the replacements (one that holds an open request when its turn
    comes is skipped); once the list is used up cells are drawn at random.
``faults``
    ``{agent: time_s}`` or ``[(agent, time_s), ...]``: when each agent is disabled, at most
    one entry per agent (a second one is refused, naming the agent); a time of ``inf`` means
    never (the agent does not fail), as for an agent left out.

Unknown option keys are ignored with a ``UserWarning`` (PettingZoo's conformance test passes
``{"options": 1}``); bad values raise :class:`OptionError` and leave the env as it was.

Arguments
---------
``scenario`` (a :class:`~gatherzoo.scenario.config.Scenario`, a name in ``envs/`` or a TOML path;
default ``"tiny"``), ``render_mode`` (``None``, ``"rgb_array"``, ``"ansi"``, ``"human"``),
``masked_action`` (``"stay"``, ``"warn"`` or ``"raise"``, see "Masked actions"), ``max_cycles``
(optional step cap; PettingZoo's ``max_cycles_test`` passes ``max_cycles=4`` to ``env()`` and
``parallel_env()`` of :mod:`gatherzoo.data_gathering_v0`), ``mask_in_infos`` (``False``; when
``True`` each info also holds ``action_mask``, the same int8 array as the observation's, for
clients that read masks from infos such as AgileRL), ``render_scale`` (pixels per cell of the
frames, :mod:`gatherzoo.mission.render`; an optional plan overlay with
:meth:`DataGatheringEnv.set_overlay`, kept across resets), and any scenario field as a keyword
override (``map=``, ``oc=``, ``n_agents=`` ...).

Metrics (``infos``)
-------------------
Each agent's info dict has the same keys at every step of an episode, reset included, and
every value is a Python ``int``, ``float`` or ``bool`` or a small numpy array (never ``None``,
never a nested dict), so clients that turn infos into tensors (TorchRL) or compare them
(PettingZoo's seed tests) take them as they are. Team metrics, the same in every agent's info:

=========================  ==============================================================
``t``, ``step``            elapsed seconds (float), steps taken (int)
``deliveries``             packages received by the OC so far (int)
``t_refresh``              the executed ``T_refresh`` so far, seconds (float; 0.0 while no
                           agent has two upload sessions); see "Refresh time" below
``mean_tau``               mean ``tau = t_delivery - t_request`` of those deliveries, seconds
                           (float; 0.0 while ``deliveries`` is 0)
``open_requests``          requests not yet gathered (int)
``open_age_mean``          mean age of those, seconds (float; 0.0 while ``open_requests``
                           is 0)
``outstanding_age_mean``   mean age of all M undelivered requests, seconds (float)
``held``                   packages held per agent (int64 array of shape ``(N,)``)
``held_total``             their sum (int)
``in_flight``              transmissions in progress (int; a batch counts once)
=========================  ==============================================================

**Refresh time.** The paper's ``T_refresh`` (Sect. 3.1) is "the mean time of the collectors
T_c and of the workers that transmit directly to the OC": a mean of *periods*, not of the
per-request ``tau`` (which the env reports as ``mean_tau`` and pays in the reward). The env
measures it from the OC's side, without knowing any plan, so that the planner and learned
policies are measured alike:

* An **upload session** of agent ``i`` is a maximal run of consecutive step ends at which
  ``i`` is enabled and inside the OC's link area, in which the OC receives at least one
  package from ``i``. Its time is that of the last package the OC receives from ``i`` in the
  run (for a collector that then leaves, its departure from the OC).
* An **uploader** is an agent with at least two upload sessions in the episode so far; its
  period is the mean interval between its consecutive sessions, ``(t_last - t_first) /
  (sessions - 1)``. An agent with one session has no interval yet and does not count. Which
  agents these are follows from what the team does, with no plan needed: for the expert
  they are its collectors and its direct workers (plus a collector's worker that reached the
  OC itself twice, after missing its collector); for a learned policy, whoever uploads.
* ``t_refresh`` is the mean of the uploaders' periods, each counted once (the planner's
  default ``weighting="uploaders"``); ``episode_summary(weighting="packages")`` weighs each
  by its packages per session, as the planner's ``"packages"`` option weighs by packages
  per cycle.

Per agent: ``masked_actions`` (int), how many of this agent's actions in the episode were
masked and replaced by stay; with ``mask_in_infos=True`` also ``action_mask`` (int8 array of
shape ``(9,)``). Absent values are 0.0 with a count of 0 beside them rather than NaN, because
NaN never equals itself and PettingZoo's ``parallel_seed_test`` compares infos with ``==``.

**Episode summary.** :meth:`DataGatheringEnv.episode_summary` (reach it through wrappers as
``env.unwrapped.episode_summary()``) returns the summary of the episode so far, at any time
after a reset: ``ended`` (whether the episode is over), ``t``, ``steps``, ``deliveries``,
``t_refresh`` (``None`` without an uploader) with ``t_refresh_weighting``, ``uploaders``
(agent indices), ``upload_sessions`` and ``upload_periods`` (per agent; ``None`` for an agent
that is not an uploader), ``mean_tau`` and ``max_tau`` (``None`` before the first delivery:
the summary is a report, written to JSON, not an info), ``return`` and its two terms
``delivery_term`` and ``refresh_term`` (the latter from ``mean_tau``, as the reward pays),
``t_ref``, ``relayed`` packages, ``gathered_by_agent``, ``held_at_end``, ``open_at_end``,
``n_collectors``, ``disabled`` agents, ``masked_actions`` (per agent) and
``masked_actions_total``. Infos never carry it (a key present only on the last step breaks
clients that fix the info layout at reset). (Nothing is named ``episode``: that key means
Monitor statistics to SB3 and Gymnasium.) The records are typed in
:mod:`gatherzoo.mission.records` (``AgentObservation``, ``Info``, ``InfoWithMask``,
``EpisodeSummary``).

What policies may read besides observations
-------------------------------------------
:meth:`DataGatheringEnv.snapshot` returns a read-only :class:`~gatherzoo.mission.world.Snapshot`:
the OC's *broadcast* (the M outstanding requests: cell, request time, id, whether already
taken) and the team's *telemetry* (each agent's cell, role, enabled flag, in-transit flag,
packages held, claimed request, transmission target). :attr:`DataGatheringEnv.layout` holds
the static map data (mission mask, FMM field and descent actions towards the OC, OC link
area). Observations are per-agent local sensing; the snapshot is what a centralised planner
(the paper's, which plans at the OC) or a scripted policy is allowed to know.

Determinism
-----------
``reset(seed)`` makes a ``SeedSequence`` from which each episode spawns its request stream
and the seeds of the agents' action and observation spaces; ``reset()`` without a seed spawns
the next episode of the same sequence (the first one uses the scenario's ``seed``). Same seed
and actions, same episode, step for step.

Clients
-------
PettingZoo's test utilities pass on default settings. Stable-Baselines3 runs through
:mod:`gatherzoo.learning.sb3` (parameter sharing, ``action_masks()`` for MaskablePPO; plain PPO
too), RLlib through :mod:`gatherzoo.learning.rllib` (RLlib's observation keys, a masked PPO config),
TorchRL's ``PettingZooWrapper`` on the ``ParallelEnv`` and Tianshou's ``PettingZooEnv`` on the AEC
``env()`` as they are (``docs/clients.md`` has a runnable snippet for each).

Wrappers
--------
``env()`` is the AEC env as PettingZoo's own environments build theirs: :func:`raw_env`
(``parallel_to_aec_wrapper`` over the ``ParallelEnv``), then ``AssertOutOfBoundsWrapper``
(an action outside ``Discrete(9)`` is an error) and ``OrderEnforcingWrapper`` (``step``
before ``reset`` is an error). The usual wrappers that do not apply:

* ``TerminateIllegalWrapper`` reads ``_cumulative_rewards`` and the legal moves of the
  agent selected, and ends the game on an illegal move: an AEC-native board game's rule.
  Here the team acts in parallel, a masked move is a counted no-op (``masked_action``), and
  the converted env keeps no ``_cumulative_rewards`` of its own: wrapped, ``env()`` runs until
  the first masked move, which ends in an ``AttributeError`` (pettingzoo 1.28). For the strict
  rule, ``masked_action="raise"`` refuses a masked move with an
  :class:`ActionError` and leaves the state as it was.
* ``CaptureStdoutWrapper`` turns a ``"human"`` render that prints text into ``"ansi"``; the
  env renders ``"ansi"`` itself and its ``"human"`` mode opens a window.
* ``ClipOutOfBoundsWrapper`` is for ``Box`` actions.

Version
-------
``DataGathering-v0``, in gatherzoo 0.1.0: the env as this page describes it. A change to the
rules, spaces, options, metrics or reward that alters what an episode does or reports comes
with a new version, ``DataGathering-v1``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, get_args

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv

from gatherzoo.grid.arrays import Float32Array, IntArray
from gatherzoo.mission import ENV_ID
from gatherzoo.mission.actions import ActionParser
from gatherzoo.mission.errors import EpisodeEndedError, OptionError
from gatherzoo.mission.layout import Layout, get_layout
from gatherzoo.mission.observation import (
    ObservationSpec,
    build_observations,
    build_state,
    observation_space,
    state_space,
)
from gatherzoo.mission.options import ResetOptionParser
from gatherzoo.mission.overlay import Overlay, check_overlay
from gatherzoo.mission.records import (
    ActionLike,
    AgentObservation,
    EnvArguments,
    EpisodeSummary,
    Info,
    Infos,
    InfoWithMask,
    MaskedAction,
    Observations,
    RenderMode,
)
from gatherzoo.mission.reward import default_t_ref
from gatherzoo.mission.world import Snapshot, World
from gatherzoo.scenario.config import Scenario, ScenarioFields, load_scenario
from gatherzoo.scenario.utility import WEIGHTINGS, Weighting
from gatherzoo.utils.checks import fail, integer, one_of

if TYPE_CHECKING:  # typing.Unpack is 3.11+; the checker reads typing_extensions for 3.10
    from typing_extensions import Unpack

    from gatherzoo.mission.render import HumanWindow

__all__ = ["ENV_ID", "DataGatheringEnv", "env", "parallel_env"]

_RENDER_MODES: list[RenderMode] = list(get_args(RenderMode))
_RENDER_FPS = 10


class DataGatheringEnv(ParallelEnv[str, AgentObservation, np.int64]):
    """The data-gathering mission as a PettingZoo ``ParallelEnv``; see the module docstring."""

    # An instance attribute in pettingzoo's ParallelEnv, so not a ClassVar here.
    metadata: dict[str, object] = {  # noqa: RUF012
        "name": "gatherzoo/DataGathering-v0",
        "render_modes": _RENDER_MODES,
        "render_fps": _RENDER_FPS,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: Scenario | str | Path = "tiny",
        render_mode: RenderMode | None = None,
        *,
        masked_action: MaskedAction = "stay",
        max_cycles: int | None = None,
        render_scale: int | None = None,
        mask_in_infos: bool = False,
        **overrides: Unpack[ScenarioFields],
    ) -> None:
        one_of("render_mode", render_mode, (None, *_RENDER_MODES))
        one_of("masked_action", masked_action, get_args(MaskedAction))
        if not isinstance(mask_in_infos, bool):  # one_of would let 1 and 0 pass as True, False
            fail("mask_in_infos", mask_in_infos, "True or False")
        max_cycles = integer("max_cycles", max_cycles, low=1, optional=True)
        render_scale = integer("render_scale", render_scale, low=1, optional=True)
        sc = load_scenario(scenario, **overrides)
        self.scenario: Scenario = sc
        self.render_mode: RenderMode | None = render_mode
        self.max_cycles = max_cycles
        self.mask_in_infos = mask_in_infos
        self.layout: Layout = get_layout(sc.grid, sc.oc, float(sc.d_com), sc.window_radius)
        t_ref = (
            sc.t_ref if sc.t_ref is not None else default_t_ref(self.layout.oc_time_max, sc.speed)
        )
        self.world = World(sc, self.layout, t_ref)
        n = sc.n_agents
        self.possible_agents = [f"agent_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._options = ResetOptionParser(sc, self.layout, self.possible_agents)
        self._actions = ActionParser(self.possible_agents, masked_action)
        self.obs_spec = ObservationSpec(radius=sc.window_radius, k_requests=sc.k_requests)
        self._obs_spaces = {a: observation_space(self.obs_spec) for a in self.possible_agents}
        self._act_spaces: dict[str, spaces.Discrete[np.int64]] = {
            a: spaces.Discrete(9) for a in self.possible_agents
        }
        self.state_space = state_space(n, sc.n_goals)
        self._root: np.random.SeedSequence | None = None
        self._started = False
        self._masks = np.zeros((n, 9), dtype=np.int8)
        self._stale = False  # observations (masks) not built since the last advance()
        self._masked_counts = np.zeros(n, dtype=np.int64)
        self._renderer: HumanWindow | None = None
        self.render_scale = render_scale
        self._overlay: Overlay | None = None

    # ------------------------------------------------------------------------------ spaces
    # gymnasium's Dict space is typed as sampling dict[str, Any], not our AgentObservation.
    def observation_space(self, agent: str) -> spaces.Dict:  # type: ignore[override]
        return self._obs_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Discrete[np.int64]:
        return self._act_spaces[self._check_agent(agent)]

    def _check_agent(self, agent: str) -> str:
        return one_of("unknown agent", agent, self._index, KeyError)

    @property
    def masked_action(self) -> MaskedAction:
        """What a masked action does: ``"stay"``, ``"warn"`` or ``"raise"`` (settable)."""
        return self._actions.mode

    @masked_action.setter
    def masked_action(self, mode: MaskedAction) -> None:
        self._actions.mode = one_of("masked_action", mode, get_args(MaskedAction))

    @property
    def t_ref(self) -> float:
        return self.world.t_ref

    @property
    def unwrapped(self) -> DataGatheringEnv:  # typed: env.unwrapped.episode_summary() checks
        return self

    # ------------------------------------------------------------------------------- reset
    # PettingZoo declares infos as dict[str, dict[str, Any]]; ours are the Info TypedDict (a
    # Mapping, not a dict subtype), hence the ignores of reset and step.
    def reset(  # type: ignore[override]
        self, seed: int | None = None, options: Mapping[str, object] | None = None
    ) -> tuple[Observations, Infos]:
        seed = integer("reset seed", seed, low=0, optional=True, error=OptionError)
        roles, direct, positions, requests, faults = self._options.parse(options)
        if seed is not None:
            self._root = np.random.SeedSequence(int(seed))
        elif self._root is None:
            self._root = np.random.SeedSequence(int(self.scenario.seed))
        episode = self._root.spawn(1)[0]
        req_ss, space_ss = episode.spawn(2)
        if seed is not None:
            space_seeds = space_ss.generate_state(2 * len(self.possible_agents))
            for i, a in enumerate(self.possible_agents):
                self._act_spaces[a].seed(int(space_seeds[2 * i]))
                self._obs_spaces[a].seed(int(space_seeds[2 * i + 1]))
        rng = np.random.Generator(np.random.PCG64(req_ss))
        self.world.reset(rng, roles, direct, positions, requests, faults)
        self.agents = self.possible_agents[:]
        self._started = True
        self._masked_counts[:] = 0
        obs = self._observe()
        return obs, self._infos(self.agents)

    # -------------------------------------------------------------------------------- step
    def step(  # type: ignore[override]
        self, actions: Mapping[str, ActionLike]
    ) -> tuple[Observations, dict[str, float], dict[str, bool], dict[str, bool], Infos]:
        if not self._started:
            raise EpisodeEndedError("step() called before reset()")
        if not self.agents:
            raise EpisodeEndedError(
                f"step() called after the episode ended at t = {self.world.t:g} s; call reset()"
            )
        if self._stale:
            self._observe()
        acts = self._actions.parse(
            actions, self.agents, self._masks, self.world, self._masked_counts
        )
        reward = self.world.step(acts)
        world = self.world
        trunc = world.done or (self.max_cycles is not None and world.k >= self.max_cycles)
        agents = self.agents
        obs = self._observe()
        rewards = dict.fromkeys(agents, reward)
        terms = dict.fromkeys(agents, False)
        truncs = dict.fromkeys(agents, trunc)
        infos = self._infos(agents)
        if trunc:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def advance(self, acts: IntArray) -> tuple[float, bool]:
        """One step of ``step()``'s rules without its dicts or observations: ``(reward,
        truncated)``. For a driver whose ``(N,)`` int64 actions are all allowed by the masks
        (none is checked or counted); :meth:`infos` gives the step's infos."""
        if not self.agents:
            raise EpisodeEndedError("advance() called before reset() or after the episode ended")
        reward = self.world.step(acts)
        world = self.world
        trunc = world.done or (self.max_cycles is not None and world.k >= self.max_cycles)
        self._stale = True
        if trunc:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return reward, trunc

    def observations(self) -> Observations:
        """The observations ``step()`` would return now (built afresh; after :meth:`advance`)."""
        return self._observe()

    def infos(self, agents: list[str]) -> Infos:
        """The infos ``step()`` would give ``agents`` now (after :meth:`advance`)."""
        if self._stale and self.mask_in_infos:
            self._observe()
        return self._infos(agents)

    def _infos(self, agents: list[str]) -> Infos:
        """Each agent's info: the team metrics, its masked-action count, maybe its mask."""
        # every key in the template: each copy is a plain copy
        template: Info = {**self.world.metrics(), "masked_actions": 0}
        counts = self._masked_counts.tolist()
        idx = self._index
        out: Infos = {}
        for a in agents:
            info = template.copy()
            info["masked_actions"] = counts[idx[a]]
            if self.mask_in_infos:
                with_mask: InfoWithMask = {**info, "action_mask": self._masks[idx[a]].copy()}
                info = with_mask
            out[a] = info
        return out

    def _observe(self) -> Observations:
        obs, masks = build_observations(self.world, self.obs_spec)
        self._masks = masks
        self._stale = False
        return {
            a: {"observation": o, "action_mask": m}
            for a, o, m in zip(self.possible_agents, list(obs), list(masks))
        }

    # ------------------------------------------------------------------------ read access
    def state(self) -> Float32Array:
        if not self._started:
            raise EpisodeEndedError("state() called before reset()")
        return build_state(self.world)

    def snapshot(self) -> Snapshot:
        """The OC's broadcast and the team telemetry, read-only (see the module docstring)."""
        if not self._started:
            raise EpisodeEndedError("snapshot() called before reset()")
        return self.world.snapshot()

    def episode_summary(self, weighting: Weighting = "uploaders") -> EpisodeSummary:
        """The summary of the episode so far, ``ended`` says whether it is over (see the module
        docstring, "Episode summary"); callable at any time after ``reset()``. ``weighting``
        averages the uploaders' periods into ``t_refresh`` (``"uploaders"`` or
        ``"packages"``, the planner's option)."""
        if not self._started:
            raise EpisodeEndedError("episode_summary() called before reset()")
        one_of("weighting", weighting, WEIGHTINGS)
        counts = self._masked_counts
        return {
            "ended": not self.agents,
            **self.world.summary(weighting),
            "masked_actions": tuple(counts.tolist()),
            "masked_actions_total": int(counts.sum()),
        }

    # ------------------------------------------------------------------------------ render
    def render(self) -> npt.NDArray[np.uint8] | str | None:
        if self.render_mode is None:
            warnings.warn(
                "render() called with render_mode None; pass render_mode='rgb_array', 'ansi' "
                "or 'human'",
                UserWarning,
                stacklevel=2,
            )
            return None
        if not self._started:
            raise EpisodeEndedError("render() called before reset()")
        from gatherzoo.mission import render as _render

        if self.render_mode == "ansi":
            return _render.ansi(self.world)
        frame = _render.rgb_frame(self.world, self.render_scale, self._overlay)
        if self.render_mode == "rgb_array":
            return frame
        if self._renderer is None:
            self._renderer = _render.HumanWindow(_RENDER_FPS)
        self._renderer.show(frame)
        return None

    def set_overlay(self, overlay: Overlay | None) -> None:
        """Plan layers (:class:`gatherzoo.mission.overlay.Overlay`) for the frames; None: off."""
        self._overlay = check_overlay(overlay, self.layout)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def parallel_env(
    scenario: Scenario | str | Path = "tiny",
    render_mode: RenderMode | None = None,
    **kw: Unpack[EnvArguments],
) -> DataGatheringEnv:
    """A :class:`DataGatheringEnv`; ``kw`` takes env arguments and scenario field overrides."""
    return DataGatheringEnv(scenario, render_mode, **kw)


def raw_env(
    scenario: Scenario | str | Path = "tiny",
    render_mode: RenderMode | None = None,
    **kw: Unpack[EnvArguments],
) -> AECEnv[str, AgentObservation, np.int64 | None]:
    """The AEC env: the ``ParallelEnv`` through PettingZoo's ``parallel_to_aec_wrapper``,
    with no other wrapper (see "Wrappers")."""
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    # pettingzoo types the converter's input as taking None actions (the AEC's dead steps).
    return parallel_to_aec_wrapper(parallel_env(scenario, render_mode, **kw))  # type: ignore[arg-type]


def env(
    scenario: Scenario | str | Path = "tiny",
    render_mode: RenderMode | None = None,
    **kw: Unpack[EnvArguments],
) -> AECEnv[str, AgentObservation, np.int64 | None]:
    """The AEC env with PettingZoo's usual wrappers: ``AssertOutOfBoundsWrapper``, then
    ``OrderEnforcingWrapper`` (see "Wrappers")."""
    from pettingzoo.utils.wrappers import AssertOutOfBoundsWrapper, OrderEnforcingWrapper

    return OrderEnforcingWrapper(AssertOutOfBoundsWrapper(raw_env(scenario, render_mode, **kw)))
