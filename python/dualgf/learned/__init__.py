"""Learned baselines on Stable-Baselines3: RL(SAC), TarGF(SAC), GAIL and RCE (paper App.
C.2–C.5), trained on the batched Rust environments.

Public API::

    from dualgf.learned import train_baseline, load_policy, METHODS

    result = train_baseline("sac", "navigation-static", steps=100_000, seed=0)
    dualgf.plan("navigation-static", planner="sac",
                params=dualgf.LearnedParams(policy=result.policy), num_episodes=100)
"""

from .features import NavigationFeatures
from .methods import METHODS, SAC_SETTINGS, Method, get_method
from .policy import LoadedPolicy, load_policy, read_policy_metadata, save_policy
from .rewards import TarGFReward, TaskReward
from .training import TrainBaselineResult, train_baseline
from .vec_env import RustVecEnv, Transitions

__all__ = [
    "METHODS",
    "SAC_SETTINGS",
    "LoadedPolicy",
    "Method",
    "NavigationFeatures",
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
