"""Fields evaluated in Rust: the planner's path for every network the core implements.

``native_fields(target, support)`` hands two :class:`~dualgf.fields.ScoreField` fields --
their metadata (the network's registry name and options) and their weights -- to the Rust
core (``dualgf._core.NativeFields``), which evaluates both inside the planner loop with no
Python callback per step. The core implements the networks that ship: ``NavigationScoreNet``
(every ``navigation-*-mlp`` name), ``ImageScoreNet`` (``navigation-image``,
``navigation-image-d4``: the core draws each scene's picture, encodes it once and keeps the
encoding by the scene's condition), ``BallScoreNet`` (``ball-gnn``) and ``BallPairNet``
(``ball-pair``). ``native_fields`` returns ``None`` for any other network, and the planner
calls the PyTorch modules back instead; it also returns ``None`` when the native evaluation
disagrees with PyTorch on a seeded probe batch, so a module edited after loading falls back
too.

Agreement: the native code computes the same layers in float32 with another order of
summation (and the constant noise-level features folded into the biases), so it differs
from PyTorch by rounding. Measured on 10,000 probe states of the Navigation fields (scores
up to 85) against a float64 evaluation of the same network: native max 4.9e-5, rms 5.4e-6;
PyTorch max 4.4e-5, rms 6.0e-6. An absolute bound of 1e-5 is below float32's floor at these
magnitudes, so the test and the probe bound ``|Δ| ≤ tol · max(1, |g|)``.
"""

from __future__ import annotations

import json

import numpy as np
import torch

from dualgf import _core
from dualgf.errors import UnsupportedError

from .field import ScoreField

__all__ = ["NATIVE_TOLERANCE", "native_fields", "network_parameters", "probe_states"]

#: Bound on ``|native − PyTorch| / max(1, |g|)`` for a network to count as known.
#: Ours: the two float32 evaluations differ by up to 3.3e-5 on that scale (module docstring);
#: 1e-4 leaves room and still rejects any real change of the network (percent, not 1e-4).
NATIVE_TOLERANCE: float = 1e-4
#: Rows of the probe batch checked when the pair is built.
_PROBE_ROWS: int = 256


def network_parameters(field: ScoreField) -> dict[str, np.ndarray]:
    """The field's weights by ``state_dict`` name, float32 C-contiguous arrays."""
    return {
        name: np.ascontiguousarray(value.detach().cpu().numpy(), dtype=np.float32)
        for name, value in field.module.state_dict().items()
    }


def _is_registered(field: ScoreField) -> bool:
    """Whether the field's module is the registered network its metadata names (not a
    module swapped in or wrapped after loading)."""
    network = field.metadata.get("network")
    module = field.module
    name = getattr(module, "network_name", None) or getattr(type(module), "NETWORK_NAME", None)
    return isinstance(network, dict) and network.get("name") == name


def _native(target: ScoreField, support: ScoreField) -> _core.NativeFields | None:
    if not (_is_registered(target) and _is_registered(support)):
        return None  # a ScoreField built by hand around some module
    try:
        return _core.NativeFields(
            json.dumps(target.metadata),
            network_parameters(target),
            json.dumps(support.metadata),
            network_parameters(support),
        )
    except UnsupportedError:
        return None


def native_fields(
    target: ScoreField, support: ScoreField, *, probe_seed: int = 0
) -> _core.NativeFields | None:
    """Both fields as one native evaluator, or ``None`` (keep the Python callbacks) when
    either network is unknown to the core or the native result disagrees with PyTorch on the
    probe. A malformed description raises ``FieldFileError``."""
    native = _native(target, support)
    if native is None:
        return None
    states = probe_states(_probe_dim(target, support), _PROBE_ROWS, probe_seed)
    if max_relative_difference(native, target, support, states=states) > NATIVE_TOLERANCE:
        return None
    return native


def _probe_dim(target: ScoreField, support: ScoreField) -> int:
    """The width of the probe states: the fixed one of the pair (a field that reads any
    count reads the other's)."""
    return target.dim if not target.any_count or support.any_count else support.dim


def probe_states(dim: int, rows: int, seed: int) -> np.ndarray:
    """Seeded states uniform in the normalised box ``[-1, 1]^d``."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (rows, dim)).astype(np.float32)


def max_relative_difference(
    native: _core.NativeFields,
    target: ScoreField,
    support: ScoreField,
    *,
    states: np.ndarray | None = None,
    probe_seed: int = 0,
) -> float:
    """``max |native − PyTorch| / max(1, |g_PyTorch|)`` over ``states`` (default: a seeded
    probe batch), both fields."""
    if states is None:
        states = probe_states(_probe_dim(target, support), _PROBE_ROWS, probe_seed)
    states = _ball_classes(target, support, states)
    with torch.inference_mode():
        reference = np.concatenate([target(states), support(states)], axis=1)
    difference = np.abs(native(states) - reference) / np.maximum(1.0, np.abs(reference))
    return float(difference.max())


def _ball_classes(target: ScoreField, support: ScoreField, states: np.ndarray) -> np.ndarray:
    """The probe states with valid ball classes in the class entries where the layout has
    them (``class<i>`` segments, every third entry): a uniform draw in [-1, 1] would put
    classes out of the networks' range."""
    if not target.layout.startswith("*ball0:2,class0:1"):
        return states
    counts = [
        f.metadata["network"]["options"].get("num_classes", 1)
        for f in (target, support)
        if "network" in f.metadata
    ]
    num_classes = int(min(counts, default=1))
    states = states.copy()
    uniform = (states[:, 2::3] + 1.0) / 2.0
    states[:, 2::3] = np.floor(uniform * num_classes).clip(0, num_classes - 1)
    return states
