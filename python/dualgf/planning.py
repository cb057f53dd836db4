"""``dualgf.plan``: run DualGF, its ablations or a baseline on tasks or user scenes."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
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
from dualgf.errors import DTypeError, FieldFileError, InvalidInputError, UnsupportedError
from dualgf.families import get_family
from dualgf.layout import StateLayout
from dualgf.planners import (
    LEARNED_PLANNERS,
    PLANNERS,
    PLUS_ABLATIONS,
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    PotentialFieldParams,
    PRMParams,
    TarGFORCAParams,
    check_plus_ablation,
    default_params,
)
from dualgf.shipped import (
    load_shipped_fields,
    shipped_policy_path,
)
from dualgf.tasks import TaskInfo, get_task
from dualgf.threads import field_threads

__all__ = ["FIELD_BACKENDS", "PlanResult", "load_shipped_fields", "plan"]

FieldLike = Any  # a ScoreField, a path to a field file, or any callable states -> gradients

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
        collisions: ``(T, B)`` bodies touched per step.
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


def _resolve_field(value: FieldLike, kind: str, info: TaskInfo) -> Any:
    from dualgf.fields import ScoreField, load_field

    if isinstance(value, str | os.PathLike):
        value = load_field(value, kind=kind)
    if isinstance(value, ScoreField):
        if value.kind != kind:
            raise FieldFileError(f"the {kind} field slot got a {value.kind!r} field")
        if not get_family(info.family).field_fits(StateLayout.parse(value.layout), info, kind):
            raise FieldFileError(
                f"the {kind} field was made for layout {value.layout!r}, task {info.name!r} "
                f"has {info.layout.signature!r}"
            )
        if value.task not in (info.name, info.family):
            raise FieldFileError(
                f"the {kind} field was made for task {value.task!r}, not {info.name!r}"
            )
    elif not callable(value):
        raise DTypeError(
            f"the {kind} field must be a ScoreField, a path or a callable, got {value!r}"
        )
    return value


def _fields(fields: Sequence[FieldLike] | None, info: TaskInfo) -> tuple[Any, Any]:
    if fields is None:
        target, support = load_shipped_fields(info.name)
    elif isinstance(fields, str) and fields == "exact":
        return get_family(info.family).exact_fields(info.name)
    else:
        if isinstance(fields, str | os.PathLike | bytes):
            raise InvalidInputError(
                f"fields must be a pair (target, support) or 'exact', got {fields!r:.80}"
            )
        if not isinstance(fields, Sequence):
            raise DTypeError(
                "fields must be a pair (target, support) or 'exact', got "
                f"{type(fields).__name__} {fields!r:.60}"
            )
        if len(fields) != 2:
            raise InvalidInputError(
                f"fields must be a pair (target, support) or 'exact', got {len(fields)} items"
            )
        target, support = fields
    return _resolve_field(target, "target", info), _resolve_field(support, "support", info)


#: The last fused pair: ``(target, support, backend, fused)``. One entry, so memory stays
#: flat however many fields a process loads; a repeated plan with the same fields reuses it.
_LAST_FUSED: list[tuple[Any, Any, str, Any]] = []


def _fused(target: Any, support: Any, backend: str = "auto") -> Any:
    """Both loaded fields as one native evaluator when both are
    :class:`dualgf.fields.ScoreField` of networks the core implements and ``backend`` is
    ``"auto"`` or ``"native"``; else ``None`` (two Python callbacks)."""
    from dualgf.fields import ScoreField
    from dualgf.fields.native import native_fields

    if backend == "python":
        return None
    if not (isinstance(target, ScoreField) and isinstance(support, ScoreField)):
        if backend == "native":
            raise UnsupportedError(
                "field_backend='native' needs two loaded field files (ScoreFields), "
                f"got {type(target).__name__} and {type(support).__name__}"
            )
        return None
    if _LAST_FUSED and _LAST_FUSED[0][:3] == (target, support, backend):
        return _LAST_FUSED[0][3]
    try:
        fused = native_fields(target, support)
    except FieldFileError:
        # The core refuses a description PyTorch could build: with "auto", PyTorch evaluates.
        if backend == "native":
            raise
        fused = None
    if fused is None and backend == "native":
        names = [f.metadata.get("network", {}).get("name", "?") for f in (target, support)]
        raise UnsupportedError(
            f"the core has no native evaluator for these networks ({' / '.join(names)}) or it "
            "disagrees with PyTorch on them; use field_backend='auto' or 'python'"
        )
    if fused is None:
        return None
    _LAST_FUSED[:] = [(target, support, backend, fused)]
    return fused


def _settle(params: DualGFParams | DualGFPlusParams, info: TaskInfo) -> tuple[float, float] | None:
    """The core's settling parameters: ``(σ(t)², position_scale / Δt)`` at the fields'
    noise level t = 0.01, or ``None`` when off."""
    if not params.settle:
        return None
    from dualgf.fields.sde import FIELD_T, marginal_std

    return float(marginal_std(FIELD_T)) ** 2, info.position_scale / info.dt


def _prepared_fields(
    fields: Sequence[FieldLike] | None,
    info: TaskInfo,
    num_envs: int,
    details: dict[str, Any],
    *,
    fuse: bool = True,
    backend: str = "auto",
    support_t: float | None = None,
) -> tuple[Any, Any, Any]:
    """``(target, support, fused)``: the fields resolved (the support at noise level
    ``support_t`` if given), fused into one native evaluator (see
    :data:`FIELD_BACKENDS`) when ``fuse`` and they can be (else ``fused`` is ``None``),
    warmed up, and described in ``details``."""
    target, support = _fields(fields, info)
    if support_t is not None:
        if not hasattr(support, "at_noise_level"):
            raise UnsupportedError(
                "support_t needs a loaded support field (a ScoreField or a field file) or "
                f"the exact fields, got {type(support).__name__}"
            )
        support = support.at_noise_level(support_t)
    fused = _fused(target, support, backend) if fuse else None
    for f in (target, support) if fused is None else (fused,):
        if hasattr(f, "warm_up"):
            f.warm_up(num_envs)
    details["fields"] = {
        k: getattr(f, "metadata", repr(f)) for k, f in (("target", target), ("support", support))
    }
    details["fused_fields"] = fused is not None
    details["field_backend"] = "callbacks" if fused is None else "native"
    return target, support, fused


def _run_dualgf_plus(
    env: Any,
    info: TaskInfo,
    params: DualGFPlusParams,
    fields: Sequence[FieldLike] | None,
    steps: int,
    details: dict[str, Any],
    backend: str = "auto",
) -> dict[str, Any]:
    """DualGF+ in the core; ``details["modes"]`` gets what each step did."""
    from dualgf.fields.sde import FIELD_T, marginal_std

    target, support, fused = _prepared_fields(
        fields, info, env.num_envs, details, backend=backend, support_t=params.support_t
    )
    # The barrier reads the clearance in units of the support field's own noise.
    support_noise = float(marginal_std(getattr(support, "t", FIELD_T)))
    object_dim = 0
    if params.object_barrier:
        width = info.layout.agent_segment_width
        if width is None:
            raise InvalidInputError(
                f"object_barrier needs agent segments of one width; {info.name!r} has "
                f"{info.layout.signature!r}"
            )
        object_dim = width
    with field_threads(env.num_envs):
        record = _core.run_dualgf_plus_rollout(
            env,
            target if fused is None else fused,
            support,
            params,
            steps=steps,
            v_max=info.v_max,
            noise_std=support_noise,
            step_length=info.v_max * info.dt / info.position_scale,
            object_dim=object_dim,
            settle=_settle(params, info),
            fused=fused is not None,
        )
    details["modes"] = record.pop("modes")
    # Field rows per environment and step: the batch's own, plus the lookahead's.
    imagined = record.pop("imagined_rows")
    details["field_evaluations_per_step"] = 1.0 + float(imagined.sum()) / max(
        imagined.size * env.num_envs, 1
    )
    return record


def _learned_policy(planner: str, info: TaskInfo, params: LearnedParams) -> Any:
    """The policy of a learned baseline: a loaded one, a file, or the shipped file."""
    from dualgf.learned.policy import LoadedPolicy, load_policy

    policy = params.policy
    if isinstance(policy, LoadedPolicy):
        if (policy.method, policy.task) != (planner, info.name):
            raise FieldFileError(
                f"the policy is {policy.method!r} on {policy.task!r}, "
                f"not {planner!r} on {info.name!r}"
            )
        return policy
    if policy is None:
        path = shipped_policy_path(planner, info.name)
        if not path.exists():
            raise FieldFileError(
                f"no shipped {planner!r} policy for {info.name!r}; train one with "
                f"`dualgf train-baseline {planner} --task {info.name}` and pass "
                "params=LearnedParams(policy=<its policy.zip>)"
            )
        policy = path
    if not isinstance(policy, str | os.PathLike):
        raise DTypeError(f"LearnedParams.policy must be a path or a loaded policy, got {policy!r}")
    return load_policy(policy, method=planner, task=info.name)


def _run_policy(env: Any, policy: Any, steps: int) -> dict[str, Any]:
    """Steps ``env`` for ``steps`` steps with ``policy.act`` on the whole batch; the record
    of the Rust rollouts (no λ)."""
    states = [env.states()]
    actions, rewards, collisions, policy_s, sim_s = [], [], [], [], []
    with field_threads(env.num_envs):
        for _ in range(steps):
            start = time.perf_counter()
            command = policy.act(states[-1])
            middle = time.perf_counter()
            next_states, reward, touched, _, _ = env.step(command)
            policy_s.append(middle - start)
            sim_s.append(time.perf_counter() - middle)
            states.append(next_states)
            actions.append(command)
            rewards.append(reward)
            collisions.append(touched)
    return {
        "states": np.stack(states),
        "actions": np.stack(actions),
        "rewards": np.stack(rewards),
        "collisions": np.stack(collisions),
        "policy_seconds": np.asarray(policy_s),
        "simulation_seconds": np.asarray(sim_s),
    }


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
            Tracking, :mod:`dualgf.exact`). Default: the fields that ship with the package.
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
    if planner not in PLANNERS:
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

    if planner in PLUS_ABLATIONS:
        if not isinstance(params, DualGFPlusParams):
            raise DTypeError(
                f"planner {planner!r} takes DualGFPlusParams, got {type(params).__name__}"
            )
        check_plus_ablation(params, planner)
        record = _run_dualgf_plus(env, info, params, fields, steps, details, field_backend)
    elif planner.startswith("dualgf"):
        if not isinstance(params, DualGFParams):
            raise DTypeError(f"planner {planner!r} takes DualGFParams, got {type(params).__name__}")
        expected_rule = {
            "dualgf": "adaptive",
            "dualgf-fixed": "fixed",
            "dualgf-wo-sup": "zero",
            "dualgf-settle": "adaptive",
        }
        if params.rule != expected_rule[planner]:
            raise InvalidInputError(
                f"planner {planner!r} uses rule {expected_rule[planner]!r}, "
                f"params have {params.rule!r}"
            )
        if planner == "dualgf-settle" and not params.settle:
            raise InvalidInputError("planner 'dualgf-settle' needs params with settle=True")
        target, support, fused = _prepared_fields(
            fields, info, env.num_envs, details, fuse=params.rule != "zero", backend=field_backend
        )
        with field_threads(env.num_envs):
            record = _core.run_dualgf_rollout(
                env,
                target if fused is None else fused,
                support,
                params,
                steps=steps,
                v_max=info.v_max,
                settle=_settle(params, info),
                fused=fused is not None,
            )
    elif planner in LEARNED_PLANNERS:
        if not isinstance(params, LearnedParams):
            raise DTypeError(
                f"planner {planner!r} takes LearnedParams, got {type(params).__name__}"
            )
        if fields is not None:
            raise InvalidInputError(
                f"planner {planner!r} is a trained policy: it takes no fields (TarGF(SAC) "
                "uses the shipped target field it was trained with)"
            )
        policy = _learned_policy(planner, info, params)
        details["policy"] = policy.metadata
        record = _run_policy(env, policy, steps)
    elif planner == "prm":
        if not isinstance(params, PRMParams):
            raise DTypeError(f"planner 'prm' takes PRMParams, got {type(params).__name__}")
        record = _core.run_prm_rollout(
            env,
            steps=steps,
            num_samples=params.num_samples,
            k_neighbours=params.k_neighbours,
            max_edge_length=float(params.max_edge_length),
            seed=seed,
        )
        details["planning"] = record.pop("planning")
    elif planner == "targf-orca":
        if not isinstance(params, TarGFORCAParams):
            raise DTypeError(
                f"planner 'targf-orca' takes TarGFORCAParams, got {type(params).__name__}"
            )
        target, _ = _fields(fields, info)
        if hasattr(target, "warm_up"):
            target.warm_up(env.num_envs)
        details["fields"] = {"target": getattr(target, "metadata", repr(target))}
        with field_threads(env.num_envs):
            record = _core.run_targf_orca_rollout(
                env,
                target,
                steps=steps,
                neighbours=check_count(params.neighbours, "neighbours"),
                time_horizon=float(params.time_horizon),
                radius=float(params.radius),
                max_speed=info.v_max,
                least_violation=params.infeasible == "least-violation",
            )
    else:
        if not isinstance(params, PotentialFieldParams):
            raise DTypeError(
                f"planner 'potential-field' takes PotentialFieldParams, got {type(params).__name__}"
            )
        record = _core.run_potential_field_rollout(
            env,
            steps=steps,
            zeta=float(params.zeta),
            eta=float(params.eta),
            q_star=float(params.q_star),
        )
    return PlanResult(
        planner=planner,
        task=info.name,
        states=record["states"],
        actions=record["actions"],
        rewards=record["rewards"],
        collisions=record["collisions"],
        lambdas=record.get("lambdas"),
        policy_seconds=record["policy_seconds"],
        simulation_seconds=record["simulation_seconds"],
        scenes=initial_scenes,
        info=details,
    )
