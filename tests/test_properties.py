"""Property-based tests (hypothesis) of the public API: the native fields, plan's argument
checks and the SB3 environment."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import dualgf
from dualgf.errors import DualGFError
from dualgf.fields.native import NATIVE_TOLERANCE, native_fields
from dualgf.learned import RustVecEnv
from dualgf.shipped import load_shipped_fields

QUICK = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def pair():
    target, support = load_shipped_fields("navigation-dynamic")
    return target, support, native_fields(target, support)


states = arrays(
    np.float32,
    st.tuples(st.integers(1, 40), st.just(24)),
    elements=st.floats(-1.5, 1.5, width=32),
)


@QUICK
@given(batch=states)
def test_native_fields_agree_with_pytorch_on_any_states(pair, batch: np.ndarray) -> None:
    target, support, native = pair
    reference = np.concatenate([target(batch), support(batch)], axis=1)
    got = native(batch)
    assert np.isfinite(got).all()
    assert (np.abs(got - reference) <= NATIVE_TOLERANCE * np.maximum(1.0, np.abs(reference))).all()


@QUICK
@given(batch=states, order=st.randoms(use_true_random=False))
def test_a_native_row_does_not_depend_on_its_batch(pair, batch: np.ndarray, order) -> None:
    _, _, native = pair
    perm = list(range(len(batch)))
    order.shuffle(perm)
    np.testing.assert_array_equal(native(batch)[perm], native(np.ascontiguousarray(batch[perm])))


@QUICK
@given(
    num_episodes=st.one_of(
        st.integers(-3, 3), st.booleans(), st.floats(-1, 3), st.text(max_size=3)
    ),
    seed=st.one_of(st.integers(-5, 2**65), st.none(), st.floats(0, 5)),
    backend=st.one_of(
        st.sampled_from(["auto", "native", "python", "torchscript"]), st.text(max_size=6)
    ),
    horizon=st.one_of(st.none(), st.integers(-2, 3)),
)
def test_plan_either_plans_or_raises_a_named_error(num_episodes, seed, backend, horizon) -> None:
    try:
        result = dualgf.plan(
            "navigation-static",
            num_episodes=num_episodes,
            seed=seed,
            field_backend=backend,
            horizon=horizon,
        )
    except DualGFError:
        return
    assert result.states.shape[1] == num_episodes
    assert np.isfinite(result.states).all()


@QUICK
@given(
    actions=arrays(np.float32, (4, 2), elements=st.floats(-10, 10, width=32)),
    steps=st.integers(1, 5),
    seed=st.integers(0, 2**32),
)
def test_the_sb3_environment_stays_finite_and_in_range(actions, steps, seed) -> None:
    env = RustVecEnv("navigation-dynamic", 4, seed=seed)
    obs = env.reset()
    for _ in range(steps):
        obs, rewards, _, infos = env.step(actions)
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
        assert (np.abs(obs) <= 1.0 + 1e-6).all()
        assert len(infos) == 4


@QUICK
@given(
    actions=arrays(np.float32, (30, 2), elements=st.floats(-0.5, 0.5, width=32)),
    seed=st.integers(0, 2**32),
)
def test_tracking_pays_exactly_the_distance_closed_and_the_goals(actions, seed) -> None:
    """Whatever the agent does, Tracking's return is the distance to each goal closed while
    it was held plus the goals reached: no path earns anything by hovering."""
    env = dualgf.DualGFEnv("tracking")
    env.reset(seed=seed)
    config, scale = env.task_info.config, env.task_info.position_scale
    expected, total = 0.0, 0.0
    for action in actions:
        # Positions in metres (an agent pressed into a wall may pass the encoding's ±1).
        scene = env.scene()
        goal = np.asarray(scene["goal"])
        before = float(np.linalg.norm(np.asarray(scene["agent"]) - goal))
        _, reward, *_ = env.step(action)
        scene = env.scene()
        reached = not np.array_equal(np.asarray(scene["goal"]), goal)
        after = float(np.linalg.norm(np.asarray(scene["agent"]) - goal))
        expected += config["tracking_progress_weight"] * (before - after) / scale
        expected += config["tracking_goal_bonus"] * reached
        total += reward
    assert total == pytest.approx(expected, abs=1e-4)


ball_positions = arrays(
    np.float32,
    st.tuples(st.integers(1, 4), st.integers(2, 12), st.just(2)),
    elements=st.floats(-1.25, 1.25, width=32),
)


@pytest.fixture(scope="module")
def pair_exact():
    from dualgf.families.balls.exact import PairSupportField

    return PairSupportField()


@QUICK
@given(positions=ball_positions, order=st.randoms(use_true_random=False))
def test_the_pair_exact_support_field_is_permutation_equivariant_and_finite(
    pair_exact, positions: np.ndarray, order
) -> None:
    b, n, _ = positions.shape
    states = np.concatenate([positions, np.zeros((b, n, 1), np.float32)], axis=2).reshape(b, -1)
    score = pair_exact(states)
    assert score.shape == (b, 2 * n) and np.isfinite(score).all()
    perm = list(range(n))
    order.shuffle(perm)
    permuted = np.ascontiguousarray(states.reshape(b, n, 3)[:, perm].reshape(b, -1))
    np.testing.assert_allclose(
        pair_exact(permuted).reshape(b, n, 2), score.reshape(b, n, 2)[:, perm], atol=1e-4
    )
    # Pair forces are equal and opposite: the pair terms sum to zero over the balls, so the
    # total is the sum of the wall terms alone.
    walls = pair_exact.wall_slope(positions.astype(np.float64)).sum(axis=1)
    np.testing.assert_allclose(score.reshape(b, n, 2).sum(axis=1), walls, atol=1e-3, rtol=1e-4)
