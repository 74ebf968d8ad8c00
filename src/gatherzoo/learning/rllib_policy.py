"""RLlib policies saved for evaluation: export, a sha256 manifest, and a :class:`Policy` loader.

``train/rllib_ppo.py`` writes a full algorithm checkpoint (for ``--resume``) and, beside it, a
*policy directory*: only what acting needs, one RLModule checkpoint per policy id
(``worker/``, ``collector/`` or ``shared/``, as RLlib writes them under
``learner_group/learner/rl_module/``), ``gatherzoo.json`` (:class:`RLlibSettings`: the action
mode, the macro settings, the agent -> policy mapping; plain JSON) and ``MANIFEST.sha256``.

**Loading runs pickled code** (an RLModule checkpoint holds pickles of its class and
constructor arguments), so the rule of :mod:`gatherzoo.learning.saved` for SB3 zips holds here too:
:func:`check_manifest` recomputes the sha256 of every file against the manifest written at
save time and, where a model card ``DIR.md`` sits beside the directory (the Hugging Face form
of ``policies/``), compares the manifest's own sha256 with the card's ``sha256``. A missing
manifest, a file added, changed or missing, or a card that does not match raises
:class:`~gatherzoo.learning.saved.UntrustedPolicyError` unless ``trust=True`` (``--trust``).

:class:`RLlibPolicy` acts with each module's ``forward_inference`` (the masked logits'
argmax: deterministic) behind the one policy interface, so ``gatherzoo evaluate --policy
rllib:DIR`` runs the same seeds, reward and summary as every other policy. In macro mode it is
a :class:`~gatherzoo.learning.macro.policy.MacroPolicy` whose chooser asks each deciding agent's
module; the reset options fix the roles the modules were trained for (the scenario's
``n_collectors``, :func:`gatherzoo.learning.rllib.agent_roles`).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gatherzoo.learning.rllib import (
    ACTION_MODES,
    ActionMode,
    PolicyMapping,
    agent_roles,
    policy_map,
)
from gatherzoo.policies.base import Observations, Policy
from gatherzoo.policies.cards import UntrustedPolicyError, card_path, read_card, sha256_of
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import fail, one_of
from gatherzoo.utils.extras import require

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = [
    "MANIFEST",
    "PREFIX",
    "SETTINGS_FILE",
    "RLlibPolicy",
    "RLlibSettings",
    "check_fits",
    "check_manifest",
    "check_policy",
    "export_policy",
    "load_policy",
    "policy_dir",
    "write_manifest",
]

PREFIX = "rllib:"
"""``make_policy("rllib:DIR")`` and ``--policy rllib:DIR`` name a policy directory."""
MANIFEST = "MANIFEST.sha256"
SETTINGS_FILE = "gatherzoo.json"
_MODULES_IN_CHECKPOINT = Path("learner_group", "learner", "rl_module")


@dataclass(frozen=True)
class RLlibSettings:
    """What a policy directory needs to act, stored as JSON (no pickle)."""

    action_mode: ActionMode
    policies: dict[str, str]
    """Agent id -> policy id (a subdirectory holding that RLModule)."""
    roles: list[str]
    """Each agent's role label, in agent order, as in training (reset option ``roles``)."""
    scenario: str = "tiny"
    macro: dict[str, Any] = field(default_factory=dict)
    """:class:`~gatherzoo.learning.macro.controller.MacroConfig` fields (macro mode); without
    ``paths``, FMM paths (:func:`~gatherzoo.learning.macro.controller.saved_config`)."""

    @classmethod
    def of(
        cls,
        scenario: Scenario,
        action_mode: ActionMode,
        policies: PolicyMapping = "roles",
        macro: Mapping[str, Any] | None = None,
    ) -> RLlibSettings:
        """The settings of a run on ``scenario`` (its roles and agent -> policy mapping)."""
        return cls(
            action_mode=action_mode,
            policies=policy_map(scenario, policies),
            roles=[r.label for r in agent_roles(scenario).values()],
            scenario=scenario.name,
            macro=dict(macro or {}),
        )

    def __post_init__(self) -> None:
        one_of(f"{SETTINGS_FILE} action_mode", self.action_mode, ACTION_MODES)
        if len(self.roles) != len(self.policies):
            raise ValueError(
                f"{SETTINGS_FILE}: {len(self.roles)} roles for {len(self.policies)} agents"
            )


# ------------------------------------------------------------------------------- manifest
def _files(directory: Path) -> list[str]:
    return sorted(
        p.relative_to(directory).as_posix()
        for p in directory.rglob("*")
        if p.is_file() and p.name != MANIFEST and "__pycache__" not in p.parts
    )


