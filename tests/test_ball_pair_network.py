"""The pairwise ball support network (``ball-pair``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import dualgf
from dualgf.errors import InvalidInputError
from dualgf.families import FAMILIES
from dualgf.families.balls.networks import ball_layout
from dualgf.families.balls.pair_network import BallPairNet
from dualgf.fields import build_network, train_field_from_examples
from dualgf.fields.loss import dsm_loss

torch.set_num_threads(1)


def _states(batch: int, n: int, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    balls = torch.zeros(batch, n, 3)
    balls[:, :, :2] = torch.rand(batch, n, 2, generator=gen) * 2.0 - 1.0
    return balls.reshape(batch, 3 * n)


def test_field_file_round_trip_for_any_ball_count(tmp_path) -> None:
    from dualgf.fields import export_field, load_field

    torch.manual_seed(0)
    net = BallPairNet(hidden_dim=16).eval()
    path = export_field(
        net,
        tmp_path / "pair.safetensors",
        task="balls",
        kind="support",
        layout=ball_layout(30),
        agent_dim=60,
        dim=90,
        any_count=True,
    )
    loaded = load_field(path).module
    for n in (1, 2, 21, 30):
        states, t = _states(3, n, seed=n), torch.full((3,), 0.01)
        with torch.no_grad():
            out = loaded(states, t)
            torch.testing.assert_close(out, net(states, t), atol=0, rtol=0)
        assert out.shape == (3, 2 * n) and bool(torch.isfinite(out).all())


def test_pair_forces_are_equal_and_opposite_and_balls_are_exchangeable() -> None:
    torch.manual_seed(1)
    net = BallPairNet(hidden_dim=16).eval()
    states, t = _states(4, 7, seed=2), torch.full((4,), 0.02)
    perm = torch.randperm(7)
    with torch.no_grad():
        out = net(states, t).reshape(4, 7, 2)
        permuted = net(states.reshape(4, 7, 3)[:, perm].reshape(4, 21), t).reshape(4, 7, 2)
        torch.testing.assert_close(permuted, out[:, perm], atol=1e-5, rtol=1e-5)
        net.wall[-1].weight.zero_()
        net.wall[-1].bias.zero_()
        pairs_only = net(states, t).reshape(4, 7, 2)
    assert float(pairs_only.abs().max()) > 1e-3
    torch.testing.assert_close(pairs_only.sum(dim=1), torch.zeros(4, 2), atol=1e-4, rtol=0)


def test_it_learns_the_exclusion_of_two_hard_discs() -> None:
    # Two discs of diameter 0.4 (normalised), uniform in [-1, 1]² and apart: the smoothed
    # score pushes touching discs apart; a few hundred DSM steps find it.
    gen = torch.Generator().manual_seed(3)

    def sample(count: int) -> torch.Tensor:
        out = torch.zeros(0, 6)
        while len(out) < count:
            pos = torch.rand(4 * count, 2, 2, generator=gen) * 2.0 - 1.0
            apart = (pos[:, 0] - pos[:, 1]).norm(dim=1) > 0.4
            rows = torch.zeros(int(apart.sum()), 2, 3)
            rows[:, :, :2] = pos[apart]
            out = torch.cat([out, rows.reshape(-1, 6)])
        return out[:count]

    torch.manual_seed(4)
    net = BallPairNet(hidden_dim=32)
    optimiser = torch.optim.Adam(net.parameters(), lr=2e-3)
    columns = torch.tensor([0, 1, 3, 4])
    for _ in range(400):
        loss = dsm_loss(net, sample(256), 4, gen, t_max=0.05, agent_columns=columns)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    touching = torch.tensor([[-0.2, 0.0, 0.0, 0.2, 0.0, 0.0], [-0.6, 0.0, 0.0, -0.2, 0.0, 0.0]])
    with torch.no_grad():
        score = net(touching, torch.full((2,), 0.01))
    repulsion = score[:, 2] - score[:, 0]  # ball 1 pushed right, ball 0 left
    assert bool((repulsion > 1.0).all()), repulsion


def test_the_ball_family_trains_its_support_field_with_it() -> None:
    family = FAMILIES["balls"]
    assert (family.network_for("support"), family.network_for("target")) == (
        "ball-pair",
        "ball-gnn",
    )
    navigation = FAMILIES["navigation"]
    assert (navigation.network_for("support"), navigation.network_for("target")) == (
        "navigation-gated-mlp",
        "navigation-posterior-mlp",
    )
    examples = dualgf.sample_support_examples("clustering", 64, seed=0)
    result = train_field_from_examples(
        examples, task="balls", seed=0, steps=2, batch_size=16, hidden_dim=8, progress=False
    )
    assert result.config["network"] == "ball-pair"
    assert isinstance(result.model, BallPairNet)
    assert np.isfinite(result.train_losses).all()


@pytest.mark.parametrize("kwargs", [{"hidden_dim": 0}, {"embed_dim": True}])
def test_bad_arguments_raise(kwargs: dict[str, object]) -> None:
    with pytest.raises(InvalidInputError):
        BallPairNet(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="ball layout"):
        build_network("ball-pair", "agent:2", "support")
    assert isinstance(build_network("ball-pair", ball_layout(3), "support"), BallPairNet)
