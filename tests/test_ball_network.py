"""The graph score network for Ball Rearrangement (``dualgf.families.balls.networks``)."""

from __future__ import annotations

import pytest
import torch

from dualgf.errors import InvalidInputError
from dualgf.families.balls.networks import (
    BallScoreNet,
    DenseEdgeConv,
    ball_layout,
    parse_ball_layout,
)
from dualgf.fields.sde import marginal_std_tensor

torch.set_num_threads(1)


def _states(batch: int, n: int, seed: int, num_classes: int = 3) -> torch.Tensor:
    """Random ball states [batch, 3n]: positions in [-1, 1], integer classes."""
    gen = torch.Generator().manual_seed(seed)
    balls = torch.empty(batch, n, 3)
    balls[:, :, :2] = torch.rand(batch, n, 2, generator=gen) * 2.0 - 1.0
    balls[:, :, 2] = torch.randint(0, num_classes, (batch, n), generator=gen).float()
    return balls.reshape(batch, 3 * n)


def _times(batch: int, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return torch.rand(batch, generator=gen) * 0.99 + 0.01


def _net(kind: str, seed: int = 0, **kwargs: object) -> BallScoreNet:
    torch.manual_seed(seed)
    return BallScoreNet(kind, **kwargs).eval()  # type: ignore[arg-type]


def _naive_edge_conv(conv: DenseEdgeConv, h: torch.Tensor) -> torch.Tensor:
    """EdgeConv by the book: build [h_i, h_j − h_i] for every ordered pair i ≠ j."""
    n = h.shape[1]
    out = []
    for i in range(n):
        msgs = []
        for j in range(n):
            if j == i:
                continue
            edge = torch.cat([h[:, i], h[:, j] - h[:, i]], dim=-1)
            hidden = torch.nn.functional.linear(edge, conv.first.weight, conv.first.bias)
            if isinstance(conv.act, torch.nn.ReLU):
                hidden = torch.relu(hidden)
            else:
                hidden = torch.nn.functional.silu(hidden)
            msgs.append(conv.second(hidden))
        out.append(torch.stack(msgs, dim=1).amax(dim=1))
    return torch.stack(out, dim=1)


# --- shapes -----------------------------------------------------------------------


@pytest.mark.parametrize("activation", ["relu", "silu"])
def test_support_net_takes_any_ball_count(activation: str) -> None:
    net = _net("support", activation=activation)
    with torch.no_grad():
        for n in (21, 30, 2):
            out = net(_states(5, n, seed=n), _times(5, seed=n))
            assert out.shape == (5, 2 * n)
            assert out.dtype == torch.float32
            assert torch.isfinite(out).all()


def test_target_net_shapes_and_single_ball() -> None:
    net = _net("target")
    with torch.no_grad():
        assert net(_states(4, 21, seed=1), _times(4, seed=1)).shape == (4, 42)
        single = net(_states(3, 1, seed=2), _times(3, seed=2))
    assert single.shape == (3, 2)
    assert torch.isfinite(single).all()


def test_bad_state_width_and_bad_classes_raise() -> None:
    net = _net("target")
    with pytest.raises(ValueError):
        net(torch.zeros(2, 7), torch.full((2,), 0.5))
    states = _states(2, 4, seed=3)
    states[1, 5] = 3.0  # ball 1 of sample 1: class 3 with num_classes = 3
    with pytest.raises(ValueError, match="class"):
        net(states, torch.full((2,), 0.5))


def test_output_is_scaled_by_marginal_std() -> None:
    net = _net("support")
    raw: list[torch.Tensor] = []
    net.conv3.register_forward_hook(lambda _m, _i, out: raw.append(out))
    states = _states(3, 5, seed=4)
    t = torch.tensor([1e-3, 0.01, 1.0])
    with torch.no_grad():
        out = net(states, t)
    expected = raw[0] / (marginal_std_tensor(t) + 1e-7)[:, None, None]
    torch.testing.assert_close(out, expected.reshape(3, 10))


# --- structure ----------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["target", "support"])
def test_permutation_equivariance(kind: str) -> None:
    net = _net(kind, seed=5)
    n = 21
    states = _states(6, n, seed=6)
    t = _times(6, seed=6)
    perm = torch.randperm(n, generator=torch.Generator().manual_seed(7))
    permuted = states.reshape(6, n, 3)[:, perm].reshape(6, 3 * n)
    with torch.no_grad():
        out = net(states, t).reshape(6, n, 2)
        out_perm = net(permuted, t).reshape(6, n, 2)
    torch.testing.assert_close(out_perm, out[:, perm], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("activation", ["relu", "silu"])
def test_lean_edge_conv_equals_concatenation_form(activation: str) -> None:
    torch.manual_seed(8)
    conv = DenseEdgeConv(12, 16, 5, activation)
    h = torch.randn(3, 7, 12)
    with torch.no_grad():
        lean = conv(h)
        naive = _naive_edge_conv(conv, h)
    assert lean.shape == (3, 7, 5)
    torch.testing.assert_close(lean, naive, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("activation", ["relu", "silu"])
def test_lean_edge_conv_gradients_match(activation: str) -> None:
    torch.manual_seed(9)
    conv = DenseEdgeConv(6, 8, 3, activation)
    h = torch.randn(2, 5, 6, requires_grad=True)
    params = [h, *conv.parameters()]
    grads_lean = torch.autograd.grad(conv(h).square().sum(), params)
    grads_naive = torch.autograd.grad(_naive_edge_conv(conv, h).square().sum(), params)
    for lean, naive in zip(grads_lean, grads_naive, strict=True):
        torch.testing.assert_close(lean, naive, atol=1e-5, rtol=1e-5)


def test_edge_conv_single_node_gives_zeros() -> None:
    conv = DenseEdgeConv(4, 8, 3, "relu")
    out = conv(torch.randn(2, 1, 4))
    assert torch.equal(out, torch.zeros(2, 1, 3))


def test_target_net_reads_classes_support_net_ignores_them() -> None:
    states = _states(4, 10, seed=10)
    changed = states.clone()
    changed[:, 2] = (changed[:, 2] + 1.0) % 3.0  # re-colour ball 0
    t = _times(4, seed=10)
    target = _net("target", seed=11)
    support = _net("support", seed=11)
    assert target.use_classes and not support.use_classes
    with torch.no_grad():
        assert not torch.allclose(target(states, t), target(changed, t))
        assert torch.equal(support(states, t), support(changed, t))


# --- field files ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["target", "support"])
def test_field_file_round_trip_for_any_ball_count(kind: str, tmp_path) -> None:
    from dualgf.fields import export_field, load_field

    net = _net(kind, seed=12)
    path = export_field(
        net,
        tmp_path / f"ball-{kind}.safetensors",
        task="clustering",
        kind=kind,
        layout=ball_layout(21),
        agent_dim=42,
        dim=63,
        any_count=True,
    )
    loaded = load_field(path).module
    assert loaded.sigma == net.sigma
    assert loaded.use_classes == (kind == "target")
    for n in (1, 21, 30):
        states = _states(3, n, seed=n)
        t = _times(3, seed=n)
        with torch.no_grad():
            torch.testing.assert_close(loaded(states, t), net(states, t), atol=0, rtol=0)


# --- layouts and arguments ----------------------------------------------------------


def test_from_layout() -> None:
    layout = ball_layout(21)
    assert layout.startswith("*ball0:2,class0:1,*ball1:2,class1:1,")
    assert parse_ball_layout(layout) == 21
    assert BallScoreNet.from_layout(layout, "target").use_classes
    assert not BallScoreNet.from_layout(ball_layout(30), "support").use_classes
    net = BallScoreNet.from_layout(layout, "support", use_classes=True, hidden_dim=16)
    assert net.use_classes and net.hidden_dim == 16 and net.kind == "support"


@pytest.mark.parametrize(
    "layout",
    [
        "",
        "agent:2",
        "agent:2,goal:2,obstacle0:5",
        "*ball0:2,class0:2",  # no agent mark
        "*ball0:2",  # class segment missing
        "*ball0:3,class0:1",
        "*ball0:2,class0:2",
        "*ball0:2,class1:1",
        "*ball0:2,class0:1,*ball2:2,class2:1",  # index gap
        "*ball1:2,class1:1",
        "*ball00:2,class00:1",
        "class0:1,*ball0:2",
        "*ball0:2,class0:1,",
    ],
)
def test_bad_layouts_raise(layout: str) -> None:
    with pytest.raises(InvalidInputError):
        BallScoreNet.from_layout(layout, "target")


@pytest.mark.parametrize("kind", ["", "Target", "both", "navigation"])
def test_bad_kinds_raise(kind: str) -> None:
    with pytest.raises(InvalidInputError, match="kind"):
        BallScoreNet.from_layout(ball_layout(3), kind)
    with pytest.raises(InvalidInputError, match="kind"):
        BallScoreNet(kind)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"activation": "tanh"},
        {"hidden_dim": 0},
        {"embed_dim": 7},  # Fourier features need an even width
        {"num_classes": 0},
        {"use_classes": 1},
    ],
)
def test_bad_arguments_raise(kwargs: dict[str, object]) -> None:
    with pytest.raises(InvalidInputError):
        BallScoreNet("target", **kwargs)  # type: ignore[arg-type]


