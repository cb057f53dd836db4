"""Type stubs of the compiled module ``dualgf._core`` (the Rust core's PyO3 bindings).

Arrays are numpy arrays; float arrays must be float32 and C-contiguous. Errors are raised as
the classes of :mod:`dualgf.errors`.
"""

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

F32 = npt.NDArray[np.float32]
Field = Callable[[F32], F32]

def navigation_tasks() -> list[str]: ...
def navigation_config() -> dict[str, float]: ...
def navigation_layout() -> tuple[int, list[tuple[str, int]]]: ...
def sample_target_examples(count: int, seed: int) -> F32: ...
def sample_support_examples(num_layouts: int, per_layout: int, seed: int) -> F32: ...
def sample_initial_states(task_name: str, count: int, seed: int) -> F32: ...
def decode_states(states: F32) -> dict[str, F32]: ...
def collision_free(obstacles: F32, points: F32) -> npt.NDArray[np.bool_]: ...

class NavigationVecEnv:
    def __init__(self, task_name: str, num_envs: int, seed: int) -> None: ...
    @property
    def task(self) -> str: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def agent_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def elapsed(self) -> npt.NDArray[np.uint64]: ...
    def reset(
        self, seeds: Sequence[int] | None = None, mask: Sequence[bool] | None = None
    ) -> F32: ...
    def reset_to_scenes(
        self, agents: F32, goals: F32, obstacles: F32, seeds: Sequence[int] | None = None
    ) -> F32: ...
    def states(self) -> F32: ...
    def scenes(self) -> dict[str, F32]: ...
    def step(
        self, actions: F32, active: Sequence[bool] | None = None
    ) -> tuple[F32, F32, npt.NDArray[np.uint32], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]: ...

def run_dualgf_rollout(
    env: NavigationVecEnv,
    target: Field,
    support: Field,
    *,
    steps: int,
    epsilon: float,
    v_max: float,
    state_scale: float,
    lambda0: float,
    mu_lambda: float,
    c_prime: float,
    lambda_grad_clip: float,
    rule_name: str,
) -> dict[str, np.ndarray]: ...
def run_prm_rollout(
    env: NavigationVecEnv,
    *,
    steps: int,
    num_samples: int,
    k_neighbours: int,
    max_edge_length: float,
    seed: int,
) -> dict[str, object]: ...
def run_potential_field_rollout(
    env: NavigationVecEnv, *, steps: int, zeta: float, eta: float, q_star: float
) -> dict[str, np.ndarray]: ...
def summarize_episodes(
    rewards: F32, collisions: npt.NDArray[np.uint32]
) -> dict[str, float | int | None]: ...
