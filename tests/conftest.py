"""Shared fixtures."""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest

# Run manifests are signed with a per-user key (dualgf.learned.training.run_key); the tests
# use their own, not the user's ~/.config/dualgf/run-key.
os.environ.setdefault(
    "DUALGF_RUN_KEY", os.path.join(tempfile.mkdtemp(prefix="dualgf-tests-"), "run-key")
)


@pytest.fixture
def corridor_scene() -> dict[str, np.ndarray]:
    """Two boxes leaving a 35 mm gap on x = 0 (the agent is 30 mm wide), two more aside."""
    side = 0.06
    half_gap = 0.0175
    return {
        "agent": np.array([0.0, -0.09]),
        "goal": np.array([0.0, 0.09]),
        "obstacles": np.array(
            [
                [-(half_gap + side / 2), 0.0, 0.0, side],
                [half_gap + side / 2, 0.0, 0.0, side],
                [-0.08, 0.08, 0.3, 0.03],
                [0.08, -0.08, 1.0, 0.03],
            ]
        ),
    }
