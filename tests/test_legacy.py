"""Format-1 (TorchScript) field files: reading them without TorchScript, refusing hostile
ones, converting them to format 2 (``dualgf convert-field``).

The two fixtures in ``tests/data/legacy/`` are always tested; the repository's other format-1
files are tested while they exist. The comparisons against TorchScript itself need
``torch.jit.load``, which torch 2.16 dropped; they are skipped there.
"""

from __future__ import annotations

import hashlib
import json
import struct
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dualgf.cli import main
from dualgf.errors import FieldFileError
from dualgf.fields import load_field
from dualgf.fields.field_file import read_field_file
from dualgf.fields.legacy import _posterior_std, convert_field, read_legacy_field

SHIPPED = Path(__file__).resolve().parents[1] / "python" / "dualgf" / "data" / "fields"
FIXTURES = Path(__file__).resolve().parent / "data" / "legacy"
NAVIGATION = FIXTURES / "navigation-target.pt"
BALLS = FIXTURES / "balls-support.pt"
HAS_JIT_LOAD = callable(getattr(torch.jit, "load", None))
needs_jit = pytest.mark.skipif(not HAS_JIT_LOAD, reason="torch.jit.load is gone (torch >= 2.16)")


def _jit_load(path: Path) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.load(str(path), map_location="cpu")


def _bits(array: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=np.float32).view(np.uint32)


