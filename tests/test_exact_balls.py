"""The pair-exact ball support field (dualgf.families.balls.exact)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import dualgf
from dualgf import errors
from dualgf.families.balls.exact import PairSupportField, monte_carlo_pair_repulsion

INFO = dualgf.get_task("clustering")
SCALE = INFO.position_scale
RADIUS = float(INFO.config["ball_radius"])


@pytest.fixture(scope="module")
def field() -> PairSupportField:
    return PairSupportField()


def pair(gap_m: float) -> np.ndarray:
    half = (2 * RADIUS + gap_m) / SCALE / 2
    return np.array([[-half, 0.0, 0.0, half, 0.0, 1.0]], dtype=np.float32)


@pytest.mark.parametrize("gap_m", [0.0, 0.01, 0.05])
def test_an_isolated_pair_matches_monte_carlo(field, gap_m) -> None:
    score = field(pair(gap_m))[0]
    repulsion = score[2] - score[0]
    assert repulsion == pytest.approx(monte_carlo_pair_repulsion(gap_m), abs=0.1)
    assert score[1] == score[3] == 0.0, "the push is along the line of centres"
    assert score[0] == -score[2], "equal and opposite"


def test_the_push_falls_with_the_gap_and_vanishes_far_away(field) -> None:
    pushes = [field(pair(g))[0, 2] for g in (0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)]
    assert all(a > b for a, b in itertools.pairwise(pushes)), pushes
    assert pushes[0] > 2.5 and abs(pushes[-1]) < 1e-4


def test_walls_push_inwards_and_any_ball_count_is_read(field) -> None:
    one = np.array([[0.95, -0.95, 2.0]], dtype=np.float32)
    score = field(one)[0]
    assert score[0] < -1.0 and score[1] > 1.0
    assert np.abs(field(np.zeros((1, 3), dtype=np.float32))).max() < 1e-9
    states = dualgf.sample_initial_states("clustering", 4, seed=0).states
    assert field(states).shape == (4, 42)
    thirty = dualgf.sample_support_examples("clustering", 3, seed=0).states
    assert field(thirty).shape == (3, 60)
    assert np.isfinite(field(states)).all()


def test_bad_input_is_refused(field) -> None:
    with pytest.raises(errors.InvalidInputError, match="3 entries per ball"):
        field(np.zeros((2, 4), dtype=np.float32))
    with pytest.raises(errors.InvalidInputError):
        field(np.full((1, 3), np.nan, dtype=np.float32))
    with pytest.raises(errors.InvalidInputError, match="ball task"):
        PairSupportField("navigation-static")
    with pytest.raises(errors.InvalidInputError, match="t must be"):
        PairSupportField(t=0.0)


def test_dualgf_plans_with_it(field) -> None:
    from dualgf.shipped import load_shipped_fields

    target, _ = load_shipped_fields("clustering")
    result = dualgf.plan("clustering", fields=(target, field), num_episodes=2, horizon=3)
    assert result.states.shape[:2] == (4, 2) and np.isfinite(result.states).all()
