"""Saved learned policies: SB3 ``.zip`` files with their settings and a model card, and a loader.

A saved policy is ``NAME.zip`` (a MaskablePPO model saved by stable-baselines3, or a PPO one,
plus a ``gatherzoo.json`` member with the :class:`PolicySettings` it needs to run: algorithm,
action mode, macro settings, the scenario it was trained on) next to ``NAME.md``, a model card
in Hugging Face's form (YAML front matter, then prose).

**Loading is code execution**: an SB3 zip holds pickled objects. :func:`load_policy` reads
the card's ``sha256`` and compares it with the zip's before anything is unpickled; a missing
card, a card without a hash or a mismatch raises :class:`UntrustedPolicyError` unless
``trust=True`` (``--trust`` on the commands). :func:`gatherzoo.policies.make_policy` calls it
for any name that ends in ``.zip``.
"""

from __future__ import annotations

import base64
import contextlib
import json
import math
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from gatherzoo.learning.macro.controller import MacroConfig, saved_config
from gatherzoo.policies.base import Observations, Policy
from gatherzoo.policies.cards import UntrustedPolicyError, card_path, read_card, sha256_of
from gatherzoo.utils.checks import fail, one_of
from gatherzoo.utils.extras import require
from gatherzoo.utils.io import atomic_path

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.learning.geodesic import GeodesicFeatures
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.mission.records import AgentObservation
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "ALGORITHMS",
    "SETTINGS_MEMBER",
    "ActionMode",
    "Algorithm",
    "LearnedPolicy",
    "PolicySettings",
    "check_fits",
    "check_policy",
    "expected_sizes",
    "load_policy",
    "read_settings",
    "save_model",
]

ActionMode = Literal["macro", "primitive"]
#: SB3's algorithms for a masked discrete action: MaskablePPO reads the masks; PPO does not,
#: and a masked move it picks is the env's counted no-op (``masked_action="stay"``; primitive
#: mode only: the macro env refuses a masked choice).
Algorithm = Literal["MaskablePPO", "PPO"]
ALGORITHMS: tuple[Algorithm, ...] = ("MaskablePPO", "PPO")
SETTINGS_MEMBER = "gatherzoo.json"


@dataclass(frozen=True)
class PolicySettings:
    """What a saved policy needs to run, stored in its zip as JSON (no pickle)."""

    action_mode: ActionMode = "macro"
    scenario: str = "tiny"
    macro: dict[str, Any] = field(default_factory=dict)
    """:class:`MacroConfig` fields (macro mode); without ``paths``, FMM paths
    (:func:`saved_config`)."""
    roles: str = "scenario"
    """``"scenario"`` (the scenario's ``n_collectors``) or ``"workers"`` (every agent a worker)."""
    deterministic: bool = False
    """Act by the most probable action; default: sample it, seeded by the episode seed."""
    geodesic: bool = False
    """Primitive mode: observations carry :mod:`gatherzoo.learning.geodesic` request features."""
    algorithm: Algorithm = "MaskablePPO"
    """The SB3 class that saved the model (files without the key: MaskablePPO)."""

    def __post_init__(self) -> None:
        one_of("policy settings action_mode", self.action_mode, ("macro", "primitive"))
        one_of("policy settings roles", self.roles, ("scenario", "workers"))
        one_of("policy settings algorithm", self.algorithm, ALGORITHMS)
        if self.algorithm == "PPO" and self.action_mode != "primitive":
            raise ValueError(
                "policy settings algorithm 'PPO': expected action_mode 'primitive' (the macro "
                "env refuses a masked choice; use MaskablePPO)"
            )

    def macro_config(self) -> MacroConfig:
        return saved_config(self.macro)


def save_model(model: Any, path: str | Path, settings: PolicySettings) -> Path:
    """Save an SB3 model to ``path`` (.zip) with its settings as a JSON member."""
    p = Path(path)
    if p.suffix != ".zip":
        raise ValueError(f"policy file {str(p)!r}: expected a name ending in .zip")
    log = getattr(model, "tensorboard_log", None)
    model.tensorboard_log = None  # a local folder of the training machine: not for the file
    try:
        with atomic_path(p) as tmp:  # a stopped save leaves the previous file (last.zip) whole
            model.save(tmp)
            with zipfile.ZipFile(tmp, "a") as z:
                z.writestr(SETTINGS_MEMBER, json.dumps(asdict(settings), sort_keys=True))
    finally:
        model.tensorboard_log = log
    return p


