"""The planner runners: one function per kind of planner, each running a batch of
episodes in the core. ``dualgf.planners.PLANNERS`` names each planner's settings type and
runner (``"dualgf.runners:run_dualgf"``); ``dualgf.plan`` checks the settings' type and
calls the runner with a :class:`PlannerRun`."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dualgf import _core
from dualgf.errors import DTypeError, FieldFileError, InvalidInputError
from dualgf.planners import (
    IMAGE_PLANNERS,
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    check_plus_ablation,
)
from dualgf.registry import get_family
from dualgf.shipped import shipped_policy_path
from dualgf.tasks import TaskInfo
from dualgf.threads import field_threads

__all__ = [
    "PlannerRun",
    "run_dualgf",
    "run_dualgf_plus",
    "run_learned",
    "run_potential_field",
    "run_prm",
    "run_targf_orca",
]


@dataclass
class PlannerRun:
    """What a runner gets: the batch of environments (reset to the episodes' starts), the
    task, the planner's name and settings (of its type), the fields as ``plan`` took them,
    the steps, the base seed and the field backend. The runner returns the core's record
    and may add what it measured to ``details`` (``PlanResult.info``)."""

    env: Any
    info: TaskInfo
    planner: str
    params: Any
    fields: Sequence[Any] | str | None
    steps: int
    seed: int
    backend: str = "auto"
    details: dict[str, Any] = field(default_factory=dict)


def _settle(params: DualGFParams | DualGFPlusParams, info: TaskInfo) -> tuple[float, float] | None:
    """The core's settling parameters: ``(σ(t)², position_scale / Δt)`` at the fields'
    noise level t = 0.01, or ``None`` when off."""
    if not params.settle:
        return None
    from dualgf.fields.sde import FIELD_T, marginal_std

    return float(marginal_std(FIELD_T)) ** 2, info.position_scale / info.dt


#: The λ rule each DualGF planner runs (§6.2's ablations, and ours with settling).
_DUALGF_RULES = {
    "dualgf": "adaptive",
    "dualgf-fixed": "fixed",
    "dualgf-wo-sup": "zero",
    "dualgf-settle": "adaptive",
    "dualgf-image": "adaptive",
    "dualgf-image-fixed": "fixed",
    "dualgf-image-wo-sup": "zero",
}


def _fields_of_planner(run: PlannerRun) -> Any:
    """The fields of a DualGF planner as ``plan`` takes them, checked for its field set: an
    image planner (App. D.4) gets the shipped image fields unless given, and given field
    files must hold image networks; the others refuse image fields."""
    from dualgf.fields import ScoreField, load_field
    from dualgf.shipped import load_shipped_fields

    image = run.planner in IMAGE_PLANNERS
    if image and run.fields is None:
        return load_shipped_fields(run.info.name, "image")
    if run.fields is None or isinstance(run.fields, str | bytes | os.PathLike):
        return run.fields  # the shipped state fields, "exact", or an error in prepare_fields
    if not isinstance(run.fields, Sequence) or len(run.fields) != 2:
        return run.fields
    networks = get_family(run.info.family).field_set_networks.get("image", ())
    pair = []
    for kind, value in zip(("target", "support"), run.fields, strict=True):
        if isinstance(value, str | os.PathLike):
            value = load_field(value, kind=kind)
        if isinstance(value, ScoreField):
            name = value.metadata.get("network", {}).get("name")
            if image and name not in networks:
                raise FieldFileError(
                    f"planner {run.planner!r} plans with image fields (networks "
                    f"{', '.join(networks) or 'none in this family'}); the {kind} field is a "
                    f"{name!r} network over states (use planner 'dualgf')"
                )
            if not image and name in networks:
                raise FieldFileError(
                    f"planner {run.planner!r} plans with fields over states; the {kind} field "
                    f"is the image network {name!r} (use planner 'dualgf-image')"
                )
        pair.append(value)
    return tuple(pair)


def run_dualgf(run: PlannerRun) -> dict[str, Any]:
    """DualGF (Eq. 12) and its ablations."""
    from dualgf.fields.resolve import prepare_fields

    params, info, env = run.params, run.info, run.env
    if params.rule != _DUALGF_RULES[run.planner]:
        raise InvalidInputError(
            f"planner {run.planner!r} uses rule {_DUALGF_RULES[run.planner]!r}, "
            f"params have {params.rule!r}"
        )
    if run.planner == "dualgf-settle" and not params.settle:
        raise InvalidInputError("planner 'dualgf-settle' needs params with settle=True")
    fields = _fields_of_planner(run)
    target, support, fused = prepare_fields(
        fields,
        info,
        env.num_envs,
        run.details,
        fuse_them=params.rule != "zero",
        backend=run.backend,
    )
    with field_threads(env.num_envs):
        return _core.run_dualgf_rollout(
            env,
            target if fused is None else fused,
            support,
            params,
            steps=run.steps,
            v_max=info.v_max,
            settle=_settle(params, info),
            fused=fused is not None,
        )


def run_dualgf_plus(run: PlannerRun) -> dict[str, Any]:
    """DualGF+ and its ablations in the core; ``details["modes"]`` gets what each step
    did."""
    from dualgf.fields.resolve import prepare_fields
    from dualgf.fields.sde import FIELD_T, marginal_std

    params, info, env, details = run.params, run.info, run.env, run.details
    check_plus_ablation(params, run.planner)
    target, support, fused = prepare_fields(
        run.fields, info, env.num_envs, details, backend=run.backend, support_t=params.support_t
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
            steps=run.steps,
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


def run_learned(run: PlannerRun) -> dict[str, Any]:
    """A learned baseline's policy (Stable-Baselines3), stepped on the whole batch."""
    if run.fields is not None:
        raise InvalidInputError(
            f"planner {run.planner!r} is a trained policy: it takes no fields (TarGF(SAC) "
            "uses the shipped target field it was trained with)"
        )
    policy = _learned_policy(run.planner, run.info, run.params)
    run.details["policy"] = policy.metadata
    return _run_policy(run.env, policy, run.steps)


def run_prm(run: PlannerRun) -> dict[str, Any]:
    """PRM (App. C.6), re-planning when the goal moves; ``details["planning"]`` gets its
    planning statistics."""
    params = run.params
    record = _core.run_prm_rollout(
        run.env,
        steps=run.steps,
        num_samples=params.num_samples,
        k_neighbours=params.k_neighbours,
        max_edge_length=float(params.max_edge_length),
        seed=run.seed,
    )
    run.details["planning"] = record.pop("planning")
    return record


def run_potential_field(run: PlannerRun) -> dict[str, Any]:
    """The artificial potential field (App. C.7)."""
    params = run.params
    return _core.run_potential_field_rollout(
        run.env,
        steps=run.steps,
        zeta=float(params.zeta),
        eta=float(params.eta),
        q_star=float(params.q_star),
    )


def run_targf_orca(run: PlannerRun) -> dict[str, Any]:
    """TarGF(ORCA) (App. C.3): the target field's gradient as ORCA's preferred velocities."""
    from dualgf.fields.resolve import resolve_fields

    params, info, env = run.params, run.info, run.env
    target, _ = resolve_fields(run.fields, info)
    if hasattr(target, "warm_up"):
        target.warm_up(env.num_envs)
    run.details["fields"] = {"target": getattr(target, "metadata", repr(target))}
    with field_threads(env.num_envs):
        return _core.run_targf_orca_rollout(
            env,
            target,
            steps=run.steps,
            neighbours=params.neighbours,
            time_horizon=float(params.time_horizon),
            radius=float(params.radius),
            max_speed=info.v_max,
            least_violation=params.infeasible == "least-violation",
        )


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
    actions, rewards, collisions, events, policy_s, sim_s = [], [], [], [], [], []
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
            events.append(env.contact_events)
    return {
        "states": np.stack(states),
        "actions": np.stack(actions),
        "rewards": np.stack(rewards),
        "collisions": np.stack(collisions),
        "contact_events": np.stack(events),
        "policy_seconds": np.asarray(policy_s),
        "simulation_seconds": np.asarray(sim_s),
    }
