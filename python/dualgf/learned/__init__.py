"""Learned baselines on Stable-Baselines3: RL(SAC), TarGF(SAC), GAIL and RCE (paper App.
C.2–C.5), trained on the batched Rust environments.

Public API::

    from dualgf.learned import train_baseline, load_policy, METHODS

    result = train_baseline("sac", "navigation-static", steps=100_000, seed=0)
    dualgf.plan("navigation-static", planner="sac",
                params=dualgf.LearnedParams(policy=result.policy), num_episodes=100)
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: Each public name and the submodule that defines it: loaded on first use, so importing
#: one part (``dualgf.learned.policy``, which ``plan`` reads) does not import training.
_EXPORTS: dict[str, str] = {
    "METHODS": "methods",
    "SAC_SETTINGS": "methods",
    "Method": "methods",
    "get_method": "methods",
    "LoadedPolicy": "policy",
    "load_policy": "policy",
    "read_policy_metadata": "policy",
    "save_policy": "policy",
    "TarGFReward": "rewards",
    "TaskReward": "rewards",
    "TrainBaselineResult": "training",
    "train_baseline": "training",
    "RustVecEnv": "vec_env",
    "Transitions": "vec_env",
}

__all__ = [
    "METHODS",
    "SAC_SETTINGS",
    "LoadedPolicy",
    "Method",
    "RustVecEnv",
    "TarGFReward",
    "TaskReward",
    "TrainBaselineResult",
    "Transitions",
    "get_method",
    "load_policy",
    "read_policy_metadata",
    "save_policy",
    "train_baseline",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'dualgf.learned' has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)


def __dir__() -> list[str]:
    return sorted(__all__)
