"""Bad input gets a named dualgf exception, never a panic, a hang or a NaN."""

from __future__ import annotations

import numpy as np
import pytest

from dualgf import (
    NavigationEnv,
    NavigationVectorEnv,
    _core,
    errors,
    load_examples,
    sample_support_examples,
    sample_target_examples,
)


@pytest.fixture
def vec() -> NavigationVectorEnv:
    env = NavigationVectorEnv("tracking", 3)
    env.reset(seed=0)
    return env


def test_every_error_is_a_dualgf_error() -> None:
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), errors.DualGFError)
    assert issubclass(errors.ShapeError, ValueError)
    assert issubclass(errors.DTypeError, TypeError)


@pytest.mark.parametrize(
    ("actions", "error"),
    [
        (np.zeros((3, 3)), errors.ShapeError),
        (np.zeros((2, 2)), errors.ShapeError),
        (np.zeros(6), errors.ShapeError),
        (np.array([["a", "b"]] * 3), errors.DTypeError),
        (np.array([[0.0, np.nan], [0, 0], [0, 0]]), errors.NonFiniteError),
        (np.array([[0.0, 0.0], [np.inf, 0], [0, 0]]), errors.NonFiniteError),
    ],
)
def test_bad_actions(vec: NavigationVectorEnv, actions: np.ndarray, error: type) -> None:
    with pytest.raises(error, match="actions"):
        vec.step(actions)


def test_bad_action_for_single_env() -> None:
    env = NavigationEnv()
    env.reset(seed=0)
    with pytest.raises(errors.NonFiniteError):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(errors.ShapeError):
        env.step(np.zeros(3))


def test_the_rust_layer_checks_too(vec: NavigationVectorEnv) -> None:
    core = _core.VecEnv("tracking", 2, 0)
    with pytest.raises(errors.DTypeError, match="float32"):
        core.step(np.zeros((2, 2), dtype=np.float64))
    with pytest.raises(errors.ShapeError, match=r"\(2, 2\)"):
        core.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(errors.NonFiniteError):
        core.step(np.full((2, 2), np.nan, dtype=np.float32))
    with pytest.raises(errors.InvalidInputError, match="C-contiguous"):
        core.step(np.zeros((2, 4), dtype=np.float32)[:, ::2])
    with pytest.raises(errors.InvalidInputError, match="num_envs"):
        _core.VecEnv("tracking", 0, 0)
    with pytest.raises(errors.UnknownTaskError, match="navigation-static"):
        _core.VecEnv("maze", 1, 0)
    with pytest.raises(errors.InvalidInputError, match="count"):
        _core.sample_examples("tracking", "target", 0, 1)


@pytest.mark.parametrize("num_envs", [0, -3])
def test_bad_batch_size(num_envs: int) -> None:
    with pytest.raises(errors.InvalidInputError, match="num_envs"):
        NavigationVectorEnv("tracking", num_envs)


@pytest.mark.parametrize(
    ("seed", "error"),
    [
        (1.5, errors.DTypeError),
        ("3", errors.DTypeError),
        (True, errors.DTypeError),
        (-1, errors.InvalidInputError),
        (2**64, errors.InvalidInputError),
    ],
)
def test_bad_seeds(seed: object, error: type) -> None:
    with pytest.raises(error, match="seed"):
        sample_target_examples(count=10, seed=seed)
    with pytest.raises(error, match="seed"):
        NavigationEnv().reset(seed=seed)


def test_bad_counts_and_task_names() -> None:
    with pytest.raises(errors.InvalidInputError, match="count"):
        sample_target_examples(count=0)
    with pytest.raises(errors.InvalidInputError, match="per_layout"):
        sample_support_examples(num_layouts=2, per_layout=-5)
    with pytest.raises(errors.DTypeError, match="num_layouts"):
        sample_support_examples(num_layouts=2.0)
    with pytest.raises(errors.UnknownTaskError, match="tracking"):
        NavigationEnv("Navigation")
    with pytest.raises(errors.UnknownTaskError):
        sample_target_examples("kitchen", count=10)


def test_bad_vector_seeds(vec: NavigationVectorEnv) -> None:
    with pytest.raises(errors.ShapeError, match="seeds"):
        vec.reset(seed=[1, 2])
    with pytest.raises(errors.InvalidInputError):
        vec.reset(seed=[1, 2, -3])


def test_invalid_scenes(corridor_scene) -> None:
    env = NavigationEnv()
    inside = {**corridor_scene, "agent": np.array([0.05, 0.0])}
    with pytest.raises(errors.InvalidSceneError, match=r"agent .* collides"):
        env.reset(seed=0, options={"scene": inside})
    outside = {**corridor_scene, "goal": np.array([0.3, 0.0])}
    with pytest.raises(errors.InvalidSceneError, match="outside"):
        env.reset(seed=0, options={"scene": outside})
    nan = {**corridor_scene, "obstacles": corridor_scene["obstacles"].copy()}
    nan["obstacles"][0, 2] = np.nan
    with pytest.raises(errors.NonFiniteError):
        env.reset(seed=0, options={"scene": nan})
    with pytest.raises(errors.InvalidSceneError, match="4"):
        env.reset(
            seed=0,
            options={"scene": {**corridor_scene, "obstacles": corridor_scene["obstacles"][:3]}},
        )
    with pytest.raises(errors.InvalidInputError, match="scene"):
        env.reset(seed=0, options={"scene": {"agent": [0, 0]}})
    # The environment still works after the refused resets.
    env.reset(seed=0, options={"scene": corridor_scene})
    env.step(np.zeros(2))


def test_not_an_examples_file(tmp_path) -> None:
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(errors.InvalidInputError, match="not a dualgf examples file"):
        load_examples(path)
    with pytest.raises(FileNotFoundError):
        load_examples(tmp_path / "missing.npz")


def test_render_mode_is_checked() -> None:
    with pytest.raises(errors.InvalidInputError, match="render_mode"):
        NavigationEnv(render_mode="human")


def test_collision_free_takes_any_number_of_boxes() -> None:
    boxes = np.tile(np.array([[0.05, 0.05, 0.0, 0.02]], dtype=np.float32), (100, 1))
    points = np.array([[0.05, 0.05], [-0.05, -0.05]], dtype=np.float32)
    np.testing.assert_array_equal(_core.navigation.collision_free(boxes, points), [False, True])
