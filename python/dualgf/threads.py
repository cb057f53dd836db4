"""How many torch threads the fields get while the Rust planner loop runs.

After a forward, torch's OpenMP workers spin for a while, and the rayon threads of the
physics step that follows compete with them for the cores; when another process holds a
core, a spinning worker also waits for it. Measured with ``python benches/bench_threads.py``
(docs/benchmarks.md): up to B = 1024 one torch thread is as fast as two on an idle machine
and 3–5× faster with the other core busy; at B = 4096 two threads are 1.5× faster idle and
2× slower busy. So batches up to :data:`SINGLE_THREAD_MAX_BATCH` run the fields on one
thread; larger ones keep torch's setting. ``DUALGF_FIELD_THREADS=n`` fixes the count.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["SINGLE_THREAD_MAX_BATCH", "field_threads", "threads_for_batch"]

#: Largest batch whose fields run on one torch thread (ours, from benches/bench_threads.py:
#: never slower there, idle or busy).
SINGLE_THREAD_MAX_BATCH = 1024


def threads_for_batch(batch: int) -> int | None:
    """The torch intra-op threads for a batch of ``batch`` states (``None``: torch's own)."""
    override = os.environ.get("DUALGF_FIELD_THREADS")
    if override:
        return max(1, int(override))
    return 1 if batch <= SINGLE_THREAD_MAX_BATCH else None


@contextmanager
def field_threads(batch: int) -> Iterator[None]:
    """Sets torch's intra-op threads for a rollout of ``batch`` environments and restores
    them afterwards. Does nothing when torch is not loaded (numpy fields)."""
    torch = sys.modules.get("torch")
    wanted = threads_for_batch(batch)
    if torch is None or wanted is None or wanted == torch.get_num_threads():
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(wanted)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
