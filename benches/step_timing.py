"""Per-step timing of several simulators on the same episodes, interleaved episode by
episode so that every contender sees the same machine load, and PyBullet's contact counting
(``bench_balls.py``, ``bench_rooms.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["Contender", "Timer", "interleaved", "record_bullet_contacts", "timed_episode"]

#: ``(name, reset(), step(action) -> contacts)``.
Contender = tuple[str, Callable[[], None], Callable[[np.ndarray], int]]


class Timer:
    """Per-step wall times and contact counts of one contender."""

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self.collisions: list[int] = []

    def median_ms(self) -> float:
        return float(np.median(self.seconds) * 1e3)

    def mean_ms(self) -> float:
        return float(np.mean(self.seconds) * 1e3)


def timed_episode(
    reset: Callable[[], None], step: Callable[[np.ndarray], int], actions: np.ndarray, t: Timer
) -> None:
    """Resets, then times each step of ``actions`` into ``t``."""
    reset()
    for a in actions:
        start = time.perf_counter()
        n = step(a)
        t.seconds.append(time.perf_counter() - start)
        t.collisions.append(n)


def interleaved(contenders: Sequence[Contender], actions: np.ndarray) -> dict[str, Timer]:
    """Every contender on each episode of ``actions`` ``(episodes, steps, a)`` in turn, after
    one untimed warm-up episode each (the first)."""
    for _, reset, step in contenders:
        timed_episode(reset, step, actions[0], Timer())
    timers = {name: Timer() for name, _, _ in contenders}
    for episode in actions:
        for name, reset, step in contenders:
            timed_episode(reset, step, episode, timers[name])
    return timers


def record_bullet_contacts(
    bullet: Any,
    cid: int,
    mode: str,
    pairs: Sequence[tuple[int, int]],
    bodies: set[int],
    touched: set[tuple[int, int]],
) -> None:
    """Adds to ``touched`` the watched body pairs in contact in PyBullet client ``cid`` now:
    ``mode`` ``"pairs"`` asks ``getContactPoints(a, b)`` for each of ``pairs`` (the reference
    environments' way), ``"all"`` asks ``getContactPoints()`` once and keeps pairs of
    ``bodies``, ``"none"`` asks nothing. ``bullet`` is the ``pybullet`` module."""
    if mode == "pairs":
        for a, b in pairs:
            if bullet.getContactPoints(a, b, physicsClientId=cid):
                touched.add((a, b))
    elif mode == "all":
        for c in bullet.getContactPoints(physicsClientId=cid):
            a, b = c[1], c[2]
            if a in bodies and b in bodies:
                touched.add((min(a, b), max(a, b)))
