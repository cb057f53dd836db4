"""dualgf: example-based planning with dual gradient fields.

A Rust core (simulation, collision checks, samplers, planner loop, baselines) with a Python
face (tasks, examples, Gymnasium environments, score fields, plots). See the README and docs/.
"""

from dualgf import errors
from dualgf._core import __version__
from dualgf.envs import DualGFEnv, DualGFVectorEnv, NavigationEnv, NavigationVectorEnv
from dualgf.errors import DualGFError
from dualgf.examples import (
    Examples,
    load_examples,
    sample_initial_states,
    sample_support_examples,
    sample_target_examples,
)
from dualgf.families import FAMILIES, family_of, get_family
from dualgf.layout import StateLayout
from dualgf.planners import LearnedParams
from dualgf.planning import PlanResult, plan
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import TASKS, TaskInfo, get_task

__all__ = [
    "FAMILIES",
    "TASKS",
    "DualGFEnv",
    "DualGFError",
    "DualGFVectorEnv",
    "Examples",
    "LearnedParams",
    "NavigationEnv",
    "NavigationVectorEnv",
    "PlanResult",
    "StateLayout",
    "TaskInfo",
    "__version__",
    "errors",
    "family_of",
    "get_family",
    "get_task",
    "load_examples",
    "load_shipped_fields",
    "plan",
    "sample_initial_states",
    "sample_support_examples",
    "sample_target_examples",
]
