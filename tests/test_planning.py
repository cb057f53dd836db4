"""``dualgf.plan``: DualGF and its ablations, the baselines, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import dualgf
from dualgf import analytic, errors
from dualgf.planners import LEARNED_PLANNERS, DualGFParams, PRMParams
from dualgf.planning import plan
from dualgf.scenes import Box, Scene
from dualgf.shipped import shipped_policy_path

SCALE = dualgf.get_task("navigation-dynamic").position_scale


goal_score = analytic.navigation_goal_score
zero_field = analytic.zero_score


ANALYTIC = (goal_score, zero_field)


def open_scene() -> Scene:
    """Four small boxes in the corners; start and goal far apart in the open middle."""
    corner = 0.1
    boxes = tuple(Box(sx * corner, sy * corner, 0.0, 0.02) for sx in (-1, 1) for sy in (-1, 1))
    return Scene(obstacles=boxes, start=(-0.08, 0.0), goal=(0.08, 0.02))


def corridor_scene() -> Scene:
    side, half_gap = 0.06, 0.0175
    return Scene(
        obstacles=(
            Box(-(half_gap + side / 2), 0.0, 0.0, side),
            Box(half_gap + side / 2, 0.0, 0.0, side),
            Box(-0.08, 0.08, 0.3, 0.03),
            Box(0.08, -0.08, 1.0, 0.03),
        ),
        start=(0.0, -0.09),
        goal=(0.0, 0.09),
    )


def final_distance(result: dualgf.planning.PlanResult) -> np.ndarray:
    return np.linalg.norm(result.positions()[-1] - result.goals()[-1], axis=-1)


@pytest.mark.parametrize("task", dualgf.TASKS)
def test_plan_with_the_shipped_fields_runs_a_short_episode(task: str) -> None:
    info = dualgf.get_task(task)
    result = plan(task, horizon=10, num_episodes=3, seed=1)
    assert result.states.shape == (11, 3, info.layout.dim)
    assert result.actions.shape == (10, 3, info.layout.agent_dim)
    assert result.lambdas.shape == (10, 3)
    assert np.isfinite(result.states).all() and np.isfinite(result.lambdas).all()
    speeds = np.linalg.norm(result.actions, axis=-1)
    assert np.all(speeds <= info.v_max * 1.0001)
    summary = result.summary()
    family = dualgf.get_family(info.family)
    assert {m for _, metrics in family.tables for m in metrics} <= set(summary)
    assert result.info["fields"]["target"]["kind"] == "target"


def test_an_exact_target_field_reaches_the_goal() -> None:
    result = plan(open_scene(), planner="dualgf-wo-sup", fields=ANALYTIC, horizon=60)
    # Eq. 11 always moves at v_max, so the agent ends within one step ε of the goal.
    info = dualgf.get_task("navigation-dynamic")
    assert final_distance(result)[0] < 1.01 * info.v_max * info.dt
    assert result.success[0]
    assert np.all(result.lambdas == 0.0)


def test_fixed_lambda_stays_and_adaptive_lambda_moves() -> None:
    fixed = plan(
        open_scene(),
        planner="dualgf-fixed",
        fields=(goal_score, goal_score),
        params=DualGFParams(lambda0=0.7, c_prime=8.0, rule="fixed"),
        horizon=20,
    )
    np.testing.assert_array_equal(fixed.lambdas, np.float32(0.7))
    # A zero support field leaves Σ⟨g_sup, Δs⟩ = 0 < c′: λ grows by μ_λ·c′ = 0.08 a step.
    params = DualGFParams(lambda0=1.0, c_prime=8.0)
    rising = plan(open_scene(), fields=(goal_score, zero_field), params=params, horizon=20)
    assert rising.lambdas[0, 0] == 1.0
    np.testing.assert_allclose(np.diff(rising.lambdas[:, 0]), 0.08, rtol=1e-4)
    # A support field that rises along the path makes Σ exceed c′: λ falls to 0 (ReLU).
    falling = plan(open_scene(), fields=(goal_score, goal_score), params=params, horizon=20)
    assert falling.lambdas[-1, 0] == 0.0
    assert np.all(np.diff(falling.lambdas[2:, 0]) <= 0)


def test_same_seed_gives_identical_trajectories() -> None:
    for planner in ("dualgf", "prm", "potential-field"):
        a = plan("tracking", planner=planner, horizon=15, num_episodes=4, seed=3)
        b = plan("tracking", planner=planner, horizon=15, num_episodes=4, seed=3)
        np.testing.assert_array_equal(a.states, b.states, err_msg=planner)
    c = plan("tracking", planner="prm", horizon=15, num_episodes=4, seed=4)
    assert not np.array_equal(a.states, c.states)


def test_every_planner_starts_from_the_same_initial_states() -> None:
    starts = {
        p: plan(
            "navigation-dynamic",
            planner=p,
            horizon=2,
            num_episodes=5,
            seed=7,
            fields=None if p in LEARNED_PLANNERS else ANALYTIC,
        ).states[0]
        for p in dualgf.family_of("navigation-dynamic").planners
        if p not in LEARNED_PLANNERS or shipped_policy_path(p, "navigation-dynamic").exists()
    }
    for s in starts.values():
        np.testing.assert_array_equal(s, starts["prm"])


def test_prm_drives_through_a_narrow_corridor() -> None:
    result = plan(corridor_scene(), planner="prm", params=PRMParams(num_samples=500))
    assert result.success[0]
    assert final_distance(result)[0] < 0.003
    assert result.info["planning"]["plans"][0] == 1


def test_potential_field_reaches_the_goal_in_an_open_arena() -> None:
    result = plan(open_scene(), planner="potential-field")
    assert result.success[0]
    assert final_distance(result)[0] < 0.005


def test_batched_scenes() -> None:
    result = plan([open_scene(), corridor_scene()], planner="prm", horizon=80)
    assert result.num_episodes == 2 and result.success.all()


class CallbackFailure(Exception):
    pass


def test_a_raising_callback_reaches_the_caller_unchanged() -> None:
    calls = []

    def failing(states: np.ndarray) -> np.ndarray:
        calls.append(1)
        if len(calls) == 3:
            raise CallbackFailure("field exploded")
        return goal_score(states)

    with pytest.raises(CallbackFailure, match="field exploded"):
        plan(open_scene(), fields=(failing, zero_field), horizon=10)
    assert len(calls) == 3, "the loop stopped at the failing step"
    # The package still works afterwards.
    plan(open_scene(), fields=ANALYTIC, horizon=2)


@pytest.mark.parametrize(
    ("output", "match"),
    [
        (lambda s: np.zeros((s.shape[0], 3), np.float32), "shape"),
        (lambda s: np.zeros((s.shape[0], 2), np.float64), "float32"),
        (lambda s: [[0.0, 0.0]] * s.shape[0], "float32"),
        (lambda s: np.full((s.shape[0], 2), np.nan, np.float32), "non-finite"),
    ],
)
def test_bad_callback_outputs(output, match: str) -> None:
    with pytest.raises(errors.FieldOutputError, match=match):
        plan(open_scene(), fields=(goal_score, output), horizon=3)
    with pytest.raises(errors.FieldOutputError, match="target"):
        plan(open_scene(), fields=(output, zero_field), horizon=3)


def test_bad_scenes_and_arguments() -> None:
    inside = Scene(obstacles=open_scene().obstacles, start=(0.1, 0.1), goal=(0.0, 0.0))
    with pytest.raises(errors.InvalidSceneError, match=r"start|agent"):
        plan(inside, fields=ANALYTIC)
    outside = Scene(obstacles=open_scene().obstacles, start=(0.0, 0.2), goal=(0.0, 0.0))
    with pytest.raises(errors.InvalidSceneError, match="outside"):
        plan(outside, fields=ANALYTIC)
    nan = Scene(obstacles=open_scene().obstacles, start=(float("nan"), 0.0), goal=(0.0, 0.0))
    with pytest.raises(errors.NonFiniteError):
        plan(nan, fields=ANALYTIC)
    with pytest.raises(errors.InvalidInputError, match="planner"):
        plan("tracking", planner="rrt")
    with pytest.raises(errors.UnknownTaskError):
        plan("maze")
    with pytest.raises(errors.InvalidInputError, match="num_episodes"):
        plan("tracking", num_episodes=0)
    with pytest.raises(errors.DTypeError, match="seed"):
        plan("tracking", seed=1.5)
    with pytest.raises(errors.DTypeError, match="PRMParams"):
        plan("tracking", planner="prm", params=DualGFParams(lambda0=1.0, c_prime=1.0))
    with pytest.raises(errors.InvalidInputError, match="num_samples"):
        plan("tracking", planner="prm", params=PRMParams(num_samples=0), horizon=2)


def test_fields_for_another_layout_are_refused(tmp_path) -> None:
    from dualgf.families.navigation.networks import NavigationScoreNet
    from dualgf.fields import export_field

    layout = "agent:2,goal:2,obstacle0:5,obstacle1:5,obstacle2:5"
    net = NavigationScoreNet.from_layout(layout, "target", hidden_dim=8)
    path = export_field(
        net, tmp_path / "f.pt", task="navigation", kind="target", layout=layout, agent_dim=2, dim=19
    )
    with pytest.raises(errors.FieldFileError, match="layout"):
        plan("tracking", fields=(path, zero_field), horizon=2)
    with pytest.raises(errors.FieldFileError, match=r"kind|support"):
        target, _ = dualgf.planning.load_shipped_fields()
        plan("tracking", fields=(target, target), horizon=2)


def test_requests_beyond_the_limits_are_refused() -> None:
    with pytest.raises(errors.InvalidInputError, match="horizon"):
        plan("tracking", horizon=10**12)
    with pytest.raises(errors.InvalidInputError, match="num_samples"):
        plan("tracking", planner="prm", params=PRMParams(num_samples=10**12), horizon=2)


def test_initial_states_sampler_matches_the_planned_episodes() -> None:
    states = dualgf.sample_initial_states("tracking", 3, seed=40).states
    result = plan("tracking", planner="prm", num_episodes=3, seed=40, horizon=1)
    np.testing.assert_array_equal(states, result.states[0])


def test_settle_reaches_a_goal_that_a_biased_support_field_holds_the_agent_off() -> None:
    # A support field with a constant push, as a learned one has in the open: the dual
    # field's zero sits λ·3 / 100 = 0.12 normalised units (13 mm) beside the goal.
    def biased_support(states: np.ndarray) -> np.ndarray:
        return np.tile(np.array([[3.0, 0.0]], dtype=np.float32), (len(states), 1))

    scene = open_scene()
    params = DualGFParams(lambda0=4.0, c_prime=0.0, rule="fixed")
    end = {}
    for settle in (False, True):
        r = plan(
            scene,
            planner="dualgf-fixed",
            fields=(goal_score, biased_support),
            params=DualGFParams(**{**params.__dict__, "settle": settle}),
        )
        end[settle] = np.linalg.norm(r.positions()[-1, 0] - np.array(scene.goal))
        assert r.success[0]
    assert end[False] > 0.008 and end[True] < 0.001, end
    with pytest.raises(errors.InvalidInputError, match="settle"):
        plan(scene, planner="dualgf-settle", fields=ANALYTIC, params=DualGFParams(1.0, 0.0))
    with pytest.raises(errors.DTypeError, match="settle"):
        DualGFParams(1.0, 0.0, settle="yes")  # type: ignore[arg-type]


def test_fields_run_on_one_torch_thread_for_small_batches(monkeypatch) -> None:
    import torch

    from dualgf.threads import SINGLE_THREAD_MAX_BATCH, field_threads, threads_for_batch

    monkeypatch.delenv("DUALGF_FIELD_THREADS", raising=False)
    assert threads_for_batch(1) == 1 and threads_for_batch(SINGLE_THREAD_MAX_BATCH) == 1
    assert threads_for_batch(SINGLE_THREAD_MAX_BATCH + 1) is None
    before = torch.get_num_threads()
    seen = []

    def target(states: np.ndarray) -> np.ndarray:
        seen.append(torch.get_num_threads())
        return goal_score(states)

    plan(open_scene(), planner="dualgf", fields=(target, zero_field), horizon=3)
    assert seen == [1, 1, 1] and torch.get_num_threads() == before
    monkeypatch.setenv("DUALGF_FIELD_THREADS", "2")
    with field_threads(1):
        assert torch.get_num_threads() == 2
