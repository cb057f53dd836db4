"""Field files of format 1 (TorchScript archives): read without TorchScript, convert to format 2.

A format-1 field file is what TorchScript's ``save`` wrote: a zip archive ``<root>/...`` holding
the module's pickled object tree (``data.pkl``), the raw bytes of each tensor storage
(``data/<key>``), the module's TorchScript source (``code/__torch__/...``) and our metadata
(``extra/dualgf.json``). torch 2.16 has no TorchScript ``load`` any more, and loading such an
archive runs code from it anyway, so this module reads one with :mod:`zipfile` and a
restricted unpickler instead:

* the only globals the pickle may name are the tensor rebuild functions (replaced by ours,
  which cut numpy arrays out of the storage bytes), the storage types,
  ``collections.OrderedDict`` and ``__torch__.*`` classes (turned into plain attribute
  holders); anything else is refused before it is called;
* which attributes are parameters and buffers, and the root module's ``Final`` constants,
  are parsed from the archived source text with regular expressions and
  :func:`ast.literal_eval` (literals only; the source is never executed).

:func:`read_legacy_field` needs numpy only. :func:`convert_field` (``dualgf convert-field``)
also rebuilds the network from the registry to check that the archived constants and
weights describe it, and writes a format-2 file (:mod:`dualgf.fields.field_file`).
"""

from __future__ import annotations

import ast
import collections
import hashlib
import io
import json
import math
import os
import pickle
import re
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dualgf.errors import FieldFileError

__all__ = ["MAX_LEGACY_BYTES", "LegacyField", "convert_field", "read_legacy_field"]

#: Largest format-1 file read, and largest total of its entries unpacked (bytes). The
#: shipped ones are below 1 MB; the bound keeps a corrupt or hostile archive (a zip bomb)
#: from exhausting memory. Ours.
MAX_LEGACY_BYTES: int = 256 * 1024 * 1024
#: The metadata entry under the archive's root (``FIELD_EXTRA_FILE`` in ``constants.py``;
#: repeated here so that this module's reading part needs numpy only).
_EXTRA_ENTRY = "extra/dualgf.json"
#: ``FIELD_FORMAT`` of ``constants.py``.
_FORMAT = "dualgf-field"
#: The default registry name of each network class that format-1 files hold, for files
#: whose training information does not name the network.
DEFAULT_NETWORKS: Mapping[str, str] = {
    "NavigationScoreNet": "navigation-mlp",
    "BallScoreNet": "ball-gnn",
    "BallPairNet": "ball-pair",
}
#: Deepest module nesting accepted (ours have 3 levels); bounds the walk over a hostile tree.
_MAX_DEPTH = 32
#: numpy dtype of each storage type the TorchScript pickler names (only float32 is accepted
#: in a field's state_dict; the others are recognised to say so). ``None``: no numpy dtype.
_STORAGE_DTYPES: Mapping[str, str | None] = {
    "FloatStorage": "f4",
    "DoubleStorage": "f8",
    "HalfStorage": "f2",
    "BFloat16Storage": None,
    "LongStorage": "i8",
    "IntStorage": "i4",
    "ShortStorage": "i2",
    "CharStorage": "i1",
    "ByteStorage": "u1",
    "BoolStorage": "?",
    "ComplexFloatStorage": "c8",
    "ComplexDoubleStorage": "c16",
}
_MANGLE = re.compile(r"\.___torch_mangle_[0-9]+")
_CLASS_LINE = re.compile(r"^class ([A-Za-z_][A-Za-z0-9_]*)\(([A-Za-z_][A-Za-z0-9_.]*)\):\s*$")
_LIST_LINE = re.compile(r"^  (__parameters__|__buffers__) = (\[.*\])\s*$")
_FINAL_LINE = re.compile(r"^  ([A-Za-z_][A-Za-z0-9_]*) : Final\[(.*)\] = (.+?)\s*$")
_SPECIAL_FLOATS = {
    "inf": math.inf,
    "-inf": -math.inf,
    "nan": math.nan,
    'float("inf")': math.inf,
    'float("-inf")': -math.inf,
    'float("nan")': math.nan,
}
_STORAGE_KEY = re.compile(r"^[A-Za-z0-9_]{1,64}$")


