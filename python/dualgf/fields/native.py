"""The shipped score networks evaluated in Rust: an optional fast path.

``native_fields(target, support)`` hands the parameters of two
:class:`~dualgf.fields.NavigationScoreNet` fields to the Rust core, which then evaluates
them inside the planner loop with no Python callback per step (``dualgf._core``'s
``NativeFields``). It returns ``None`` for any network it does not know, and the planner
keeps the TorchScript callback; a network is known when its module is a
``NavigationScoreNet`` *and* the native evaluation agrees with TorchScript on a seeded
probe batch, so an edited network of the same name falls back too.

Agreement: the native code computes the same layers in float32 with a different order of
summation (and the constant noise-level features folded into the biases), so it differs
from TorchScript by rounding. Measured on 10,000 probe states of the shipped Navigation
fields (scores up to 85), against a float64 evaluation of the same network: native max
4.9e-5, rms 5.4e-6; TorchScript max 4.4e-5, rms 6.0e-6; and TorchScript differs from itself
by 3.5e-5 between batch sizes 1 and 10,000. An absolute bound of 1e-5 is below float32's
floor at these magnitudes, so the test and the probe bound ``|Δ| ≤ tol · max(1, |g|)``
and the test also checks that the native error against float64 is no larger than
TorchScript's own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from dualgf import _core

from .field import ScoreField

__all__ = ["NATIVE_TOLERANCE", "native_fields", "network_description"]

#: Bound on ``|native − TorchScript| / max(1, |g|)`` for a network to count as known.
#: Ours: the two float32 evaluations differ by up to 3.3e-5 on that scale (module docstring);
#: 1e-4 leaves room and still rejects any real change of the network (percent, not 1e-4).
NATIVE_TOLERANCE: float = 1e-4
#: Rows of the probe batch checked when the pair is built.
_PROBE_ROWS: int = 256
#: The TorchScript class the native code implements.
_KNOWN_NETWORK: str = "NavigationScoreNet"
#: The module constants that describe its architecture.
_SPEC_KEYS: tuple[str, ...] = (
    "agent_dim",
    "goal_dim",
    "num_obstacles",
    "obstacle_dim",
    "goal_relative",
    "obstacle_frame",
    "sigma",
    "std_eps",
)


def network_description(field: ScoreField) -> dict[str, Any] | None:
    """The ``{"spec", "parameters"}`` dict the core builds a native network from, or
    ``None`` when the field's module is not a network the core knows."""
    module = field.module
    if getattr(module, "original_name", type(module).__name__) != _KNOWN_NETWORK:
        return None
    try:
        spec = {key: getattr(module, key) for key in _SPEC_KEYS}
    except AttributeError:
        return None
    # Field files written before the box features have no such constant.
    spec["box_half_side"] = (
        (float(module.half_side_base), float(module.half_side_slope))
        if getattr(module, "box_offsets", False)
        else None
    )
    spec["boundary_gate"] = None
    if getattr(module, "boundary_gate", False):
        try:
            gate = (module.agent_radius, module.free_half_extent, module.gate_width)
        except AttributeError:
            return None  # a gated network of another make: TorchScript evaluates it
        spec["boundary_gate"] = tuple(float(v) for v in gate)
    # Field files written before the goal skip have no such constant.
    spec["goal_skip"] = bool(getattr(module, "goal_skip", False))
    # ... and before the posterior gate.
    spec["target_variance"] = (
        float(module.target_variance) if getattr(module, "posterior_gate", False) else None
    )
    spec["posterior_inputs"] = bool(getattr(module, "posterior_inputs", False))
    spec["t"] = float(field.t)
    parameters = {
        name: np.ascontiguousarray(value.detach().cpu().numpy(), dtype=np.float32)
        for name, value in module.state_dict().items()
    }
    return {"spec": spec, "parameters": parameters}


def native_fields(
    target: ScoreField, support: ScoreField, *, probe_seed: int = 0
) -> _core.NativeFields | None:
    """Both fields as one native evaluator, or ``None`` (keep TorchScript) when either
    network is unknown or the native result disagrees with TorchScript on the probe."""
    if target.dim != support.dim or target.agent_dim != support.agent_dim:
        return None
    described = [network_description(f) for f in (target, support)]
    if described[0] is None or described[1] is None:
        return None
    native = _core.NativeFields(described[0], described[1])
    if max_relative_difference(native, target, support, probe_seed=probe_seed) > NATIVE_TOLERANCE:
        return None
    return native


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
    """``max |native − TorchScript| / max(1, |g_TorchScript|)`` over ``states`` (default: a
    seeded probe batch), both fields."""
    if states is None:
        states = probe_states(target.dim, _PROBE_ROWS, probe_seed)
    with torch.inference_mode():
        reference = np.concatenate([target(states), support(states)], axis=1)
    difference = np.abs(native(states) - reference) / np.maximum(1.0, np.abs(reference))
    return float(difference.max())
