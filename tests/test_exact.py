"""Exact Navigation fields (App. D.8), field quality, scene difficulty and reaching metrics."""

from __future__ import annotations

import numpy as np
import pytest

import dualgf
from dualgf import _core, analytic, errors
from dualgf.families.navigation import REACH_RADIUS_M, reaching_metrics
from dualgf.families.navigation.exact import ExactField, clearance, exact_fields
from dualgf.field_quality import held_out_states, measure_field_quality
from dualgf.shipped import load_shipped_fields

SCALE = dualgf.get_task("navigation-dynamic").position_scale


def states_near_boxes(count: int = 64, seed: int = 5) -> np.ndarray:
    """Held-out free states, the ones close to a box or wall first."""
    states = dualgf.sample_support_examples(num_layouts=4, per_layout=200, seed=seed).states
    order = np.argsort(clearance(states))
    return np.ascontiguousarray(states[order[:count]])


@pytest.mark.parametrize("t", [None, 0.002])  # the planner's level, and DualGF+'s lowest read
def test_halving_the_quadrature_cell_changes_the_scores_by_under_one_percent(t) -> None:
    states = states_near_boxes(32)
    for kind in ("target", "support"):
        coarse = ExactField(kind, t)(states)
        fine = ExactField(kind, t, cell=0.00025)(states)
        rel = np.linalg.norm(coarse - fine, axis=1) / np.linalg.norm(fine, axis=1)
        assert rel.max() < 0.01, (kind, rel.max())


def test_exact_support_is_small_in_the_open_and_large_at_walls() -> None:
    states = dualgf.sample_support_examples(num_layouts=4, per_layout=500, seed=9).states
    c = clearance(states)
    norm = np.linalg.norm(ExactField("support")(states), axis=1)
    assert np.median(norm[c > 0.03]) < 0.01 * np.median(norm[c < 0.01])


def test_exact_target_points_at_the_goal_in_the_open() -> None:
    states = dualgf.sample_support_examples(num_layouts=4, per_layout=500, seed=9).states
    far = states[clearance(states) > 0.03]
    score = ExactField("target")(far)
    to_goal = far[:, 2:4] - far[:, :2]
    cosine = (
        (score * to_goal).sum(1) / np.linalg.norm(score, axis=1) / np.linalg.norm(to_goal, axis=1)
    )
    assert np.median(cosine) > 0.99


def test_plan_with_exact_fields_reaches_goals_on_free_straight_paths() -> None:
    free = _core.navigation.straight_line_free("navigation-dynamic", 40, 0)
    r = dualgf.plan("navigation-dynamic", fields="exact", num_episodes=40, seed=0)
    assert r.info["fields"]["target"]["field"] == "exact"
    end = np.linalg.norm(r.positions()[-1] - r.goals()[-1], axis=1)
    assert free.any() and (end[free] < 0.02).mean() >= 0.8


def test_exact_fields_refuse_bad_input() -> None:
    with pytest.raises(errors.InvalidInputError, match="kind"):
        ExactField("both")
    with pytest.raises(errors.InvalidInputError, match="t must be"):
        ExactField("target", t=0.0)
    with pytest.raises(errors.InvalidInputError):
        ExactField("support", cell=-1.0)
    field = ExactField("support")
    states = states_near_boxes(2)
    bad = states.copy()
    bad[0, 0] = np.nan
    with pytest.raises(errors.NonFiniteError):
        field(bad)
    with pytest.raises(errors.ShapeError):
        field(states[:, :10])
    with pytest.raises(errors.UnsupportedError, match="exact"):
        dualgf.plan("clustering", fields="exact")


