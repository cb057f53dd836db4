"""Gymnasium environments over the Rust simulation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dualgf
from dualgf import NavigationEnv, NavigationVectorEnv


@pytest.mark.parametrize("task", dualgf.TASKS)
def test_gymnasium_checker_passes(task: str) -> None:
    env = gym.make(dualgf.envs.GYM_IDS[task], render_mode="rgb_array")
    check_env(env.unwrapped)


def test_gymnasium_make_vec() -> None:
    env = gym.make_vec(
        dualgf.envs.GYM_IDS["tracking"], num_envs=3, vectorization_mode="vector_entry_point"
    )
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 24)


def _actions(rng: np.random.Generator, n: int, v_max: float, dim: int = 2) -> np.ndarray:
    return rng.uniform(-v_max, v_max, size=(n, dim)).astype(np.float32)


@pytest.mark.parametrize("task", dualgf.TASKS)
def test_batched_and_single_envs_agree_step_by_step(task: str) -> None:
    """Env i of a vector env reset with seed s is a single env reset with s + i, through an
    autoreset at the horizon."""
    num_envs, index, seed = 6, 4, 123
    vec = dualgf.DualGFVectorEnv(task, num_envs)
    single = dualgf.DualGFEnv(task)
    obs_v, _ = vec.reset(seed=seed)
    obs_s, _ = single.reset(seed=seed + index)
    np.testing.assert_array_equal(obs_v[index], obs_s)
    rng = np.random.default_rng(0)
    horizon = vec.task_info.horizon
    single_done = False
    dim = vec.single_action_space.shape[0]
    for step in range(horizon + 20):
        actions = _actions(rng, num_envs, vec.task_info.v_max, dim)
        obs_v, rew_v, term_v, trunc_v, info_v = vec.step(actions)
        if single_done:
            # Next-step autoreset: the vector env reset this env and ignored its action.
            obs_s, _ = single.reset()
            rew_s, term_s, trunc_s, col_s = 0.0, False, False, 0
            single_done = False
        else:
            obs_s, rew_s, term_s, trunc_s, info_s = single.step(actions[index])
            col_s = info_s["collisions"]
            single_done = term_s or trunc_s
        np.testing.assert_array_equal(obs_v[index], obs_s, err_msg=f"step {step}")
        assert rew_v[index] == pytest.approx(rew_s, abs=0.0)
        assert info_v["collisions"][index] == col_s
        assert (term_v[index], trunc_v[index]) == (term_s, trunc_s)
    assert trunc_v.dtype == bool


def test_same_seed_same_trajectory_and_observations_in_space() -> None:
    def rollout(seed: int) -> np.ndarray:
        env = NavigationVectorEnv("navigation-dynamic", 8)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(50):
            obs, *_ = env.step(_actions(rng, 8, env.task_info.v_max))
            assert env.observation_space.contains(obs)
            out.append(obs)
        return np.stack(out)

    np.testing.assert_array_equal(rollout(5), rollout(5))
    assert not np.array_equal(rollout(5), rollout(6))


def test_static_layout_is_fixed_and_dynamic_layout_changes() -> None:
    static = NavigationVectorEnv("navigation-static", 3)
    obs, _ = static.reset(seed=0)
    assert np.all(obs[:, 4:] == obs[0, 4:]), "one layout for every episode"
    dynamic = NavigationVectorEnv("navigation-dynamic", 3)
    obs, _ = dynamic.reset(seed=0)
    assert not np.all(obs[:, 4:] == obs[0, 4:])


def test_reset_to_a_given_scene_and_drive_through_the_gap(corridor_scene) -> None:
    env = NavigationEnv("navigation-dynamic")
    obs, _ = env.reset(seed=0, options={"scene": corridor_scene})
    scale = env.task_info.position_scale
    np.testing.assert_allclose(obs[:2] * scale, corridor_scene["agent"], atol=1e-6)
    collisions = 0
    for _ in range(env.task_info.horizon):
        s = env.scene()
        v = (s["goal"] - s["agent"]) / env.task_info.dt
        _, _, _, _, info = env.step(v.astype(np.float32))
        collisions += info["collisions"]
    assert collisions == 0
    np.testing.assert_allclose(env.scene()["agent"], corridor_scene["goal"], atol=1e-3)


def test_collisions_are_counted_when_driving_into_a_wall(corridor_scene) -> None:
    env = NavigationEnv("navigation-dynamic")
    env.reset(seed=2, options={"scene": {**corridor_scene, "agent": np.array([0.05, 0.1])}})
    hits = [env.step(np.array([env.task_info.v_max, 0.0]))[4]["collisions"] for _ in range(50)]
    config = env.task_info.config
    wall = config["arena_half_extent"] - config["agent_radius"]
    assert hits[:5] == [0] * 5, "free at first"
    assert sum(hits) > 30, "pressed against the wall afterwards"
    assert env.scene()["agent"][0] == pytest.approx(wall, abs=1e-3)


def test_reward_is_the_unnormalised_target_density() -> None:
    env = NavigationEnv("navigation-dynamic")
    env.reset(seed=11)
    obs, reward, *_ = env.step(np.zeros(2, dtype=np.float32))
    width = env.task_info.config["reward_width"]
    expected = np.exp(-np.sum((obs[:2] - obs[2:4]) ** 2) / (2 * width**2))
    assert reward == pytest.approx(expected, rel=1e-5)


def test_tracking_reward_is_the_distance_closed_plus_a_bonus_per_goal() -> None:
    env = NavigationEnv("tracking")
    obs, _ = env.reset(seed=11)
    config = env.task_info.config
    goals, total, closed = 0, 0.0, 0.0
    for _ in range(env.task_info.horizon):
        goal = obs[2:4].copy()
        before = np.linalg.norm(obs[:2] - goal)
        # Straight at the goal at full speed; where a box stops the agent the reward still
        # follows its position.
        direction = goal - obs[:2]
        action = env.task_info.v_max * direction / max(float(np.linalg.norm(direction)), 1e-9)
        obs, reward, *_ = env.step(action.astype(np.float32))
        after = np.linalg.norm(obs[:2] - goal)
        hit = not np.array_equal(obs[2:4], goal)
        expected = config["tracking_progress_weight"] * (before - after)
        expected += config["tracking_goal_bonus"] * hit
        assert reward == pytest.approx(expected, abs=1e-5)
        goals += hit
        total += reward
        closed += before - after
    assert goals >= 1, "the straight-line agent of seed 11 reaches a goal"
    assert total == pytest.approx(closed + goals, abs=1e-3)


def test_render_returns_an_image() -> None:
    env = NavigationEnv("tracking", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
