"""Training a target or support score network with the DSM loss (paper §4.4, App. C.1).

``train_field`` takes plain arrays and strings; ``train_field_from_examples`` accepts
any object with ``states``, ``agent_dim``, ``task``, ``kind`` and ``layout``
attributes (such as ``dualgf.examples.Examples``).

Reproducibility: every random stream (network initialisation, held-out split, batch
order, training noise, held-out noise) is a separate ``torch.Generator`` seeded from
``seed`` via ``numpy.random.SeedSequence``; the global torch RNG is not touched.  A
checkpoint stores the model, the optimiser, the step, the generator states and the
current epoch permutation, so resuming gives the same weights and losses as an
uninterrupted run (on the same machine and thread count).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dualgf import _validation as v
from dualgf.errors import DTypeError, InvalidInputError
from dualgf.registry import FAMILIES, family_of
from dualgf.tasks import TASKS

from .constants import (
    ADAM_BETAS,
    BATCH_SIZE,
    EVAL_EVERY,
    HELD_OUT_FRACTION,
    HIDDEN_DIM,
    LEARNING_RATE,
    SIGMA,
    T_EPS,
    check_kind,
)
from .registry import NETWORKS
from .train_loop import TrainResult, run_training

__all__ = ["TrainResult", "train_field", "train_field_from_examples"]

#: What the loss regresses the score on (``train_field``'s ``score_target``).
SCORE_TARGETS = ("sample", "posterior")


def train_field(
    states: np.ndarray,
    *,
    agent_dim: int,
    task: str,
    kind: str,
    layout: str,
    seed: int,
    steps: int,
    batch_size: int = BATCH_SIZE,
    lr: float = LEARNING_RATE,
    betas: tuple[float, float] = ADAM_BETAS,
    held_out_fraction: float = HELD_OUT_FRACTION,
    eval_every: int = EVAL_EVERY,
    checkpoint_path: str | os.PathLike[str] | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    progress: bool = True,
    num_threads: int | None = None,
    hidden_dim: int = HIDDEN_DIM,
    t_max: float = 1.0,
    t_min: float = T_EPS,
    network: str | None = None,
    score_target: str = "sample",
    ema_rate: float = 0.0,
    noise_draws: int = 1,
) -> TrainResult:
    """Train a score network on examples ``states`` with the DSM loss of Eq. 16.

    Args:
        states: (N, d) float array of examples; columns follow ``layout``.
        agent_dim: width d_a of the agent part (must match ``layout``).
        task: task name recorded in the result (e.g. ``'navigation'``).
        kind: ``'target'`` or ``'support'``.
        layout: state-layout signature, e.g. ``'agent:2,goal:2,obstacle0:5,...'``.
        seed: non-negative int; fixes initialisation, split, batches and noise.
        steps: total number of optimiser steps (counting those in a resumed checkpoint).
        batch_size: examples per step (capped at the training-set size).
        lr: Adam's learning rate (reference code: 2e-4).
        betas: Adam's betas (reference code: (0.5, 0.999)).
        held_out_fraction: fraction in [0, 0.5] of the examples kept out of training to
            monitor the DSM loss (at least one example if > 0).
        eval_every: steps between held-out evaluations (also at the last step).
        checkpoint_path: where to write checkpoints (atomically); ``None`` for none.
        checkpoint_every: steps between checkpoints; defaults to ``eval_every``.  A
            checkpoint is also written at the last step.
        resume: continue from ``checkpoint_path`` if that file exists (its
            configuration must match); otherwise start afresh.
        progress: show a tqdm progress bar with the loss.
        num_threads: torch intra-op threads during training (restored afterwards).
        hidden_dim: hidden width of the network.
        t_max: upper end of the training times t ~ U(T_EPS, t_max).  The paper (Eq. 16)
            and the reference code use 1; a smaller value (e.g. 0.2) spends the training
            budget near the read-out level FIELD_T = 0.01 at the cost of the fields at
            large t, which the planner does not use.  An option of ours, off by default.
        t_min: lower end of the training times (default ``T_EPS``, the reference code's);
            ``t_min = t_max`` trains at the one level ``t_max``. An option of ours.
        network: the network's name in ``dualgf.fields.NETWORKS``; default: the family's
            network for ``kind`` (``TaskFamily.network_for``; ``task`` a task or family
            name), else ``navigation-mlp``.
        score_target: ``"sample"`` (Eq. 16: the drawn noise) or ``"posterior"``: its
            expectation given the noisy state over the examples that share the state's
            condition (:func:`dualgf.fields.loss.posterior_noise`; the same minimiser, far
            less variance where examples come in groups, as Navigation's support examples
            do). An option of ours; the held-out loss stays Eq. 16's.
        ema_rate: in ``[0, 1)``; above 0, an exponential moving average of the weights,
            ``θ̄ ← r θ̄ + (1 − r) θ`` after every step, is what the held-out loss is measured
            on and what is returned (score_sde evaluates its EMA weights; 0: the last
            iterate).
        noise_draws: noise draws ``(t, z)`` per example and step (ours; default 1, Eq.
            16's one): the batch holds ``batch_size × noise_draws`` rows. For networks that
            encode each distinct condition once a batch (the image networks), more draws per
            example make a step's score-matching signal larger at a fixed encoding cost.

    Raises:
        DTypeError, ShapeError, NonFiniteError, InvalidInputError: on invalid arguments.
        DualGFError: if the training loss becomes non-finite.
    """
    arr = v.check_states(states)
    task = v.check_task(task)
    kind = check_kind(kind)
    n, dim = arr.shape
    agent_dim = v.check_int("agent_dim", agent_dim, minimum=1)
    if agent_dim >= dim:
        raise InvalidInputError(
            f"agent_dim must be in [1, {dim - 1}] for d = {dim}, got {agent_dim}"
        )
    parsed = v.check_layout(layout, agent_dim=agent_dim, dim=dim)
    seed = v.check_seed(seed)
    steps = v.check_int("steps", steps, minimum=1)
    batch_size = v.check_int("batch_size", batch_size, minimum=1)
    eval_every = v.check_int("eval_every", eval_every, minimum=1)
    checkpoint_every = (
        eval_every
        if checkpoint_every is None
        else v.check_int("checkpoint_every", checkpoint_every, minimum=1)
    )
    hidden_dim = v.check_int("hidden_dim", hidden_dim, minimum=1)
    t_max = v.check_float("t_max", t_max, low=T_EPS, high=1.0, low_open=True, high_open=False)
    t_min = v.check_float("t_min", t_min, low=T_EPS, high=t_max, low_open=False, high_open=False)
    lr = v.check_float("lr", lr, low=0.0, high=float("inf"), low_open=True, high_open=True)
    if not isinstance(betas, tuple | list) or len(betas) != 2:
        raise DTypeError(f"betas must be a pair of floats, got {betas!r}")
    beta_pair = tuple(
        v.check_float(f"betas[{i}]", b, low=0.0, high=1.0, low_open=False, high_open=True)
        for i, b in enumerate(betas)
    )
    held_out_fraction = v.check_float(
        "held_out_fraction", held_out_fraction, low=0.0, high=0.5, low_open=False, high_open=False
    )
    if num_threads is not None:
        num_threads = v.check_int("num_threads", num_threads, minimum=1)
    if network is None:
        network = _family_network(task, kind)
    if network not in NETWORKS:
        raise InvalidInputError(
            f"unknown score network {network!r}; known: {', '.join(sorted(NETWORKS))}"
        )
    if resume and checkpoint_path is None:
        raise InvalidInputError("resume=True needs a checkpoint_path")
    ema_rate = v.check_float(
        "ema_rate", ema_rate, low=0.0, high=1.0, low_open=False, high_open=True
    )
    noise_draws = v.check_int("noise_draws", noise_draws, minimum=1)
    if score_target not in SCORE_TARGETS:
        raise InvalidInputError(
            f"score_target must be one of {', '.join(SCORE_TARGETS)}, got {score_target!r}"
        )

    n_held = 0 if held_out_fraction == 0.0 else max(1, round(n * held_out_fraction))
    if n - n_held < 1:
        raise InvalidInputError(
            f"{n} examples leave no training data with held_out_fraction={held_out_fraction}"
        )

    config: dict[str, Any] = {
        "task": task,
        "kind": kind,
        "layout": parsed.signature,
        "agent_dim": agent_dim,
        "dim": dim,
        "seed": seed,
        "batch_size": batch_size,
        "lr": lr,
        "betas": list(beta_pair),
        "held_out_fraction": held_out_fraction,
        "hidden_dim": hidden_dim,
        "network": network,
        "sigma": SIGMA,
        "t_eps": t_min,
        "t_max": t_max,
        "n_examples": n,
        "n_held_out": n_held,
        "data_sha256": hashlib.sha256(arr.data).hexdigest(),
    }
    if score_target != "sample":
        # Only when set, so that checkpoints written before the option still resume.
        config["score_target"] = score_target
    if ema_rate > 0.0:
        config["ema_rate"] = ema_rate
    if noise_draws > 1:
        config["noise_draws"] = noise_draws

    prev_threads = torch.get_num_threads()
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    try:
        return run_training(
            arr,
            config,
            steps=steps,
            eval_every=eval_every,
            checkpoint_path=None if checkpoint_path is None else Path(checkpoint_path),
            checkpoint_every=checkpoint_every,
            resume=resume,
            progress=progress,
        )
    finally:
        if num_threads is not None:
            torch.set_num_threads(prev_threads)


#: The network of tasks that belong to no registered family.
DEFAULT_NETWORK = "navigation-mlp"


def _family_network(task: str, kind: str) -> str:
    """The score network of a ``kind`` field of the family of ``task`` (a task or family
    name)."""
    if task in FAMILIES:
        return FAMILIES[task].network_for(kind)
    if task in TASKS:
        return family_of(task).network_for(kind)
    # A task of no known family: the MLP serves any layout `agent[,goal],object*`.
    return DEFAULT_NETWORK


def train_field_from_examples(examples: Any, **kwargs: Any) -> TrainResult:
    """``train_field`` on an ``Examples``-like object.

    ``examples`` needs ``states``, ``agent_dim``, ``task``, ``kind`` and ``layout``
    attributes; ``kwargs`` (``seed``, ``steps``, ...) are passed on and may override
    ``task`` or ``kind``.
    """
    missing = [
        a for a in ("states", "agent_dim", "task", "kind", "layout") if not hasattr(examples, a)
    ]
    if missing:
        raise DTypeError(
            f"{type(examples).__name__} object lacks attribute(s) {missing} of an Examples set"
        )
    params: dict[str, Any] = {
        "agent_dim": examples.agent_dim,
        "task": examples.task,
        "kind": examples.kind,
        "layout": examples.layout,
    }
    params.update(kwargs)
    return train_field(np.asarray(examples.states), **params)