def test_field_quality_of_the_exact_fields_is_perfect_and_of_zero_fields_is_not() -> None:
    states = dualgf.sample_support_examples(num_layouts=2, per_layout=300, seed=11).states
    near_goal = dualgf.sample_target_examples(count=100, seed=11).states
    states = np.ascontiguousarray(np.concatenate([states, near_goal]))
    exact = measure_field_quality(exact_fields(), states)
    for quality in exact:
        for band in quality.bands:
            assert band.states > 0 and band.cosine == pytest.approx(1.0, abs=1e-6), band
            assert band.relative_error == pytest.approx(0.0, abs=1e-6)
    rng = np.random.default_rng(0)

    def noise(s: np.ndarray) -> np.ndarray:
        return rng.normal(size=(len(s), 2)).astype(np.float32)

    random = measure_field_quality((noise, noise), states)
    assert all(abs(b.cosine) < 0.2 for q in random for b in q.bands)
    assert "| band |" in exact[1].markdown()


def test_the_shipped_fields_meet_the_issues_bounds_on_held_out_layouts() -> None:
    # Issue "Navigation as hard as the paper's": cosine >= 0.95 at 0.01-0.03 m from an edge,
    # magnitude within 30 % of exact within 3 cm of one, and in the open <= 1 % of its
    # value at a wall (README, "Field quality"; 2200 of the 10,000 held-out states).
    states = held_out_states(uniform=2000, near_goal=200)
    target, support = measure_field_quality(load_shipped_fields("navigation-static"), states)
    near, middle = support.bands[:2]
    assert middle.cosine >= 0.95, middle
    for band in (near, middle):
        assert 0.7 <= band.magnitude_ratio <= 1.3, band
    assert support.open_over_wall_learned <= 0.01, support
    # ... and the target field at cosine >= 0.99 in every band (near boxes, 1–3 cm, open,
    # near the goal).
    for band in target.bands:
        assert band.cosine >= 0.99, band


def test_reaching_metrics_count_what_sr_hides() -> None:
    r = REACH_RADIUS_M
    # Three episodes of three states: one settles, one reaches and leaves, one never moves.
    distances = np.array([[0.1, 0.1, 0.1], [r / 2, r / 2, 0.1], [r / 2, 2 * r, 0.1]])
    success = np.array([True, True, True])
    m = reaching_metrics(distances, success, tracking=False, goals_reached=np.zeros(3))
    assert m["reached"] == pytest.approx(1 / 3) and m["sr_reached"] == pytest.approx(1 / 3)
    assert m["settled"] == pytest.approx(1 / 2)
    t = reaching_metrics(distances, np.array([True, False, True]), True, np.array([2, 1, 0]))
    assert t["reached"] == pytest.approx(1.0) and t["sr_reached"] == pytest.approx(1 / 3)
    assert t["settled"] is None


def test_scenes_are_as_hard_as_the_papers_and_solvable() -> None:
    # A straight-to-goal agent succeeds in 5–15 % of episodes of each task (measured over
    # 1000 scenes by experiments/scene_difficulty.py; here 300, with a margin for the sample).
    for task in ("navigation-static", "navigation-dynamic"):
        free = _core.navigation.straight_line_free(task, 300, 0).mean()
        assert 0.03 <= free <= 0.2, (task, free)
    straight = dualgf.plan(
        "tracking",
        planner="dualgf-wo-sup",
        fields=(analytic.navigation_goal_score, analytic.zero_score),
        num_episodes=300,
    )
    assert 0.03 <= straight.summary()["sr"] <= 0.2
    prm = dualgf.plan("navigation-dynamic", planner="prm", num_episodes=30, seed=0)
    assert (np.asarray(prm.info["planning"]["failures"]) == 0).mean() >= 0.9


def test_cli_field_quality_prints_both_fields_tables(capsys) -> None:
    from dualgf.cli import main

    assert main(["field-quality", "--states", "400", "--near-goal", "20"]) == 0
    out = capsys.readouterr().out
    assert "**target field**" in out and "**support field**" in out
    assert out.count("| in the open (> 0.03 m) |") == 2
    assert main(["field-quality", "--states", "0"]) == 2
