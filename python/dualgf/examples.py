"""Target examples, support examples and initial states, sampled in Rust.

Sets are plain numpy arrays with metadata, saved to and loaded from ``.npz`` files.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dualgf import _core
from dualgf._validation import check_count, check_seed
from dualgf.errors import InvalidInputError
from dualgf.tasks import StateLayout, get_task

__all__ = [
    "Examples",
    "load_examples",
    "sample_initial_states",
    "sample_support_examples",
    "sample_target_examples",
]

ExampleKind = Literal["target", "support", "initial"]
_FORMAT = "dualgf-examples"
_FORMAT_VERSION = 1

# Paper defaults (App. A.1): 100,000 target examples; 200 layouts × 1000 support examples.
DEFAULT_TARGET_COUNT = 100_000
DEFAULT_SUPPORT_LAYOUTS = 200
DEFAULT_SUPPORT_PER_LAYOUT = 1000


@dataclass
class Examples:
    """A set of states with what made them.

    Attributes:
        states: ``(N, d)`` float32 array of normalised states.
        task: the task name.
        kind: ``"target"``, ``"support"`` or ``"initial"``.
        layout: the state layout's signature (see :class:`dualgf.tasks.StateLayout`).
        agent_dim: dimension of the agent part ``s_a``.
        metadata: sampler arguments, seed, the task's constants, format version.
    """

    states: np.ndarray
    task: str
    kind: ExampleKind
    layout: str
    agent_dim: int
    metadata: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.states.shape[0])

    @property
    def state_layout(self) -> StateLayout:
        """The task's :class:`StateLayout`."""
        return get_task(self.task).layout

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the set to ``path`` (``.npz``) and returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            **self.metadata,
            "format": _FORMAT,
            "format_version": _FORMAT_VERSION,
            "task": self.task,
            "kind": self.kind,
            "layout": self.layout,
            "agent_dim": self.agent_dim,
            "count": len(self),
            "dim": int(self.states.shape[1]),
        }
        np.savez(path, states=self.states, metadata=np.array(json.dumps(meta)))
        return path


def load_examples(path: str | os.PathLike[str]) -> Examples:
    """Loads a set written by :meth:`Examples.save`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            states = np.ascontiguousarray(data["states"], dtype=np.float32)
            meta = json.loads(str(data["metadata"]))
    except (KeyError, ValueError, OSError) as err:
        if isinstance(err, FileNotFoundError):
            raise
        raise InvalidInputError(f"{path} is not a dualgf examples file: {err}") from err
    if meta.get("format") != _FORMAT:
        raise InvalidInputError(
            f"{path} is not a dualgf examples file (format {meta.get('format')!r})"
        )
    if states.ndim != 2 or states.shape[1] != meta["dim"]:
        raise InvalidInputError(
            f"{path}: states of shape {states.shape} do not match dim {meta['dim']}"
        )
    return Examples(
        states=states,
        task=meta["task"],
        kind=meta["kind"],
        layout=meta["layout"],
        agent_dim=int(meta["agent_dim"]),
        metadata=meta,
    )


def _make(task: str, kind: ExampleKind, states: np.ndarray, **args: Any) -> Examples:
    info = get_task(task)
    return Examples(
        states=states,
        task=task,
        kind=kind,
        layout=info.layout.signature,
        agent_dim=info.layout.agent_dim,
        metadata={"sampler": args, "config": dict(info.config)},
    )


def sample_target_examples(
    task: str = "navigation-dynamic", count: int = DEFAULT_TARGET_COUNT, seed: int = 0
) -> Examples:
    """Target examples (App. A.1): random obstacles and goal, the agent drawn from
    ``N(g, 0.1² I)`` (normalised units) until it is collision-free.

    Layouts are random for every task, so one pair of fields serves all three.
    """
    get_task(task)
    count = check_count(count, "count")
    seed = check_seed(seed)
    states = _core.sample_target_examples(count, seed)
    return _make(task, "target", states, count=count, seed=seed)


def sample_support_examples(
    task: str = "navigation-dynamic",
    num_layouts: int = DEFAULT_SUPPORT_LAYOUTS,
    per_layout: int = DEFAULT_SUPPORT_PER_LAYOUT,
    seed: int = 0,
) -> Examples:
    """Support examples (App. A.1): ``num_layouts`` random layouts, each with ``per_layout``
    agents uniform over its collision-free space. Rows come layout by layout."""
    get_task(task)
    num_layouts = check_count(num_layouts, "num_layouts")
    per_layout = check_count(per_layout, "per_layout")
    seed = check_seed(seed)
    states = _core.sample_support_examples(num_layouts, per_layout, seed)
    return _make(task, "support", states, num_layouts=num_layouts, per_layout=per_layout, seed=seed)


def sample_initial_states(task: str, count: int, seed: int = 0) -> Examples:
    """Initial states of ``task``: obstacles first, then a free agent and a free goal."""
    get_task(task)
    count = check_count(count, "count")
    seed = check_seed(seed)
    states = _core.sample_initial_states(task, count, seed)
    return _make(task, "initial", states, count=count, seed=seed)
