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
    "default_params",
]

#: Every planner ``dualgf.plan`` runs. The first three are DualGF and its ablations (§6.2).
PLANNERS: tuple[str, ...] = ("dualgf", "dualgf-wo-sup", "dualgf-fixed", "prm", "potential-field")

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
    """

    lambda0: float
    c_prime: float
    mu_lambda: float = 0.01
    lambda_grad_clip: float = 10.0
    rule: LambdaRule = "adaptive"

    def __post_init__(self) -> None:
        for name in ("lambda0", "c_prime", "mu_lambda", "lambda_grad_clip"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DTypeError(f"{name} must be a number, got {value!r}")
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


def default_params(planner: str, task: str) -> DualGFParams | PRMParams | PotentialFieldParams:
    """The default settings of ``planner`` on ``task`` (each family keeps its own, with
    how they were chosen)."""
    from dualgf.families import family_of

    if planner not in PLANNERS:
        raise InvalidInputError(
            f"unknown planner {planner!r}; known planners: {', '.join(PLANNERS)}"
        )
    return family_of(task).default_params(planner, task)
