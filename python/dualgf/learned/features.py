"""Policy and critic features with the score networks' feature extraction (paper App. C.4).

SB3 ``BaseFeaturesExtractor`` subclasses, one per task family, in the family's folder
(``families/<name>/features.py``) and named by its ``policy_features`` entry point
(``"module:class"``); SB3's actor and critic put their own MLP heads on top (each with its own
extractor). This module holds what they share.
"""

from __future__ import annotations

from importlib import import_module

from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from dualgf.errors import UnsupportedError

__all__ = ["FEATURE_HIDDEN", "feature_mlp", "get_features"]

#: Width of the encoders. Ours: the shipped target network's width.
FEATURE_HIDDEN: int = 64


def feature_mlp(inputs: int, hidden: int) -> nn.Sequential:
    """The two-layer SiLU encoder the extractors use."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU())


def get_features(entry_point: str) -> type[BaseFeaturesExtractor]:
    """The features extractor at ``entry_point`` (``"module:class"``, a family's
    ``policy_features``)."""
    module, _, name = entry_point.partition(":")
    if not module or not name:
        raise UnsupportedError(f"no policy features {entry_point!r} (expected 'module:class')")
    return getattr(import_module(module), name)
