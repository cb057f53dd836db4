"""The one place where TorchScript's deprecation warnings are silenced.

Current torch emits ``FutureWarning: `torch.jit.script` is deprecated...`` (likewise
for ``torch.jit.save`` / ``load`` / ``trace``; older versions used
``DeprecationWarning``) on every call.  Field files are TorchScript by design (the
Rust planner loop needs a self-contained module), so we hide exactly these messages
around our own calls and nothing else.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["quiet_torchscript"]

_MESSAGE = r"`torch\.jit\.(script|trace|save|load)` is deprecated"


@contextmanager
def quiet_torchscript() -> Iterator[None]:
    """Ignore TorchScript's own deprecation warnings inside the ``with`` block.

    Note: like every ``warnings.catch_warnings`` use, this swaps the process-wide
    filter list for the duration of the block (not thread-safe in CPython < 3.14).
    """
    with warnings.catch_warnings():
        for category in (FutureWarning, DeprecationWarning):
            warnings.filterwarnings("ignore", message=_MESSAGE, category=category)
        yield
