"""Multi-noise denoising score-matching loss (paper Eq. 14 and 16, App. C.1).

Only the agent part ``s_a`` of a state is perturbed; the condition ``s_c`` (goal,
obstacles, class labels) stays clean (Eq. 14). The agent columns are given by the state
layout (``agent_columns``); by default they are the leading ``z.shape[1]`` columns.
With one t ~ U(ε, 1) and z ~ N(0, I) per sample, ``s̃_a = s_a + σ(t) z`` and the target score is
``−z / σ(t)``.  Weighting by λ(t) = σ(t)² (as in the reference code) gives

    loss = mean_b ‖σ(t_b) · Φ(s̃_b, t_b) + z_b‖²   (sum over the agent dimensions).

**The posterior target** (ours, an option; ``posterior_noise``). Where examples come in
groups that share their condition (Navigation's support examples: 1000 agents per obstacle
layout, App. A.1), the loss's minimiser is, for each group, the score of the group's
empirical distribution smoothed by the noise: ``E[−z/σ | s̃]`` over which of the group's
examples ``s̃`` was drawn from. That expectation is computable: with the group's agent parts
``x_j``, ``E[z | s̃] = Σ_j w_j (s̃_a − x_j)/σ`` with ``w_j ∝ exp(−‖s̃_a − x_j‖²/(2σ²))``. Using it
in place of the drawn ``z`` (Rao–Blackwellisation, as the "stable target field" of Xu et
al., 2023) leaves the minimiser unchanged and removes the sampling noise of the target,
which near a boundary is many times the score being learned.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor

from .constants import SIGMA, T_EPS
from .sde import marginal_std_tensor

__all__ = [
    "ScoreFn",
    "dsm_loss",
    "dsm_loss_with_noise",
    "perturb",
    "posterior_noise",
    "sample_noise",
]

#: A score network: ``(states [B, d], t [B]) -> scores [B, d_a]``.
ScoreFn = Callable[[Tensor, Tensor], Tensor]


def sample_noise(
    batch: int,
    agent_dim: int,
    generator: torch.Generator,
    *,
    t_eps: float = T_EPS,
    t_max: float = 1.0,
    dtype: torch.dtype = torch.float32,
) -> tuple[Tensor, Tensor]:
    """Draw ``t ~ U(t_eps, t_max)`` [batch] and ``z ~ N(0, I)`` [batch, agent_dim].

    The paper and reference code use ``t_max = 1``.
    """
    t = torch.rand(batch, generator=generator, dtype=dtype) * (t_max - t_eps) + t_eps
    z = torch.randn(batch, agent_dim, generator=generator, dtype=dtype)
    return t, z


def perturb(states: Tensor, noise: Tensor, agent_columns: Tensor | None = None) -> Tensor:
    """``states`` with ``noise`` [B, d_a] added to the agent columns (a new tensor)."""
    if agent_columns is None:
        agent_dim = noise.shape[1]
        return torch.cat([states[:, :agent_dim] + noise, states[:, agent_dim:]], dim=1)
    out = states.clone()
    out[:, agent_columns] += noise
    return out


def posterior_noise(
    agent: Tensor,
    std: Tensor,
    references: Tensor,
    valid: Tensor | None = None,
    squared_norms: Tensor | None = None,
) -> Tensor:
    """``E[z | s̃]`` [B, d_a] for noisy agent parts ``agent`` [B, d_a] at noise ``std`` [B, 1],
    each drawn from one of its group's clean agent parts ``references`` [B, M, d_a] (rows
    where ``valid`` [B, M] is false are padding). ``squared_norms`` [B, M]: ``‖x_j‖²`` of the
    references, ``+inf`` on padding, for callers that reuse references (computed from them
    otherwise)."""
    if squared_norms is None:
        squared_norms = (references**2).sum(dim=2)
    # −‖s̃ − x_j‖²/(2σ²) up to a per-row constant, as products (no [B, M, d_a] temporaries;
    # the product with the transposed references is the one bmm runs fast for small d_a).
    cross = torch.bmm(agent[:, None, :], references.transpose(1, 2))[:, 0]  # [B, M]
    logits = (cross - 0.5 * squared_norms) / std**2
    if valid is not None:
        logits = logits.masked_fill(~valid, float("-inf"))
    weights = torch.softmax(logits, dim=1)
    mean = torch.bmm(weights[:, None, :], references)[:, 0]  # E[x_0 | s̃]
    return (agent - mean) / std


def dsm_loss_with_noise(
    score_fn: ScoreFn,
    states: Tensor,
    t: Tensor,
    z: Tensor,
    *,
    sigma: float = SIGMA,
    agent_columns: Tensor | None = None,
    references: tuple[Tensor, Tensor] | None = None,
    agent_gates: Tensor | None = None,
) -> Tensor:
    """The σ²-weighted DSM loss for given times ``t`` [B] and agent noise ``z`` [B, d_a].

    ``states`` [B, d] are clean examples; ``agent_columns`` (int64 [d_a]) are the columns of
    the agent part (default: the leading ``z.shape[1]``).  With ``references`` (the clean
    agent parts of each row's group [B, M, d_a] and their squared norms [B, M], ``+inf`` on
    padding) the target is the posterior one (:func:`posterior_noise`) instead of ``z``.
    With ``agent_gates`` (int64 [d_a]: the column of the presence entry that gates each agent
    entry, −1 where none does; :attr:`dualgf.layout.StateLayout.agent_gates`) a padding
    slot is neither perturbed nor scored, so a batch may mix object counts. Returns a
    scalar: the batch mean of the per-sample squared error.
    """
    std = marginal_std_tensor(t, sigma)[:, None]
    mask = None
    if agent_gates is not None:
        present = states[:, agent_gates.clamp(min=0)]
        mask = torch.where(agent_gates >= 0, present, torch.ones_like(present))
        z = z * mask
    perturbed = perturb(states, std * z, agent_columns)
    score = score_fn(perturbed, t)
    if mask is not None:
        score = score * mask
    if references is not None:
        columns = torch.arange(z.shape[1]) if agent_columns is None else agent_columns
        agents, squared_norms = references
        z = posterior_noise(perturbed[:, columns], std, agents, squared_norms=squared_norms)
    return torch.sum((score * std + z) ** 2, dim=1).mean()


def dsm_loss(
    score_fn: ScoreFn,
    states: Tensor,
    agent_dim: int,
    generator: torch.Generator,
    *,
    sigma: float = SIGMA,
    t_eps: float = T_EPS,
    t_max: float = 1.0,
    agent_columns: Tensor | None = None,
    references: tuple[Tensor, Tensor] | None = None,
    agent_gates: Tensor | None = None,
) -> Tensor:
    """The DSM loss of Eq. 16 on a batch, with ``t ~ U(t_eps, t_max)`` and ``z`` drawn
    from ``generator`` (``references``, ``agent_gates``: see :func:`dsm_loss_with_noise`)."""
    t, z = sample_noise(
        states.shape[0], agent_dim, generator, t_eps=t_eps, t_max=t_max, dtype=states.dtype
    )
    return dsm_loss_with_noise(
        score_fn,
        states,
        t,
        z,
        sigma=sigma,
        agent_columns=agent_columns,
        references=references,
        agent_gates=agent_gates,
    )