def _states(meta: dict, count: int, seed: int, dim: int | None = None) -> np.ndarray:
    """Seeded states of the field's width (or ``dim``): uniform in [-1, 1], the class of each
    ball (``x, y, class`` per ball) a whole number in [0, 3)."""
    rng = np.random.default_rng(seed)
    dim = meta["dim"] if dim is None else dim
    states = rng.uniform(-1.0, 1.0, size=(count, dim)).astype(np.float32)
    if meta["layout"].startswith("*ball"):
        states[:, 2::3] = rng.integers(0, 3, size=(count, dim // 3))
    return states


# --- (a) every format-1 file converts, to the same weights and outputs ------------------------


@pytest.mark.parametrize("old", [NAVIGATION, BALLS], ids=["navigation", "balls"])
def test_converts_to_the_same_weights_and_outputs(old: Path, tmp_path: Path) -> None:
    legacy = read_legacy_field(old)
    new = convert_field(old, tmp_path / "field.safetensors")
    assert new == tmp_path / "field.safetensors"
    meta, tensors = read_field_file(new)

    v1 = legacy.metadata
    assert meta["format_version"] == 2 and v1["format_version"] == 1
    for key in ("task", "kind", "t", "sigma", "layout", "agent_dim", "dim", "torch_version"):
        assert meta[key] == v1[key]
    assert meta["any_count"] == v1.get("any_count", False)
    trained = v1["extra"]["training"]["network"]
    assert meta["network"]["name"] == trained
    assert meta["extra"]["converted_from"] == {
        "format_version": 1,
        "torch_version": v1["torch_version"],
        "sha256": hashlib.sha256(old.read_bytes()).hexdigest(),
    }
    assert {k: v for k, v in meta["extra"].items() if k != "converted_from"} == v1["extra"]
    assert list(tensors) == sorted(legacy.tensors)  # safetensors keeps them sorted
    for name, array in legacy.tensors.items():
        assert np.array_equal(_bits(tensors[name]), _bits(array)), name

    field = load_field(new, task=v1["task"], kind=v1["kind"], layout=v1["layout"])
    if not HAS_JIT_LOAD:
        return  # what follows compares with TorchScript itself
    scripted = _jit_load(old)
    reference = scripted.state_dict()
    assert list(reference) == list(legacy.tensors)  # state_dict's own order
    for name, value in reference.items():
        assert np.array_equal(_bits(value.numpy()), _bits(legacy.tensors[name])), name
    # The ball support field reads any ball count: it is trained on 30 balls, used on 21.
    widths = [v1["dim"], 63] if v1.get("any_count") else [v1["dim"]]
    for seed, (dim, t) in enumerate((d, t) for d in widths for t in (v1["t"], 0.3)):
        states = _states(v1, 256, seed=seed, dim=dim)
        with torch.no_grad():
            expected = scripted(torch.from_numpy(states), torch.full((256,), t)).numpy()
        got = field.evaluate(states, t=t)
        assert got.shape == expected.shape == (256, v1["agent_dim"] * dim // v1["dim"])
        assert np.all(np.abs(got - expected) <= 1e-5 * np.maximum(1.0, np.abs(expected)))


@needs_jit
@pytest.mark.parametrize("old", [NAVIGATION, BALLS], ids=["navigation", "balls"])
def test_reads_the_state_dict_torchscript_reads(old: Path) -> None:
    legacy = read_legacy_field(old)
    scripted = _jit_load(old)
    assert legacy.network_class == scripted.original_name
    assert list(legacy.tensors) == list(scripted.state_dict())
    for key, value in legacy.constants.items():
        assert getattr(scripted, key) == value, key


def test_reads_constants_and_names_without_torchscript() -> None:
    legacy = read_legacy_field(NAVIGATION)
    assert legacy.network_class == "NavigationScoreNet"
    assert legacy.constants["agent_dim"] == 2
    assert legacy.constants["goal_skip"] is True
    assert legacy.constants["sigma"] == 25.0 and isinstance(legacy.constants["sigma"], float)
    assert legacy.constants["std_eps"] == 1e-7
    assert {"time_embed.0.W", "fusion.0.weight", "goal_gain.bias"} <= set(legacy.tensors)
    assert legacy.modules["time_embed.0"].endswith("GaussianFourierProjection")
    assert all(a.dtype == np.float32 and a.flags.c_contiguous for a in legacy.tensors.values())
    assert legacy.metadata["extra"]["training"]["network"] == "navigation-posterior-mlp"
    balls = read_legacy_field(BALLS)
    assert balls.network_class == "BallPairNet"
    # Linear(bias=False): a None parameter, left out as PyTorch leaves it out.
    assert "pair_time.weight" in balls.tensors and "pair_time.bias" not in balls.tensors


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=1e-6, max_value=1e6))
def test_posterior_std_squares_to_the_archived_variance(std: float) -> None:
    variance = std**2  # as NavigationScoreNet squares its posterior_gate
    assert _posterior_std(variance) ** 2 == variance


# --- archives built for the tests ------------------------------------------------------------


def _root(archive: zipfile.ZipFile) -> str:
    return next(n for n in archive.namelist() if n.endswith("/data.pkl")).split("/")[0]


def _rewrite(src: Path, dst: Path, changes: dict[str, bytes | None]) -> Path:
    """A copy of the archive ``src`` with the entries named (relative to its root) replaced,
    or left out where the value is None."""
    with zipfile.ZipFile(src) as old, zipfile.ZipFile(dst, "w") as new:
        root = _root(old)
        for info in old.infolist():
            rel = info.filename[len(root) + 1 :]
            if rel in changes:
                if changes[rel] is not None:
                    new.writestr(info, changes[rel])
            else:
                new.writestr(info, old.read(info))
    return dst


def _entry(path: Path, rel: str) -> bytes:
    with zipfile.ZipFile(path) as archive:
        return archive.read(f"{_root(archive)}/{rel}")


# A few pickle opcodes (protocol 2), to build hostile and malformed data.pkl entries.
def _global(module: str, name: str) -> bytes:
    return b"c" + f"{module}\n{name}\n".encode()


def _str(text: str) -> bytes:
    raw = text.encode()
    return b"X" + struct.pack("<I", len(raw)) + raw


def _int(value: int) -> bytes:
    return b"J" + struct.pack("<i", value)


def _tuple(*items: bytes) -> bytes:
    return b"(" + b"".join(items) + b"t"


def _call(function: bytes, *args: bytes) -> bytes:
    return function + _tuple(*args) + b"R"


def _pickle(body: bytes) -> bytes:
    return b"\x80\x02" + body + b"."


_FALSE = b"\x89"
_HOOKS = _call(_global("collections", "OrderedDict"))


def _storage(key: str, numel: int, kind: str = "FloatStorage") -> bytes:
    return (
        _tuple(_str("storage"), _global("torch", kind), _str(key), _str("cpu"), _int(numel)) + b"Q"
    )


def _tensor(storage: bytes, offset: int, size: tuple[int, ...], stride: tuple[int, ...]) -> bytes:
    return _call(
        _global("torch._utils", "_rebuild_tensor_v2"),
        storage,
        _int(offset),
        _tuple(*map(_int, size)),
        _tuple(*map(_int, stride)),
        _FALSE,
        _HOOKS,
    )


def _module(qualified: str, state: dict[str, bytes]) -> bytes:
    """A TorchScript object: NEWOBJ of its class, then BUILD with ``state``."""
    module, _, name = qualified.rpartition(".")
    items = b"".join(_str(k) + v for k, v in state.items())
    return _global(module, name) + b")\x81}(" + items + b"ub"


_LINEAR = "__torch__.torch.nn.modules.linear.Linear"  # in the navigation fixture's code


def _with_pickle(tmp_path: Path, body: bytes, name: str = "planted.pt") -> Path:
    return _rewrite(NAVIGATION, tmp_path / name, {"data.pkl": _pickle(body)})


def _storage_floats(key: str) -> np.ndarray:
    return np.frombuffer(_entry(NAVIGATION, f"data/{key}"), dtype="<f4")


def test_a_built_linear_reads_back(tmp_path: Path) -> None:
    """The opcodes above build what torch.jit.save writes: a control for the refusals."""
    weight = _tensor(_storage("1", 1024), 3, (4, 5), (1, 4))  # a transposed view
    bias = _tensor(_storage("0", 16), 2, (4,), (3,))
    path = _with_pickle(
        tmp_path, _module(_LINEAR, {"training": _FALSE, "weight": weight, "bias": bias})
    )
    legacy = read_legacy_field(path)
    floats1, floats0 = _storage_floats("1"), _storage_floats("0")
    expected_weight = np.lib.stride_tricks.as_strided(floats1[3:], (4, 5), (4, 16))
    assert list(legacy.tensors) == ["weight", "bias"]
    assert np.array_equal(legacy.tensors["weight"], expected_weight)
    assert np.array_equal(legacy.tensors["bias"], floats0[2:14:3])
    assert legacy.network_class == "Linear"
    assert legacy.constants == {"in_features": 32, "out_features": 32}


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(st.tuples(st.integers(0, 4), st.integers(0, 6)), min_size=0, max_size=3),
    st.integers(0, 40),
)
def test_strided_tensors_read_as_numpy_reads_them(
    tmp_path: Path, dims: list[tuple[int, int]], offset: int
) -> None:
    size = tuple(n for n, _ in dims)
    stride = tuple(s for _, s in dims)
    weight = _tensor(_storage("1", 1024), offset, size, stride)
    path = _with_pickle(tmp_path, _module(_LINEAR, {"weight": weight, "bias": b"N"}))
    array = read_legacy_field(path).tensors["weight"]
    floats = _storage_floats("1")
    expected = np.lib.stride_tricks.as_strided(floats[offset:], size, tuple(4 * s for s in stride))
    assert array.shape == size and array.dtype == np.float32 and array.flags.c_contiguous
    assert np.array_equal(array, expected)


