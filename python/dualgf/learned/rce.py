"""Recursive Classification of Examples (Eysenbach et al., 2021) on SB3's SAC.

RCE learns a classifier ``C(s, a)`` of whether the future holds a success example, from
transitions and success examples alone (no reward). SB3's critic head is linear, so its
output ``z`` is read as a logit, ``C = σ(z)``, and the odds ``w = C / (1 − C) = e^z``. One
update, on a batch of transitions ``(s, a, s')`` and of success examples ``s*``:

* success examples, with actions ``a* ~ π(s*)``: cross-entropy of ``C(s*, a*)`` against 1,
  weighted ``1 − γ``;
* transitions, with ``a' ~ π(s')`` and the odds ``w`` from the target critic at
  ``(s', a')``: cross-entropy of ``C(s, a)`` against ``γw / (1 + γw)``, weighted ``1 + γw``
  (the recursive part, RCE's Eq. 8);
* the actor maximises the critics' smallest logit, with SAC's entropy term.

γ = 0.95 (paper App. C.4). The paper's n-step variant is left out.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3 import SAC
from stable_baselines3.common.utils import polyak_update

__all__ = ["RCE", "RCE_GAMMA"]

#: Discount of RCE (paper App. C.4).
RCE_GAMMA: float = 0.95
#: Bound on the target logit before taking its odds (ours: keeps e^z finite in float32).
_MAX_LOGIT: float = 20.0


class RCE(SAC):
    """SAC with RCE's classifier critic; give the success examples with
    :meth:`set_examples` (also after loading a saved model)."""

    success_examples: torch.Tensor | None = None

    def set_examples(self, examples: np.ndarray, seed: int = 0) -> None:
        """The success examples ``(n, d)`` (target examples for our tasks)."""
        self.success_examples = torch.as_tensor(np.asarray(examples, dtype=np.float32))
        self._example_generator = torch.Generator().manual_seed(seed)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "success_examples", "_example_generator"]

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        if self.success_examples is None:
            raise RuntimeError("RCE needs its success examples: call set_examples() first")
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        gamma = self.gamma
        critic_losses, actor_losses = [], []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            idx = torch.randint(
                len(self.success_examples), (batch_size,), generator=self._example_generator
            )
            examples = self.success_examples[idx]

            actions_pi, log_prob = self.actor.action_log_prob(data.observations)
            log_prob = log_prob.reshape(-1, 1)
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = torch.exp(self.log_ent_coef.detach())
                ent_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                self.ent_coef_optimizer.zero_grad()
                ent_loss.backward()
                self.ent_coef_optimizer.step()
            else:
                ent_coef = self.ent_coef_tensor

            with torch.no_grad():
                next_actions, _ = self.actor.action_log_prob(data.next_observations)
                next_logits = torch.cat(self.critic_target(data.next_observations, next_actions), 1)
                odds = torch.exp(torch.min(next_logits, 1, keepdim=True)[0].clamp(max=_MAX_LOGIT))
                odds = odds * (1.0 - data.dones)  # no future after a true termination
                label = gamma * odds / (1.0 + gamma * odds)
                weight = 1.0 + gamma * odds
                example_actions, _ = self.actor.action_log_prob(examples)

            logits = self.critic(data.observations, data.actions)
            example_logits = self.critic(examples, example_actions)
            critic_loss = sum(
                (weight * F.binary_cross_entropy_with_logits(z, label, reduction="none")).mean()
                + (1.0 - gamma)
                * F.binary_cross_entropy_with_logits(e, torch.ones_like(e), reduction="mean")
                for z, e in zip(logits, example_logits, strict=True)
            )
            assert isinstance(critic_loss, torch.Tensor)
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            critic_losses.append(critic_loss.item())

            q_pi = torch.min(
                torch.cat(self.critic(data.observations, actions_pi), 1), 1, keepdim=True
            )[0]
            actor_loss = (ent_coef * log_prob - q_pi).mean()
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()
            actor_losses.append(actor_loss.item())

            if self._n_updates % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)
            self._n_updates += 1
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
        self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
