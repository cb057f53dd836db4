"""The learned baselines, one entry each: how to build, reward and re-attach them.

Every method is SB3's SAC (or a subclass of it) on a :class:`~dualgf.learned.RustVecEnv`, with
the task family's features extractor (``TaskFamily.policy_features``) in the actor and the
critics. A family serves the methods its ``planners`` list (Navigation: the first four;
Ball Rearrangement: ``targf-sac`` and ``heuristic-sac``; Room Rearrangement: ``targf-sac``,
``gail``, ``rce``):

============  ====================  =====================================================
name          paper                 reward / critic
============  ====================  =====================================================
``sac``       RL(SAC), App. C.5     the task reward minus a collision penalty
``targf-sac`` TarGF(SAC), App. C.3  TarGF's likelihood increment at t = 0.01 minus a
                                    collision penalty; residual policy around
                                    ``v_max · tanh(g_tar)``
``gail``      GAIL, App. C.4        two state-only discriminators (target and support
                                    examples against the agent's states)
``rce``       RCE, App. C.4         the recursive classifier of success (target) examples
``heuristic-  Heuristic(SAC),       the normalised increment of the task's hand-made
sac``         App. D.9              pseudo-likelihood (App. B.1) minus a collision penalty
============  ====================  =====================================================

Collision penalties are the family's (:meth:`dualgf.families.TaskFamily.collision_penalty`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC

from dualgf.errors import InvalidInputError
from dualgf.shipped import shipped_field_path
from dualgf.tasks import TaskInfo

from .features import get_features
from .gail import GAILSAC, DualDiscriminator, RelabellingReplayBuffer
from .rce import RCE, RCE_GAMMA
from .rewards import PseudoLikelihoodReward, TarGFReward, TaskReward
from .vec_env import BaseAction, RewardFn

__all__ = ["METHODS", "SAC_SETTINGS", "Method", "TargetBaseAction", "get_method"]

#: SAC's settings for every method (the TarGF reference code's SAC, reference-environments
#: §3: γ 0.95, τ 0.005, batch 256, 2500 random steps; SB3's learning rate 3e-4 and
#: 256 × 256 heads). ``gradient_steps`` per step of all environments: ours, so that 0.5 M
#: environment steps fit a CPU session (one update per 8 transitions with 16 environments).
SAC_SETTINGS: dict[str, Any] = {
    "learning_rate": 3e-4,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.95,
    "learning_starts": 2500,
    "train_freq": 1,
    "gradient_steps": 2,
}
#: Environments stepped together while training (ours).
NUM_ENVS: int = 16
#: The seeds of the target / support examples drawn for GAIL and RCE (those of the shipped
#: fields' example sets, docs/concepts/fields.md); how many, the family says
#: (``TaskFamily.learned_example_counts``).
EXAMPLE_SEEDS: dict[str, int] = {"target": 0, "support": 1}


class TargetBaseAction:
    """TarGF(SAC)'s base command ``v_max · tanh(g_tar(s))`` (reference code's ``'tanh'``)."""

    def __init__(self, target: Callable[[np.ndarray], np.ndarray], v_max: float) -> None:
        self.target = target
        self.v_max = float(v_max)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        score = self.target(np.ascontiguousarray(states, dtype=np.float32))
        return (self.v_max * np.tanh(score)).astype(np.float32)


@dataclass
class Setup:
    """What building a method needs: the task, the seed, the target field (a file, the
    shipped one by default; loaded on demand) and the example sets (drawn on demand)."""

    info: TaskInfo
    seed: int
    #: The target field file the method reads (``None``: the shipped one).
    target_file: Path | None = None
    _target: Any = field(default=None, repr=False)
    _examples: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def target_path(self) -> Path:
        """The target field file this setup reads."""
        if self.target_file is not None:
            return Path(self.target_file)
        return shipped_field_path(self.info.name, "target")

    @property
    def target_field(self) -> Any:
        """The target field (loaded on first use; :attr:`reads_target` is then true)."""
        if self._target is None:
            from dualgf.fields import load_field

            self._target = load_field(self.target_path, kind="target")
        return self._target

    @property
    def reads_target(self) -> bool:
        """Whether the method built on this setup reads the target field (its policy file
        then carries the field)."""
        return self._target is not None

    @property
    def collision_penalty(self) -> float:
        """The family's training penalty per collision and step."""
        from dualgf.families import get_family

        return get_family(self.info.family).collision_penalty(self.info.name)

    def examples(self, kind: str) -> np.ndarray:
        if kind not in self._examples:
            from dualgf.examples import sample_support_examples, sample_target_examples
            from dualgf.families import get_family

            count = get_family(self.info.family).learned_example_counts[kind]
            seed = EXAMPLE_SEEDS[kind]
            if kind == "target":
                self._examples[kind] = sample_target_examples(self.info.name, count, seed).states
            else:
                per_layout = self.info.support_group
                self._examples[kind] = sample_support_examples(
                    self.info.name, count // per_layout, per_layout, seed
                ).states
        return self._examples[kind]


