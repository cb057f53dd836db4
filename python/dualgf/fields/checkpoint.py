"""Training checkpoints of the score networks: written atomically, read without
unpickling code (``weights_only``), checked against the run's configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from dualgf._files import atomic_output
from dualgf.errors import InvalidInputError

from .constants import CHECKPOINT_FORMAT, CHECKPOINT_FORMAT_VERSION

__all__ = ["load_checkpoint", "save_checkpoint"]


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Writes a training checkpoint whole or not at all."""
    with atomic_output(path) as tmp:
        torch.save(payload, tmp)


def load_checkpoint(path: Path, config: dict[str, Any]) -> dict[str, Any]:
    """A training checkpoint (read with ``weights_only``), checked to be one of this
    format and of ``config``."""
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise InvalidInputError(f"cannot read training checkpoint {str(path)!r}: {exc}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise InvalidInputError(f"{str(path)!r} is not a dualgf training checkpoint")
    if ckpt.get("format_version") != CHECKPOINT_FORMAT_VERSION:
        raise InvalidInputError(
            f"{str(path)!r} has checkpoint format version {ckpt.get('format_version')!r}, "
            f"expected {CHECKPOINT_FORMAT_VERSION}"
        )
    saved = ckpt["config"]
    diffs = [
        f"{k}: checkpoint {saved.get(k)!r} vs requested {config[k]!r}"
        for k in config
        if saved.get(k) != config[k]
    ]
    if diffs:
        raise InvalidInputError(
            f"checkpoint {str(path)!r} was made with another configuration: " + "; ".join(diffs)
        )
    return ckpt
