"""State-layout signatures such as ``"agent:2,goal:2,obstacle0:5,obstacle1:5"``.

A signature names the consecutive segments of a state vector and their widths.  The
first segment is always the agent part ``s_a`` (paper §4.4); the rest is the
condition ``s_c``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from dualgf.errors import InvalidInputError

__all__ = ["ParsedLayout"]

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):([0-9]+)$")
_OBSTACLE = re.compile(r"^obstacle([0-9]+)$")


@dataclass(frozen=True)
class ParsedLayout:
    """A parsed layout signature: ordered ``(name, width)`` segments."""

    segments: tuple[tuple[str, int], ...]

    @classmethod
    def parse(cls, signature: str) -> ParsedLayout:
        """Parse ``"name:width,name:width,..."``; raise ``InvalidInputError`` if malformed."""
        if not isinstance(signature, str) or not signature.strip():
            raise InvalidInputError(f"layout must be a non-empty string, got {signature!r}")
        segments: list[tuple[str, int]] = []
        for part in signature.split(","):
            match = _SEGMENT.match(part.strip())
            if match is None:
                raise InvalidInputError(
                    f"malformed layout segment {part!r} in {signature!r} (expected 'name:width')"
                )
            name, width = match.group(1), int(match.group(2))
            if width < 1:
                raise InvalidInputError(f"layout segment {name!r} has width {width}, expected >= 1")
            segments.append((name, width))
        names = [name for name, _ in segments]
        if len(set(names)) != len(names):
            raise InvalidInputError(f"layout {signature!r} repeats a segment name")
        if names[0] != "agent":
            raise InvalidInputError(f"layout {signature!r} must start with the 'agent' segment")
        return cls(tuple(segments))

    @property
    def signature(self) -> str:
        """The canonical signature string."""
        return ",".join(f"{name}:{width}" for name, width in self.segments)

    @property
    def dim(self) -> int:
        """Total state width d."""
        return sum(width for _, width in self.segments)

    @property
    def agent_dim(self) -> int:
        """Width d_a of the agent part."""
        return self.segments[0][1]

    def offset(self, name: str) -> int:
        """Column where segment ``name`` starts."""
        start = 0
        for seg_name, width in self.segments:
            if seg_name == name:
                return start
            start += width
        raise InvalidInputError(f"layout {self.signature!r} has no segment {name!r}")

    def width(self, name: str) -> int:
        """Width of segment ``name`` (0 if absent)."""
        return dict(self.segments).get(name, 0)

    def obstacle_segments(self) -> list[tuple[str, int]]:
        """The ``obstacle<i>`` segments in order."""
        return [(n, w) for n, w in self.segments if _OBSTACLE.match(n)]

    def __str__(self) -> str:
        return self.signature
