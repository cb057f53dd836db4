"""Planner names and their settings; each family keeps its defaults, with their sources.

Values marked *paper* come from the DualGF paper (section given); *ours* are choices of
this implementation where the paper is silent, with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from dualgf._validation import check_float, check_int, check_noise_level
from dualgf.errors import DTypeError, InvalidInputError, NonFiniteError
from dualgf.registry import family_of

#: The largest float32, the precision the core plans in.
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Largest PRM roadmap (ours: 50× the paper's budget of 2000; a roadmap of 10⁶ samples took
#: minutes to build here, 2000 take milliseconds).
MAX_PRM_SAMPLES = 100_000
#: Most edges tried per PRM node (ours: 10× PythonRobotics' N_KNN = 10; every edge is a
#: swept-disc check, so the roadmap's cost grows with it).
MAX_PRM_NEIGHBOURS = 100
#: Most neighbours ORCA avoids per ball (ours: every other ball of a scene of 1000; each
#: neighbour is a half-plane of the linear program).
MAX_ORCA_NEIGHBOURS = 1000

__all__ = [
    "IMAGE_PLANNERS",
    "LEARNED_PLANNERS",
    "PLANNERS",
    "DualGFParams",
    "DualGFPlusParams",
    "LearnedParams",
    "PRMParams",
    "PlannerSpec",
    "PotentialFieldParams",
    "TarGFORCAParams",
    "default_params",
]

#: The learned baselines (``dualgf.learned``): SB3 policies trained by
#: ``dualgf train-baseline``, run by ``plan`` from a policy file (:class:`LearnedParams`).
LEARNED_PLANNERS: tuple[str, ...] = ("sac", "targf-sac", "gail", "rce", "heuristic-sac")

LambdaRule = Literal["adaptive", "fixed", "zero"]

#: DualGF and its ablations with fields that read a picture of the scene (App. D.4, Table 3):
#: the same planner, the image fields that ship by default.
IMAGE_PLANNERS: tuple[str, ...] = ("dualgf-image", "dualgf-image-wo-sup", "dualgf-image-fixed")


#: The λ settings DualGF and DualGF+ share.
_LAMBDA_SETTINGS = ("lambda0", "c_prime", "mu_lambda", "lambda_grad_clip")


def _check_fields(params: Any, *, numbers: tuple[str, ...], flags: tuple[str, ...]) -> None:
    """Types of a settings dataclass: ``numbers`` are int or float (not bool), ``flags``
    bool, and ``rule`` one of λ's rules."""
    for name in numbers:
        value = getattr(params, name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise DTypeError(f"{name} must be a number, got {value!r}")
        # The core computes in float32: a larger value would become infinity there.
        if not math.isfinite(value):
            raise NonFiniteError(f"{name} must be finite, got {value!r}")
        if abs(value) > FLOAT32_MAX:
            raise InvalidInputError(
                f"{name} = {value!r} is beyond float32's range (|x| <= {FLOAT32_MAX:.4g}), "
                "which the planner computes in"
            )
    for name in flags:
        if not isinstance(getattr(params, name), bool):
            raise DTypeError(f"{name} must be a bool, got {getattr(params, name)!r}")
    rule = params.rule
    if rule not in ("adaptive", "fixed", "zero"):
        raise InvalidInputError(f"rule must be 'adaptive', 'fixed' or 'zero', got {rule!r}")


def _check_positive(params: Any, names: tuple[str, ...]) -> None:
    """Each of ``names`` a finite number > 0 within float32's range."""
    for name in names:
        check_float(name, getattr(params, name), low=0.0, high=FLOAT32_MAX, low_open=True,
                    high_open=False)  # fmt: skip


@dataclass(frozen=True)
class DualGFParams:
    """The DualGF planner (Eq. 12).

    Attributes:
        lambda0: initial mixing rate λ_0.
        c_prime: threshold c′ of the λ update (Eq. 10).
        mu_lambda: step size μ_λ of the λ update. Paper §4.1: 0.01.
        lambda_grad_clip: the λ update's gradient is clipped to ±this (App. D.7).
        rule: ``"adaptive"`` (Eq. 12), ``"fixed"`` (λ ≡ λ_0) or ``"zero"`` (λ ≡ 0).
        step_norm: ``"l2"``: the controller of Eq. 11, ``v_max · g / ‖g‖₂`` over the joint
            agent state (paper); ``"inf"``: the TarGF/EbOR reference code's scaling, the
            largest component of the command at ``v_max``.
        settle: ours, not the paper's: where Tweedie's estimate of the denoised target,
            ``s + σ(t)² g_tar``, is less than one full step away, move by ``σ(t)² g_tar``
            and leave the support field out (the target examples there are
            collision-free), so the agent slows down and stops at a target mode instead
            of being held off it by ``λ · g_sup`` from an obstacle beside it
            (``crates/dualgf-core/src/dualgf.rs``, ``Settle``).
    """

    lambda0: float
    c_prime: float
    mu_lambda: float = 0.01
    lambda_grad_clip: float = 10.0
    rule: LambdaRule = "adaptive"
    step_norm: Literal["l2", "inf"] = "l2"
    settle: bool = False

    def __post_init__(self) -> None:
        _check_fields(self, numbers=_LAMBDA_SETTINGS, flags=("settle",))
        if self.step_norm not in ("l2", "inf"):
            raise InvalidInputError(f"step_norm must be 'l2' or 'inf', got {self.step_norm!r}")


#: Longest DualGF+ lookahead, steps (ours: 10× a Navigation episode; each stall imagines
#: 9 rollouts of this many steps, so its cost is linear in it; the shipped settings use 30-50).
MAX_LOOKAHEAD = 1000
#: Longest DualGF+ window or timeout, steps (ours: ``plan``'s longest episode).
MAX_WINDOW = 10_000

#: Each DualGF+ planner and the part it switches off (an ablation per part).
PLUS_ABLATIONS: dict[str, str | None] = {
    "dualgf-plus": None,
    "dualgf-plus-no-barrier": "barrier",
    "dualgf-plus-no-escape": "escape",
    "dualgf-plus-no-lookahead": "lookahead",
    "dualgf-plus-no-circling": "circling",
    "dualgf-plus-no-settle": "settle",
}
#: The settings of :class:`DualGFPlusParams` that switch each part off (the circling
#: escape is weighed by the lookahead, so it goes with it).
_PART_OFF: dict[str, dict[str, bool | int]] = {
    "barrier": {"barrier": False},
    "escape": {"escape": False},
    "lookahead": {"lookahead": 0, "circling_window": 0},
    "circling": {"circling_window": 0},
    "settle": {"settle": False},
}


def plus_ablation(params: DualGFPlusParams, planner: str) -> DualGFPlusParams:
    """``params`` with the part that DualGF+ planner ``planner`` ablates switched off."""
    part = PLUS_ABLATIONS[planner]
    return params if part is None else replace(params, **_PART_OFF[part])


def check_plus_ablation(params: DualGFPlusParams, planner: str) -> None:
    """Refuses settings that keep on the part ``planner`` ablates."""
    part = PLUS_ABLATIONS[planner]
    if part is None:
        return
    for name, off in _PART_OFF[part].items():
        if getattr(params, name) != off:
            raise InvalidInputError(f"planner {planner!r} needs params with {name}={off!r}")


@dataclass(frozen=True)
class DualGFPlusParams:
    """DualGF+ (ours; ``crates/dualgf-core/src/dualgf_plus.rs`` derives each part): the dual
    step of DualGF made safe by a barrier read from the support field, an escape from
    stalls that follows the support field's level sets, and the settling step.

    Distances are in units of the fields' noise ``s = σ(t)`` at t = 0.01 (11 mm in
    Navigation); the clearance ``d̂`` is read from the support score's magnitude.
    Defaults: chosen on validation episodes (seeds from 1,000,000) by
    ``experiments/tune_dualgf_plus.py``.

    Attributes:
        lambda0, c_prime, mu_lambda, lambda_grad_clip, rule: the nominal dual step's λ, as
            in :class:`DualGFParams` (default ``"zero"``: the barrier keeps the agent safe,
            so the nominal step follows the target alone).
        barrier: the safety-aware step (off in ``dualgf-plus-no-barrier``).
        safe_clearance: ``d_safe``: the step never enters ``d̂ < d_safe`` faster than the
            rate allows.
        barrier_rate: ``α ∈ (0, 1]``: a step may use this fraction of ``d̂ − d_safe``.
        object_barrier: read the barrier per agent segment (each ball's position: its own
            part of the support score, its own clearance and normal) instead of from the
            whole score, which in a crowd reads a boundary nearer than any one object's.
        escape: stall detection and the boundary follower (off in
            ``dualgf-plus-no-escape``).
        stall_window: ``W`` steps over which the target log-density's progress is read.
        stall_progress: ``ρ``: progress below ``ρ · ‖g_tar‖ · ε · W`` is a stall.
        near_boundary: a stall counts only where ``d̂`` is below this.
        follow_clearance: ``d_f``: the clearance the follower keeps.
        follow_gain: ``k``: the follower's pull towards ``d_f``.
        follow_timeout: steps after which the follower turns round (doubled each time).
        exit_margin: the follower leaves once the target log-density is this far above
            its value at the stall (and the target points away from the boundary).
        lookahead: ``K``: a new stall rolls the follower out on the fields for ``K`` steps
            to each side (imagined states, ``2(K − 1)`` field rows more) and keeps the side that
            gains more target log-density; 0 (``dualgf-plus-no-lookahead``): the side the
            target leans to.
        circling_window: ``W_o`` (0: off; needs a lookahead): a follower whose last
            ``W_o`` steps moved it less than ``circling_ratio`` of their path length is
            circling a closed level set of the support field (a pocket, the mouth of a
            narrow passage); the lookahead then weighs going on against holding one of 8
            headings for ``lookahead`` steps (``8 + 1`` imagined rollouts), the barrier
            still applying (off in ``dualgf-plus-no-circling``).
        circling_ratio: ``ρ_o ∈ (0, 1]``: the net displacement below which the last
            ``W_o`` steps count as circling, as a fraction of their path length.
        settle: the settling step of :class:`DualGFParams` (off in
            ``dualgf-plus-no-settle``).
        support_t: the noise level at which the support field is read (``None``: the
            field's own, t = 0.01). Clearances are in units of its ``s``. A lower level
            resolves narrow passages and corners more sharply where the field is accurate
            there (the exact fields); needs a loaded or the exact support field.
        step_norm: the controller, as :class:`DualGFParams`'s; ``"inf"`` needs the escape
            off and the barrier, if on, read per object (the follower and the whole-state
            barrier keep a step's Euclidean length).
    """

    lambda0: float = 0.0
    c_prime: float = 0.0
    mu_lambda: float = 0.01
    lambda_grad_clip: float = 10.0
    rule: LambdaRule = "zero"
    barrier: bool = True
    safe_clearance: float = 1.0
    barrier_rate: float = 0.5
    object_barrier: bool = False
    escape: bool = True
    stall_window: int = 10
    stall_progress: float = 0.2
    near_boundary: float = 2.5
    follow_clearance: float = 1.1
    follow_gain: float = 0.5
    follow_timeout: int = 60
    exit_margin: float = 0.0
    lookahead: int = 0
    circling_window: int = 0
    circling_ratio: float = 0.3
    settle: bool = True
    support_t: float | None = None
    step_norm: Literal["l2", "inf"] = "l2"

    def __post_init__(self) -> None:
        numbers = (
            *_LAMBDA_SETTINGS,
            "safe_clearance",
            "barrier_rate",
            "stall_progress",
            "near_boundary",
            "follow_clearance",
            "follow_gain",
            "exit_margin",
            "circling_ratio",
        )
        _check_fields(
            self, numbers=numbers, flags=("barrier", "object_barrier", "escape", "settle")
        )
        for name, low, high in (
            ("stall_window", 1, MAX_WINDOW),
            ("follow_timeout", 1, MAX_WINDOW),
            ("lookahead", 0, MAX_LOOKAHEAD),
            ("circling_window", 0, MAX_WINDOW),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise InvalidInputError(f"{name} must be an int in [{low}, {high}], got {value!r}")
        check_noise_level("support_t", self.support_t, allow_none=True)
        if self.step_norm not in ("l2", "inf"):
            raise InvalidInputError(f"step_norm must be 'l2' or 'inf', got {self.step_norm!r}")
        if self.step_norm == "inf" and not self.takes_step_norm_inf:
            raise InvalidInputError(
                "step_norm='inf' needs escape=False and, with the barrier on, "
                "object_barrier=True: the follower and the whole-state barrier keep the "
                "step's Euclidean length"
            )

    @property
    def takes_step_norm_inf(self) -> bool:
        """Whether these settings can take the largest-component controller."""
        return not self.escape and (self.object_barrier or not self.barrier)


@dataclass(frozen=True)
class PRMParams:
    """PRM (App. C.6; PythonRobotics' probabilistic road map).

    Attributes:
        num_samples: roadmap samples. Paper §6.1: a budget of 2000 (PythonRobotics: 500).
        k_neighbours: edges tried per node. PythonRobotics' N_KNN = 10.
        max_edge_length: longest edge, metres. PythonRobotics' MAX_EDGE_LEN = 30 on its
            60-unit map, rescaled to half our arena's width.
    """

    num_samples: int = 2000
    k_neighbours: int = 10
    max_edge_length: float = 0.125

    def __post_init__(self) -> None:
        check_int("num_samples", self.num_samples, minimum=1, maximum=MAX_PRM_SAMPLES)
        check_int("k_neighbours", self.k_neighbours, minimum=1, maximum=MAX_PRM_NEIGHBOURS)
        _check_positive(self, ("max_edge_length",))


@dataclass(frozen=True)
class PotentialFieldParams:
    """Artificial potential field (App. C.7), in normalised state units.

    Attributes:
        zeta: attractive gain ζ. Paper: 1.0.
        eta: repulsive gain. Paper: 1.0.
        q_star: influence distance Q*. Paper: 0.1.
    """

    zeta: float = 1.0
    eta: float = 1.0
    q_star: float = 0.1

    def __post_init__(self) -> None:
        _check_positive(self, ("zeta", "eta", "q_star"))


@dataclass(frozen=True)
class TarGFORCAParams:
    """TarGF(ORCA) (App. C.3): the target gradient as ORCA's preferred velocities.

    Attributes:
        neighbours: nearest neighbours each ball avoids. Paper C.3: 2.
        time_horizon: ORCA's τ, seconds. Paper C.3: 0.1 (the reference code uses 0.2).
        radius: ORCA's disc radius, metres. Paper C.3: 1.1 × the ball radius (0.025 m).
        infeasible: ``"zero"`` (the reference code: velocity 0 when the half-planes leave
            no solution) or ``"least-violation"`` (RVO2's fallback).
    """

    neighbours: int = 2
    time_horizon: float = 0.1
    radius: float = 1.1 * 0.025
    infeasible: Literal["zero", "least-violation"] = "zero"

    def __post_init__(self) -> None:
        check_int("neighbours", self.neighbours, minimum=1, maximum=MAX_ORCA_NEIGHBOURS)
        _check_positive(self, ("time_horizon", "radius"))
        if self.infeasible not in ("zero", "least-violation"):
            raise InvalidInputError(
                f"infeasible must be 'zero' or 'least-violation', got {self.infeasible!r}"
            )


@dataclass(frozen=True)
class LearnedParams:
    """A learned baseline (``sac``, ``targf-sac``, ``gail``, ``rce``, ``heuristic-sac``; paper
    App. C.2–C.5, D.9).

    Attributes:
        policy: the policy file written by ``dualgf train-baseline`` (or
            ``dualgf.learned.train_baseline``), or a loaded policy; ``None``: the policy that
            ships with the package for the task, where one does.
    """

    policy: Any = None


def default_params(
    planner: str, task: str, step_norm: str | None = None
) -> (
    DualGFParams
    | DualGFPlusParams
    | PRMParams
    | PotentialFieldParams
    | TarGFORCAParams
    | LearnedParams
):
    """The default settings of ``planner`` on ``task`` (each family keeps its own, with
    how they were chosen); with ``step_norm`` (``"l2"`` or ``"inf"``), those the family
    chose for that controller, for the planners that take it (see
    :meth:`TaskFamily.with_step_norm`)."""
    if not isinstance(planner, str) or planner not in PLANNERS:
        raise InvalidInputError(
            f"unknown planner {planner!r}; known planners: {', '.join(PLANNERS)}"
        )
    if step_norm not in (None, "l2", "inf"):
        raise InvalidInputError(f"step_norm must be 'l2' or 'inf', got {step_norm!r}")
    family = family_of(task)
    params = family.default_params(planner, task)
    return params if step_norm is None else family.with_step_norm(planner, task, params, step_norm)


@dataclass(frozen=True)
class PlannerSpec:
    """A planner ``dualgf.plan`` runs: the type of its settings and its runner, a
    ``"module:function"`` entry point (a layer above: it plans) that takes a
    :class:`dualgf.runners.PlannerRun` and returns the core's record."""

    params: type
    runner: str
    #: The shipped fields it plans with by default (``TaskFamily.field_sets``).
    field_set: str = "state"


def _specs(names: tuple[str, ...], params: type, runner: str) -> dict[str, PlannerSpec]:
    return {name: PlannerSpec(params, f"dualgf.runners:{runner}") for name in names}


#: Every planner ``dualgf.plan`` runs, by name. The first three are DualGF and its
#: ablations (§6.2); ``dualgf-settle`` is DualGF with our settling step
#: (:class:`DualGFParams`); the ``dualgf-image`` three are DualGF and two ablations with
#: image fields (App. D.4); ``dualgf-plus`` is our field-only planner, with one ablation per
#: part (:class:`DualGFPlusParams`); then the baselines.
PLANNERS: Mapping[str, PlannerSpec] = MappingProxyType(
    {
        **_specs(("dualgf", "dualgf-wo-sup", "dualgf-fixed", "dualgf-settle"), DualGFParams,
                 "run_dualgf"),
        **{name: PlannerSpec(DualGFParams, "dualgf.runners:run_dualgf", "image")
           for name in IMAGE_PLANNERS},
        **_specs(tuple(PLUS_ABLATIONS), DualGFPlusParams, "run_dualgf_plus"),
        "prm": PlannerSpec(PRMParams, "dualgf.runners:run_prm"),
        "potential-field": PlannerSpec(PotentialFieldParams, "dualgf.runners:run_potential_field"),
        "targf-orca": PlannerSpec(TarGFORCAParams, "dualgf.runners:run_targf_orca"),
        **_specs(LEARNED_PLANNERS, LearnedParams, "run_learned"),
    }
)  # fmt: skip
