"""State layouts: signatures, agent columns and presence entries (padding slots)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dualgf.errors import InvalidInputError
from dualgf.layout import StateLayout


def test_a_presence_entry_round_trips_through_its_signature() -> None:
    signature = "wall:2,*obj0:3,size0:2,?present0:1,*obj1:3,size1:2,?present1:1"
    layout = StateLayout.parse(signature)
    assert layout.signature == signature
    presence = [s.presence for s in layout.segments]
    assert presence == [False, False, False, True, False, False, True]
    assert layout.agent_columns.tolist() == [2, 3, 4, 8, 9, 10]
    assert layout.objects == 2


def test_a_presence_entry_is_one_entry() -> None:
    with pytest.raises(InvalidInputError, match="presence"):
        StateLayout.parse("*x0:1,?present0:2")


@given(
    st.lists(st.tuples(st.sampled_from(["", "*", "?"]), st.integers(1, 4)), min_size=1, max_size=8)
)
def test_every_valid_signature_round_trips(parts) -> None:
    parts = [(mark, 1 if mark == "?" else width) for mark, width in parts]
    if not any(mark == "*" for mark, _ in parts):
        parts[0] = ("*", parts[0][1])
    signature = ",".join(f"{mark}s{i}:{w}" for i, (mark, w) in enumerate(parts))
    assert StateLayout.parse(signature).signature == signature


def test_the_core_reports_roles_for_every_task() -> None:
    import dualgf

    for task in dualgf.TASKS:
        layout = dualgf.get_task(task).layout
        assert StateLayout.parse(layout.signature) == layout
        # Only rooms pad their objects: one presence entry per slot, gating its pose.
        padded = dualgf.get_task(task).family == "rooms"
        assert sum(s.presence for s in layout.segments) == (layout.objects if padded else 0)
        assert (layout.agent_gates >= 0).all() if padded else (layout.agent_gates < 0).all()
