"""Type stubs of the compiled module ``dualgf._core`` (the Rust core's PyO3 bindings).

Arrays are numpy arrays; float arrays must be float32 and C-contiguous. Errors are raised as
the classes of :mod:`dualgf.errors`.
"""

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from dualgf.planners import DualGFParams, DualGFPlusParams

__version__: str

F32 = npt.NDArray[np.float32]
Field = Callable[[F32], F32]

Layout = tuple[list[tuple[str, int, str]], int]

def tasks() -> list[tuple[str, str]]: ...
def task_config(task: str) -> dict[str, float]: ...
def task_support_group(task: str) -> int: ...
def task_layout(task: str) -> Layout: ...
def sample_examples(
    task: str, kind: str, count: int, seed: int, group: int = 1, procedure: str = "uniform"
) -> tuple[F32, Layout]: ...
def decode_states(task: str, states: F32) -> dict[str, np.ndarray]: ...
def navigation_collision_free(obstacles: F32, points: F32) -> npt.NDArray[np.bool_]: ...
def navigation_clearance(states: F32) -> npt.NDArray[np.float32]: ...
def support_clearance(g_sup: F32, noise_std: float) -> npt.NDArray[np.float32]: ...

class ExactNavigationScore:
    def __init__(self, kind: str, noise_std: float, cell: float = 0.0005) -> None: ...
    def __call__(self, states: F32) -> npt.NDArray[np.float32]: ...

def navigation_straight_line_free(task: str, count: int, seed: int) -> npt.NDArray[np.bool_]: ...

class VecEnv:
    def __init__(self, task: str, num_envs: int, seed: int) -> None: ...
    @property
    def task(self) -> str: ...
    @property
    def family(self) -> str: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def agent_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def layout(self) -> Layout: ...
    @property
    def elapsed(self) -> npt.NDArray[np.uint64]: ...
    def reset(
        self, seeds: Sequence[int] | None = None, mask: Sequence[bool] | None = None
    ) -> F32: ...
    def reset_to_scenes(
        self, scenes: dict[str, np.ndarray], seeds: Sequence[int] | None = None
    ) -> F32: ...
    def states(self) -> F32: ...
    def scenes(self) -> dict[str, np.ndarray]: ...
    def step(
        self, actions: F32, active: Sequence[bool] | None = None
    ) -> tuple[F32, F32, npt.NDArray[np.uint32], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]: ...

def run_dualgf_rollout(
    env: VecEnv,
    target: Field,
    support: Field,
    params: DualGFParams,
    *,
    steps: int,
    v_max: float,
    settle: tuple[float, float] | None = None,
    fused: bool = False,
) -> dict[str, np.ndarray]: ...
def run_dualgf_plus_rollout(
    env: VecEnv,
    target: Field,
    support: Field,
    params: DualGFPlusParams,
    *,
    steps: int,
    v_max: float,
    noise_std: float,
    step_length: float,
    object_dim: int = 0,
    settle: tuple[float, float] | None = None,
    fused: bool = False,
) -> dict[str, np.ndarray]: ...
def ball_likelihoods(task: str, states: F32) -> npt.NDArray[np.float64]: ...
def ball_coverage(task: str, final_states: F32, reference: F32) -> float: ...
def run_prm_rollout(
    env: VecEnv,
    *,
    steps: int,
    num_samples: int,
    k_neighbours: int,
    max_edge_length: float,
    seed: int,
) -> dict[str, object]: ...
def run_potential_field_rollout(
    env: VecEnv, *, steps: int, zeta: float, eta: float, q_star: float
) -> dict[str, np.ndarray]: ...
def run_targf_orca_rollout(
    env: VecEnv,
    target: Field,
    *,
    steps: int,
    neighbours: int,
    time_horizon: float,
    radius: float,
    max_speed: float,
    least_violation: bool,
) -> dict[str, np.ndarray]: ...
def summarize_episodes(
    rewards: F32, collisions: npt.NDArray[np.uint32]
) -> dict[str, float | int | None]: ...

class NativeFields:
    """A target and a support network evaluated in Rust, from each field file's JSON
    metadata and weights (every shipped network: ``navigation-*``, ``ball-gnn``,
    ``ball-pair``); ``UnsupportedError`` for another network."""

    def __init__(
        self,
        target_metadata: str,
        target_parameters: dict[str, F32],
        support_metadata: str,
        support_parameters: dict[str, F32],
    ) -> None: ...
    @property
    def dim(self) -> int | None: ...
    def __call__(self, states: F32) -> F32: ...
