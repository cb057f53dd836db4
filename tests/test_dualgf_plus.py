"""DualGF+: the field-only planner (``crates/dualgf-core/src/dualgf_plus.rs``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import dualgf
from dualgf import _core, analytic, errors
from dualgf.planners import PLUS_ABLATIONS, DualGFParams, DualGFPlusParams
from dualgf.planning import plan
from dualgf.scenes import Box, Scene


def cup_scene() -> Scene:
    """A cup open towards the start, the goal behind its bottom: the target pulls the agent
    into the cup, where sliding along the walls alone ends in a corner (a local minimum)."""
    return Scene(
        obstacles=(
            Box(0.03, 0.0, 0.0, 0.06),
            Box(-0.01, 0.045, 0.0, 0.03),
            Box(-0.01, -0.045, 0.0, 0.03),
            Box(0.1, -0.1, 0.0, 0.02),
        ),
        start=(-0.035, 0.002),
        goal=(0.09, 0.0),
    )


def final_distance(result: dualgf.planning.PlanResult) -> np.ndarray:
    return np.linalg.norm(result.positions()[-1] - result.goals()[-1], axis=-1)


def test_dualgf_plus_gets_out_of_a_cup_that_stalls_dualgf() -> None:
    scene = cup_scene()
    # The pair the cup was built for (λ_0 = 16, c′ = 2): DualGF stalls in it. With the static
    # task's present default (c′ = −2) it collides in the cup instead.
    stalled = plan(
        scene,
        planner="dualgf-settle",
        fields="exact",
        task="navigation-static",
        params=DualGFParams(lambda0=16.0, c_prime=2.0, settle=True),
    )
    plus = plan(scene, planner="dualgf-plus", fields="exact", task="navigation-static")
    no_escape = plan(
        scene, planner="dualgf-plus-no-escape", fields="exact", task="navigation-static"
    )
    assert stalled.success[0] and final_distance(stalled)[0] > 0.05
    assert no_escape.success[0] and final_distance(no_escape)[0] > 0.05
    assert plus.success[0] and final_distance(plus)[0] < 0.0125
    modes = plus.info["modes"]
    assert modes.shape == (plus.horizon, 1) and modes.dtype == np.uint8
    assert (modes & 4).any() and (modes & 1).any(), "it followed the box and then settled"


def test_shipped_fields_same_seed_same_result_for_every_ablation() -> None:
    for planner in PLUS_ABLATIONS:
        a = plan("navigation-dynamic", planner=planner, num_episodes=4, seed=3, horizon=40)
        b = plan("navigation-dynamic", planner=planner, num_episodes=4, seed=3, horizon=40)
        assert np.array_equal(a.states, b.states) and np.array_equal(
            a.info["modes"], b.info["modes"]
        )
        assert np.isfinite(a.states).all()


def test_the_lookahead_is_counted_and_switched_off_by_its_ablation() -> None:
    task = "navigation-dynamic"
    plus = plan(task, planner="dualgf-plus", num_episodes=20, seed=1_000_000)
    ablated = plan(task, planner="dualgf-plus-no-lookahead", num_episodes=20, seed=1_000_000)
    assert plus.info["params"].lookahead > 0 and ablated.info["params"].lookahead == 0
    # Each field row the lookahead imagines is counted; without it one row per step.
    assert plus.info["field_evaluations_per_step"] > 1.0
    assert ablated.info["field_evaluations_per_step"] == 1.0
    # The same episodes start alike and part where a follower first chose its side.
    np.testing.assert_array_equal(plus.states[0], ablated.states[0])
    with pytest.raises(errors.InvalidInputError, match="lookahead=0"):
        plan(task, planner="dualgf-plus-no-lookahead", params=DualGFPlusParams(lookahead=5))
    with pytest.raises(errors.InvalidInputError, match="lookahead"):
        DualGFPlusParams(lookahead=-1)
    with pytest.raises(errors.InvalidInputError, match="lookahead"):
        DualGFPlusParams(lookahead=True)  # type: ignore[arg-type]


def test_fields_that_return_zeros_hold_the_agent_still() -> None:
    zero = analytic.zero_score
    r = plan("navigation-static", planner="dualgf-plus", fields=(zero, zero), horizon=30)
    assert np.array_equal(r.positions()[0], r.positions()[-1])
    assert np.all(r.actions == 0.0)


def test_bad_settings_are_refused() -> None:
    task = "navigation-static"
    with pytest.raises(errors.DTypeError, match="DualGFPlusParams"):
        plan(task, planner="dualgf-plus", params=DualGFParams(1.0, 0.0))
    with pytest.raises(errors.InvalidInputError, match="escape=False"):
        plan(task, planner="dualgf-plus-no-escape", params=DualGFPlusParams())
    with pytest.raises(errors.InvalidInputError, match="stall_window"):
        DualGFPlusParams(stall_window=0)
    with pytest.raises(errors.InvalidInputError, match="follow_timeout"):
        DualGFPlusParams(follow_timeout=2**70)
    with pytest.raises(errors.DTypeError, match="safe_clearance"):
        DualGFPlusParams(safe_clearance="1")  # type: ignore[arg-type]
    with pytest.raises(errors.DTypeError, match="barrier"):
        DualGFPlusParams(barrier=1)  # type: ignore[arg-type]
    # The largest-component controller needs the escape off and a per-object barrier.
    with pytest.raises(errors.InvalidInputError, match="step_norm='inf' needs escape=False"):
        DualGFPlusParams(step_norm="inf")
    with pytest.raises(errors.InvalidInputError, match="step_norm='inf' needs"):
        DualGFPlusParams(step_norm="inf", escape=False)
    with pytest.raises(errors.InvalidInputError, match="step_norm must be"):
        DualGFPlusParams(step_norm="l1")  # type: ignore[arg-type]
    assert DualGFPlusParams(step_norm="inf", escape=False, object_barrier=True).step_norm == "inf"
    # Out-of-range numbers are refused by the core, with the name.
    for name, value in (("barrier_rate", 2.0), ("safe_clearance", -1.0), ("near_boundary", 0.0)):
        params = dataclasses.replace(DualGFPlusParams(), **{name: value})
        with pytest.raises(errors.InvalidInputError, match=name):
            plan(task, planner="dualgf-plus", params=params, horizon=2)
    # Not finite, or beyond float32 (the core's precision): refused when made.
    with pytest.raises(errors.NonFiniteError, match="follow_gain"):
        dataclasses.replace(DualGFPlusParams(), follow_gain=float("nan"))
    with pytest.raises(errors.InvalidInputError, match=r"lambda0 = 1e\+39 is beyond float32"):
        DualGFPlusParams(lambda0=1e39)


def test_the_support_read_level_is_the_fields_own_by_default_and_checked() -> None:
    from dualgf.fields.sde import FIELD_T

    task = "navigation-dynamic"
    base = plan(task, planner="dualgf-plus", num_episodes=8, seed=1_000_000, horizon=60)
    same = plan(
        task,
        planner="dualgf-plus",
        params=dataclasses.replace(base.info["params"], support_t=FIELD_T),
        num_episodes=8,
        seed=1_000_000,
        horizon=60,
    )
    np.testing.assert_array_equal(base.states, same.states)
    assert same.info["fields"]["support"]["t"] == FIELD_T
    sharp = plan(
        task,
        planner="dualgf-plus",
        params=dataclasses.replace(base.info["params"], support_t=0.004),
        num_episodes=8,
        seed=1_000_000,
        horizon=60,
    )
    # The support network is read at the new level (the target's is unchanged), and the
    # native evaluator follows it.
    assert sharp.info["fields"]["support"]["t"] == 0.004
    assert sharp.info["fields"]["target"]["t"] == FIELD_T
    assert sharp.info["field_backend"] == "native"
    assert not np.array_equal(base.states, sharp.states)
    for bad in (0.0, 1.5, float("nan"), True, "0.01"):
        with pytest.raises(errors.InvalidInputError, match="support_t"):
            DualGFPlusParams(support_t=bad)  # type: ignore[arg-type]
    with pytest.raises(errors.UnsupportedError, match="support_t"):
        plan(
            task,
            planner="dualgf-plus",
            fields=(analytic.navigation_goal_score, analytic.zero_score),
            params=DualGFPlusParams(support_t=0.004),
            horizon=2,
        )


def test_a_field_at_another_noise_level_evaluates_there() -> None:
    from dualgf.families.navigation.exact import ExactField
    from dualgf.shipped import load_shipped_fields

    _, support = load_shipped_fields("navigation-dynamic")
    states = plan("navigation-dynamic", num_episodes=16, seed=5, horizon=1).states[0]
    sharp = support.at_noise_level(0.004)
    assert sharp.t == 0.004 and support.t != 0.004
    np.testing.assert_array_equal(sharp(states), support.evaluate(states, t=0.004))
    exact = ExactField("support").at_noise_level(0.004)
    np.testing.assert_array_equal(exact(states), ExactField("support", 0.004)(states))
    for bad in (0.0, "0.004", True):
        with pytest.raises(errors.InvalidInputError, match="t must be"):
            support.at_noise_level(bad)  # type: ignore[arg-type]
        with pytest.raises(errors.InvalidInputError, match="t must be"):
            ExactField("support").at_noise_level(bad)  # type: ignore[arg-type]


def test_a_nan_support_field_is_a_field_output_error() -> None:
    def nan_support(states: np.ndarray) -> np.ndarray:
        return np.full((len(states), 2), np.nan, dtype=np.float32)

    with pytest.raises(errors.FieldOutputError, match="support"):
        plan(
            "navigation-static",
            planner="dualgf-plus",
            fields=(analytic.navigation_goal_score, nan_support),
            horizon=5,
        )


def test_a_circling_follower_escapes_by_a_heading_and_reaches_the_goal() -> None:
    # A validation episode of the dynamic task where the follower comes round in a closed
    # loop: without the circling escape it ends far from the goal, with it a heading
    # chosen by the lookahead takes the agent out, and it reaches the goal safely.
    task, seed = "navigation-dynamic", 1_000_395
    plus = plan(task, planner="dualgf-plus", seed=seed)
    ablated = plan(task, planner="dualgf-plus-no-circling", seed=seed)
    assert plus.info["params"].circling_window > 0
    assert ablated.info["params"].circling_window == 0
    modes = plus.info["modes"][:, 0]
    assert (modes & 8).any() and (modes & 16).any(), "found circling, then held a heading"
    assert not (ablated.info["modes"] & 24).any()
    assert plus.success[0] and final_distance(plus)[0] < 0.0125
    assert ablated.success[0] and final_distance(ablated)[0] > 0.05


def test_circling_settings_are_checked() -> None:
    with pytest.raises(errors.InvalidInputError, match="circling_window needs a lookahead"):
        plan(
            "navigation-dynamic", planner="dualgf-plus", params=DualGFPlusParams(circling_window=12)
        )
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(errors.InvalidInputError, match="circling_ratio"):
            plan(
                "navigation-dynamic",
                planner="dualgf-plus",
                params=DualGFPlusParams(circling_window=12, lookahead=5, circling_ratio=bad),
            )
    with pytest.raises(errors.InvalidInputError, match="circling_window"):
        DualGFPlusParams(circling_window=-1)
    with pytest.raises(errors.InvalidInputError, match="circling_window=0"):
        plan(
            "navigation-dynamic",
            planner="dualgf-plus-no-circling",
            params=DualGFPlusParams(circling_window=12, lookahead=5),
        )


def test_the_clearance_reading_inverts_the_half_plane_score() -> None:
    # The exact smoothed score of a half-plane at distance d is φ(d/s) / (s Φ(d/s)).
    s = 0.1
    d = np.array([-0.05, 0.0, 0.03, 0.1, 0.3], dtype=np.float64)
    u = d / s
    cdf = 0.5 * np.array([math.erfc(-x / math.sqrt(2.0)) for x in u])
    magnitude = np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi) / cdf / s
    g_sup = np.stack([np.zeros_like(magnitude), magnitude], 1).astype(np.float32)
    np.testing.assert_allclose(_core.support_clearance(g_sup, s), d, atol=1e-4)
    # A zero score reads as out of reach (4 s); bad input is refused.
    assert _core.support_clearance(np.zeros((1, 2), np.float32), s)[0] == pytest.approx(0.4)
    with pytest.raises(errors.InvalidInputError, match="noise_std"):
        _core.support_clearance(g_sup, 0.0)
    with pytest.raises(errors.DTypeError, match="g_sup"):
        _core.support_clearance(g_sup.astype(np.float64), s)