def read_settings(path: str | Path) -> PolicySettings:
    """The settings member of a policy zip (JSON, read without unpickling anything)."""
    p = Path(path)
    try:
        with zipfile.ZipFile(p) as z:
            damaged = z.testzip()  # CRC of every member: reads bytes, unpickles nothing
            if damaged is not None:
                raise ValueError(
                    f"policy file {str(p)!r}: member {damaged!r} is damaged (its CRC does not "
                    "match); expected an intact file: copy or download it again"
                )
            raw = json.loads(z.read(SETTINGS_MEMBER))
    except FileNotFoundError:
        raise FileNotFoundError(f"policy file {str(p)!r} does not exist") from None
    except KeyError:
        raise ValueError(
            f"policy file {str(p)!r}: no {SETTINGS_MEMBER} member (not saved by "
            "gatherzoo.learning.saved.save_model)"
        ) from None
    except zipfile.BadZipFile as exc:
        raise ValueError(
            f"policy file {str(p)!r}: not a readable zip archive ({exc}); expected a file "
            "written by save_model: a truncated or damaged copy needs copying again"
        ) from None
    return PolicySettings(**raw)


def _recorded_sizes(path: Path) -> tuple[int, int] | None:
    """``(observation size, actions)`` of the model in a policy zip, from its ``data`` member
    (JSON, where SB3 writes each space's shape and ``n`` beside its pickle); None when the
    member does not say."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
        shape = [int(v) for v in data["observation_space"]["_shape"]]
        return math.prod(shape), int(data["action_space"]["n"])
    except (KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return None


def expected_sizes(settings: PolicySettings, scenario: Scenario) -> tuple[int, int]:
    """``(observation size, actions)`` that a policy with ``settings`` gets on ``scenario``:
    the macro features of its :class:`MacroConfig`, or the env's own observation (with the
    geodesic features when the settings add them) and actions."""
    if settings.action_mode == "macro":
        config = settings.macro_config()
        return config.obs_size, config.n_actions
    from gatherzoo.mission.data_gathering import DataGatheringEnv

    env = DataGatheringEnv(scenario)
    agent = env.possible_agents[0]
    size = math.prod(env.observation_space(agent)["observation"].shape or ())
    if settings.geodesic:
        size += 3 * int(scenario.k_requests)
    return size, int(env.action_space(agent).n)


def check_fits(path: str | Path, scenario: Scenario) -> None:
    """Refuse, before any episode, a policy file whose model takes observations or actions of
    another size than ``scenario`` gives it; nothing is unpickled."""
    p = Path(path)
    settings = read_settings(p)
    recorded = _recorded_sizes(p)
    if recorded is None:
        return
    expected = expected_sizes(settings, scenario)
    fix = (
        f"run it on a scenario with the observation settings of {settings.scenario!r} "
        f"(obs_radius, or d_com, and k_requests), or use a policy trained on {scenario.name!r}"
    )
    for what, trained, given in zip(("observation size", "actions"), recorded, expected):
        if trained != given:
            fail(
                f"policy file {str(p)!r} on scenario {scenario.name!r}: {what}",
                given,
                f"{trained}, as on {settings.scenario!r} where it was trained: {fix}",
            )


def _check_hash(path: Path) -> None:
    card = card_path(path)
    if not card.exists():
        raise UntrustedPolicyError(
            f"policy file {str(path)!r}: no model card {str(card)!r} with its sha256; loading "
            "an SB3 zip runs pickled code: pass trust=True (--trust) only for a file you trust"
        )
    expected = read_card(card).get("sha256")
    if not isinstance(expected, str):
        raise UntrustedPolicyError(
            f"model card {str(card)!r}: no 'sha256' string in the front matter; loading an SB3 "
            "zip runs pickled code: pass trust=True (--trust) only for a file you trust"
        )
    actual = sha256_of(path)
    if actual != expected:
        raise UntrustedPolicyError(
            f"policy file {str(path)!r}: sha256 {actual} does not match {expected} in "
            f"{str(card)!r} (changed or tampered with); pass trust=True (--trust) to load anyway"
        )


def check_policy(path: str | Path, *, trust: bool = False) -> PolicySettings:
    """The settings of a policy file, once it exists, (unless ``trust``) its hash matches its
    card, and the ``train`` extra that runs it is installed
    (:class:`~gatherzoo.utils.extras.MissingExtraError` if not); nothing is unpickled."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"policy file {str(p)!r} does not exist")
    if not trust:
        _check_hash(p)
    settings = read_settings(p)
    require(f"policy {p.stem!r}", "train")
    return settings


def load_model(path: str | Path, *, trust: bool = False) -> tuple[Any, PolicySettings]:
    """The model and settings of a policy file (hash checked unless ``trust``): a PPO or a
    MaskablePPO, by its settings, or a :class:`~gatherzoo.learning.sb3_batched.DecisionPPO`
    for one trained with it."""
    p = Path(path)
    settings = check_policy(p, trust=trust)
    own = _own_classes(p)
    if settings.algorithm == "PPO":
        from stable_baselines3 import PPO

        return PPO.load(p, device="cpu", custom_objects=own), settings
    if own.get("rollout_buffer_class") is not None and (
        own["rollout_buffer_class"].__name__ == "DecisionBuffer"
    ):
        from gatherzoo.learning.sb3_batched import DecisionPPO

        return DecisionPPO.load(p, device="cpu", custom_objects=own), settings
    from sb3_contrib import MaskablePPO

    return MaskablePPO.load(p, device="cpu", custom_objects=own), settings