@dataclass(frozen=True)
class LegacyField:
    """What a format-1 field file holds, read without TorchScript.

    Attributes:
        metadata: the archive's ``dualgf.json`` as written (only its ``format`` and
            ``format_version`` 1 are checked).
        tensors: the module's ``state_dict`` as PyTorch names it (``"fusion.0.weight"``,
            buffers included), float32 C-contiguous arrays, in ``state_dict`` order.
        network_class: the root module's class (``"NavigationScoreNet"``).
        constants: the root class's ``Final`` constants as archived
            (``{"agent_dim": 2, "goal_skip": True, ...}``).
        attributes: the root module's other plain attributes (``kind``, ``hidden_dim``,
            ``activation``, ...), from the pickle.
        modules: every module's path (``""`` the root, ``"time_embed.0"``) to its class's
            qualified name without TorchScript's ``___torch_mangle_<n>`` parts.
        sha256: hex digest of the file's bytes.
    """

    metadata: dict[str, Any]
    tensors: dict[str, np.ndarray]
    network_class: str
    constants: dict[str, Any]
    attributes: dict[str, Any] = field(default_factory=dict)
    modules: dict[str, str] = field(default_factory=dict)
    sha256: str = ""


def _name(path: Path) -> str:
    return repr(str(path))


# --- the restricted unpickler -------------------------------------------------------------


class _ScriptObject:
    """Stands for an object of a TorchScript class (``__torch__.*``): its qualified name and
    the state the pickle gives it, nothing else (no method of the archive's class exists)."""

    __slots__ = ("state",)
    qualified_name: str = ""

    def __new__(cls, *args: object) -> _ScriptObject:
        # UnpicklingError: reported with the file's name, as every malformed pickle is.
        if args:
            raise pickle.UnpicklingError(
                f"{cls.qualified_name} is built with arguments {args!r} (TorchScript objects "
                "are built empty, then given their state)"
            )
        instance = super().__new__(cls)
        instance.state = None
        return instance

    def __init__(self, *args: object) -> None:
        if args:
            raise pickle.UnpicklingError(f"{self.qualified_name} is built with arguments {args!r}")

    def __setstate__(self, state: object) -> None:
        if self.state is not None:
            raise pickle.UnpicklingError(f"{self.qualified_name} is given a state twice")
        self.state = state


@dataclass(frozen=True)
class _StorageType:
    """Stands for ``torch.<X>Storage``: its name and numpy dtype (``None`` when none)."""

    name: str
    dtype: str | None


@dataclass(frozen=True)
class _Storage:
    """One storage's raw bytes (``data/<key>``) and element type."""

    key: str
    kind: _StorageType
    data: bytes
    numel: int


@dataclass(frozen=True)
class _ForeignTensor:
    """A tensor of a type other than float32: kept to name it when it is refused."""

    dtype: str
    shape: tuple[int, ...]


