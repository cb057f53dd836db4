"""``dualgf.plan``: run DualGF, its ablations or a baseline on tasks or user scenes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import import_module
from typing import Any

import numpy as np

from dualgf import _core
from dualgf._validation import (
    ENV_BYTES,
    FIELD_BACKENDS,
    check_count,
    check_field_backend,
    check_memory,
    check_seed,
    memory_limit,
)
from dualgf.errors import DTypeError, InvalidInputError
from dualgf.families import get_family
from dualgf.planners import (
    PLANNERS,
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    PotentialFieldParams,
    PRMParams,
    TarGFORCAParams,
    default_params,
)
from dualgf.runners import PlannerRun
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import TaskInfo, get_task

__all__ = ["FIELD_BACKENDS", "PlanResult", "load_shipped_fields", "plan"]

#: What ``fields=`` takes per slot: a ScoreField, a path to a field file, or any callable
#: ``float32[B, d] -> float32[B, d_a]`` (``dualgf.fields.resolve``).
FieldLike = Any

#: Longest episode ``plan`` runs (ours: records grow with T × B; 100× the paper's horizon).
MAX_HORIZON = 10_000


def plan_bytes(info: TaskInfo, num_episodes: int, steps: int) -> int:
    """An upper estimate of the memory ``plan`` needs for ``num_episodes`` episodes of
    ``steps`` steps: the environments and the records (states, actions, λ, rewards and
    contacts per step and episode, float32)."""
    d, da = info.layout.dim, info.layout.agent_dim
    per_episode = ENV_BYTES + 4 * ((steps + 1) * d + steps * (da + 3))
    return num_episodes * per_episode


def _check_memory(info: TaskInfo, num_episodes: int, steps: int) -> None:
    need = plan_bytes(info, num_episodes, steps)
    chunk = max(1, num_episodes * memory_limit() // max(need, 1))
    check_memory(
        f"{num_episodes} episodes × {steps} steps of {info.name!r}",
        need,
        f"plan at most {chunk} episodes a call (episode i uses seed + i, so num_episodes=k, "
        "seed=s + j·k for j = 0, 1, ... gives the same episodes)",
    )


@dataclass
class PlanResult:
    """The episodes one call of :func:`plan` ran, as arrays with the step index first.

    Attributes:
        planner: the planner's name.
        task: the task whose rules the episodes followed.
        states: ``(T + 1, B, d)`` normalised states, the start first.
        actions: ``(T, B, a)`` velocity commands of the agent part, m/s.
        rewards: ``(T, B)`` task rewards.
        collisions: ``(T, B)`` bodies touched per step (object pairs in the ball and room
            families): a lasting contact counts at every step.
        contact_events: ``(T, B)`` contact events per step: bodies (pairs) that touch in the
            step and did not in the one before, so a lasting contact counts once.
        lambdas: ``(T, B)`` mixing rate λ_t of DualGF (``None`` for the baselines).
        policy_seconds: ``(T,)`` wall time of the planner per step for the whole batch
            (field callbacks included; re-planning included for PRM).
        simulation_seconds: ``(T,)`` wall time of the simulation per step.
        scenes: the initial scenes as the family's arrays, batch first, SI units
            (Navigation: ``agents (B, 2)``, ``goals (B, 2)``, ``obstacles (B, n, 4)``).
        info: settings used (planner parameters, fields' metadata); DualGF+ adds
            ``modes`` (T, B): what each step did (bit flags 1 settle, 2 barrier, 4 follow).
    """

    planner: str
    task: str
    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    collisions: np.ndarray
    contact_events: np.ndarray
    lambdas: np.ndarray | None
    policy_seconds: np.ndarray
    simulation_seconds: np.ndarray
    scenes: dict[str, np.ndarray]
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def num_episodes(self) -> int:
        """Number of episodes ``B``."""
        return int(self.states.shape[1])

    @property
    def horizon(self) -> int:
        """Steps per episode ``T``."""
        return int(self.rewards.shape[0])

    @property
    def task_info(self) -> TaskInfo:
        """The task's :class:`TaskInfo`."""
        return get_task(self.task)

    @property
    def success(self) -> np.ndarray:
        """``(B,)``: no collision in the episode (§5.2)."""
        return self.collisions.sum(axis=0) == 0

    @property
    def returns(self) -> np.ndarray:
        """``(B,)``: the episode return ``Σ_t r_t``."""
        return self.rewards.sum(axis=0, dtype=np.float64)

    def agent_states(self) -> np.ndarray:
        """``(T + 1, B, d_a)``: the agent part of the states (normalised)."""
        return self.task_info.layout.agent_part(self.states)

    def positions(self) -> np.ndarray:
        """Positions of the moving parts in metres (Navigation: ``(T + 1, B, 2)``)."""
        return get_family(self.task_info.family).positions(self)

    def goals(self) -> np.ndarray:
        """``(T + 1, B, 2)`` goal positions in metres, for families with a goal."""
        return get_family(self.task_info.family).goals(self)

    def ms_per_step(self) -> float:
        """Planner milliseconds per step and episode: the batch's planning time per step
        divided by the batch size (the paper's Table 2 counts the planner, not physics)."""
        return float(self.policy_seconds.mean() * 1e3 / self.num_episodes)

    def summary(self) -> dict[str, float | None]:
        """The family's metrics (Navigation: TRS, SR, TR over successful episodes or
        ``None``, ACN) and ms per step."""
        return get_family(self.task_info.family).summarize(self)


def _make_env(scene: Any, task: str | None, num_episodes: int, seed: int) -> tuple[Any, TaskInfo]:
    if isinstance(scene, str):
        if task is not None and task != scene:
            raise InvalidInputError(f"scene names task {scene!r} but task={task!r}")
        info = get_task(scene)
        env = _core.VecEnv(info.name, num_episodes, 0)
        env.reset([check_seed(seed + i, "seed + episode") for i in range(num_episodes)])
        return env, info
    info = get_task(task or "navigation-dynamic")
    arrays = get_family(info.family).scene_arrays(scene, num_episodes, info)
    batch = len(next(iter(arrays.values())))
    env = _core.VecEnv(info.name, batch, 0)
    seeds = [check_seed(seed + i, "seed + episode") for i in range(batch)]
    env.reset_to_scenes(arrays, seeds)
    return env, info


def plan(
    scene: str | Any = "navigation-dynamic",
    *,
    planner: str = "dualgf",
    task: str | None = None,
    fields: Sequence[FieldLike] | None = None,
    params: DualGFParams
    | DualGFPlusParams
    | PRMParams
    | PotentialFieldParams
    | TarGFORCAParams
    | LearnedParams
    | None = None,
    horizon: int | None = None,
    num_episodes: int = 1,
    seed: int = 0,
    field_backend: str = "auto",
) -> PlanResult:
    """Plans episodes with one planner, batched over episodes.

    Args:
        scene: a task name (``num_episodes`` initial scenes are drawn; episode ``i`` uses
            seed ``seed + i``, the same for every planner), or a scene of the task's family
            (Navigation: a :class:`dualgf.scenes.Scene` or a mapping with ``start``,
            ``goal``, ``obstacles``), or a list of scenes (one episode each).
        planner: one of :data:`dualgf.planners.PLANNERS`.
        task: for user scenes, whose rules apply (default ``"navigation-dynamic"``; in
            ``"tracking"`` the goal is re-drawn when reached); it also names the family.
        fields: ``(target, support)`` fields for the DualGF planners: ScoreFields, paths
            to field files, or callables ``float32[B, d] -> float32[B, d_a]``; or
            ``"exact"``: the exact smoothed fields of the scenes (App. D.8; Navigation and
            Tracking, :mod:`dualgf.families.navigation.exact`). Default: the fields that ship
            with the package.
        params: planner settings; default :func:`dualgf.planners.default_params`.
        horizon: steps per episode (default: the task's).
        num_episodes: episodes when ``scene`` is a task name or a single scene.
        seed: base seed of the episodes.
        field_backend: how loaded fields are evaluated (:data:`FIELD_BACKENDS`): ``"auto"``
            runs networks the core implements (every field that ships) natively in Rust
            inside the loop and calls any other PyTorch module back once per step;
            ``"native"`` insists on the former, ``"python"`` on the latter. The two agree to
            float32 rounding (:mod:`dualgf.fields.native`).

    Returns:
        A :class:`PlanResult`.
    """
    if not isinstance(planner, str) or planner not in PLANNERS:
        raise InvalidInputError(
            f"unknown planner {planner!r}; known planners: {', '.join(PLANNERS)}"
        )
    num_episodes = check_count(num_episodes, "num_episodes")
    seed = check_seed(seed)
    field_backend = check_field_backend(field_backend)
    # Bounds first, before any environment is built.
    planned = get_task(scene if isinstance(scene, str) else task or "navigation-dynamic")
    steps = planned.horizon if horizon is None else check_count(horizon, "horizon")
    if steps > MAX_HORIZON:
        raise InvalidInputError(f"horizon must be at most {MAX_HORIZON}, got {steps}")
    _check_memory(planned, num_episodes, steps)
    env, info = _make_env(scene, task, num_episodes, seed)
    get_family(info.family).check_planner(planner)
    params = default_params(planner, info.name) if params is None else params
    initial_scenes = env.scenes()
    details: dict[str, Any] = {"params": params}
    spec = PLANNERS[planner]
    if not isinstance(params, spec.params):
        raise DTypeError(
            f"planner {planner!r} takes {spec.params.__name__}, got {type(params).__name__}"
        )
    module, function = spec.runner.split(":")
    runner = getattr(import_module(module), function)
    run = PlannerRun(env, info, planner, params, fields, steps, seed, field_backend, details)
    record = runner(run)
    return PlanResult(
        planner=planner,
        task=info.name,
        states=record["states"],
        actions=record["actions"],
        rewards=record["rewards"],
        collisions=record["collisions"],
        contact_events=record["contact_events"],
        lambdas=record.get("lambdas"),
        policy_seconds=record["policy_seconds"],
        simulation_seconds=record["simulation_seconds"],
        scenes=initial_scenes,
        info=details,
    )
