"""The native evaluator of the ball networks (``ball-gnn``, ``ball-pair``) against PyTorch."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import dualgf
from dualgf import _core
from dualgf.errors import InvalidInputError
from dualgf.fields.native import (
    NATIVE_TOLERANCE,
    max_relative_difference,
    native_fields,
    network_parameters,
)
from dualgf.shipped import load_shipped_fields

BALL_TASKS = ("circling", "clustering", "circling-clustering")


@pytest.fixture(scope="module", params=BALL_TASKS)
def shipped(request):
    target, support = load_shipped_fields(request.param)
    return request.param, target, support, native_fields(target, support)


def _family_states(task: str, count: int, seed: int) -> np.ndarray:
    """States the planner meets: initial scenes, target examples and a mix of both."""
    initial = dualgf.sample_initial_states(task, count, seed=seed).states
    target = dualgf.sample_target_examples(task, count, seed=seed).states
    mixed = initial.copy()
    mixed[:, :] = 0.5 * (initial + target)
    mixed[:, 2::3] = initial[:, 2::3]  # the classes stay whole
    return np.ascontiguousarray(np.concatenate([initial, target, mixed]), dtype=np.float32)


def test_the_shipped_ball_fields_run_natively_and_agree_with_pytorch(shipped) -> None:
    task, target, support, native = shipped
    assert isinstance(native, _core.NativeFields)
    assert target.metadata["network"]["name"] == "ball-gnn"
    assert support.metadata["network"]["name"] == "ball-pair"
    states = _family_states(task, 256, seed=11)
    assert max_relative_difference(native, target, support, states=states) <= NATIVE_TOLERANCE


def test_a_ball_row_gives_the_same_bits_in_any_batch(shipped) -> None:
    task, _, _, native = shipped
    states = _family_states(task, 40, seed=3)
    whole = native(states)
    for i in (0, 1, 63, len(states) - 1):
        np.testing.assert_array_equal(native(states[i : i + 1]), whole[i : i + 1])


def test_the_support_field_reads_any_ball_count(shipped) -> None:
    _, _, support, _ = shipped
    both = _core.NativeFields(
        json.dumps(support.metadata),
        network_parameters(support),
        json.dumps(support.metadata),
        network_parameters(support),
    )
    assert both.dim is None
    rng = np.random.default_rng(0)
    for balls in (1, 2, 30):
        states = rng.uniform(-1, 1, (8, 3 * balls)).astype(np.float32)
        with torch.inference_mode():
            reference = support(states)
        got = both(states)[:, : 2 * balls]
        assert np.all(
            np.abs(got - reference) <= NATIVE_TOLERANCE * np.maximum(1, np.abs(reference))
        )


def test_a_class_out_of_range_is_a_named_error(shipped) -> None:
    task, target, _, native = shipped
    states = _family_states(task, 2, seed=0)
    states[1, 2] = 3.0  # three classes: 0, 1, 2
    if target.metadata["network"]["options"]["use_classes"]:
        with pytest.raises(InvalidInputError, match="class"):
            native(states)
    else:
        assert np.isfinite(native(states)).all()


def test_an_episode_does_not_depend_on_the_batch_it_runs_in() -> None:
    """Episode i uses seed i; natively its trajectory is the same bits in a batch of 1 or 3
    (with the PyTorch callbacks it moved by up to 5e-4 m at step 50, from batched rounding)."""
    alone = dualgf.plan("clustering", num_episodes=1, seed=0, horizon=50)
    batched = dualgf.plan("clustering", num_episodes=3, seed=0, horizon=50)
    assert alone.info["field_backend"] == batched.info["field_backend"] == "native"
    np.testing.assert_array_equal(alone.states[:, 0], batched.states[:, 0])


def test_the_python_backend_plans_the_same_balls_to_rounding() -> None:
    native = dualgf.plan("circling", num_episodes=2, seed=4, horizon=6)
    python = dualgf.plan("circling", num_episodes=2, seed=4, horizon=6, field_backend="python")
    assert python.info["field_backend"] == "callbacks"
    np.testing.assert_allclose(native.states, python.states, atol=1e-4)