def _own_classes(path: Path) -> dict[str, Any]:
    """This package's classes that SB3 pickled by module path, given by their current home.

    SB3 saves a model's ``rollout_buffer_class`` by reference; a zip trained with
    :class:`~gatherzoo.learning.smdp.SMDPRolloutBuffer` may name the module that held it then,
    one trained by :class:`~gatherzoo.learning.sb3_batched.DecisionPPO` names
    ``DecisionBuffer``. The ``data`` member is JSON and the class's pickle is read as bytes:
    nothing is unpickled here.
    """
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data")) if "data" in z.namelist() else {}
    item = data.get("rollout_buffer_class") if isinstance(data, dict) else None
    if isinstance(item, dict) and str(item.get("__module__", "")).startswith("gatherzoo."):
        raw = base64.b64decode(str(item.get(":serialized:", "")))
        if b"DecisionBuffer" in raw:
            from gatherzoo.learning.sb3_batched import DecisionBuffer

            return {"rollout_buffer_class": DecisionBuffer}
        from gatherzoo.learning.smdp import SMDPRolloutBuffer

        return {"rollout_buffer_class": SMDPRolloutBuffer}
    return {}


class LearnedPolicy(Policy):
    """A trained MaskablePPO (or PPO) model as a :class:`Policy` on the primitive env.

    In macro mode it runs :class:`gatherzoo.learning.macro.policy.MacroPolicy` with the model as the
    chooser; in primitive mode :class:`gatherzoo.learning.sb3.ModelPolicy`. By default actions are
    *sampled* from the masked distribution, with a torch RNG state of its own seeded by the
    episode seed (same seed, same episode; the global torch RNG is left as it was): the argmax
    of a macro policy can repeat "wait" in a state that does not change, and measured lower
    (tiny 1.77 against 1.83, small-rooms 1.62 against 1.81 over 6 seeds).
    """

    name = "learned"

    def __init__(self, model: Any, settings: PolicySettings, label: str = "learned") -> None:
        import torch

        self.model = model
        self.settings = settings
        self.name = label  # type: ignore[misc]
        det = bool(settings.deterministic)
        if settings.action_mode == "macro":
            from gatherzoo.learning.macro.policy import MacroPolicy

            self._inner: Policy = MacroPolicy(self._choose, settings.macro_config())
        else:
            from gatherzoo.learning.sb3 import ModelPolicy

            self._inner = ModelPolicy(model, deterministic=det)
        self.observes = self._inner.observes
        self._geodesic: GeodesicFeatures | None = None
        self._rng_state = torch.get_rng_state()

    @contextlib.contextmanager
    def _own_rng(self) -> Iterator[None]:
        """Run the model on this policy's torch RNG state; the global one is left as it was."""
        import torch

        with torch.random.fork_rng(devices=[]):
            torch.set_rng_state(self._rng_state)
            yield
            self._rng_state = torch.get_rng_state()

    def _choose(self, obs: np.ndarray, masks: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """One forward pass for all deciding agents: the masked distribution of the model's
        policy, sampled (or its mode), as ``model.predict`` computes it without its checks."""
        import torch

        policy = self.model.policy
        with self._own_rng(), torch.no_grad():
            dist = policy.get_distribution(
                torch.as_tensor(obs, device=policy.device), action_masks=masks.astype(bool)
            )
            acts = dist.get_actions(deterministic=self.settings.deterministic)
        return np.asarray(acts.cpu().numpy(), dtype=np.int64)

    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        if self.settings.roles == "workers":
            return {"roles": ["worker"] * scenario.n_agents}
        return {}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        import torch

        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(0 if seed is None else int(seed))
            self._rng_state = torch.get_rng_state()
        if self.settings.geodesic and self.settings.action_mode == "primitive":
            from gatherzoo.learning.geodesic import GeodesicFeatures

            if self._geodesic is None or self._geodesic.env is not env:
                self._geodesic = GeodesicFeatures(env)
        self._inner.reset(env, seed)

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        if self.settings.action_mode == "macro":  # the chooser keeps to the policy's RNG
            return self._inner.act(observations, infos)
        with self._own_rng():
            if self._geodesic is not None and observations:
                observations = self._augment(self._geodesic, observations)
            return self._inner.act(observations, infos)

    @staticmethod
    def _augment(geo: GeodesicFeatures, observations: Observations) -> dict[str, AgentObservation]:
        names = list(geo.env.possible_agents)
        flat = np.stack([observations[a]["observation"] for a in names])
        extra = geo(flat)
        return {
            a: {
                "observation": np.concatenate([flat[i], extra[i]]),
                "action_mask": observations[a]["action_mask"],
            }
            for i, a in enumerate(names)
            if a in observations
        }


def load_policy(path: str | Path, *, trust: bool = False) -> LearnedPolicy:
    """A saved policy file as a :class:`LearnedPolicy` (see the module docstring)."""
    model, settings = load_model(path, trust=trust)
    return LearnedPolicy(model, settings, label=Path(path).stem)
