"""Target examples, support examples and initial states, sampled in Rust.

Sets are plain numpy arrays with metadata, saved to and loaded from ``.npz`` files.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dualgf import _core
from dualgf._files import atomic_output
from dualgf._validation import check_count, check_memory, check_seed
from dualgf.errors import ExamplesFileError, InvalidInputError
from dualgf.layout import StateLayout
from dualgf.tasks import get_task

__all__ = [
    "Examples",
    "load_examples",
    "sample_initial_states",
    "sample_support_examples",
    "sample_target_examples",
]

ExampleKind = Literal["target", "support", "initial"]
#: How support examples are drawn (see ``sample_support_examples``).
SupportProcedure = Literal["uniform", "paper"]
SUPPORT_PROCEDURES: tuple[str, ...] = ("uniform", "paper")
_FORMAT = "dualgf-examples"
#: The example kinds a file may hold.
_KINDS: tuple[str, ...] = ("target", "support", "initial")
_FORMAT_VERSION = 1

# Paper defaults (App. A.1): 100,000 target examples; 200 layouts (× 1000 agents, the
# Navigation family's support group).
DEFAULT_TARGET_COUNT = 100_000
DEFAULT_SUPPORT_LAYOUTS = 200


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
        """The :class:`StateLayout` of the states."""
        return StateLayout.parse(self.layout)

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
        with atomic_output(path) as tmp:
            np.savez(tmp, states=self.states, metadata=np.array(json.dumps(meta)))
        return path


def load_examples(path: str | os.PathLike[str]) -> Examples:
    """Loads a set written by :meth:`Examples.save` (read without unpickling). Raises
    ``FileNotFoundError`` for a missing file and ``ExamplesFileError`` naming the file and the
    key for anything else (a foreign, empty or damaged file, metadata of the wrong shape)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"examples file {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            states = np.ascontiguousarray(data["states"], dtype=np.float32)
            meta = json.loads(str(data["metadata"]))
    except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
        raise ExamplesFileError(f"{path} is not a dualgf examples file: {err}") from err
    _check_examples_metadata(path, meta, states)
    return Examples(
        states=states,
        task=meta["task"],
        kind=meta["kind"],
        layout=meta["layout"],
        agent_dim=int(meta["agent_dim"]),
        metadata=meta,
    )


def _check_examples_metadata(path: Path, meta: object, states: np.ndarray) -> None:
    """The metadata's schema: the format, a known task, an example kind, a layout whose
    widths are the states'."""
    bad = f"{path}: examples metadata"
    if not isinstance(meta, dict):
        raise ExamplesFileError(f"{bad} must be a JSON object, got {type(meta).__name__}")
    if meta.get("format") != _FORMAT:
        raise ExamplesFileError(
            f"{path} is not a dualgf examples file (format {meta.get('format')!r})"
        )
    for key in ("task", "kind", "layout"):
        if not isinstance(meta.get(key), str):
            raise ExamplesFileError(f"{bad} key {key!r} must be a string, got {meta.get(key)!r}")
    for key in ("dim", "agent_dim"):
        value = meta.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ExamplesFileError(f"{bad} key {key!r} must be an integer >= 1, got {value!r}")
    if meta["kind"] not in _KINDS:
        raise ExamplesFileError(f"{bad} key 'kind' must be one of {_KINDS}, got {meta['kind']!r}")
    try:
        get_task(meta["task"])
        layout = StateLayout.parse(meta["layout"])
    except InvalidInputError as err:
        raise ExamplesFileError(f"{bad}: {err}") from err
    if (layout.dim, layout.agent_dim) != (meta["dim"], meta["agent_dim"]):
        raise ExamplesFileError(
            f"{bad}: layout {meta['layout']!r} has d = {layout.dim}, d_a = {layout.agent_dim}; "
            f"the file says {meta['dim']}, {meta['agent_dim']}"
        )
    if states.ndim != 2 or states.shape[1] != meta["dim"]:
        raise ExamplesFileError(
            f"{path}: states of shape {states.shape} do not match dim {meta['dim']}"
        )


def _sample(task: str, kind: ExampleKind, count: int, seed: int, **args: Any) -> Examples:
    info = get_task(task)
    # Checked before the core allocates: the states, float32 (a failed allocation in Rust
    # would abort the process).
    check_memory(
        f"{count} {kind} examples of {task!r}",
        4 * count * info.layout.dim,
        "sample them in several sets with different seeds",
    )
    states, core_layout = _core.sample_examples(
        task, kind, count, seed, args.pop("group", 1), args.get("procedure", "uniform")
    )
    layout = StateLayout.from_core(core_layout)
    return Examples(
        states=states,
        task=task,
        kind=kind,
        layout=layout.signature,
        agent_dim=layout.agent_dim,
        metadata={"sampler": {"count": count, "seed": seed, **args}, "config": dict(info.config)},
    )


def sample_target_examples(
    task: str = "navigation-dynamic", count: int = DEFAULT_TARGET_COUNT, seed: int = 0
) -> Examples:
    """Target examples of ``task``: states that look done (Navigation, App. A.1: random
    obstacles and goal, the agent drawn from ``N(g, 0.1² I)`` until it is collision-free;
    the layouts are random for every navigation task, so one pair of fields serves all
    three)."""
    get_task(task)
    return _sample(task, "target", check_count(count, "count"), check_seed(seed))


def sample_support_examples(
    task: str = "navigation-dynamic",
    num_layouts: int = DEFAULT_SUPPORT_LAYOUTS,
    per_layout: int | None = None,
    seed: int = 0,
    procedure: SupportProcedure = "uniform",
) -> Examples:
    """Support examples of ``task``'s family: collision-free states. They come in
    ``num_layouts`` groups of ``per_layout`` that share their condition (Navigation, A.1:
    200 layouts × 1000 agents uniform over the free space, rows layout by layout; families
    without a shared condition draw ``num_layouts`` states, ``per_layout`` = 1).

    ``procedure``: ``"uniform"`` (default) draws them uniformly over the free space, as the
    paper defines support examples (§3); ``"paper"`` follows the paper's appendix as
    written. The two differ only for Ball Rearrangement, whose A.2 procedure (uniform
    positions, then physics that removes overlaps) piles pairs up at contact, 4.9× the bulk
    pair density, which cancels the ball–ball repulsion in the smoothed score; ``"uniform"``
    adds hard-disc Monte Carlo sweeps that remove that excess (docs/families/balls.md,
    "Support examples")."""
    info = get_task(task)
    num_layouts = check_count(num_layouts, "num_layouts")
    per_layout = info.support_group if per_layout is None else check_count(per_layout, "per_layout")
    seed = check_seed(seed)
    if procedure not in SUPPORT_PROCEDURES:
        raise InvalidInputError(f"procedure must be one of {SUPPORT_PROCEDURES}, got {procedure!r}")
    return _sample(
        task,
        "support",
        num_layouts * per_layout,
        seed,
        group=per_layout,
        num_layouts=num_layouts,
        per_layout=per_layout,
        procedure=procedure,
    )


def sample_initial_states(task: str, count: int, seed: int = 0) -> Examples:
    """Initial states of ``task``: state ``i`` is where episode ``i`` of
    ``plan(task, num_episodes=count, seed=seed)`` starts."""
    get_task(task)
    return _sample(task, "initial", check_count(count, "count"), check_seed(seed))
