"""The training loop of the score networks: seeded streams, batches, the held-out loss,
checkpoints every ``checkpoint_every`` steps and resumption from them (``train_field`` in
:mod:`dualgf.fields.training` checks the configuration and calls it)."""

from __future__ import annotations

import copy
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from dualgf.errors import DualGFError, InvalidInputError
from dualgf.layout import StateLayout

from .checkpoint import load_checkpoint, save_checkpoint
from .constants import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_FORMAT_VERSION,
    EVAL_CHUNK,
    FIELD_T,
    SIGMA,
)
from .export import export_field
from .loss import dsm_loss, dsm_loss_with_noise, sample_noise
from .registry import build_network

__all__ = ["TrainResult", "run_training"]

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
    gates: torch.Tensor | None = None,
) -> float:
    total = 0.0
    with torch.no_grad():
        for start in range(0, states.shape[0], EVAL_CHUNK):
            sl = slice(start, start + EVAL_CHUNK)
            loss = dsm_loss_with_noise(
                model,
                states[sl],
                t[sl],
                z[sl],
                sigma=SIGMA,
                agent_columns=columns,
                agent_gates=gates,
            )
            total += loss.item() * (min(states.shape[0], start + EVAL_CHUNK) - start)
    return total / states.shape[0]


def run_training(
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
    # Padded layouts (a presence role): padding slots are neither perturbed nor scored.
    gates = torch.from_numpy(layout.agent_gates) if (layout.agent_gates >= 0).any() else None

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
    # Noise draws per example and step (``train_field``'s ``noise_draws``).
    draws = int(config.get("noise_draws", 1))
    train_losses: list[float] = []
    held_losses: list[tuple[int, float]] = []
    step = 0
    past_wall = 0.0

    if resume and checkpoint_path is not None and checkpoint_path.exists():
        ckpt = load_checkpoint(checkpoint_path, config)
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
        save_checkpoint(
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
            if draws > 1:
                rows = rows.repeat_interleave(draws)
            loss = dsm_loss(
                model,
                train_states[rows],
                agent_dim,
                noise_gen,
                t_eps=config["t_eps"],
                t_max=config["t_max"],
                agent_columns=columns,
                references=None if references is None else references.of(rows),
                agent_gates=gates,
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
                held = _held_out_loss(scored, held_states, held_t, held_z, columns, gates)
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
