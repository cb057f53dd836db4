"""Files users pass (fields, examples, policies) with each metadata key mutated: they load, or
they raise a named dualgf error naming the file; never a raw Python exception."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.numpy import save_file

import dualgf
from dualgf.errors import DualGFError
from dualgf.examples import load_examples
from dualgf.fields import load_field
from dualgf.fields.field_file import read_field_file
from dualgf.learned.policy import load_policy
from dualgf.shipped import shipped_field_path, shipped_policy_path

#: Values a careless or hostile edit puts in a key.
BAD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
QUICK = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _named(err: BaseException, path: Path) -> None:
    assert isinstance(err, DualGFError), f"{type(err).__name__}: {err}"
    assert str(path) in str(err), str(err)


FIELD_META, FIELD_TENSORS = read_field_file(shipped_field_path("navigation-static", "support"))


@QUICK
@given(key=st.sampled_from(sorted(FIELD_META)), value=BAD_VALUES, drop=st.booleans())
def test_field_metadata_mutated(tmp_path_factory, key, value, drop) -> None:
    meta = json.loads(json.dumps(FIELD_META))
    if drop:
        del meta[key]
    else:
        meta[key] = value
    path = tmp_path_factory.mktemp("field") / "f.safetensors"
    save_file(FIELD_TENSORS, str(path), metadata={"dualgf": json.dumps(meta)})
    try:
        load_field(path)
    except Exception as err:  # the point: which exceptions come out
        _named(err, path)


@QUICK
@given(
    key=st.sampled_from(["name", "options", "hidden_dim", "gate_width", "box_half_side"]),
    value=BAD_VALUES,
)
def test_field_network_description_mutated(tmp_path_factory, key, value) -> None:
    meta = json.loads(json.dumps(FIELD_META))
    target = meta["network"] if key in ("name", "options") else meta["network"]["options"]
    target[key] = value
    path = tmp_path_factory.mktemp("field") / "f.safetensors"
    save_file(FIELD_TENSORS, str(path), metadata={"dualgf": json.dumps(meta)})
    try:
        field = load_field(path)
    except Exception as err:
        _named(err, path)
        return
    # What loads plans, natively or through PyTorch.
    dualgf.plan(
        "navigation-static",
        fields=(shipped_field_path("navigation-static", "target"), field),
        num_episodes=1,
        horizon=2,
    )


@pytest.fixture(scope="module")
def examples_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("examples") / "e.npz"
    return dualgf.sample_target_examples("navigation-static", 20, seed=0).save(path)


@QUICK
@given(
    key=st.sampled_from(["format", "task", "kind", "layout", "dim", "agent_dim"]),
    value=BAD_VALUES,
    drop=st.booleans(),
)
def test_examples_metadata_mutated(tmp_path_factory, examples_file, key, value, drop) -> None:
    with np.load(examples_file, allow_pickle=False) as data:
        states, meta = data["states"], json.loads(str(data["metadata"]))
    if drop:
        meta.pop(key, None)
    else:
        meta[key] = value
    path = tmp_path_factory.mktemp("examples") / "bad.npz"
    np.savez(path, states=states, metadata=np.array(json.dumps(meta)))
    try:
        load_examples(path)
    except Exception as err:
        _named(err, path)


@pytest.mark.parametrize("content", [b"", b"garbage", b"PK\x03\x04"])
def test_damaged_examples_files(tmp_path, content) -> None:
    path = tmp_path / "e.npz"
    path.write_bytes(content)
    with pytest.raises(DualGFError) as info:
        load_examples(path)
    assert str(path) in str(info.value)
    for metadata in ("[1, 2]", "null", '"x"'):
        np.savez(path, states=np.zeros((2, 24), np.float32), metadata=np.array(metadata))
        with pytest.raises(DualGFError):
            load_examples(path)


POLICY = shipped_policy_path("targf-sac", "navigation-static")


@QUICK
@given(
    key=st.sampled_from(
        ["format", "format_version", "method", "task", "layout", "seed", "target_field"]
    ),
    value=BAD_VALUES,
)
def test_policy_metadata_mutated(tmp_path_factory, key, value) -> None:
    with zipfile.ZipFile(POLICY) as src:
        entries = {n: src.read(n) for n in src.namelist()}
    record = json.loads(entries["dualgf.json"])
    record[key] = value
    path = tmp_path_factory.mktemp("policy") / "p.zip"
    with zipfile.ZipFile(path, "w") as dst:
        for name, data in entries.items():
            dst.writestr(name, json.dumps(record) if name == "dualgf.json" else data)
    try:
        load_policy(path, method="targf-sac", task="navigation-static")
    except Exception as err:
        _named(err, path)


@pytest.mark.parametrize("record", ["[1]", "null", "3", "{"])
def test_a_policy_whose_metadata_is_not_an_object(tmp_path, record) -> None:
    path = tmp_path / "p.zip"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("dualgf.json", record)
    path.write_bytes(buffer.getvalue())
    with pytest.raises(DualGFError) as info:
        load_policy(path, method="sac", task="navigation-static")
    assert str(path) in str(info.value)