# --- (b) planted pickles: refused, and nothing runs ---------------------------------------------


def _payloads(marker: Path) -> dict[str, bytes]:
    touch = f"touch {marker}"
    write = f"open({str(marker)!r}, 'w').close()"
    evil_os = _call(_global("os", "system"), _str(touch))
    stack_global = b"\x8c\x05posix\x8c\x06system\x93" + _str(touch) + b"\x85R"  # protocol 4 form
    return {
        "os.system": evil_os,
        "posix.system": _call(_global("posix", "system"), _str(touch)),
        "builtins.eval": _call(_global("builtins", "eval"), _str(write)),
        "builtins.exec": _call(_global("builtins", "exec"), _str(write)),
        "subprocess.getoutput": _call(_global("subprocess", "getoutput"), _str(touch)),
        "STACK_GLOBAL posix.system": stack_global,
        "INST os.system": b"(" + _str(touch) + b"ios\nsystem\n",
        "nested in a module's state": _module(_LINEAR, {"weight": evil_os}),
        "nested in a tensor's hooks": _call(
            _global("torch._utils", "_rebuild_tensor_v2"),
            _storage("0", 16),
            _int(0),
            _tuple(_int(16)),
            _tuple(_int(1)),
            _FALSE,
            evil_os,
        ),
        "copyreg._reconstructor": _call(
            _global("copyreg", "_reconstructor"), _global("os", "system"), _str(touch)
        ),
        "torch.load": _call(_global("torch", "load"), _str(str(marker))),
    }


