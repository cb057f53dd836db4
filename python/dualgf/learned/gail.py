"""GAIL with two state-only discriminators on SB3's SAC (paper App. C.4).

One discriminator tells target examples from the agent's states, the other support examples
from the agent's states; the reward is the sum of GAIL's ``−log(1 − D)`` of both
(``softplus`` of each logit). As the paper describes, each RL update is preceded by one
discriminator update on the same batch of agent states.

SAC's replay buffer would keep the rewards a discriminator gave when a transition was
collected, which go stale as it learns; :class:`RelabellingReplayBuffer` instead asks for
the rewards of every sampled batch at sampling time, so SAC's own ``train`` runs unchanged
on current rewards.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from torch import nn

__all__ = ["GAILSAC", "DualDiscriminator", "RelabellingReplayBuffer"]


class RelabellingReplayBuffer(ReplayBuffer):
    """A replay buffer whose samples get their rewards from ``relabel(next_observations)``
    (a ``(B, 1)`` tensor) when a relabelling function is attached."""

    relabel: Callable[[torch.Tensor], torch.Tensor] | None = None

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> ReplayBufferSamples:
        samples = super()._get_samples(batch_inds, env)
        if self.relabel is None:
            return samples
        return samples._replace(rewards=self.relabel(samples.next_observations))

    def __getstate__(self) -> dict[str, Any]:
        # The relabelling function belongs to the model; it is re-attached after loading.
        state = self.__dict__.copy()
        state.pop("relabel", None)
        return state


class _Classifier(nn.Module):
    def __init__(self, features: nn.Module, features_dim: int, hidden: int) -> None:
        super().__init__()
        self.features = features
        self.head = nn.Sequential(nn.Linear(features_dim, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(states))


class DualDiscriminator(nn.Module):
    """The two state-only discriminators and their examples.

    Args:
        make_features: builds a fresh features extractor ``(module, features_dim)``.
        target_examples, support_examples: float32 ``(n, d)`` example states.
        learning_rate: Adam's step size for both.
        seed: seed of the example draws.
    """

    def __init__(
        self,
        make_features: Callable[[], tuple[nn.Module, int]],
        target_examples: np.ndarray,
        support_examples: np.ndarray,
        *,
        learning_rate: float = 3e-4,
        hidden: int = 256,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.target = _Classifier(*make_features(), hidden)
        self.support = _Classifier(*make_features(), hidden)
        # Not persistent: the examples are re-drawn from their seeds, not saved with a run.
        self.register_buffer("target_examples", torch.as_tensor(target_examples), persistent=False)
        self.register_buffer(
            "support_examples", torch.as_tensor(support_examples), persistent=False
        )
        self.optimizer = torch.optim.Adam(self.parameters(), lr=learning_rate)
        self.generator = torch.Generator().manual_seed(seed)
        self.updates = 0

    def _draw(self, examples: torch.Tensor, count: int) -> torch.Tensor:
        idx = torch.randint(len(examples), (count,), generator=self.generator)
        return examples[idx]

    def update(self, agent_states: torch.Tensor) -> float:
        """One Adam step of both classifiers: examples labelled 1, agent states 0."""
        n = len(agent_states)
        loss = torch.zeros(())
        for classifier, examples in (
            (self.target, self.target_examples),
            (self.support, self.support_examples),
        ):
            expert = classifier(self._draw(examples, n))
            agent = classifier(agent_states)
            loss = (
                loss
                + F.binary_cross_entropy_with_logits(expert, torch.ones_like(expert))
                + F.binary_cross_entropy_with_logits(agent, torch.zeros_like(agent))
            )
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        self.updates += 1
        return float(loss.detach())

    @torch.no_grad()
    def reward(self, states: torch.Tensor) -> torch.Tensor:
        """``softplus(logit_tar) + softplus(logit_sup)`` = ``−log(1 − D_tar) − log(1 − D_sup)``."""
        return F.softplus(self.target(states)) + F.softplus(self.support(states))


class GAILSAC(SAC):
    """SAC whose rewards come from a :class:`DualDiscriminator`, updated once per RL update.

    Build it with ``replay_buffer_class=RelabellingReplayBuffer`` and attach the
    discriminator with :meth:`attach` (also after loading a saved model)."""

    discriminator: DualDiscriminator | None = None

    def attach(self, discriminator: DualDiscriminator) -> None:
        """Uses ``discriminator`` for the rewards from now on."""
        self.discriminator = discriminator
        assert isinstance(self.replay_buffer, RelabellingReplayBuffer)
        self.replay_buffer.relabel = self._relabel

    def _relabel(self, next_observations: torch.Tensor) -> torch.Tensor:
        assert self.discriminator is not None, "attach a discriminator first"
        # One discriminator step on this batch of agent states, then its rewards.
        self.discriminator.update(next_observations)
        return self.discriminator.reward(next_observations)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "discriminator"]
