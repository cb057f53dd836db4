"""Planner names and their settings; each family keeps its defaults, with their sources.

Values marked *paper* come from the DualGF paper (section given); *ours* are choices of
this implementation where the paper is silent, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from dualgf.errors import DTypeError, InvalidInputError

__all__ = [
    "PLANNERS",
    "DualGFParams",
    "PRMParams",
    "PotentialFieldParams",
    "TarGFORCAParams",
    "default_params",
]

#: Every planner ``dualgf.plan`` runs. The first three are DualGF and its ablations (§6.2);
#: ``dualgf-settle`` is DualGF with our settling step (:class:`DualGFParams`).
PLANNERS: tuple[str, ...] = (
    "dualgf",
    "dualgf-wo-sup",
    "dualgf-fixed",
    "dualgf-settle",
    "prm",
    "potential-field",
    "targf-orca",
)

LambdaRule = Literal["adaptive", "fixed", "zero"]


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
        for name in ("lambda0", "c_prime", "mu_lambda", "lambda_grad_clip"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DTypeError(f"{name} must be a number, got {value!r}")
        if not isinstance(self.settle, bool):
            raise DTypeError(f"settle must be a bool, got {self.settle!r}")
        if self.step_norm not in ("l2", "inf"):
            raise InvalidInputError(f"step_norm must be 'l2' or 'inf', got {self.step_norm!r}")
        if self.rule not in ("adaptive", "fixed", "zero"):
            raise InvalidInputError(
                f"rule must be 'adaptive', 'fixed' or 'zero', got {self.rule!r}"
            )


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
        if self.infeasible not in ("zero", "least-violation"):
            raise InvalidInputError(
                f"infeasible must be 'zero' or 'least-violation', got {self.infeasible!r}"
            )


def default_params(
    planner: str, task: str
) -> DualGFParams | PRMParams | PotentialFieldParams | TarGFORCAParams:
    """The default settings of ``planner`` on ``task`` (each family keeps its own, with
    how they were chosen)."""
    from dualgf.families import family_of

    if planner not in PLANNERS:
        raise InvalidInputError(
            f"unknown planner {planner!r}; known planners: {', '.join(PLANNERS)}"
        )
    return family_of(task).default_params(planner, task)
