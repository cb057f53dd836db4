"""Field files: a TorchScript score network plus ``dualgf.json`` metadata.

A field file is what ``torch.jit.save`` writes, with one extra archive entry
``dualgf.json``::

    {"format": "dualgf-field", "format_version": 1, "task": "navigation",
     "kind": "target", "t": 0.01, "sigma": 25.0,
     "layout": "*agent:2,goal:2,obstacle0:5,...", "agent_dim": 2, "dim": 24,
     "torch_version": "...", "extra": {...training info...}}
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import torch

from dualgf import _validation as v
from dualgf.errors import FieldFileError, InvalidInputError
from dualgf.layout import StateLayout

from ._torchscript import quiet_torchscript
from .constants import FIELD_EXTRA_FILE, FIELD_FORMAT, FIELD_FORMAT_VERSION, FIELD_T, SIGMA
from .field import ScoreField

__all__ = ["export_field", "load_field", "read_field_metadata"]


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
    """Script ``model`` and save it with its metadata to ``path``; return the path.

    ``any_count`` declares that the network reads states with any number of objects of
    ``layout``'s kind (the ball support field is trained on 30 balls and used on 21);
    the file then records it and :class:`ScoreField` accepts any state width.

    ``model`` maps ``(states [B, dim], t [B])`` to ``[B, agent_dim]``; it is run once on
    a zero batch to check that.  ``extra`` (JSON-serialisable) is stored under
    ``"extra"``, e.g. training information.  Raises ``InvalidInputError`` on bad
    arguments.
    """
    task = v.check_task(task)
    kind = v.check_kind(kind)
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
        "torch_version": torch.__version__,
        "extra": extra if extra is not None else {},
    }
    try:
        meta_json = json.dumps(meta, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"extra metadata is not JSON-serialisable: {exc}") from exc

    was_training = model.training
    model.eval()
    try:
        with quiet_torchscript():
            scripted = (
                model if isinstance(model, torch.jit.ScriptModule) else torch.jit.script(model)
            )
        # no_grad, not inference_mode: TorchScript shares execution plans between
        # modules of one scripted type, and a plan profiled with autograd on fails on
        # inference tensors ("Inference tensors cannot be saved for backward").
        with torch.no_grad():
            probe = scripted(torch.zeros(1, dim), torch.full((1,), t))
        if tuple(probe.shape) != (1, agent_dim):
            raise InvalidInputError(
                f"model maps (1, {dim}) states to shape {tuple(probe.shape)}, "
                f"expected (1, {agent_dim})"
            )
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        os.close(fd)
        try:
            with quiet_torchscript():
                torch.jit.save(scripted, tmp, _extra_files={FIELD_EXTRA_FILE: meta_json})
            # mkstemp creates the file private (0600); a field file is ordinary data.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    finally:
        model.train(was_training)
    return path


def _load(path: Path) -> tuple[torch.jit.ScriptModule, dict[str, Any]]:
    if not path.exists():
        # As for example files: a missing file is the built-in error, not a dualgf one.
        raise FileNotFoundError(f"field file {str(path)!r} does not exist")
    if not path.is_file():
        raise FieldFileError(f"{str(path)!r} is not a dualgf field file (not a regular file)")
    extra = {FIELD_EXTRA_FILE: ""}
    try:
        with quiet_torchscript():
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FieldFileError(
            f"{str(path)!r} is not a dualgf field file (not a TorchScript archive: {first})"
        ) from exc
    raw = extra[FIELD_EXTRA_FILE]
    if not raw:
        raise FieldFileError(
            f"{str(path)!r} is not a dualgf field file (TorchScript archive without "
            f"{FIELD_EXTRA_FILE!r})"
        )
    try:
        meta = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FieldFileError(
            f"{str(path)!r}: {FIELD_EXTRA_FILE!r} is not valid JSON: {exc}"
        ) from exc
    if not isinstance(meta, dict) or meta.get("format") != FIELD_FORMAT:
        raise FieldFileError(
            f"{str(path)!r} is not a dualgf field file (format "
            f"{meta.get('format') if isinstance(meta, dict) else None!r}, "
            f"expected {FIELD_FORMAT!r})"
        )
    version = meta.get("format_version")
    if not isinstance(version, int) or not 1 <= version <= FIELD_FORMAT_VERSION:
        raise FieldFileError(
            f"{str(path)!r} has field format version {version!r}; this dualgf reads "
            f"versions 1..{FIELD_FORMAT_VERSION}"
        )
    missing = [
        k for k in ("task", "kind", "t", "sigma", "layout", "agent_dim", "dim") if k not in meta
    ]
    if missing:
        raise FieldFileError(f"{str(path)!r}: metadata lacks {missing}")
    return module, meta


def read_field_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The metadata of a field file (loads the archive; errors as for ``load_field``)."""
    return _load(Path(path))[1]


def load_field(
    path: str | os.PathLike[str],
    *,
    task: str | None = None,
    kind: str | None = None,
    layout: str | None = None,
) -> ScoreField:
    """Load a field file as a ``ScoreField``, checking what it was made for.

    Raises ``FileNotFoundError`` if ``path`` does not exist, and ``FieldFileError`` if it
    is not a dualgf field file (or of a newer format version), or if
    ``task``, ``kind`` or ``layout`` is given and differs from the recorded one (the
    message names both values).
    """
    path = Path(path)
    module, meta = _load(path)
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
    module.eval()
    # Frozen weights: TorchScript then never builds autograd graphs for this module, so
    # calls under ``torch.inference_mode()`` (as in ``ScoreField``) are always valid.
    for param in module.parameters():
        param.requires_grad_(False)
    return ScoreField(module, meta)
