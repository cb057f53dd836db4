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

import copy
import hashlib
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from dualgf import _validation as v
from dualgf._files import atomic_output
from dualgf.errors import DTypeError, DualGFError, InvalidInputError
from dualgf.layout import StateLayout
from dualgf.registry import FAMILIES, family_of
from dualgf.tasks import TASKS

from .constants import (
    ADAM_BETAS,
    BATCH_SIZE,
    CHECKPOINT_FORMAT,
    CHECKPOINT_FORMAT_VERSION,
    EVAL_CHUNK,
    EVAL_EVERY,
    FIELD_T,
    HELD_OUT_FRACTION,
    HIDDEN_DIM,
    LEARNING_RATE,
    SIGMA,
    T_EPS,
    check_kind,
)
from .export import export_field
from .loss import dsm_loss, dsm_loss_with_noise, sample_noise
from .registry import NETWORKS, build_network

__all__ = ["TrainResult", "train_field", "train_field_from_examples"]

#: What the loss regresses the score on (``train_field``'s ``score_target``).
SCORE_TARGETS = ("sample", "posterior")

# Indices of the random streams drawn from SeedSequence(seed).spawn(...).
_STREAMS = ("init", "split", "data", "noise", "held_out")


@dataclass
class TrainResult:
    """Outcome of ``train_field``.

    Attributes:
        model: the trained network (eager, in eval mode; export it with ``export``).
        train_losses: DSM loss of every training step, from step 1.
        held_out_losses: ``(step, loss)`` pairs of the held-out DSM loss, evaluated with
            fixed t and z so that values are comparable across evaluations.
        steps_done: number of optimiser steps in the model.
        wall_time_s: wall time of this call.
        total_wall_time_s: wall time summed over all resumed sessions.
        config: the training configuration (seed, sizes, optimiser, data hash, ...).
    """

    model: torch.nn.Module
    train_losses: list[float]
    held_out_losses: list[tuple[int, float]]
    steps_done: int
    wall_time_s: float
    total_wall_time_s: float
    config: dict[str, Any] = field(default_factory=dict)

    def training_info(self) -> dict[str, Any]:
        """JSON-serialisable summary recorded in exported field files."""
        tail = self.train_losses[-100:]
        return {
            **self.config,
            "steps": self.steps_done,
            "final_train_loss": float(np.mean(tail)) if tail else None,
            "final_held_out_loss": self.held_out_losses[-1][1] if self.held_out_losses else None,
            "wall_time_s": self.total_wall_time_s,
        }

    def export(
        self,
        path: str | os.PathLike[str],
        *,
        t: float = FIELD_T,
        extra: dict[str, Any] | None = None,
        any_count: bool = False,
    ) -> Path:
        """Write the model as a field file (``export_field``) with the training info;
        ``any_count`` as in ``export_field``."""
        cfg = self.config
        return export_field(
            self.model,
            path,
            task=cfg["task"],
            kind=cfg["kind"],
            layout=cfg["layout"],
            agent_dim=cfg["agent_dim"],
            dim=cfg["dim"],
            t=t,
            sigma=cfg["sigma"],
            extra={"training": self.training_info(), **(extra or {})},
            any_count=any_count,
        )


def _seeds(seed: int) -> dict[str, int]:
    children = np.random.SeedSequence(seed).spawn(len(_STREAMS))
    return {
        name: int(child.generate_state(1, dtype=np.uint64)[0])
        for name, child in zip(_STREAMS, children, strict=True)
    }


