"""Field files, format 2: a network's weights in safetensors, its description in JSON.

A field file is a `safetensors <https://github.com/huggingface/safetensors>`_ file: an
8-byte little-endian header length, a JSON header naming each tensor's dtype, shape and byte
range, then the raw bytes. Its ``__metadata__`` holds one entry, ``"dualgf"``, a JSON object::

    {"format": "dualgf-field", "format_version": 2, "task": "navigation",
     "kind": "target", "t": 0.01, "sigma": 25.0,
     "layout": "*agent:2,goal:2,obstacle0:5,...", "agent_dim": 2, "dim": 24,
     "any_count": false,
     "network": {"name": "navigation-posterior-mlp", "options": {"hidden_dim": 64, ...}},
     "torch_version": "...", "extra": {...training info...}}

and the tensors are the network's ``state_dict``, float32. Reading a file parses JSON and
copies bytes: nothing is unpickled and no code from the file runs. The network is rebuilt
from the registry (:mod:`dualgf.fields.registry`) by ``network.name`` with
``network.options``, and the Rust core reads the same file for the networks it evaluates
natively (``crates/dualgf-core/src/networks/file.rs``).

This module needs numpy only; :mod:`dualgf.fields.export` builds the torch module.
"""

from __future__ import annotations

import json
import math
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np

from dualgf._files import atomic_output
from dualgf.errors import FieldFileError
from dualgf.layout import StateLayout

from .constants import FIELD_FORMAT, FIELD_FORMAT_VERSION, FIELD_METADATA_KEY, KINDS

__all__ = [
    "MAX_HEADER_BYTES",
    "check_field_metadata",
    "is_legacy_field_file",
    "read_field_file",
    "write_field_file",
]

#: Largest JSON header read (bytes): a field's header is a few kB (the tensor table and the
#: training information); a larger length is a corrupt or foreign file, refused before
#: anything is allocated for it. Ours.
MAX_HEADER_BYTES: int = 16 * 1024 * 1024
#: The safetensors dtype of every field tensor.
_DTYPE = "F32"
#: The first bytes of a zip archive (a format-1 TorchScript field file is one).
_ZIP_MAGIC = b"PK\x03\x04"
#: The first byte of a pickle of protocol 2 or later.
_PICKLE_MAGIC = b"\x80"


def _name(path: Path) -> str:
    return repr(str(path))


def is_legacy_field_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a zip archive with a ``dualgf.json`` entry: a format-1
    (TorchScript) field file, which ``dualgf convert-field`` turns into format 2."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            return any(n.endswith("/extra/dualgf.json") for n in archive.namelist())
    except (OSError, zipfile.BadZipFile, ValueError):
        return False


def _refuse_foreign(path: Path, head: bytes) -> None:
    if head.startswith(_ZIP_MAGIC):
        if is_legacy_field_file(path):
            raise FieldFileError(
                f"{_name(path)} is a field file of format 1 (TorchScript), which this dualgf no "
                f"longer loads: convert it with `dualgf convert-field {path} "
                f"{path.with_suffix('.safetensors')}` (that reads its weights without running "
                "code from it)"
            )
        raise FieldFileError(f"{_name(path)} is not a dualgf field file (a zip archive)")
    if head.startswith(_PICKLE_MAGIC) or head.startswith(b"("):
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (a pickle; it is not loaded)"
        )


