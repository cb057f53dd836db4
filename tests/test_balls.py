"""Ball Rearrangement end to end through the public API (analytic fields: no training)."""

from __future__ import annotations

import numpy as np
import pytest

import dualgf
from dualgf import analytic, errors
from dualgf.families.balls import BallScene
from dualgf.planners import DualGFParams
from dualgf.planning import plan

cluster_score = analytic.clustering_mode_score
repel_score = analytic.repulsion_score
FIELDS = (cluster_score, repel_score)


def test_ball_tasks_are_registered_with_their_family() -> None:
    for task in ("circling", "clustering", "circling-clustering"):
        info = dualgf.get_task(task)
        assert info.family == "balls"
        assert (info.layout.dim, info.layout.agent_dim, info.layout.objects) == (63, 42, 21)
        assert not info.layout.agent_leads
    assert dualgf.get_task("circling-clustering").horizon == 300
    assert dualgf.get_task("clustering").horizon == 100


def test_dualgf_raises_the_pseudo_likelihood_with_an_exact_target_field() -> None:
    result = plan("clustering", planner="dualgf", fields=FIELDS, num_episodes=8, seed=3)
    pl = dualgf.get_family("balls").likelihoods(result)
    assert pl.shape == (101, 8)
    log_pl = np.log(pl + 1e-300)
    assert (log_pl[-1] > log_pl[0] + 20).all(), log_pl[[0, -1]]
    summary = result.summary()
    assert summary["pl_final"] > summary["pl_start"]
    # All 42 entries move: the action is the joint 42-vector at speed v_max (Eq. 11).
    speeds = np.linalg.norm(result.actions, axis=-1)
    np.testing.assert_allclose(speeds[speeds > 0], 0.3, rtol=1e-4)


def test_the_reference_step_norm_puts_the_largest_component_at_v_max() -> None:
    params = DualGFParams(lambda0=1.0, c_prime=8.0, step_norm="inf")
    result = plan("clustering", fields=FIELDS, params=params, num_episodes=2, horizon=5)
    largest = np.abs(result.actions).max(axis=-1)
    np.testing.assert_allclose(largest, 0.3, rtol=1e-5)


def test_targf_orca_collides_less_than_the_target_field_alone() -> None:
    orca = plan("clustering", planner="targf-orca", fields=FIELDS, num_episodes=6, seed=5)
    alone = plan("clustering", planner="dualgf-wo-sup", fields=FIELDS, num_episodes=6, seed=5)
    np.testing.assert_array_equal(orca.states[0], alone.states[0])
    assert orca.collisions.sum() < alone.collisions.sum()
    assert np.abs(orca.actions).max() <= 0.3 + 1e-6


def test_same_seed_same_ball_episodes() -> None:
    a = plan("circling", fields=FIELDS, num_episodes=3, seed=11, horizon=20)
    b = plan("circling", fields=FIELDS, num_episodes=3, seed=11, horizon=20)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.lambdas, b.lambdas)


def test_user_ball_scenes_plan_and_bad_ones_are_refused() -> None:
    info = dualgf.get_task("clustering")
    start = dualgf.sample_initial_states("clustering", 1, seed=0).states[0]
    scene = dualgf.get_family("balls").one_scene(
        dualgf._core.decode_states("clustering", start[None]), 0
    )
    result = plan(
        BallScene.of(scene["positions"], scene["classes"]),
        task="clustering",
        fields=FIELDS,
        horizon=3,
    )
    np.testing.assert_allclose(result.states[0, 0], start, atol=1e-6)
    overlapping = scene["positions"].copy()
    overlapping[1] = overlapping[0] + [0.01, 0.0]
    with pytest.raises(errors.InvalidSceneError, match="overlap"):
        plan(BallScene.of(overlapping, scene["classes"]), task="clustering", fields=FIELDS)
    with pytest.raises(errors.InvalidInputError, match="21 balls"):
        plan(
            BallScene.of(scene["positions"][:5], scene["classes"][:5]),
            task="clustering",
            fields=FIELDS,
        )
    with pytest.raises(errors.DTypeError, match="integers"):
        BallScene.of(scene["positions"], scene["classes"].astype(float))
    assert info.layout.objects == 21
    # 21 balls all of class 0: not the 7 / 7 / 7 the target fields were trained on.
    with pytest.raises(errors.InvalidInputError, match=r"\[21, 0, 0\] balls"):
        plan(BallScene.of(scene["positions"], 0 * scene["classes"]), task="clustering")


def test_planners_refuse_families_they_do_not_serve() -> None:
    with pytest.raises(errors.UnsupportedError, match="prm"):
        plan("clustering", planner="prm")
    with pytest.raises(errors.UnsupportedError, match="targf-orca"):
        plan("navigation-dynamic", planner="targf-orca")


def test_a_field_that_returns_the_wrong_ball_count_is_a_field_output_error() -> None:
    def short(states: np.ndarray) -> np.ndarray:
        return np.zeros((states.shape[0], 40), dtype=np.float32)

    with pytest.raises(errors.FieldOutputError, match="42"):
        plan("clustering", fields=(short, repel_score), horizon=2)


