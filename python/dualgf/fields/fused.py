"""Both fields in one TorchScript call: the planner's one callback per step.

``FusedFields(target, support)`` scripts a module that evaluates the two networks on the same
states and returns ``[g_tar | g_sup]`` side by side, and freezes it (parameters become
constants). The planner calls it once per step instead of calling the two fields one after
the other; any other pair of callables keeps working as two callbacks. The outputs are
bit-identical to the separate fields' (tested), so trajectories are too; we leave out
``torch.jit.optimize_for_inference``, which changed small batches' rounding by up to 2e-5
and with it the trajectories.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import Tensor

from dualgf.errors import FieldFileError

from .field import ScoreField

__all__ = ["FusedFields"]


class _Both(torch.nn.Module):
    def __init__(self, target: torch.nn.Module, support: torch.nn.Module) -> None:
        super().__init__()
        self.target = target
        self.support = support

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        return torch.cat([self.target(states, t), self.support(states, t)], dim=1)


class FusedFields:
    """A target and a support :class:`ScoreField` of one layout and noise level, evaluated
    together: ``float32 (B, d) -> float32 (B, 2 d_a)``, the target's columns first."""

    def __init__(self, target: ScoreField, support: ScoreField) -> None:
        for name in ("dim", "agent_dim", "t"):
            if getattr(target, name) != getattr(support, name):
                raise FieldFileError(
                    f"fields with different {name} cannot be fused: "
                    f"{getattr(target, name)} and {getattr(support, name)}"
                )
        self.target = target
        self.support = support
        both = _Both(target.module, support.module).eval()
        with warnings.catch_warnings():
            # torch 2.x marks TorchScript deprecated; the design keeps it (fields are
            # TorchScript files the Rust loop calls back).
            warnings.simplefilter("ignore", FutureWarning)
            warnings.simplefilter("ignore", DeprecationWarning)
            scripted = torch.jit.script(both)
            self._module = torch.jit.freeze(scripted)
        self._t = torch.tensor([target.t], dtype=torch.float32)
        self.metadata = {"fused": True, "target": target.metadata, "support": support.metadata}

    def __call__(self, states: np.ndarray) -> np.ndarray:
        # ScoreField's checks; then one forward of both networks.
        self.target._check_states(states)
        with torch.inference_mode():
            out = self._module(torch.from_numpy(states), self._t.expand(states.shape[0]))
        return out.numpy()

    def warm_up(self, batch_size: int = 1, calls: int = 3) -> None:
        """A few calls on a zero batch (TorchScript optimises on its first calls)."""
        zeros = np.zeros((batch_size, self.target.dim), dtype=np.float32)
        for _ in range(calls):
            self(zeros)
