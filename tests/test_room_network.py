"""The room score network: padding sends and receives nothing and scores 0; one object's
score does not depend on where a padding slot's entries point; the order of objects is
equivariant."""

from __future__ import annotations

import pytest
import torch

from dualgf.errors import InvalidInputError
from dualgf.families.rooms.dataset import load_room_set
from dualgf.families.rooms.networks import RoomScoreNet, room_layout
from dualgf.tasks import get_task


def _states(count: int = 6) -> torch.Tensor:
    from dualgf.examples import sample_target_examples

    return torch.from_numpy(sample_target_examples("room", count, seed=0).states)


def test_the_layout_is_the_cores() -> None:
    assert room_layout() == get_task("room").layout.signature
    assert len(load_room_set(count=5, test=1)) == 5


@pytest.mark.parametrize("kind", ["target", "support"])
def test_padding_scores_zero_and_changes_nothing(kind: str) -> None:
    torch.manual_seed(0)
    net = RoomScoreNet(kind, hidden_dim=16, embed_dim=8)
    states = _states()
    t = torch.full((states.shape[0],), 0.1)
    out = net(states, t)
    present = states[:, 3:].reshape(-1, 8, 7)[:, :, 6] >= 0.5
    scores = out.reshape(-1, 8, 3)
    assert torch.all(scores[~present] == 0) and torch.isfinite(out).all()
    # Garbage in a padding slot's entries (but its presence 0) changes no score.
    noisy = states.clone().reshape(-1)
    slots = noisy[: states.numel()].reshape(states.shape[0], -1)[:, 3:].reshape(-1, 8, 7)
    slots[..., :6] = torch.where(present[..., None], slots[..., :6], torch.tensor(5.0))
    torch.testing.assert_close(net(noisy.reshape(states.shape), t), out)


def test_objects_are_permutation_equivariant() -> None:
    torch.manual_seed(1)
    net = RoomScoreNet("target", hidden_dim=16, embed_dim=8)
    states = _states(1)
    n = int((states[0, 3:].reshape(8, 7)[:, 6] >= 0.5).sum())
    order = list(reversed(range(n))) + list(range(n, 8))
    slots = states[0, 3:].reshape(8, 7)[order]
    swapped = torch.cat([states[0, :3], slots.reshape(-1)])[None]
    t = torch.tensor([0.05])
    torch.testing.assert_close(
        net(swapped, t).reshape(8, 3), net(states, t).reshape(8, 3)[order], atol=1e-5, rtol=1e-5
    )


def test_another_layout_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="room network"):
        RoomScoreNet.from_layout("*ball0:2,class0:1", "target")