@pytest.mark.parametrize("payload", list(_payloads(Path("m"))))
def test_planted_globals_are_refused_and_never_run(tmp_path: Path, payload: str) -> None:
    marker = tmp_path / "pwned"
    path = _with_pickle(tmp_path, _payloads(marker)[payload])
    with pytest.raises(FieldFileError) as info:
        read_legacy_field(path)
    assert str(path) in str(info.value)
    assert "refused" in str(info.value)
    assert not marker.exists()
    with pytest.raises(FieldFileError):
        convert_field(path, tmp_path / "out.safetensors")
    assert not marker.exists() and not (tmp_path / "out.safetensors").exists()


def _malformed(marker: Path) -> dict[str, bytes]:
    """Allowed globals called with arguments they do not take from TorchScript."""
    return {
        "OrderedDict of a string": _call(_global("collections", "OrderedDict"), _str("abc")),
        "a TorchScript class with arguments": _call(
            _global("__torch__.dualgf.fields.networks", "NavigationScoreNet"),
            _str(f"touch {marker}"),
        ),
        "a storage type called": _call(_global("torch", "FloatStorage"), _int(16)),
        "a tensor on a string": _call(
            _global("torch._utils", "_rebuild_tensor_v2"),
            _str("not a storage"),
            _int(0),
            _tuple(_int(1)),
            _tuple(_int(1)),
            _FALSE,
            _HOOKS,
        ),
        "a tensor beyond its storage": _tensor(_storage("0", 16), 0, (1000,), (1,)),
        "a tensor at an offset beyond its storage": _tensor(_storage("0", 16), 16, (1,), (1,)),
        "a negative stride": _tensor(_storage("0", 16), 15, (4,), (-1,)),
        "a negative offset": _tensor(_storage("0", 16), -1, (1,), (1,)),
        "a size of another length than the stride": _tensor(_storage("0", 16), 0, (4, 4), (1,)),
        "a storage of the wrong size": _tensor(_storage("0", 17), 0, (1,), (1,)),
        "a storage the archive lacks": _tensor(_storage("999", 16), 0, (1,), (1,)),
        "a storage outside data/": _tensor(_storage("../data.pkl", 16), 0, (1,), (1,)),
        "a bad persistent id": _tuple(_str("storage"), _int(3)) + b"Q",
        "a float64 weight": _module(
            _LINEAR, {"weight": _tensor(_storage("0", 8, "DoubleStorage"), 0, (8,), (1,))}
        ),
        "a root that is no module": _call(_global("collections", "OrderedDict")),
        # NEWOBJ, BINPUT 0, then a state whose "again" is the object itself (BINGET 0)
        "a module that holds itself": _global("__torch__.torch.nn.modules.linear", "Linear")
        + b")\x81q\x00}("
        + _str("again")
        + b"h\x00ub",
        "a class without source": _module("__torch__.nowhere.Nothing", {}),
        "truncated pickle": _global("collections", "OrderedDict")[:-3],
    }


@pytest.mark.parametrize("case", list(_malformed(Path("m"))))
def test_allowed_globals_with_weird_arguments_are_refused(tmp_path: Path, case: str) -> None:
    marker = tmp_path / "pwned"
    body = _malformed(marker)[case]
    path = _rewrite(NAVIGATION, tmp_path / "weird.pt", {"data.pkl": b"\x80\x02" + body + b"."})
    with pytest.raises(FieldFileError) as info:
        read_legacy_field(path)
    assert str(path) in str(info.value)
    assert not marker.exists()


def test_source_constants_are_parsed_as_literals_only(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    source = _entry(NAVIGATION, "code/__torch__/dualgf/fields/networks.py").decode()
    planted = source.replace(
        "  agent_dim : Final[int] = 2",
        f"  agent_dim : Final[int] = __import__('os').system('touch {marker}')",
    )
    assert planted != source
    path = _rewrite(
        NAVIGATION,
        tmp_path / "code.pt",
        {"code/__torch__/dualgf/fields/networks.py": planted.encode()},
    )
    with pytest.raises(FieldFileError, match="not a literal"):
        read_legacy_field(path)
    assert not marker.exists()


# --- (c) damaged and foreign files ----------------------------------------------------------------


def test_truncated_zip_is_refused(tmp_path: Path) -> None:
    data = NAVIGATION.read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 1):
        path = tmp_path / f"cut{cut}.pt"
        path.write_bytes(data[:cut])
        with pytest.raises(FieldFileError) as info:
            read_legacy_field(path)
        assert str(path) in str(info.value)