# --- training sanity ----------------------------------------------------------------


def _ball_dsm_loss(
    net: BallScoreNet, states: torch.Tensor, t: torch.Tensor, z: torch.Tensor
) -> torch.Tensor:
    """σ²-weighted DSM loss with the noise on the position columns only (classes clean)."""
    n = states.shape[1] // 3
    std = marginal_std_tensor(t)[:, None]
    balls = states.reshape(-1, n, 3)
    noisy = torch.cat([balls[:, :, :2] + (std * z).reshape(-1, n, 2), balls[:, :, 2:]], dim=2)
    score = net(noisy.reshape(-1, 3 * n), t)
    return torch.sum((score * std + z) ** 2, dim=1).mean()


def test_dsm_training_reduces_held_out_loss() -> None:
    gen = torch.Generator().manual_seed(13)
    centres = torch.tensor([[-0.5, -0.3], [0.5, -0.3], [0.0, 0.6]])

    def sample(count: int) -> torch.Tensor:
        balls = torch.zeros(count, 3, 3)
        balls[:, :, :2] = centres + 0.05 * torch.randn(count, 3, 2, generator=gen)
        return balls.reshape(count, 9)

    held_out = sample(1024)
    t_held = torch.rand(1024, generator=gen) * (1.0 - 1e-5) + 1e-5
    z_held = torch.randn(1024, 6, generator=gen)
    # The position columns of the flat state are those of ``[0, 1, 3, 4, 6, 7]``.
    assert held_out[:, [0, 1, 3, 4, 6, 7]].reshape(-1, 3, 2).sub(centres).abs().max() < 0.5

    torch.manual_seed(14)
    net = BallScoreNet("support", hidden_dim=32)
    with torch.no_grad():
        initial = float(_ball_dsm_loss(net, held_out, t_held, z_held))
    optimiser = torch.optim.Adam(net.parameters(), lr=2e-3)
    for _ in range(150):
        batch = sample(128)
        t = torch.rand(128, generator=gen) * (1.0 - 1e-5) + 1e-5
        z = torch.randn(128, 6, generator=gen)
        loss = _ball_dsm_loss(net, batch, t, z)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    with torch.no_grad():
        final = float(_ball_dsm_loss(net, held_out, t_held, z_held))
    assert final < 0.8 * initial, (initial, final)