def _features_class(info: TaskInfo) -> type[torch.nn.Module]:
    from dualgf.families import get_family

    return get_features(get_family(info.family).policy_features)


def policy_kwargs(info: TaskInfo) -> dict[str, Any]:
    """SB3's ``policy_kwargs`` of every method: the family's features, 256 × 256 heads."""
    return {
        "features_extractor_class": _features_class(info),
        "features_extractor_kwargs": {"layout": info.layout.signature},
        "net_arch": [256, 256],
    }


def _make_features(info: TaskInfo, space: Any) -> Callable[[], tuple[torch.nn.Module, int]]:
    def make() -> tuple[torch.nn.Module, int]:
        extractor = _features_class(info)(space, info.layout.signature)
        return extractor, extractor.features_dim

    return make


@dataclass(frozen=True)
class Method:
    """One learned baseline.

    Attributes:
        name: the planner name.
        title: the paper's row name.
        algorithm: the SB3 class.
        reward: the training reward for a setup (``None``: the method ignores rewards).
        base_action: a base command for a setup (``None``: the policy acts alone).
        extra_kwargs: constructor arguments beyond :data:`SAC_SETTINGS`.
        attach: called on a built or loaded model with its setup (examples, discriminators).
    """

    name: str
    title: str
    algorithm: type[SAC]
    reward: Callable[[Setup], RewardFn | None]
    base_action: Callable[[Setup], BaseAction | None] = lambda setup: None
    extra_kwargs: dict[str, Any] = field(default_factory=dict)
    attach: Callable[[SAC, Setup], None] = lambda model, setup: None

    def build(
        self,
        env: Any,
        setup: Setup,
        *,
        buffer_size: int,
        settings: dict[str, Any] | None = None,
        device: str = "cpu",
    ) -> SAC:
        """A fresh model on ``env``; ``settings`` override :data:`SAC_SETTINGS` (and the
        method's own, e.g. RCE's γ)."""
        unknown = set(settings or {}) - set(SAC_SETTINGS)
        if unknown:
            raise InvalidInputError(
                f"unknown SAC settings {sorted(unknown)}; known: {sorted(SAC_SETTINGS)}"
            )
        kwargs = {**SAC_SETTINGS, **self.extra_kwargs, **(settings or {})}
        model = self.algorithm(
            "MlpPolicy",
            env,
            buffer_size=buffer_size,
            policy_kwargs=policy_kwargs(setup.info),
            seed=setup.seed,
            device=device,
            verbose=0,
            **kwargs,
        )
        self.attach(model, setup)
        return model


def _attach_gail(model: SAC, setup: Setup) -> None:
    assert isinstance(model, GAILSAC)
    discriminator = DualDiscriminator(
        _make_features(setup.info, model.observation_space),
        setup.examples("target"),
        setup.examples("support"),
        seed=setup.seed,
    )
    model.attach(discriminator)


def _attach_rce(model: SAC, setup: Setup) -> None:
    assert isinstance(model, RCE)
    model.set_examples(setup.examples("target"), seed=setup.seed)


#: Every learned baseline, by planner name.
METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "sac",
            "RL(SAC)",
            SAC,
            reward=lambda setup: TaskReward(setup.collision_penalty),
        ),
        Method(
            "targf-sac",
            "TarGF(SAC)",
            SAC,
            reward=lambda setup: TarGFReward(
                setup.target_field, setup.info.layout, setup.collision_penalty
            ),
            base_action=lambda setup: TargetBaseAction(setup.target_field, setup.info.v_max),
        ),
        Method(
            "gail",
            "GAIL",
            GAILSAC,
            reward=lambda setup: None,
            extra_kwargs={"replay_buffer_class": RelabellingReplayBuffer},
            attach=_attach_gail,
        ),
        Method(
            "rce",
            "RCE",
            RCE,
            reward=lambda setup: None,
            extra_kwargs={"gamma": RCE_GAMMA},
            attach=_attach_rce,
        ),
        Method(
            "heuristic-sac",
            "Heuristic(SAC)",
            SAC,
            reward=lambda setup: PseudoLikelihoodReward(setup.info.name, setup.collision_penalty),
        ),
    )
}


def get_method(name: str) -> Method:
    """The method called ``name``, or an error naming the known ones."""
    if name not in METHODS:
        raise InvalidInputError(f"unknown learned baseline {name!r}; known: {', '.join(METHODS)}")
    return METHODS[name]