def _generator(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


class _Batches:
    """Epoch-wise shuffled batches (the last incomplete batch of an epoch is dropped)."""

    def __init__(self, n: int, batch_size: int, generator: torch.Generator) -> None:
        self.n = n
        self.batch_size = min(batch_size, n)
        self.generator = generator
        self.perm = torch.empty(0, dtype=torch.long)
        self.cursor = 0

    def next(self) -> torch.Tensor:
        if self.cursor + self.batch_size > self.perm.numel():
            self.perm = torch.randperm(self.n, generator=self.generator)
            self.cursor = 0
        idx = self.perm[self.cursor : self.cursor + self.batch_size]
        self.cursor += self.batch_size
        return idx


class _GroupReferences:
    """The clean agent parts of every training example's group (the examples with the same
    condition columns), padded to the largest group, and their squared norms (``+inf`` on
    padding, which gives it no weight), for the posterior target."""

    def __init__(self, states: torch.Tensor, layout: StateLayout) -> None:
        agent = torch.from_numpy(layout.agent_columns)
        condition = torch.from_numpy(np.setdiff1d(np.arange(states.shape[1]), layout.agent_columns))
        _, group = torch.unique(states[:, condition], dim=0, return_inverse=True)
        order = torch.argsort(group, stable=True)
        sizes = torch.bincount(group)
        starts = torch.cumsum(sizes, 0) - sizes
        slot = torch.empty_like(group)
        slot[order] = torch.arange(group.numel()) - starts[group[order]]
        self.agents = torch.zeros(sizes.numel(), int(sizes.max()), agent.numel())
        self.agents[group, slot] = states[:, agent]
        self.squared_norms = torch.full((sizes.numel(), int(sizes.max())), float("inf"))
        self.squared_norms[group, slot] = (states[:, agent] ** 2).sum(dim=1)
        self.group = group

    def of(self, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        g = self.group[rows]
        return self.agents[g], self.squared_norms[g]


def _held_out_loss(
    model: torch.nn.Module,
    states: torch.Tensor,
    t: torch.Tensor,
    z: torch.Tensor,
    columns: torch.Tensor | None,
) -> float:
    total = 0.0
    with torch.no_grad():
        for start in range(0, states.shape[0], EVAL_CHUNK):
            sl = slice(start, start + EVAL_CHUNK)
            loss = dsm_loss_with_noise(
                model, states[sl], t[sl], z[sl], sigma=SIGMA, agent_columns=columns
            )
            total += loss.item() * (min(states.shape[0], start + EVAL_CHUNK) - start)
    return total / states.shape[0]


def _save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    with atomic_output(path) as tmp:
        torch.save(payload, tmp)


def _load_checkpoint(path: Path, config: dict[str, Any]) -> dict[str, Any]:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise InvalidInputError(f"cannot read training checkpoint {str(path)!r}: {exc}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise InvalidInputError(f"{str(path)!r} is not a dualgf training checkpoint")
    if ckpt.get("format_version") != CHECKPOINT_FORMAT_VERSION:
        raise InvalidInputError(
            f"{str(path)!r} has checkpoint format version {ckpt.get('format_version')!r}, "
            f"expected {CHECKPOINT_FORMAT_VERSION}"
        )
    saved = ckpt["config"]
    diffs = [
        f"{k}: checkpoint {saved.get(k)!r} vs requested {config[k]!r}"
        for k in config
        if saved.get(k) != config[k]
    ]
    if diffs:
        raise InvalidInputError(
            f"checkpoint {str(path)!r} was made with another configuration: " + "; ".join(diffs)
        )
    return ckpt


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
        lr, betas: Adam hyper-parameters (reference code: 2e-4, (0.5, 0.999)).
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

    prev_threads = torch.get_num_threads()
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    try:
        return _train(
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


def _train(
    arr: np.ndarray,
    config: dict[str, Any],
    *,
    steps: int,
    eval_every: int,
    checkpoint_path: Path | None,
    checkpoint_every: int,
    resume: bool,
    progress: bool,
) -> TrainResult:
    started = time.perf_counter()
    seeds = _seeds(config["seed"])
    n_held = config["n_held_out"]
    agent_dim = config["agent_dim"]
    layout = StateLayout.parse(config["layout"])
    columns = None if layout.agent_leads else torch.from_numpy(layout.agent_columns)

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seeds["init"])
        model = build_network(
            config["network"], config["layout"], config["kind"], hidden_dim=config["hidden_dim"]
        )
    optimiser = torch.optim.Adam(model.parameters(), lr=config["lr"], betas=tuple(config["betas"]))
    ema_rate = float(config.get("ema_rate", 0.0))
    # The averaged weights start at the initial ones (score_sde's ExponentialMovingAverage).
    averaged = copy.deepcopy(model) if ema_rate > 0.0 else None

    data = torch.from_numpy(arr)
    order = torch.randperm(data.shape[0], generator=_generator(seeds["split"]))
    held_states = data[order[:n_held]]
    train_states = data[order[n_held:]]
    held_t, held_z = sample_noise(
        n_held,
        agent_dim,
        _generator(seeds["held_out"]),
        t_eps=config["t_eps"],
        t_max=config["t_max"],
    )

    references = (
        _GroupReferences(train_states, layout)
        if config.get("score_target", "sample") == "posterior"
        else None
    )
    batches = _Batches(train_states.shape[0], config["batch_size"], _generator(seeds["data"]))
    noise_gen = _generator(seeds["noise"])
    train_losses: list[float] = []
    held_losses: list[tuple[int, float]] = []
    step = 0
    past_wall = 0.0

    if resume and checkpoint_path is not None and checkpoint_path.exists():
        ckpt = _load_checkpoint(checkpoint_path, config)
        if ckpt["step"] > steps:
            raise InvalidInputError(
                f"checkpoint {str(checkpoint_path)!r} is at step {ckpt['step']}, "
                f"beyond steps={steps}"
            )
        model.load_state_dict(ckpt["model"])
        optimiser.load_state_dict(ckpt["optimizer"])
        if averaged is not None:
            averaged.load_state_dict(ckpt["ema"])
        batches.generator.set_state(ckpt["rng"]["data"])
        noise_gen.set_state(ckpt["rng"]["noise"])
        batches.perm = ckpt["perm"]
        batches.cursor = int(ckpt["cursor"])
        train_losses = [float(x) for x in ckpt["train_losses"]]
        held_losses = [(int(s), float(x)) for s, x in ckpt["held_out_losses"]]
        step = int(ckpt["step"])
        past_wall = float(ckpt["wall_time_s"])

    def save() -> None:
        assert checkpoint_path is not None
        _save_checkpoint(
            checkpoint_path,
            {
                "format": CHECKPOINT_FORMAT,
                "format_version": CHECKPOINT_FORMAT_VERSION,
                "config": config,
                "step": step,
                "model": model.state_dict(),
                "optimizer": optimiser.state_dict(),
                "rng": {"data": batches.generator.get_state(), "noise": noise_gen.get_state()},
                "perm": batches.perm,
                "cursor": batches.cursor,
                "train_losses": train_losses,
                "held_out_losses": [list(p) for p in held_losses],
                "wall_time_s": past_wall + time.perf_counter() - started,
                **({} if averaged is None else {"ema": averaged.state_dict()}),
            },
        )

    bar = tqdm(
        total=steps,
        initial=step,
        desc=f"{config['task']}/{config['kind']}",
        unit="step",
        disable=not progress,
        dynamic_ncols=True,
    )
    postfix: dict[str, str] = {}
    try:
        model.train()
        while step < steps:
            rows = batches.next()
            loss = dsm_loss(
                model,
                train_states[rows],
                agent_dim,
                noise_gen,
                t_eps=config["t_eps"],
                t_max=config["t_max"],
                agent_columns=columns,
                references=None if references is None else references.of(rows),
            )
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            if averaged is not None:
                with torch.no_grad():
                    torch._foreach_lerp_(
                        list(averaged.parameters()), list(model.parameters()), 1.0 - ema_rate
                    )
            value = loss.item()
            if not math.isfinite(value):
                raise DualGFError(f"DSM loss became non-finite ({value}) at step {step + 1}")
            train_losses.append(value)
            step += 1
            if n_held and (step % eval_every == 0 or step == steps):
                scored = model if averaged is None else averaged
                held = _held_out_loss(scored, held_states, held_t, held_z, columns)
                held_losses.append((step, held))
                postfix["held_out"] = f"{held_losses[-1][1]:.4f}"
            if checkpoint_path is not None and (step % checkpoint_every == 0 or step == steps):
                save()
            bar.update(1)
            if step % 10 == 0 or step == steps:
                postfix["loss"] = f"{np.mean(train_losses[-10:]):.4f}"
                bar.set_postfix(postfix, refresh=False)
    finally:
        bar.close()
        model.eval()

    wall = time.perf_counter() - started
    if averaged is not None:
        averaged.eval()
    return TrainResult(
        model=model if averaged is None else averaged,
        train_losses=train_losses,
        held_out_losses=held_losses,
        steps_done=step,
        wall_time_s=wall,
        total_wall_time_s=past_wall + wall,
        config=config,
    )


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