def _ball_field(tmp_path, kind: str, balls: int, task: str) -> str:
    from dualgf.families.balls.networks import BallScoreNet, ball_layout
    from dualgf.fields import export_field

    net = BallScoreNet(kind, hidden_dim=8, embed_dim=4)
    path = tmp_path / f"{task}-{kind}-{balls}.safetensors"
    export_field(
        net,
        path,
        task=task,
        kind=kind,
        layout=ball_layout(balls),
        agent_dim=2 * balls,
        dim=3 * balls,
        any_count=kind == "support",
    )
    return str(path)


def test_field_files_check_the_ball_count_and_the_support_field_takes_any(tmp_path) -> None:
    support30 = _ball_field(tmp_path, "support", 30, "balls")
    target21 = _ball_field(tmp_path, "target", 21, "clustering")
    target30 = _ball_field(tmp_path, "target", 30, "clustering")
    result = plan("clustering", fields=(target21, support30), horizon=2, num_episodes=2)
    assert result.states.shape == (3, 2, 63)
    with pytest.raises(errors.FieldFileError, match="layout"):
        plan("clustering", fields=(target30, support30), horizon=2)
    other_task = _ball_field(tmp_path, "target", 21, "circling")
    with pytest.raises(errors.FieldFileError, match="circling"):
        plan("clustering", fields=(other_task, support30), horizon=2)
    nav_support = dualgf.planning.load_shipped_fields("navigation-dynamic")[1]
    with pytest.raises(errors.FieldFileError, match="layout"):
        plan("clustering", fields=(target21, nav_support), horizon=2)


def test_the_shipped_ball_support_field_pushes_touching_balls_apart() -> None:
    # experiments/probe_ball_support.py's probe: balls 0 and 1 side by side at the table's
    # centre, the others moved away; score(1).x − score(0).x pushes them apart. The exact
    # smoothed score of an isolated pair of hard discs gives 5.7 at contact, 0.1 at 10 cm.
    support = dualgf.load_shipped_fields("clustering")[1]
    info = dualgf.get_task("clustering")
    scale, radius = info.position_scale, info.config["ball_radius"]
    repulsion = []
    for gap in (0.0, 0.1):
        s = dualgf.sample_initial_states("clustering", 20, seed=5).states.copy()
        half = (2 * radius + gap) / scale / 2
        s[:, 0:2], s[:, 3:5] = (-half, 0.0), (half, 0.0)
        others = s[:, 6:].reshape(len(s), -1, 3)
        near = (np.abs(others[:, :, 0]) < half + 0.1 / scale) & (
            np.abs(others[:, :, 1]) < 0.1 / scale
        )
        others[near, 1] = np.where(others[near, 1] >= 0, 0.6, -0.6)
        s[:, 6:] = others.reshape(len(s), -1)
        g = support(np.ascontiguousarray(s))
        repulsion.append(float(np.median(g[:, 2] - g[:, 0])))
    assert repulsion[0] > 3.0 and repulsion[1] < 1.5, repulsion


def test_dualgf_plus_on_the_balls_reads_its_barrier_per_ball() -> None:
    # With the shipped support field, the per-ball barrier lowers the ACN of DualGF's step.
    from dataclasses import replace

    from dualgf.families.balls import BALL_DUALGF_PLUS

    assert BALL_DUALGF_PLUS.object_barrier
    run = dict(num_episodes=8, seed=1_000_000, horizon=40)
    dual = plan("clustering", planner="dualgf", **run)
    plus = plan("clustering", planner="dualgf-plus", **run)
    wide = replace(BALL_DUALGF_PLUS, safe_clearance=1.5)
    wider = plan("clustering", planner="dualgf-plus", params=wide, **run)
    acn = [r.collisions.mean() for r in (dual, plus, wider)]
    assert acn[0] >= acn[1] > acn[2], acn


def test_dualgf_plus_takes_the_largest_component_controller_on_the_balls() -> None:
    from dataclasses import replace

    from dualgf.evaluation import _params
    from dualgf.families.balls import BALL_DUALGF_PLUS, BALL_DUALGF_PLUS_INF
    from dualgf.planners import default_params

    run = dict(num_episodes=4, seed=1_000_000, horizon=20)
    fast = replace(BALL_DUALGF_PLUS, step_norm="inf")
    l2 = plan("clustering", planner="dualgf-plus", **run)
    inf = plan("clustering", planner="dualgf-plus", params=fast, **run)
    v_max = l2.task_info.v_max
    # Eq. 11 spreads v_max over the 42-vector; here the fastest coordinate moves at v_max.
    assert np.median(np.abs(l2.actions).max(axis=-1)) < 0.5 * v_max
    fastest = np.abs(inf.actions).max(axis=-1)
    assert fastest.max() <= v_max * (1 + 1e-5) and np.median(fastest) > 0.9 * v_max
    # `dualgf eval --step-norm inf` gives it to the ball DualGF+, with the clearance chosen
    # for it, and not to Navigation's (escape).
    assert _params("dualgf-plus", "clustering", "inf") == BALL_DUALGF_PLUS_INF
    assert BALL_DUALGF_PLUS_INF.step_norm == "inf"
    assert BALL_DUALGF_PLUS_INF.safe_clearance != BALL_DUALGF_PLUS.safe_clearance
    assert _params("dualgf-plus", "clustering", "l2") == BALL_DUALGF_PLUS
    assert _params("dualgf-plus", "navigation-static", "inf").step_norm == "l2"
    assert default_params("dualgf", "navigation-static", "inf").step_norm == "inf"
    with pytest.raises(errors.InvalidInputError, match="step_norm must be"):
        default_params("dualgf", "clustering", "l1")