def read_field_file(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``(metadata, tensors)`` of a field file, the metadata checked
    (:func:`check_field_metadata`) and the tensors float32 arrays by ``state_dict`` name.

    Raises ``FileNotFoundError`` if ``path`` does not exist and ``FieldFileError`` naming the
    file and the problem for anything else (a foreign, truncated or malformed file)."""
    path = Path(path)
    if not path.exists():
        # As for example files: a missing file is the built-in error, not a dualgf one.
        raise FileNotFoundError(f"field file {str(path)!r} does not exist")
    if not path.is_file():
        raise FieldFileError(f"{_name(path)} is not a dualgf field file (not a regular file)")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FieldFileError(f"{_name(path)} cannot be read: {exc}") from exc
    (header_len,) = struct.unpack("<Q", data[:8]) if len(data) >= 8 else (0,)
    if len(data) < 9 or data[8:9] != b"{" or header_len > min(MAX_HEADER_BYTES, len(data) - 8):
        # Not safetensors: name what it is where we can (a header length may start with any
        # byte, so the magic numbers are only read once the safetensors layout failed).
        _refuse_foreign(path, data[:8])
        if len(data) < 9:
            raise FieldFileError(
                f"{_name(path)} is not a dualgf field file (truncated: {len(data)} bytes)"
            )
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (header of {header_len} bytes in a file "
            f"of {len(data)})"
        )
    try:
        header = json.loads(data[8 : 8 + header_len].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (its header is not JSON: {exc})"
        ) from exc
    if not isinstance(header, dict):
        raise FieldFileError(f"{_name(path)} is not a dualgf field file (header not an object)")
    extra = header.pop("__metadata__", None)
    if not isinstance(extra, dict) or not isinstance(extra.get(FIELD_METADATA_KEY), str):
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (a safetensors file without "
            f"{FIELD_METADATA_KEY!r} metadata)"
        )
    try:
        meta = json.loads(extra[FIELD_METADATA_KEY])
    except json.JSONDecodeError as exc:
        raise FieldFileError(
            f"{_name(path)}: its {FIELD_METADATA_KEY!r} metadata is not JSON: {exc}"
        ) from exc
    check_field_metadata(meta, path)
    body = memoryview(data)[8 + header_len :]
    tensors = {name: _tensor(path, name, entry, body) for name, entry in header.items()}
    return meta, tensors


def _tensor(path: Path, name: str, entry: object, body: memoryview) -> np.ndarray:
    bad = f"{_name(path)}: tensor {name!r}"
    if not isinstance(entry, dict):
        raise FieldFileError(f"{bad} has no description")
    if entry.get("dtype") != _DTYPE:
        raise FieldFileError(f"{bad} has dtype {entry.get('dtype')!r}, expected {_DTYPE!r}")
    shape, offsets = entry.get("shape"), entry.get("data_offsets")
    if not (isinstance(shape, list) and all(_is_count(n) for n in shape)):
        raise FieldFileError(f"{bad} has shape {shape!r}, expected a list of counts")
    if not (isinstance(offsets, list) and len(offsets) == 2 and all(map(_is_count, offsets))):
        raise FieldFileError(f"{bad} has data offsets {offsets!r}")
    start, end = offsets
    count = math.prod(shape)
    if not start <= end <= len(body) or end - start != 4 * count:
        raise FieldFileError(
            f"{bad} needs bytes {start}..{end} ({count} float32) of a body of {len(body)}"
        )
    array = np.frombuffer(body[start:end], dtype="<f4").reshape(shape).astype(np.float32)
    if not np.isfinite(array).all():
        raise FieldFileError(f"{bad} has non-finite values")
    return array


def _is_count(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _fail(path: Path | None, message: str) -> FieldFileError:
    where = f"{_name(path)}: " if path is not None else ""
    return FieldFileError(f"{where}field metadata {message}")


def check_field_metadata(meta: object, path: Path | None = None) -> None:
    """Check a field's metadata against the schema of format 2: types and ranges of every
    key (``t`` in (0, 1], ``sigma`` > 1, ``1 <= agent_dim <= dim``, a layout of that width,
    a network name and options object). Raises ``FieldFileError`` naming the file and key."""
    if not isinstance(meta, dict):
        raise _fail(path, f"must be a JSON object, got {type(meta).__name__}")
    if meta.get("format") != FIELD_FORMAT:
        raise _fail(path, f"has format {meta.get('format')!r}, expected {FIELD_FORMAT!r}")
    version = meta.get("format_version")
    if version != FIELD_FORMAT_VERSION:
        raise _fail(
            path,
            f"has format_version {version!r}; this dualgf reads version {FIELD_FORMAT_VERSION}",
        )
    for key, kind in (("task", str), ("kind", str), ("layout", str)):
        if not isinstance(meta.get(key), kind):
            raise _fail(path, f"key {key!r} must be a string, got {meta.get(key)!r}")
    if meta["kind"] not in KINDS:
        raise _fail(path, f"key 'kind' must be one of {KINDS}, got {meta['kind']!r}")
    for key in ("agent_dim", "dim"):
        value = meta.get(key)
        if not (_is_count(value) and value >= 1):
            raise _fail(path, f"key {key!r} must be an integer >= 1, got {value!r}")
    if meta["agent_dim"] > meta["dim"]:
        raise _fail(path, f"has agent_dim {meta['agent_dim']} > dim {meta['dim']}")
    t, sigma = meta.get("t"), meta.get("sigma")
    if not (_is_real(t) and 0.0 < t <= 1.0):
        raise _fail(path, f"key 't' must be a number in (0, 1], got {t!r}")
    if not (_is_real(sigma) and 1.0 < sigma < math.inf):
        raise _fail(path, f"key 'sigma' must be a finite number > 1, got {sigma!r}")
    if not isinstance(meta.get("any_count", False), bool):
        raise _fail(path, f"key 'any_count' must be a bool, got {meta.get('any_count')!r}")
    try:
        layout = StateLayout.parse(meta["layout"])
    except ValueError as exc:
        raise _fail(path, f"key 'layout' is not a state layout: {exc}") from exc
    if (layout.dim, layout.agent_dim) != (meta["dim"], meta["agent_dim"]):
        raise _fail(
            path,
            f"layout has d = {layout.dim}, d_a = {layout.agent_dim}; the file says "
            f"{meta['dim']}, {meta['agent_dim']}",
        )
    network = meta.get("network")
    if not (
        isinstance(network, dict)
        and isinstance(network.get("name"), str)
        and isinstance(network.get("options"), dict)
    ):
        raise _fail(
            path, f"key 'network' must be {{'name': str, 'options': {{...}}}}, got {network!r}"
        )
    if not isinstance(meta.get("extra", {}), dict):
        raise _fail(path, f"key 'extra' must be an object, got {meta.get('extra')!r}")


def _is_real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def write_field_file(
    path: str | os.PathLike[str], meta: dict[str, Any], tensors: dict[str, np.ndarray]
) -> Path:
    """Write ``tensors`` (float32 arrays by name) and ``meta`` (checked first) to ``path``
    atomically: a temporary file beside it, then a rename. Returns the path."""
    from safetensors.numpy import save

    path = Path(path)
    check_field_metadata(meta, path)
    arrays = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in tensors.items()}
    blob = save(
        arrays, metadata={FIELD_METADATA_KEY: json.dumps(meta, allow_nan=False, sort_keys=True)}
    )
    with atomic_output(path) as tmp:
        tmp.write_bytes(blob)
    return path