def test_zip_without_metadata_is_refused(tmp_path: Path) -> None:
    path = _rewrite(NAVIGATION, tmp_path / "bare.pt", {"extra/dualgf.json": None})
    with pytest.raises(FieldFileError, match=r"dualgf\.json") as info:
        read_legacy_field(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    "meta",
    [b"{not json", b'{"format": "something-else", "format_version": 1}', b"[1, 2]"],
    ids=["not JSON", "foreign format", "not an object"],
)
def test_bad_metadata_is_refused(tmp_path: Path, meta: bytes) -> None:
    path = _rewrite(NAVIGATION, tmp_path / "meta.pt", {"extra/dualgf.json": meta})
    with pytest.raises(FieldFileError) as info:
        read_legacy_field(path)
    assert str(path) in str(info.value)


def test_other_zips_and_garbage_are_refused(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(bytes(range(256)) * 8)
    plain_zip = tmp_path / "plain.zip"
    with zipfile.ZipFile(plain_zip, "w") as archive:
        archive.writestr("hello.txt", "hello")
    for path in (garbage, plain_zip):
        with pytest.raises(FieldFileError) as info:
            read_legacy_field(path)
        assert str(path) in str(info.value)
    with pytest.raises(FieldFileError, match="not a regular file"):
        read_legacy_field(tmp_path)
    with pytest.raises(FileNotFoundError):
        read_legacy_field(tmp_path / "missing.pt")


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.data())
def test_corrupted_bytes_fail_only_with_field_file_errors(
    tmp_path: Path, data: st.DataObject
) -> None:
    raw = bytearray(BALLS.read_bytes())
    for _ in range(data.draw(st.integers(1, 4))):
        at = data.draw(st.integers(0, len(raw) - 1))
        raw[at] = data.draw(st.integers(0, 255))
    path = tmp_path / "corrupt.pt"
    path.write_bytes(bytes(raw))
    try:
        legacy = read_legacy_field(path)
    except FieldFileError as exc:
        assert str(path) in str(exc)
    else:  # a byte nobody reads (the debug entries): the CRCs guard the rest
        original = read_legacy_field(BALLS)
        assert legacy.network_class == original.network_class
        assert legacy.constants == original.constants
        assert legacy.tensors.keys() == original.tensors.keys()
        for name, array in original.tensors.items():
            assert np.array_equal(_bits(legacy.tensors[name]), _bits(array)), name


def test_constant_that_the_rebuilt_network_lacks_is_reported(tmp_path: Path) -> None:
    source = _entry(NAVIGATION, "code/__torch__/dualgf/fields/networks.py").decode()
    planted = source.replace(
        "  std_eps : Final[float] = 9.9999999999999995e-08", "  std_eps : Final[float] = 1e-06"
    )
    assert planted != source
    path = _rewrite(
        NAVIGATION,
        tmp_path / "eps.pt",
        {"code/__torch__/dualgf/fields/networks.py": planted.encode()},
    )
    with pytest.raises(FieldFileError, match="std_eps"):
        convert_field(path, tmp_path / "eps.safetensors")
    assert not (tmp_path / "eps.safetensors").exists()


def test_network_of_another_class_is_reported(tmp_path: Path) -> None:
    meta = json.loads(_entry(NAVIGATION, "extra/dualgf.json"))
    meta["extra"]["training"]["network"] = "ball-pair"
    path = _rewrite(
        NAVIGATION, tmp_path / "other.pt", {"extra/dualgf.json": json.dumps(meta).encode()}
    )
    with pytest.raises(FieldFileError) as info:
        convert_field(path, tmp_path / "other.safetensors")
    assert str(path) in str(info.value)
    meta["extra"]["training"]["network"] = "no-such-network"
    path = _rewrite(
        NAVIGATION, tmp_path / "unknown.pt", {"extra/dualgf.json": json.dumps(meta).encode()}
    )
    with pytest.raises(FieldFileError, match="no-such-network"):
        convert_field(path, tmp_path / "unknown.safetensors")


def test_layout_that_the_weights_do_not_fit_is_reported(tmp_path: Path) -> None:
    meta = json.loads(_entry(NAVIGATION, "extra/dualgf.json"))
    meta["layout"] = "*agent:2,goal:2,obstacle0:5,obstacle1:5,obstacle2:5"
    meta["dim"] = 19
    path = _rewrite(
        NAVIGATION, tmp_path / "three.pt", {"extra/dualgf.json": json.dumps(meta).encode()}
    )
    with pytest.raises(FieldFileError, match="num_obstacles"):
        convert_field(path, tmp_path / "three.safetensors")


