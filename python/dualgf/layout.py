"""The state layout: which entries of a state the planner moves (paper §4.4).

A state ``s`` is a flat vector of named segments. *Agent* segments form ``s_a``, the part
the planner moves and the score fields return a gradient for; the others form the
condition ``s_c`` (goal, obstacles, class labels). Agent segments need not lead: in Ball
Rearrangement each ball's position is followed by its class label.

The signature ``*agent:2,goal:2,obstacle0:5,...`` (``*`` marks agent segments) is stored in
example and field files so that files made for another layout are refused. Signatures of
field files of format version 1 carry no ``*``; their first segment is the agent part.

This is the one layout type of the Python package; the Rust core has its twin
(``dualgf_sim::StateLayout``) and hands layouts over as ``(segments, objects)``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dualgf.errors import InvalidInputError

__all__ = ["Segment", "StateLayout"]

_SEGMENT = re.compile(r"^([*?]?)([A-Za-z_][A-Za-z0-9_]*):([0-9]+)$")
_INDEXED = re.compile(r"^([A-Za-z_]+?)([0-9]+)$")


@dataclass(frozen=True)
class Segment:
    """A named run of ``width`` entries; ``agent`` marks a part of ``s_a``; ``presence`` a
    one-entry flag, 1 where the object it closes is in the scene and 0 where its slot is
    padding, gating the agent segments since the previous presence flag (scenes of
    different object counts then share one layout of the largest count; ``?`` in a
    signature)."""

    name: str
    width: int
    agent: bool = False
    presence: bool = False


@dataclass(frozen=True)
class StateLayout:
    """The segments of a state, in order, and the number of objects of the scene.

    Attributes:
        segments: the segments in state order.
        objects: how many objects (obstacles, balls) the scene holds.
    """

    segments: tuple[Segment, ...]
    objects: int = 0

    def __post_init__(self) -> None:
        names = [s.name for s in self.segments]
        if not self.segments or len(set(names)) != len(names):
            raise InvalidInputError(f"a layout needs unique segment names, got {names}")
        if any(s.width < 1 for s in self.segments):
            raise InvalidInputError("every layout segment needs a width >= 1")
        if not any(s.agent for s in self.segments):
            raise InvalidInputError(f"layout {self.signature!r} has no agent segment")
        if any(s.presence and (s.width != 1 or s.agent) for s in self.segments):
            raise InvalidInputError("a presence segment is one entry and not an agent one")

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_core(cls, core: tuple[Iterable[tuple[str, int, str]], int]) -> StateLayout:
        """From the Rust core's ``([(name, width, role), ...], objects)``, role one of
        ``"agent"``, ``"condition"``, ``"presence"``."""
        segments, objects = core
        return cls(
            tuple(
                Segment(n, int(w), agent=role == "agent", presence=role == "presence")
                for n, w, role in segments
            ),
            int(objects),
        )

    @classmethod
    def parse(cls, signature: str) -> StateLayout:
        """From a signature ``*name:width,name:width,...``; raise ``InvalidInputError`` if
        malformed. Without any ``*`` (field files of format 1) the first segment is the
        agent part."""
        if not isinstance(signature, str) or not signature.strip():
            raise InvalidInputError(f"layout must be a non-empty string, got {signature!r}")
        parsed: list[tuple[str, str, int]] = []
        for part in signature.split(","):
            match = _SEGMENT.match(part.strip())
            if match is None:
                raise InvalidInputError(
                    f"malformed layout segment {part!r} in {signature!r} "
                    "(expected '[*|?]name:width')"
                )
            parsed.append((match.group(1), match.group(2), int(match.group(3))))
        if not any(mark == "*" for mark, _, _ in parsed):
            parsed[0] = ("*", parsed[0][1], parsed[0][2])
        segments = tuple(
            Segment(name, width, agent=mark == "*", presence=mark == "?")
            for mark, name, width in parsed
        )
        return cls(segments, objects=_count_objects(segments))

    # -- derived quantities --------------------------------------------------------
    @property
    def signature(self) -> str:
        """The canonical signature string."""
        marks = {(True, False): "*", (False, True): "?", (False, False): ""}
        return ",".join(f"{marks[s.agent, s.presence]}{s.name}:{s.width}" for s in self.segments)

    @property
    def dim(self) -> int:
        """Full state dimension ``d``."""
        return sum(s.width for s in self.segments)

    @property
    def agent_dim(self) -> int:
        """Dimension ``d_a`` of the agent part."""
        return sum(s.width for s in self.segments if s.agent)

    @cached_property
    def agent_columns(self) -> np.ndarray:
        """The state columns of ``s_a``, in order (int64)."""
        columns: list[int] = []
        start = 0
        for s in self.segments:
            if s.agent:
                columns.extend(range(start, start + s.width))
            start += s.width
        return np.asarray(columns, dtype=np.int64)

    @cached_property
    def agent_gates(self) -> np.ndarray:
        """For each agent column (in :attr:`agent_columns` order), the state column of the
        presence entry that gates it, −1 where none does (int64; the core's
        ``StateLayout::agent_gates``): a presence entry gates the agent segments since the
        previous one."""
        gates: list[int] = []
        pending: list[int] = []
        start = 0
        for s in self.segments:
            if s.agent:
                pending.extend(range(len(gates), len(gates) + s.width))
                gates.extend([-1] * s.width)
            elif s.presence:
                for i in pending:
                    gates[i] = start
                pending = []
            start += s.width
        return np.asarray(gates, dtype=np.int64)

    @property
    def agent_segment_width(self) -> int | None:
        """The width shared by every agent segment (a ball's 2), or ``None`` if they differ."""
        widths = {s.width for s in self.segments if s.agent}
        return widths.pop() if len(widths) == 1 else None

    @property
    def agent_leads(self) -> bool:
        """Whether ``s_a`` is exactly the first ``d_a`` entries."""
        return bool(np.array_equal(self.agent_columns, np.arange(self.agent_dim)))

    def offset(self, name: str) -> int:
        """Column where segment ``name`` starts."""
        start = 0
        for s in self.segments:
            if s.name == name:
                return start
            start += s.width
        raise InvalidInputError(f"layout {self.signature!r} has no segment {name!r}")

    def width(self, name: str) -> int:
        """Width of segment ``name`` (0 if absent)."""
        return next((s.width for s in self.segments if s.name == name), 0)

    def indexed(self, prefix: str) -> list[Segment]:
        """The segments ``prefix0``, ``prefix1``, ... in order."""
        found = []
        for s in self.segments:
            match = _INDEXED.match(s.name)
            if match and match.group(1) == prefix:
                found.append(s)
        return found

    def agent_part(self, states: np.ndarray) -> np.ndarray:
        """``states[..., agent_columns]``."""
        return np.asarray(states)[..., self.agent_columns]

    def __str__(self) -> str:
        return self.signature


def _count_objects(segments: tuple[Segment, ...]) -> int:
    """Objects of a parsed signature: the longest run of indexed segments of one prefix
    (``obstacle0..3`` -> 4, ``ball0..20`` -> 21)."""
    counts: dict[str, int] = {}
    for s in segments:
        match = _INDEXED.match(s.name)
        if match:
            counts[match.group(1)] = counts.get(match.group(1), 0) + 1
    return max(counts.values(), default=0)
