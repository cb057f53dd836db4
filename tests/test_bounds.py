"""Resource bounds stated and checked up front: a call that would take unbounded memory or
compute is refused at once, with a message that says how to split it."""

from __future__ import annotations

import time

import pytest

import dualgf
from dualgf.errors import InvalidInputError
from dualgf.planners import (
    MAX_LOOKAHEAD,
    MAX_PRM_NEIGHBOURS,
    MAX_PRM_SAMPLES,
    DualGFPlusParams,
    PRMParams,
)
from dualgf.planning import plan_bytes


@pytest.mark.parametrize("task", ["clustering", "navigation-dynamic"])
def test_a_plan_that_needs_more_memory_than_there_is_is_refused_at_once(task) -> None:
    start = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"plan at most \d+ episodes a call"):
        dualgf.plan(task, num_episodes=10**9, horizon=1)
    assert time.perf_counter() - start < 0.5  # before any environment is built


def test_the_memory_limit_is_overridable_and_the_estimate_counts_the_records(
    monkeypatch,
) -> None:
    info = dualgf.get_task("clustering")
    need = plan_bytes(info, 10, 100)
    assert need > 10 * 4 * 101 * info.layout.dim  # the states alone
    monkeypatch.setenv("DUALGF_MEMORY_LIMIT", str(need - 1))
    with pytest.raises(InvalidInputError, match="DUALGF_MEMORY_LIMIT"):
        dualgf.plan("clustering", num_episodes=10, horizon=100)
    monkeypatch.setenv("DUALGF_MEMORY_LIMIT", str(need))
    dualgf.plan("clustering", num_episodes=10, horizon=1)
    monkeypatch.setenv("DUALGF_MEMORY_LIMIT", "lots")
    with pytest.raises(InvalidInputError, match="number of bytes"):
        dualgf.plan("clustering", num_episodes=1, horizon=1)


def test_unbounded_compute_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="lookahead"):
        DualGFPlusParams(lookahead=MAX_LOOKAHEAD + 1)
    with pytest.raises(InvalidInputError, match="num_samples"):
        dualgf.plan(
            "navigation-static", planner="prm", params=PRMParams(num_samples=MAX_PRM_SAMPLES + 1)
        )
    with pytest.raises(InvalidInputError, match="k_neighbours"):
        dualgf.plan(
            "navigation-static",
            planner="prm",
            params=PRMParams(k_neighbours=MAX_PRM_NEIGHBOURS + 1),
        )
    with pytest.raises(InvalidInputError, match="horizon"):
        dualgf.plan("navigation-static", horizon=10**6)


def test_sampling_more_examples_than_memory_holds_is_refused_at_once() -> None:
    start = time.perf_counter()
    with pytest.raises(InvalidInputError, match="several sets"):
        dualgf.sample_target_examples("navigation-static", 10**12, seed=0)
    assert time.perf_counter() - start < 0.5
