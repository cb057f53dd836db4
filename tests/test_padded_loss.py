"""The DSM loss on padded states (a presence role): padding slots are neither perturbed nor
scored, so a batch of scenes of different object counts trains as each scene alone."""

from __future__ import annotations

import numpy as np
import torch

from dualgf.fields.loss import dsm_loss_with_noise
from dualgf.layout import StateLayout

PADDED = StateLayout.parse("room:1,*p0:2,?present0:1,*p1:2,?present1:1,*p2:2,?present2:1")
PLAIN = StateLayout.parse("room:1,*p0:2,*p1:2")


def test_the_layout_names_the_gate_of_each_agent_entry() -> None:
    np.testing.assert_array_equal(PADDED.agent_columns, [1, 2, 4, 5, 7, 8])
    np.testing.assert_array_equal(PADDED.agent_gates, [3, 3, 6, 6, 9, 9])
    np.testing.assert_array_equal(PLAIN.agent_gates, [-1, -1, -1, -1])
    mixed = StateLayout.parse("*a:2,*b:1,?pb:1,c:1,*d:1")
    np.testing.assert_array_equal(mixed.agent_gates, [3, 3, 3, -1])


def test_padding_is_not_perturbed_and_its_score_does_not_count() -> None:
    # Two present objects and one padding slot, against the same scene without padding.
    padded = torch.tensor([[0.5, 0.1, 0.2, 1.0, -0.3, 0.4, 1.0, 0.0, 0.0, 0.0]])
    plain = torch.tensor([[0.5, 0.1, 0.2, -0.3, 0.4]])
    t = torch.tensor([0.3])
    z = torch.tensor([[0.7, -1.1, 0.2, 0.5, 9.0, -9.0]])
    seen = []

    def score(gate_fill: float):
        def fn(states, t):
            seen.append(states.clone())
            out = states[:, [1, 2, 4, 5, 7, 8]] * 0.0 + 0.25
            out[:, 4:] = gate_fill  # whatever the network says on padding
            return out

        return fn

    gates = torch.from_numpy(PADDED.agent_gates)
    columns = torch.from_numpy(PADDED.agent_columns)
    a = dsm_loss_with_noise(score(3.0), padded, t, z, agent_columns=columns, agent_gates=gates)
    b = dsm_loss_with_noise(score(-7.0), padded, t, z, agent_columns=columns, agent_gates=gates)
    assert torch.equal(seen[0][0, 7:9], torch.zeros(2)), "padding perturbed"
    assert a == b, "the padding score counted"

    def plain_score(states, t):
        return states[:, [1, 2, 3, 4]] * 0.0 + 0.25

    c = dsm_loss_with_noise(
        plain_score, plain, t, z[:, :4], agent_columns=torch.from_numpy(PLAIN.agent_columns)
    )
    torch.testing.assert_close(a, c)