def test_default_network_of_the_class_when_training_does_not_name_it(tmp_path: Path) -> None:
    meta = json.loads(_entry(BALLS, "extra/dualgf.json"))
    del meta["extra"]["training"]["network"]
    path = _rewrite(
        BALLS, tmp_path / "unnamed.pt", {"extra/dualgf.json": json.dumps(meta).encode()}
    )
    new = convert_field(path, tmp_path / "unnamed.safetensors")
    assert read_field_file(new)[0]["network"]["name"] == "ball-pair"


# --- (d) the command line -------------------------------------------------------------------------


def test_cli_converts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    new = tmp_path / "sub" / "navigation-target.safetensors"
    assert main(["convert-field", str(NAVIGATION), str(new)]) == 0
    out, err = capsys.readouterr()
    assert out == f"wrote {new}\n" and err == ""
    assert read_field_file(new)[0]["network"]["name"] == "navigation-posterior-mlp"


@pytest.mark.parametrize(
    "case", ["proc", "directory", "missing input", "garbage input", "same file"]
)
def test_cli_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"garbage")
    args = {
        "proc": [str(NAVIGATION), "/proc/x"],
        # checked before reading: the garbage input is not what is reported
        "directory": [str(garbage), str(tmp_path)],
        "missing input": [str(tmp_path / "missing.pt"), str(tmp_path / "new.safetensors")],
        "garbage input": [str(garbage), str(tmp_path / "new.safetensors")],
        "same file": [str(garbage), str(garbage)],
    }[case]
    assert main(["convert-field", *args]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("dualgf: error: ")
    assert "Traceback" not in err
    if case == "directory":
        assert "a folder" in err
    assert not (tmp_path / "new.safetensors").exists()


def test_a_policy_with_a_format_1_target_field_is_refused_then_converted(tmp_path) -> None:
    """TarGF(SAC) policies carried their target field as ``target.pt``: loading one names the
    command, which converts the field inside and keeps everything else."""
    import dualgf
    from dualgf.learned.policy import load_policy
    from dualgf.shipped import shipped_policy_path

    shipped = shipped_policy_path("targf-sac", "navigation-static")
    legacy_field = (FIXTURES / "navigation-target.pt").read_bytes()
    old = tmp_path / "old.zip"
    with zipfile.ZipFile(shipped) as src, zipfile.ZipFile(old, "w") as dst:
        record = json.loads(src.read("dualgf.json"))
        record["target_field"] = {
            "sha256": hashlib.sha256(legacy_field).hexdigest(),
            "source": "navigation-target.pt",
        }
        dst.writestr("dualgf.json", json.dumps(record))
        dst.writestr("actor.pth", src.read("actor.pth"))
        dst.writestr("target.pt", legacy_field)
    with pytest.raises(FieldFileError, match="convert-field"):
        load_policy(old, method="targf-sac", task="navigation-static")
    new = tmp_path / "new.zip"
    assert main(["convert-field", str(old), str(new)]) == 0
    converted = load_policy(new, method="targf-sac", task="navigation-static")
    reference = load_policy(shipped, method="targf-sac", task="navigation-static")
    states = dualgf.sample_initial_states("navigation-static", 16, seed=3).states
    np.testing.assert_array_equal(converted.act(states), reference.act(states))
    assert converted.metadata["target_field"]["converted_from_sha256"] == (
        hashlib.sha256(legacy_field).hexdigest()
    )


@pytest.mark.parametrize("old", [NAVIGATION, BALLS], ids=["navigation", "balls"])
def test_the_shipped_fields_are_the_conversions_of_the_format_1_ones(old: Path, tmp_path) -> None:
    """The fixtures are the shipped fields as they were in format 1: the shipped files hold
    the same weights and metadata (the conversion of every shipped file is in the note of
    issue 28)."""
    converted = read_field_file(convert_field(old, tmp_path / "f.safetensors"))
    shipped = read_field_file(SHIPPED / old.with_suffix(".safetensors").name)
    assert converted[0] == shipped[0]
    assert converted[1].keys() == shipped[1].keys()
    for name, array in converted[1].items():
        assert np.array_equal(_bits(array), _bits(shipped[1][name])), name
