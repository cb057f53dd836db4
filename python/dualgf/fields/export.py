"""Writing and loading field files: a registered score network's weights and metadata.

The format is :mod:`dualgf.fields.field_file`'s (format 2: safetensors). Loading rebuilds
the network from the registry by the recorded name and options, loads the weights into it
(every tensor, each of the right shape) and runs it eagerly: no code from the file runs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dualgf import _validation as v
from dualgf.errors import FieldFileError, InvalidInputError
from dualgf.layout import StateLayout

from .constants import FIELD_FORMAT, FIELD_FORMAT_VERSION, FIELD_T, SIGMA, check_kind
from .field import ScoreField
from .field_file import read_field_file, write_field_file
from .registry import NETWORKS, build_network

__all__ = ["export_field", "load_field", "network_of", "read_field_metadata"]


def network_of(model: torch.nn.Module) -> dict[str, Any]:
    """``{"name", "options"}`` of a registered network: what a field file records so that
    the registry can build the same architecture again. Raises ``InvalidInputError`` for a
    module that is no registered network (register a builder with ``register_network`` and
    give the module an ``options()`` method returning its constructor's keyword arguments)."""
    name = getattr(model, "network_name", None) or getattr(type(model), "NETWORK_NAME", None)
    options = getattr(model, "options", None)
    if not isinstance(name, str) or name not in NETWORKS or not callable(options):
        raise InvalidInputError(
            f"export_field needs a registered network (a builder in dualgf.fields.NETWORKS and "
            f"an options() method), got {type(model).__name__}"
        )
    return {"name": name, "options": options()}


def export_field(
    model: torch.nn.Module,
    path: str | os.PathLike[str],
    *,
    task: str,
    kind: str,
    layout: str,
    agent_dim: int,
    dim: int,
    t: float = FIELD_T,
    sigma: float = SIGMA,
    extra: dict[str, Any] | None = None,
    any_count: bool = False,
) -> Path:
    """Save ``model``'s weights with its metadata to ``path`` (format 2); return the path.

    ``model`` is a registered network (:func:`network_of`) mapping ``(states [B, dim],
    t [B])`` to ``[B, agent_dim]``; it is run once on a zero batch to check that, and the
    file is read back and checked to rebuild the same outputs. ``any_count`` declares that
    the network reads states with any number of objects of ``layout``'s kind (the ball
    support field is trained on 30 balls and used on 21); :class:`ScoreField` then accepts
    any state width. ``extra`` (JSON-serialisable) is stored under ``"extra"``, e.g.
    training information. Raises ``InvalidInputError`` on bad arguments.
    """
    task = v.check_task(task)
    kind = check_kind(kind)
    agent_dim = v.check_int("agent_dim", agent_dim, minimum=1)
    dim = v.check_int("dim", dim, minimum=agent_dim)
    v.check_layout(layout, agent_dim=agent_dim, dim=dim)
    t = v.check_float("t", t, low=0.0, high=1.0, low_open=True, high_open=False)
    sigma = v.check_float("sigma", sigma, low=1.0, high=float("inf"), low_open=True, high_open=True)
    model_sigma = getattr(model, "sigma", None)
    if isinstance(model_sigma, float) and model_sigma != sigma:
        raise InvalidInputError(f"sigma {sigma} disagrees with the model's sigma {model_sigma}")
    meta: dict[str, Any] = {
        "format": FIELD_FORMAT,
        "format_version": FIELD_FORMAT_VERSION,
        "task": task,
        "kind": kind,
        "t": t,
        "sigma": sigma,
        "layout": layout,
        "agent_dim": agent_dim,
        "dim": dim,
        "any_count": bool(any_count),
        "network": network_of(model),
        "torch_version": torch.__version__,
        "extra": extra if extra is not None else {},
    }
    was_training = model.training
    model.eval()
    try:
        with torch.inference_mode():
            probe_states = torch.zeros(1, dim)
            probe = model(probe_states, torch.full((1,), t))
        if tuple(probe.shape) != (1, agent_dim):
            raise InvalidInputError(
                f"model maps (1, {dim}) states to shape {tuple(probe.shape)}, "
                f"expected (1, {agent_dim})"
            )
        tensors = {name: value.detach().cpu().numpy() for name, value in model.state_dict().items()}
        try:
            path = write_field_file(path, meta, tensors)
        except FieldFileError as exc:  # the metadata: one of the arguments above
            raise InvalidInputError(str(exc)) from exc
        except ValueError as exc:
            raise InvalidInputError(f"extra metadata is not JSON-serialisable: {exc}") from exc
        except TypeError as exc:
            raise InvalidInputError(f"extra metadata is not JSON-serialisable: {exc}") from exc
    finally:
        model.train(was_training)
    rebuilt = load_field(path)
    with torch.inference_mode():
        again = rebuilt.module(probe_states, torch.full((1,), t))
    if not torch.equal(again, probe):
        Path(path).unlink(missing_ok=True)
        raise InvalidInputError(
            f"{type(model).__name__} rebuilt from its name {meta['network']['name']!r} and "
            "options gives other outputs: its options() do not describe it"
        )
    return Path(path)


def read_field_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The metadata of a field file (checked; errors as for ``load_field``)."""
    return read_field_file(path)[0]


def _rebuild(path: Path, meta: dict[str, Any], tensors: dict[str, np.ndarray]) -> torch.nn.Module:
    """The registered network ``meta["network"]`` with the file's weights, eval mode, frozen."""
    name, options = meta["network"]["name"], meta["network"]["options"]
    if name not in NETWORKS:
        raise FieldFileError(
            f"{str(path)!r} holds a network {name!r} this dualgf does not know "
            f"(known: {', '.join(sorted(NETWORKS))})"
        )

    def build() -> torch.nn.Module:
        try:
            with torch.random.fork_rng(devices=[]):  # construction draws; the caller's stays
                return build_network(name, meta["layout"], meta["kind"], **options)
        except (InvalidInputError, TypeError, ValueError, OverflowError, RuntimeError) as exc:
            # RuntimeError: torch's own refusal of a size (an overflowing shape, say).
            raise FieldFileError(
                f"{str(path)!r}: network {name!r} cannot be built from its options "
                f"{options!r}: {exc}"
            ) from exc

    # On the meta device first: the shapes, with no memory (options such as a huge width
    # would otherwise allocate before the weights are compared).
    with torch.device("meta"):
        expected = build().state_dict()
    missing = sorted(set(expected) - set(tensors))
    unexpected = sorted(set(tensors) - set(expected))
    if missing or unexpected:
        raise FieldFileError(
            f"{str(path)!r}: the weights do not fit network {name!r}: missing {missing}, "
            f"unexpected {unexpected}"
        )
    for key, array in tensors.items():
        if tuple(expected[key].shape) != array.shape:
            raise FieldFileError(
                f"{str(path)!r}: tensor {key!r} has shape {array.shape}, network {name!r} "
                f"needs {tuple(expected[key].shape)}"
            )
    module = build()
    module.load_state_dict({k: torch.from_numpy(a) for k, a in tensors.items()}, strict=True)
    module.eval()
    for param in module.parameters():
        param.requires_grad_(False)
    return module


def load_field(
    path: str | os.PathLike[str],
    *,
    task: str | None = None,
    kind: str | None = None,
    layout: str | None = None,
) -> ScoreField:
    """Load a field file as a ``ScoreField``, checking what it was made for.

    Raises ``FileNotFoundError`` if ``path`` does not exist, and ``FieldFileError`` if it is
    not a dualgf field file of format 2 (a format-1 TorchScript file gets the command that
    converts it), if its weights do not fit its network, or if ``task``, ``kind`` or
    ``layout`` is given and differs from the recorded one (the message names both values).
    """
    path = Path(path)
    meta, tensors = read_field_file(path)
    for name, expected in (("task", task), ("kind", kind), ("layout", layout)):
        if expected is None:
            continue
        same = (
            StateLayout.parse(meta[name]) == StateLayout.parse(expected)
            if name == "layout"
            else meta[name] == expected
        )
        if not same:
            raise FieldFileError(
                f"field file {str(path)!r} was made for {name} {meta[name]!r}, "
                f"but {name} {expected!r} was requested"
            )
    return ScoreField(_rebuild(path, meta, tensors), meta)