def write_manifest(directory: str | Path) -> str:
    """Write ``MANIFEST.sha256`` (``sha256  path`` per file) and return the manifest's sha256."""
    d = Path(directory)
    lines = [f"{sha256_of(d / rel)}  {rel}" for rel in _files(d)]
    (d / MANIFEST).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return sha256_of(d / MANIFEST)


def check_manifest(directory: str | Path) -> str:
    """Verify a policy directory against its manifest (and card); return the manifest's hash.

    Raises :class:`~gatherzoo.learning.saved.UntrustedPolicyError` naming what does not match.
    """
    d = Path(directory)
    hint = "loading an RLlib checkpoint runs pickled code: pass trust=True (--trust) only for"
    manifest = d / MANIFEST
    if not manifest.is_file():
        raise UntrustedPolicyError(
            f"policy directory {str(d)!r}: no {MANIFEST} written at save time; {hint} a "
            "directory you trust"
        )
    listed: dict[str, str] = {}
    for n, line in enumerate(manifest.read_text(encoding="utf-8").splitlines(), 1):
        digest, sep, rel = line.partition("  ")
        if not sep or len(digest) != 64:
            raise UntrustedPolicyError(f"{str(manifest)!r} line {n}: expected 'SHA256  PATH'")
        listed[rel] = digest
    present = _files(d)
    extra = sorted(set(present) - set(listed))
    missing = sorted(set(listed) - set(present))
    changed = sorted(r for r in set(listed) & set(present) if sha256_of(d / r) != listed[r])
    if extra or missing or changed:
        raise UntrustedPolicyError(
            f"policy directory {str(d)!r} does not match {MANIFEST}: changed {changed}, added "
            f"{extra}, missing {missing}; {hint} files you trust"
        )
    digest = sha256_of(manifest)
    card = card_path(d)
    if card.is_file():
        expected = read_card(card).get("sha256")
        if expected != digest:
            raise UntrustedPolicyError(
                f"model card {str(card)!r}: sha256 {expected!r} is not the sha256 {digest} of "
                f"{str(manifest)!r}; {hint} files you trust"
            )
    return digest