def _is_count(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _is_empty(value: object) -> bool:
    """``None`` or an empty dict (a tensor's backward hooks and metadata, as pickled)."""
    return value is None or (isinstance(value, dict) and not value)


class _Unpickler(pickle.Unpickler):
    """``data.pkl``'s unpickler: admits the globals a TorchScript module pickle needs, each
    replaced by a harmless stand-in, and refuses every other global by name."""

    def __init__(self, path: Path, pickled: bytes, archive: zipfile.ZipFile, root: str) -> None:
        super().__init__(io.BytesIO(pickled))
        self._path = path
        self._archive = archive
        self._root = root
        self._big_endian = False
        self._storages: dict[str, _Storage] = {}
        self._classes: dict[str, type[_ScriptObject]] = {}

    def set_byteorder(self, big_endian: bool) -> None:
        self._big_endian = big_endian

    def find_class(self, module: str, name: str) -> Any:
        qualified = f"{module}.{name}"
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return self._rebuild_tensor
        if module == "torch._utils" and name == "_rebuild_parameter":
            return self._rebuild_parameter
        if module == "torch" and name in _STORAGE_DTYPES:
            return _StorageType(name, _STORAGE_DTYPES[name])
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        if (module == "__torch__" or module.startswith("__torch__.")) and _is_dotted(qualified):
            cls = self._classes.get(qualified)
            if cls is None:
                cls = type(name, (_ScriptObject,), {"__slots__": (), "qualified_name": qualified})
                self._classes[qualified] = cls
            return cls
        raise FieldFileError(
            f"{_name(self._path)}: its data.pkl names the global {qualified!r}, which a field "
            "file has no use for; refused (nothing from the file was run)"
        )

    def persistent_load(self, pid: Any) -> _Storage:
        """TorchScript's storage reference ``('storage', type, key, location, numel)``."""
        if not (
            isinstance(pid, tuple)
            and len(pid) == 5
            and pid[0] == "storage"
            and isinstance(pid[1], _StorageType)
            and isinstance(pid[2], str)
            and isinstance(pid[3], str)
            and _is_count(pid[4])
        ):
            raise FieldFileError(f"{_name(self._path)}: data.pkl has a bad storage id {pid!r}")
        kind, key, numel = pid[1], pid[2], pid[4]
        if not _STORAGE_KEY.match(key):
            raise FieldFileError(f"{_name(self._path)}: data.pkl names a storage {key!r}")
        known = self._storages.get(key)
        if known is not None:
            if known.kind != kind or known.numel != numel:
                raise FieldFileError(
                    f"{_name(self._path)}: storage {key!r} is named with two types or sizes"
                )
            return known
        entry = f"{self._root}/data/{key}"
        try:
            data = self._archive.read(entry)
        except KeyError:
            raise FieldFileError(
                f"{_name(self._path)}: data.pkl refers to storage {key!r}, which the archive lacks"
            ) from None
        itemsize = np.dtype(kind.dtype).itemsize if kind.dtype is not None else None
        if itemsize is not None and len(data) != numel * itemsize:
            raise FieldFileError(
                f"{_name(self._path)}: storage {key!r} has {len(data)} bytes, {numel} elements "
                f"of {kind.name} need {numel * itemsize}"
            )
        storage = _Storage(key, kind, data, numel)
        self._storages[key] = storage
        return storage

    def _rebuild_tensor(
        self,
        storage: object,
        storage_offset: object,
        size: object,
        stride: object,
        requires_grad: object = False,
        backward_hooks: object = None,
        metadata: object = None,
    ) -> np.ndarray | _ForeignTensor:
        """``torch._utils._rebuild_tensor_v2``'s stand-in: a float32 copy of the strided view
        of the storage (no torch; every index checked to lie in the storage)."""
        bad = f"{_name(self._path)}: a tensor in data.pkl"
        if not isinstance(storage, _Storage):
            raise FieldFileError(f"{bad} is built on {type(storage).__name__}, not a storage")
        if not (
            _is_count(storage_offset)
            and isinstance(size, tuple)
            and isinstance(stride, tuple)
            and len(size) == len(stride)
            and all(_is_count(n) for n in size)
            and all(_is_count(s) for s in stride)
        ):
            raise FieldFileError(
                f"{bad} has offset {storage_offset!r}, size {size!r} and stride {stride!r} "
                "(expected counts, size and stride of one length)"
            )
        if not isinstance(requires_grad, bool) or not _is_empty(backward_hooks):
            raise FieldFileError(f"{bad} has requires_grad {requires_grad!r} or backward hooks")
        if not _is_empty(metadata):
            raise FieldFileError(f"{bad} has metadata {metadata!r}")
        shape = tuple(int(n) for n in size)
        numel = math.prod(shape)
        if numel > 0:
            last = storage_offset + sum((n - 1) * s for n, s in zip(shape, stride, strict=True))
            if last >= storage.numel or numel > storage.numel:
                raise FieldFileError(
                    f"{bad} of size {shape} at offset {storage_offset} with stride {stride} "
                    f"reaches beyond its storage of {storage.numel} elements"
                )
        if storage.kind.dtype != "f4":
            return _ForeignTensor(storage.kind.name.removesuffix("Storage"), shape)
        dtype = np.dtype(">f4" if self._big_endian else "<f4")
        if numel == 0:
            return np.zeros(shape, dtype=np.float32)
        view = np.ndarray(
            shape,
            dtype=dtype,
            buffer=storage.data,
            offset=storage_offset * 4,
            strides=tuple(s * 4 for s in stride),
        )
        return np.array(view, dtype=np.float32, order="C", copy=True)

    def _rebuild_parameter(
        self, data: object, requires_grad: object, backward_hooks: object
    ) -> object:
        """``torch._utils._rebuild_parameter``'s stand-in: the tensor itself."""
        if not isinstance(data, np.ndarray | _ForeignTensor) or not _is_empty(backward_hooks):
            raise FieldFileError(f"{_name(self._path)}: a parameter in data.pkl is malformed")
        return data


def _is_dotted(name: str) -> bool:
    return all(part.isidentifier() for part in name.split("."))


# --- the archived source -------------------------------------------------------------------


@dataclass(frozen=True)
class _ClassInfo:
    base: str
    parameters: tuple[str, ...]
    buffers: tuple[str, ...]
    constants: dict[str, Any]


class _Sources:
    """The class declarations of the archive's ``code/`` text, parsed on demand."""

    def __init__(self, path: Path, archive: zipfile.ZipFile, root: str) -> None:
        self._path = path
        self._archive = archive
        self._root = root
        self._files: dict[str, str] = {}
        self._classes: dict[str, _ClassInfo] = {}

    def info(self, qualified: str) -> _ClassInfo:
        """The declaration of ``__torch__.a.b.C`` (in ``code/__torch__/a/b.py``)."""
        known = self._classes.get(qualified)
        if known is not None:
            return known
        module, _, name = qualified.rpartition(".")
        entry = f"{self._root}/code/{module.replace('.', '/')}.py"
        text = self._files.get(entry)
        if text is None:
            try:
                text = self._archive.read(entry).decode("utf-8")
            except KeyError:
                raise FieldFileError(
                    f"{_name(self._path)}: the archive has no source for class {qualified!r} "
                    f"({entry!r})"
                ) from None
            except UnicodeDecodeError as exc:
                raise FieldFileError(f"{_name(self._path)}: {entry!r} is not text: {exc}") from exc
            self._files[entry] = text
        info = self._parse(text, name, qualified)
        self._classes[qualified] = info
        return info

    def _parse(self, text: str, name: str, qualified: str) -> _ClassInfo:
        lines = text.splitlines()
        start = None
        base = ""
        for i, line in enumerate(lines):
            match = _CLASS_LINE.match(line)
            if match is not None and match.group(1) == name:
                start, base = i + 1, match.group(2)
                break
        if start is None:
            raise FieldFileError(
                f"{_name(self._path)}: the archived source declares no class {qualified!r}"
            )
        lists: dict[str, tuple[str, ...]] = {"__parameters__": (), "__buffers__": ()}
        constants: dict[str, Any] = {}
        for line in lines[start:]:
            if line and not line.startswith(" "):
                break  # the next top-level statement
            if (match := _LIST_LINE.match(line)) is not None:
                names = _literal(match.group(2))
                if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
                    raise FieldFileError(
                        f"{_name(self._path)}: class {qualified!r} declares "
                        f"{match.group(1)} = {match.group(2)!r}"
                    )
                lists[match.group(1)] = tuple(names)
            elif (match := _FINAL_LINE.match(line)) is not None:
                constants[match.group(1)] = self._constant(qualified, *match.group(1, 2, 3))
        return _ClassInfo(base, lists["__parameters__"], lists["__buffers__"], constants)

    def _constant(self, qualified: str, name: str, kind: str, text: str) -> Any:
        if text in _SPECIAL_FLOATS:
            return _SPECIAL_FLOATS[text]
        value = _literal(text)
        if value is _NOT_LITERAL:
            raise FieldFileError(
                f"{_name(self._path)}: constant {name} of class {qualified!r} has the value "
                f"{text!r}, which is not a literal"
            )
        if kind == "float" and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        return value


_NOT_LITERAL = object()


def _literal(text: str) -> Any:
    """The value of a Python literal (``ast.literal_eval``: no name is looked up, nothing
    is called), or ``_NOT_LITERAL``."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return _NOT_LITERAL


# --- reading --------------------------------------------------------------------------------


def read_legacy_field(path: str | os.PathLike[str]) -> LegacyField:
    """The metadata, weights and constants of a format-1 (TorchScript) field file, read
    without TorchScript and without running anything from the file.

    Raises ``FileNotFoundError`` if ``path`` does not exist and ``FieldFileError`` naming the
    file for anything else: not a zip archive, truncated, no ``dualgf.json``, a pickle that
    names a global other than the tensor machinery (``os.system``...), a tensor that is not
    float32 or lies outside its storage, a class without source.
    """
    path = Path(path)
    data = _read_bytes(path)
    return _read_legacy(path, data)


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise FileNotFoundError(f"field file {str(path)!r} does not exist")
    if not path.is_file():
        raise FieldFileError(f"{_name(path)} is not a field file (not a regular file)")
    try:
        size = path.stat().st_size
        if size > MAX_LEGACY_BYTES:
            raise FieldFileError(
                f"{_name(path)} has {size} bytes; a field file of format 1 has at most "
                f"{MAX_LEGACY_BYTES}"
            )
        return path.read_bytes()
    except OSError as exc:
        raise FieldFileError(f"{_name(path)} cannot be read: {exc}") from exc


def _read_legacy(path: Path, data: bytes) -> LegacyField:
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except Exception as exc:  # BadZipFile mostly; a damaged directory can raise others
        raise FieldFileError(
            f"{_name(path)} is not a field file of format 1 (not a zip archive: {exc})"
        ) from exc
    with archive:
        try:
            return _read_archive(path, archive, data)
        except FieldFileError:
            raise
        except Exception as exc:
            # A damaged entry: a bad CRC, short data, a corrupt deflate stream (zlib.error),
            # an unknown compression method (NotImplementedError), a set encryption bit...
            raise FieldFileError(
                f"{_name(path)} is a damaged zip archive: {type(exc).__name__}: {exc}"
            ) from exc


def _archive_root(path: Path, archive: zipfile.ZipFile) -> str:
    infos = archive.infolist()
    if sum(info.file_size for info in infos) > MAX_LEGACY_BYTES:
        raise FieldFileError(
            f"{_name(path)} unpacks to more than {MAX_LEGACY_BYTES} bytes; not a field file"
        )
    roots = {
        name.split("/")[0]
        for name in archive.namelist()
        if name.count("/") == 1 and name.endswith("/data.pkl")
    }
    if len(roots) != 1:
        raise FieldFileError(
            f"{_name(path)} is not a field file of format 1 (a zip archive with "
            f"{len(roots)} TorchScript data.pkl entries, expected one)"
        )
    return roots.pop()


def _read_archive(path: Path, archive: zipfile.ZipFile, data: bytes) -> LegacyField:
    root = _archive_root(path, archive)
    try:
        raw_meta = archive.read(f"{root}/{_EXTRA_ENTRY}")
    except KeyError:
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (a TorchScript archive without "
            f"{_EXTRA_ENTRY!r})"
        ) from None
    try:
        metadata = json.loads(raw_meta.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FieldFileError(f"{_name(path)}: its {_EXTRA_ENTRY!r} is not JSON: {exc}") from exc
    if not isinstance(metadata, dict) or metadata.get("format") != _FORMAT:
        found = metadata.get("format") if isinstance(metadata, dict) else metadata
        raise FieldFileError(
            f"{_name(path)} is not a dualgf field file (format {found!r}, expected {_FORMAT!r})"
        )
    if metadata.get("format_version") != 1:
        raise FieldFileError(
            f"{_name(path)}: a TorchScript archive of format_version "
            f"{metadata.get('format_version')!r}; format 1 was the TorchScript one"
        )

    unpickler = _Unpickler(path, archive.read(f"{root}/data.pkl"), archive, root)
    try:
        order = archive.read(f"{root}/byteorder").decode("ascii").strip()
    except KeyError:
        order = "little"  # archives older than the entry are little-endian
    if order not in ("little", "big"):
        raise FieldFileError(f"{_name(path)} has byte order {order!r}")
    unpickler.set_byteorder(order == "big")
    try:
        tree = unpickler.load()
    except (FieldFileError, zipfile.BadZipFile):
        raise  # a damaged storage entry is reported as one by _read_legacy
    except Exception as exc:  # any malformed pickle: the unpickler has run nothing of it
        raise FieldFileError(
            f"{_name(path)}: its data.pkl is not a TorchScript module ({type(exc).__name__}: {exc})"
        ) from exc
    if not isinstance(tree, _ScriptObject):
        raise FieldFileError(
            f"{_name(path)}: its data.pkl holds a {type(tree).__name__}, not a TorchScript module"
        )
    sources = _Sources(path, archive, root)
    tensors: dict[str, np.ndarray] = {}
    modules: dict[str, str] = {}
    _walk(path, sources, tree, "", tensors, modules, set())
    root_info = sources.info(tree.qualified_name)
    state = tree.state if isinstance(tree.state, dict) else {}
    attributes = {
        k: v
        for k, v in state.items()
        if isinstance(k, str) and isinstance(v, bool | int | float | str | type(None))
    }
    return LegacyField(
        metadata=metadata,
        tensors=tensors,
        network_class=tree.qualified_name.rpartition(".")[2],
        constants=dict(root_info.constants),
        attributes=attributes,
        modules=modules,
        sha256=hashlib.sha256(data).hexdigest(),
    )


def _walk(
    path: Path,
    sources: _Sources,
    module: _ScriptObject,
    prefix: str,
    tensors: dict[str, np.ndarray],
    modules: dict[str, str],
    seen: set[int],
) -> None:
    """Add ``module``'s parameters, buffers and submodules' entries to ``tensors`` in the
    order ``nn.Module.state_dict`` gives them: parameters, then buffers, each in attribute
    order, then each submodule's (``None`` values skipped, as PyTorch skips them).

    A module met twice (the pickle's memo can share one, or make a cycle) is refused: no
    field network shares modules, and a shared tree can be exponentially large to walk."""
    where = prefix.rstrip(".") or "the root module"
    if id(module) in seen:
        raise FieldFileError(f"{_name(path)}: {where} is a module met before (shared or a cycle)")
    seen.add(id(module))
    if prefix.count(".") > _MAX_DEPTH:
        raise FieldFileError(f"{_name(path)}: modules nested deeper than {_MAX_DEPTH}")
    info = sources.info(module.qualified_name)
    if info.base != "Module":
        raise FieldFileError(f"{_name(path)}: {where} is a {module.qualified_name!r}, not a module")
    if not isinstance(module.state, dict) or not all(isinstance(k, str) for k in module.state):
        raise FieldFileError(f"{_name(path)}: {where} has no attribute dictionary")
    modules[prefix.rstrip(".")] = _MANGLE.sub("", module.qualified_name)
    state: dict[str, Any] = module.state
    for names in (info.parameters, info.buffers):
        for key, value in state.items():
            if key not in names or value is None:
                continue
            name = prefix + key
            if isinstance(value, _ForeignTensor):
                raise FieldFileError(
                    f"{_name(path)}: tensor {name!r} is {value.dtype}; field tensors are float32"
                )
            if not isinstance(value, np.ndarray):
                raise FieldFileError(
                    f"{_name(path)}: {name!r} is declared a tensor but holds {type(value).__name__}"
                )
            tensors[name] = value
    for key, value in state.items():
        if isinstance(value, _ScriptObject) and sources.info(value.qualified_name).base == "Module":
            _walk(path, sources, value, f"{prefix}{key}.", tensors, modules, seen)


# --- conversion -------------------------------------------------------------------------------


def check_output(old: Path, new: Path) -> None:
    """Fail before converting if ``new`` cannot be written: a directory, the file converted,
    or in a folder where no file can be created."""
    from dualgf._validation import check_file_creatable

    if old.exists() and new.exists() and os.path.samefile(old, new):
        raise FieldFileError(f"cannot write {_name(new)}: it is the file being converted")
    check_file_creatable(new, FieldFileError)


def _posterior_std(variance: float) -> float:
    """The σ_tar whose square (as ``NavigationScoreNet`` computes it) is the archived
    ``target_variance``, to the bit: ``sqrt`` may be an ulp off, so its neighbours are tried
    (squared with ``** 2``, as the module squares it: ``pow`` may round otherwise than
    ``x * x``)."""
    candidate = math.sqrt(variance)
    for _ in range(4):
        candidate = math.nextafter(candidate, 0.0)
    for _ in range(9):
        if candidate**2 == variance:
            return candidate
        candidate = math.nextafter(candidate, math.inf)
    return math.sqrt(variance)  # no exact root: the constant check reports the mismatch


def _width(legacy: LegacyField, key: str, factor: int = 1) -> int:
    """``factor`` times the first dimension of tensor ``key`` (a layer's output width)."""
    try:
        return factor * int(legacy.tensors[key].shape[0])
    except (KeyError, IndexError):
        raise KeyError(f"tensor {key!r}") from None


def _need(constants: Mapping[str, Any], key: str) -> Any:
    try:
        return constants[key]
    except KeyError:
        raise KeyError(f"constant {key!r}") from None


def _navigation_options(legacy: LegacyField) -> dict[str, Any]:
    c = legacy.constants
    box = c.get("box_offsets", False)
    gate = c.get("boundary_gate", False)
    posterior = c.get("posterior_gate", False)
    options: dict[str, Any] = {
        "hidden_dim": _width(legacy, "agent_encoder.0.weight"),
        "fourier_dim": _width(legacy, "time_embed.0.W", 2),
        "box_half_side": (
            [_need(c, "half_side_base"), _need(c, "half_side_slope")] if box else None
        ),
        "boundary_gate": (
            [_need(c, "agent_radius"), _need(c, "free_half_extent")] if gate else None
        ),
        "goal_skip": c.get("goal_skip", False),
        "posterior_gate": _posterior_std(_need(c, "target_variance")) if posterior else None,
        "posterior_inputs": c.get("posterior_inputs", False),
    }
    for key in ("sigma", "gate_width"):
        if key in c:
            options[key] = c[key]
    return options


def _activation_of(legacy: LegacyField) -> str:
    """The ball network's activation: its recorded name, else the class of ``act``."""
    named = legacy.attributes.get("activation")
    if isinstance(named, str):
        return named
    act = legacy.modules.get("act", "").rpartition(".")[2]
    return {"ReLU": "relu", "SiLU": "silu"}.get(act, act)


def _ball_options(legacy: LegacyField) -> dict[str, Any]:
    c = legacy.constants
    options: dict[str, Any] = {
        "use_classes": c.get("use_classes", "class_encoder.0.weight" in legacy.tensors),
        "hidden_dim": _width(legacy, "pos_encoder.0.weight"),
        "embed_dim": _width(legacy, "time_embed.0.W", 2),
        "activation": _activation_of(legacy),
    }
    for key in ("num_classes", "sigma"):
        if key in c:
            options[key] = c[key]
    return options


def _ball_pair_options(legacy: LegacyField) -> dict[str, Any]:
    options: dict[str, Any] = {
        "hidden_dim": _width(legacy, "pair_distance.weight"),
        "embed_dim": _width(legacy, "time_embed.0.W", 2),
    }
    if "sigma" in legacy.constants:
        options["sigma"] = legacy.constants["sigma"]
    return options


#: The constructor options of each class, from its archived constants and tensor shapes.
#: ``fourier_scale`` is not archived (it only draws the initial frequencies, which the
#: archived buffer ``W`` replaces), so the rebuilt network records the default.
_OPTIONS: Mapping[str, Callable[[LegacyField], dict[str, Any]]] = {
    "NavigationScoreNet": _navigation_options,
    "BallScoreNet": _ball_options,
    "BallPairNet": _ball_pair_options,
}


def _same(archived: object, rebuilt: object) -> bool:
    """Whether a constant equals the rebuilt attribute: bools only to bools, numbers by
    value (``Final[float] = 1.`` against ``1.0``), anything else by type and value."""
    if isinstance(archived, bool) or isinstance(rebuilt, bool):
        return type(archived) is type(rebuilt) and archived == rebuilt
    if _is_real(archived) and _is_real(rebuilt):
        both_nan = math.isnan(archived) and math.isnan(rebuilt)  # type: ignore[arg-type]
        return both_nan or archived == rebuilt
    if isinstance(archived, tuple) and isinstance(rebuilt, list | tuple):
        return len(archived) == len(rebuilt) and all(map(_same, archived, rebuilt))
    return type(archived) is type(rebuilt) and archived == rebuilt


def _is_real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def convert_field(old: str | os.PathLike[str], new: str | os.PathLike[str]) -> Path:
    """Convert the format-1 field file ``old`` into a format-2 file ``new``; return ``new``.

    The network is the one the training information names (else the class's default,
    :data:`DEFAULT_NETWORKS`), rebuilt from the registry with options read off the archived
    constants and tensor shapes; every archived constant must equal the rebuilt network's
    attribute and the ``state_dict`` keys and shapes must match exactly, so the new file
    describes the same function. The weights are copied bit for bit; the metadata is the old
    one with ``format_version`` 2, the ``network`` entry and ``extra["converted_from"]``
    (the old format, torch version and SHA-256).

    Raises ``FileNotFoundError`` if ``old`` does not exist and ``FieldFileError`` for
    anything else (checked before reading: ``new`` a directory or not writable).
    """
    import torch

    from .export import network_of
    from .field_file import read_field_file, write_field_file
    from .registry import NETWORKS, build_network

    old, new = Path(old), Path(new)
    check_output(old, new)
    legacy = _read_legacy(old, _read_bytes(old))
    meta = legacy.metadata
    extra = meta.get("extra", {})
    if not isinstance(extra, dict):
        raise FieldFileError(f"{_name(old)}: its metadata's 'extra' is not an object")
    training = extra.get("training")
    name = training.get("network") if isinstance(training, dict) else None
    if name is None:
        name = DEFAULT_NETWORKS.get(legacy.network_class)
    if not isinstance(name, str) or name not in NETWORKS:
        raise FieldFileError(
            f"{_name(old)} holds a {legacy.network_class} network "
            f"{'' if name is None else repr(name) + ' '}that this dualgf does not know "
            f"(known: {', '.join(sorted(NETWORKS))})"
        )
    options_of = _OPTIONS.get(legacy.network_class)
    if options_of is None:
        raise FieldFileError(
            f"{_name(old)} holds a network of unknown class {legacy.network_class}"
        )
    try:
        options = options_of(legacy)
    except KeyError as exc:
        raise FieldFileError(
            f"{_name(old)}: its {legacy.network_class} lacks {exc.args[0]}"
        ) from None
    for key in ("layout", "kind"):
        if not isinstance(meta.get(key), str):
            raise FieldFileError(f"{_name(old)}: its metadata has no {key!r}")
    try:
        with torch.random.fork_rng(devices=[]):  # construction draws; the caller's stream stays
            module = build_network(name, meta["layout"], meta["kind"], **options)
    except (ValueError, TypeError) as exc:  # InvalidInputError is a ValueError
        raise FieldFileError(
            f"{_name(old)}: network {name!r} cannot be built from options {options!r}: {exc}"
        ) from exc
    if type(module).__name__ != legacy.network_class:
        raise FieldFileError(
            f"{_name(old)} holds a {legacy.network_class}, but network {name!r} is a "
            f"{type(module).__name__}"
        )
    mismatched = [
        f"{key} = {value!r} (rebuilt: {getattr(module, key, '<none>')!r})"
        for key, value in legacy.constants.items()
        if not _same(value, getattr(module, key, _NOT_LITERAL))
    ]
    if mismatched:
        raise FieldFileError(
            f"{_name(old)}: network {name!r} rebuilt with {options!r} differs from the archived "
            f"one in {', '.join(mismatched)}"
        )
    expected = module.state_dict()
    shapes = {k: tuple(v.shape) for k, v in expected.items()}
    archived = {k: v.shape for k, v in legacy.tensors.items()}
    if list(shapes) != list(archived) or shapes != archived:
        missing = sorted(set(shapes) - set(archived))
        unexpected = sorted(set(archived) - set(shapes))
        reshaped = sorted(k for k in set(shapes) & set(archived) if shapes[k] != archived[k])
        raise FieldFileError(
            f"{_name(old)}: its weights do not fit network {name!r} with {options!r}: missing "
            f"{missing}, unexpected {unexpected}, other shapes {reshaped}"
            + ("" if missing or unexpected or reshaped else ", other order")
        )
    module.load_state_dict({k: torch.from_numpy(v) for k, v in legacy.tensors.items()})

    extra = dict(extra)
    extra["converted_from"] = {
        "format_version": 1,
        "torch_version": meta.get("torch_version"),
        "sha256": legacy.sha256,
    }
    meta_v2 = {**meta, "format_version": 2, "network": network_of(module), "extra": extra}
    meta_v2["any_count"] = bool(meta.get("any_count", False))
    try:
        write_field_file(new, meta_v2, legacy.tensors)
    except OSError as exc:
        raise FieldFileError(f"cannot write {_name(new)}: {exc}") from exc
    # Read back as load_field reads it: a file that does not load is not left behind.
    try:
        _, written = read_field_file(new)
    except FieldFileError as exc:
        new.unlink(missing_ok=True)
        raise FieldFileError(f"{exc} (written by the conversion, which removed it)") from exc
    if written.keys() != legacy.tensors.keys() or not all(
        np.array_equal(written[k].view(np.uint32), v.view(np.uint32))
        for k, v in legacy.tensors.items()
    ):
        new.unlink(missing_ok=True)
        raise FieldFileError(f"{_name(new)} did not read back bit for bit; removed")
    return new
