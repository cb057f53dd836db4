"""``ScoreField``: a loaded gradient field, callable on a batch of states."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from dualgf._validation import check_noise_level
from dualgf.errors import DTypeError, InvalidInputError, ShapeError, UnsupportedError

__all__ = ["ScoreField"]


class ScoreField:
    """A score network ∇_{s_a} log p_t(s) frozen at one noise level t, plus its metadata.

    Calling it maps a batch of states to the agent part of the score::

        field = load_field("target.safetensors", task="navigation", kind="target")
        grads = field(states)          # float32 (B, d) -> float32 (B, d_a)

    The planner calls this once per step on the whole batch, so ``__call__`` does only
    cheap type/shape checks (no finiteness check) and no copies of the input.

    Evaluation runs eagerly under ``torch.inference_mode()``; ``load_field`` freezes the
    module's parameters (``requires_grad=False``). The planner evaluates the networks the
    core implements natively instead (:mod:`dualgf.fields.native`).

    Args:
        module: a module ``(states [B, d], t [B]) -> [B, d_a]``.
        metadata: the field's metadata (see ``export_field``); must contain ``task``,
            ``kind``, ``t``, ``agent_dim``, ``dim`` and ``layout``.
    """

    __slots__ = ("_agent_dim", "_any_count", "_dim", "_metadata", "_module", "_t", "_t_scalar")

    def __init__(self, module: torch.nn.Module, metadata: dict[str, Any]) -> None:
        self._module = module
        self._metadata = copy.deepcopy(metadata)
        self._t = float(metadata["t"])
        self._dim = int(metadata["dim"])
        self._agent_dim = int(metadata["agent_dim"])
        self._any_count = bool(metadata.get("any_count", False))
        # A one-element tensor that ``expand`` turns into a [B] view without allocating.
        self._t_scalar = torch.tensor([self._t], dtype=torch.float32)

    # -- evaluation ---------------------------------------------------------------
    def __call__(self, states: np.ndarray) -> np.ndarray:
        """Score at the recorded t: float32 C-contiguous (B, d) -> new float32 (B, d_a)."""
        return self.evaluate(states)

    def evaluate(self, states: np.ndarray, t: float | None = None) -> np.ndarray:
        """Like ``__call__``, but optionally at another noise level ``t`` in (0, 1]."""
        self._check_states(states)
        if t is None:
            t_vec = self._t_scalar.expand(states.shape[0])
        else:
            if not 0.0 < t <= 1.0:
                raise InvalidInputError(f"t must be in (0, 1], got {t}")
            t_vec = torch.full((states.shape[0],), float(t), dtype=torch.float32)
        with torch.inference_mode():
            out = self._module(torch.from_numpy(states), t_vec)
        return out.numpy()

    def evaluate_images(
        self, images: np.ndarray, agents: np.ndarray, t: float | None = None
    ) -> np.ndarray:
        """An image field's score at ``agents`` (B, 2) (normalised, float32) in the scenes of
        ``images`` (B, 64, 64, 3) (uint8, or float32 in [0, 1]), at the recorded t or
        ``t`` (App. D.4; :mod:`dualgf.families.navigation.images`). A field over states
        raises ``UnsupportedError``."""
        score_images = getattr(self._module, "score_images", None)
        if score_images is None:
            raise UnsupportedError(
                f"this {self.kind} field reads states, not images (network "
                f"{self._metadata.get('network', {}).get('name', '?')!r}); image fields are "
                "the 'navigation-image' networks"
            )
        if t is not None and not 0.0 < t <= 1.0:
            raise InvalidInputError(f"t must be in (0, 1], got {t}")
        return score_images(images, agents, self._t if t is None else float(t))

    def _check_states(self, states: np.ndarray) -> None:
        """Cheap checks of a batch of states (no finiteness check: see the class doc)."""
        if type(states) is not np.ndarray:
            raise DTypeError(f"states must be a numpy.ndarray, got {type(states).__name__}")
        if states.dtype != np.float32:
            raise DTypeError(f"states must have dtype float32, got {states.dtype}")
        if states.ndim != 2 or (states.shape[1] != self._dim and not self._any_count):
            raise ShapeError(f"states must have shape (B, {self._dim}), got {states.shape}")
        if not states.flags.c_contiguous:
            raise InvalidInputError("states must be C-contiguous (use np.ascontiguousarray)")

    def warm_up(self, batch_size: int = 1, calls: int = 3) -> None:
        """Run a few calls on a zero batch of ``batch_size`` states (the first calls of an
        eager module allocate its buffers); do this before timing-sensitive loops."""
        states = np.zeros((batch_size, self._dim), dtype=np.float32)
        for _ in range(calls):
            self(states)

    # -- metadata -------------------------------------------------------------------
    @property
    def module(self) -> torch.nn.Module:
        """The underlying PyTorch module (rebuilt from the registry by ``load_field``)."""
        return self._module

    @property
    def task(self) -> str:
        """Task the field was trained for, e.g. ``'navigation'``."""
        return str(self._metadata["task"])

    @property
    def kind(self) -> str:
        """``'target'`` or ``'support'``."""
        return str(self._metadata["kind"])

    @property
    def t(self) -> float:
        """Noise level at which ``__call__`` evaluates the network."""
        return self._t

    def at_noise_level(self, t: float) -> ScoreField:
        """The same network evaluated at noise level ``t`` in (0, 1] (the metadata records
        it, so the native evaluator follows)."""
        return ScoreField(self._module, {**self._metadata, "t": check_noise_level("t", t)})

    @property
    def sigma(self) -> float:
        """σ of the VE-SDE the network was trained with."""
        return float(self._metadata["sigma"])

    @property
    def agent_dim(self) -> int:
        """Width d_a of the output (the agent part of the state)."""
        return self._agent_dim

    @property
    def dim(self) -> int:
        """Width d of the input state."""
        return self._dim

    @property
    def any_count(self) -> bool:
        """Whether the field reads states with any number of objects (then ``dim`` and
        ``agent_dim`` are those of the layout it was trained on)."""
        return self._any_count

    @property
    def layout(self) -> str:
        """State-layout signature, e.g. ``'agent:2,goal:2,obstacle0:5,...'``."""
        return str(self._metadata["layout"])

    @property
    def metadata(self) -> dict[str, Any]:
        """A copy of the full metadata dict (as stored in the field file)."""
        return copy.deepcopy(self._metadata)

    def __repr__(self) -> str:
        return (
            f"ScoreField(task={self.task!r}, kind={self.kind!r}, t={self._t}, "
            f"dim={self._dim}, agent_dim={self._agent_dim}, layout={self.layout!r})"
        )
