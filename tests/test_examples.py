"""Samplers of target examples, support examples and initial states."""

from __future__ import annotations

import numpy as np
import pytest

import dualgf
from dualgf import (
    load_examples,
    sample_initial_states,
    sample_support_examples,
    sample_target_examples,
)
from dualgf.errors import InvalidInputError


def test_target_examples_shape_range_and_reproducibility() -> None:
    ex = sample_target_examples("navigation-dynamic", count=3000, seed=4)
    assert ex.states.shape == (3000, 24) and ex.states.dtype == np.float32
    assert np.all(np.abs(ex.states) <= 1.0)
    assert ex.kind == "target" and ex.agent_dim == 2
    assert ex.layout == dualgf.get_task("tracking").layout.signature
    np.testing.assert_array_equal(ex.states, sample_target_examples(count=3000, seed=4).states)
    assert not np.array_equal(ex.states, sample_target_examples(count=3000, seed=5).states)
    offsets = ex.states[:, :2] - ex.states[:, 2:4]
    assert np.abs(offsets.mean(axis=0)).max() < 0.01
    assert np.all(np.abs(offsets.std(axis=0) - 0.1) < 0.015)


def test_support_examples_come_layout_by_layout() -> None:
    ex = sample_support_examples("navigation-dynamic", num_layouts=7, per_layout=50, seed=2)
    assert ex.states.shape == (350, 24)
    blocks = ex.states.reshape(7, 50, 24)
    # Within a layout the condition is shared; across layouts it differs.
    assert np.all(blocks[:, :, 2:] == blocks[:, :1, 2:])
    assert not np.array_equal(blocks[0, 0, 2:], blocks[1, 0, 2:])
    # Agents spread over the arena, unlike target examples.
    assert blocks[..., :2].std() > 0.4


def test_save_and_load_round_trip(tmp_path) -> None:
    ex = sample_support_examples(num_layouts=3, per_layout=10, seed=1)
    path = ex.save(tmp_path / "sub" / "support.npz")
    back = load_examples(path)
    np.testing.assert_array_equal(back.states, ex.states)
    assert (back.task, back.kind, back.layout, back.agent_dim) == (
        ex.task,
        ex.kind,
        ex.layout,
        ex.agent_dim,
    )
    assert back.metadata["sampler"] == {
        "count": 30,
        "num_layouts": 3,
        "per_layout": 10,
        "seed": 1,
        "procedure": "uniform",
    }
    assert back.metadata["config"]["agent_radius"] == pytest.approx(0.015)


def test_initial_states_differ_by_task() -> None:
    static = sample_initial_states("navigation-static", 20, seed=0).states
    assert np.all(static[:, 4:] == static[0, 4:])
    dynamic = sample_initial_states("navigation-dynamic", 20, seed=0).states
    assert not np.all(dynamic[:, 4:] == dynamic[0, 4:])


def test_cli_sample_writes_a_file(tmp_path) -> None:
    from dualgf.cli import main

    out = tmp_path / "t.npz"
    assert main(["sample", "target", "--count", "100", "--seed", "3", "--out", str(out)]) == 0
    assert len(load_examples(out)) == 100
    assert main(["sample", "support", "--layouts", "0", "--out", str(out)]) == 2


def test_demo_writes_a_picture(tmp_path) -> None:
    from dualgf.demo import run_demo

    result = run_demo(tmp_path / "demo.png", task="tracking", seed=1)
    assert result.path.stat().st_size > 10_000
    assert result.trajectory.shape == (101, 2)


def test_ball_support_procedures_differ_only_at_contact() -> None:
    # The paper's A.2 procedure piles pairs up at contact; "uniform" removes the excess.
    def contact_excess(procedure: str) -> float:
        ex = sample_support_examples("clustering", 2000, seed=4, procedure=procedure)
        assert ex.metadata["sampler"]["procedure"] == procedure
        pos = ex.states.reshape(len(ex), -1, 3)[:, :, :2] * 0.275
        d = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)[:, *np.triu_indices(30, 1)]
        near = np.count_nonzero((d >= 0.05) & (d < 0.055)) / (0.055**2 - 0.05**2)
        bulk = np.count_nonzero((d >= 0.07) & (d < 0.09)) / (0.09**2 - 0.07**2)
        assert d.min() > 0.05 - 1e-3  # collision-free either way
        return near / bulk

    assert contact_excess("paper") > 3.0
    assert contact_excess("uniform") < 1.7
    same = sample_support_examples("clustering", 50, seed=4)
    assert np.array_equal(same.states, sample_support_examples("clustering", 50, seed=4).states)
    nav = [
        sample_support_examples("navigation-static", 2, 5, seed=1, procedure=p).states
        for p in ("uniform", "paper")
    ]
    assert np.array_equal(*nav)  # A.1's rejection sampling is uniform already
    with pytest.raises(InvalidInputError, match="procedure"):
        sample_support_examples("clustering", 5, procedure="physics")  # type: ignore[arg-type]