# --------------------------------------------------------------------------------- export
def export_policy(checkpoint: str | Path, out: str | Path, settings: RLlibSettings) -> str:
    """Copy the RLModules of an algorithm checkpoint to the policy directory ``out``.

    ``out`` is replaced as a whole; returns the manifest's sha256 (the card's ``sha256``).
    """
    src = Path(checkpoint) / _MODULES_IN_CHECKPOINT
    ids = sorted(set(settings.policies.values()))
    for pid in ids:
        if not (src / pid).is_dir():
            raise FileNotFoundError(f"checkpoint {str(checkpoint)!r}: no RLModule {pid!r}")
    dst = Path(out)
    tmp = dst.with_name(dst.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for pid in ids:
        shutil.copytree(src / pid, tmp / pid)
    (tmp / SETTINGS_FILE).write_text(
        json.dumps(asdict(settings), indent=1, sort_keys=True) + "\n", encoding="utf-8"
    )
    digest = write_manifest(tmp)
    shutil.rmtree(dst, ignore_errors=True)
    tmp.rename(dst)
    return digest


def policy_dir(path: str | Path) -> Path:
    """The policy directory of ``path``: itself, or a training run's ``policy/``."""
    p = Path(str(path).removeprefix(PREFIX))
    if not p.is_dir():
        raise FileNotFoundError(f"RLlib policy {str(p)!r}: no such directory")
    if not (p / SETTINGS_FILE).is_file() and (p / "policy" / SETTINGS_FILE).is_file():
        p = p / "policy"
    if not (p / SETTINGS_FILE).is_file():
        raise ValueError(
            f"RLlib policy {str(p)!r}: no {SETTINGS_FILE} (expected a directory written by "
            "train/rllib_ppo.py: DIR or DIR/policy)"
        )
    return p


def read_settings(directory: str | Path) -> RLlibSettings:
    p = Path(directory) / SETTINGS_FILE
    try:
        raw = json.loads(p.read_text(encoding="utf-8"))
        return RLlibSettings(**raw)
    except (json.JSONDecodeError, TypeError) as exc:
        raise ValueError(f"{str(p)!r}: not RLlib policy settings ({exc})") from None


# ------------------------------------------------------------------------------- policy
class RLlibPolicy(Policy):
    """RLModules of a policy directory as a :class:`Policy` (see the module docstring)."""

    name = "rllib"

    def __init__(self, modules: Mapping[str, Any], settings: RLlibSettings, label: str) -> None:
        import torch

        self._torch = torch
        self.modules = dict(modules)
        self.settings = settings
        self.name = label  # type: ignore[misc]
        agents = list(settings.policies)
        self._agent_policy = [settings.policies[a] for a in agents]
        self._inner: Policy | None = None
        if settings.action_mode == "macro":
            from gatherzoo.learning.macro.controller import saved_config
            from gatherzoo.learning.macro.policy import MacroPolicy

            self._inner = MacroPolicy(self._choose, saved_config(settings.macro))
            self.observes = False

    def _logits(self, pid: str, obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        torch = self._torch
        batch = {
            "obs": {
                "observations": torch.as_tensor(np.asarray(obs, dtype=np.float32)),
                "action_mask": torch.as_tensor(np.asarray(masks, dtype=np.float32)),
            }
        }
        with torch.no_grad():
            out = self.modules[pid].forward_inference(batch)
        return np.asarray(out["action_dist_inputs"].numpy(), dtype=np.float64)

    def _decide(self, idx: np.ndarray, obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """Argmax of each agent's module over its masked logits, grouped by policy id."""
        out = np.zeros(len(idx), dtype=np.int64)
        pids = np.array([self._agent_policy[i] for i in idx.tolist()])
        for pid in np.unique(pids).tolist():
            rows = np.flatnonzero(pids == pid)
            logits = self._logits(pid, obs[rows], masks[rows])
            logits = np.where(masks[rows] > 0, logits, -np.inf)  # never a masked action
            out[rows] = logits.argmax(axis=1)
        return out

    def _choose(self, obs: np.ndarray, masks: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return self._decide(np.asarray(idx), obs, masks)

    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        n = len(self.settings.roles)
        if scenario.n_agents != n:
            raise ValueError(
                f"RLlib policy {self.name!r} was trained for {n} agents; scenario "
                f"{scenario.name!r} has n_agents = {scenario.n_agents}"
            )
        return {"roles": list(self.settings.roles)}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        if self._inner is not None:
            self._inner.reset(env, seed)
        self._agents = list(env.possible_agents)

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        if self._inner is not None:
            return self._inner.act(observations, infos)
        live = [a for a in self._agents if a in observations]
        idx = np.array([self._agents.index(a) for a in live], dtype=np.int64)
        obs = np.stack([observations[a]["observation"] for a in live])
        masks = np.stack([observations[a]["action_mask"] for a in live])
        acts = self._decide(idx, obs, masks)
        return {a: int(v) for a, v in zip(live, acts.tolist())}


def check_policy(path: str | Path, *, trust: bool = False) -> Path:
    """The policy directory of ``path`` (or ``rllib:path``), once its manifest (and the card
    beside it) match, unless ``trust``, and the ``train`` and ``ray`` extras that run it are
    installed (:class:`~gatherzoo.utils.extras.MissingExtraError` if not); nothing is
    unpickled."""
    d = policy_dir(path)
    if not trust:
        check_manifest(d)
    require(f"RLlib policy {str(d)!r}", "train", "ray")
    return d


def check_fits(path: str | Path, scenario: Scenario) -> None:
    """Refuse, before any episode, a policy directory trained for another team size than
    ``scenario``'s (its settings, read as JSON; nothing is unpickled)."""
    d = policy_dir(path)
    n = len(read_settings(d).roles)
    if scenario.n_agents != n:
        fail(
            f"RLlib policy {str(d)!r} on scenario {scenario.name!r}: n_agents",
            scenario.n_agents,
            f"{n}, the team it was trained for: add --set n_agents={n}, or use a policy "
            "trained for this team",
        )


def load_policy(path: str | Path, *, trust: bool = False) -> RLlibPolicy:
    """The policy directory ``path`` (or ``rllib:path``) as an :class:`RLlibPolicy`.

    The manifest (and the card beside the directory) is checked before any pickle is read,
    unless ``trust``.
    """
    d = check_policy(path, trust=trust)
    settings = read_settings(d)
    import torch
    from ray.rllib.core.rl_module.rl_module import RLModule

    torch.set_num_threads(1)
    modules = {}
    for pid in sorted(set(settings.policies.values())):
        module = RLModule.from_checkpoint((d / pid).resolve())  # RLlib reads a URI or abs path
        if isinstance(module, torch.nn.Module):  # a TorchRLModule: inference mode
            module.eval()
        modules[pid] = module
    label = d.parent.name if d.name == "policy" else d.name
    return RLlibPolicy(modules, settings, label=f"rllib:{label}")
