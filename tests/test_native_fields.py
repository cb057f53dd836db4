"""The native evaluator of the Navigation networks (dualgf.fields.native); the ball networks' in
tests/test_native_balls.py."""

from __future__ import annotations

import copy
import json
import os

import numpy as np
import pytest
import torch

import dualgf
from dualgf import _core
from dualgf.errors import (
    DTypeError,
    FieldFileError,
    InvalidInputError,
    ShapeError,
    UnsupportedError,
)
from dualgf.examples import sample_support_examples
from dualgf.families.navigation.networks import (
    NAVIGATION_GATE_WIDTH,
    navigation_box_half_side,
    navigation_free_space,
    navigation_target_std,
)
from dualgf.fields import build_network, export_field, load_field
from dualgf.fields.native import (
    NATIVE_TOLERANCE,
    max_relative_difference,
    native_fields,
    network_parameters,
    probe_states,
)
from dualgf.fields.sde import marginal_std_tensor
from dualgf.shipped import load_shipped_fields

NAV_LAYOUT = "*agent:2,goal:2,obstacle0:5,obstacle1:5,obstacle2:5,obstacle3:5"


def network_description(field) -> dict:
    """What the core builds a native network from: the field's metadata and weights."""
    return {"metadata": field.metadata, "parameters": network_parameters(field)}


def options(description: dict) -> dict:
    """The network options of a description (to edit)."""
    return description["metadata"]["network"]["options"]


def native_pair(target: dict, support: dict) -> _core.NativeFields:
    return _core.NativeFields(
        json.dumps(target["metadata"]),
        target["parameters"],
        json.dumps(support["metadata"]),
        support["parameters"],
    )


@pytest.fixture(scope="module")
def shipped():
    target, support = load_shipped_fields("navigation-static")
    return target, support, native_fields(target, support)


def _float64_reference(field, states: np.ndarray) -> np.ndarray:
    module = copy.deepcopy(field.module).double()
    t = torch.full((len(states),), field.t, dtype=torch.float64)
    with torch.no_grad():
        return module(torch.from_numpy(states).double(), t).numpy()


def test_shipped_fields_agree_with_pytorch_on_10000_states(shipped) -> None:
    target, support, native = shipped
    assert isinstance(native, _core.NativeFields)
    states = probe_states(target.dim, 10_000, seed=123)
    assert max_relative_difference(native, target, support, states=states) <= NATIVE_TOLERANCE
    # Against a float64 evaluation of the same networks the native error is no larger than
    # PyTorch's own float32 error (the absolute floor of both, see the module doc).
    exact = np.concatenate([_float64_reference(f, states) for f in (target, support)], axis=1)
    with torch.inference_mode():
        scripted = np.concatenate([target(states), support(states)], axis=1)
    native_err = np.abs(native(states) - exact)
    script_err = np.abs(scripted - exact)
    assert native_err.max() <= 2.0 * script_err.max()
    assert np.sqrt((native_err**2).mean()) <= 1.5 * np.sqrt((script_err**2).mean())


def test_a_row_gives_the_same_bits_in_any_batch(shipped) -> None:
    target, _, native = shipped
    states = probe_states(target.dim, 300, seed=5)
    whole = native(states)
    for i in (0, 63, 64, 299):
        np.testing.assert_array_equal(native(states[i : i + 1]), whole[i : i + 1])


def test_networks_the_core_does_not_implement_stay_python_callbacks(tmp_path) -> None:
    from dualgf.families.navigation.networks import NavigationScoreNet
    from dualgf.fields import register_network

    class Scaled(NavigationScoreNet):
        NETWORK_NAME = "test-scaled-navigation"

        def forward(self, states: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            return super().forward(states, t) * 0.5

    register_network("test-scaled-navigation")(
        lambda layout, kind, **o: Scaled.from_layout(layout, kind, **o)
    )
    torch.manual_seed(0)
    fields = [
        _navigation_field(Scaled.from_layout(NAV_LAYOUT, kind, hidden_dim=8), tmp_path / k, kind)
        for kind, k in (("target", "t.safetensors"), ("support", "s.safetensors"))
    ]
    assert native_fields(*fields) is None
    result = dualgf.plan("navigation-static", fields=fields, num_episodes=2, horizon=3, seed=0)
    assert result.info["field_backend"] == "callbacks"
    with pytest.raises(UnsupportedError, match="no native evaluator"):
        dualgf.plan(
            "navigation-static", fields=fields, num_episodes=1, horizon=2, field_backend="native"
        )


def _navigation_field(net: torch.nn.Module, path, kind: str):
    """``net`` written as a Navigation field file of the shipped layout and loaded back."""
    return load_field(
        export_field(
            net, path, task="navigation", kind=kind, layout=NAV_LAYOUT, agent_dim=2, dim=24
        )
    )


def _native_agreeing_on_probes(fields: list) -> tuple[_core.NativeFields, np.ndarray]:
    """The native pair of ``fields``, checked against PyTorch on 4000 probe states."""
    native = native_fields(*fields)
    assert isinstance(native, _core.NativeFields)
    states = probe_states(24, 4000, seed=9)
    assert max_relative_difference(native, *fields, states=states) <= NATIVE_TOLERANCE
    return native, states


def test_the_box_network_runs_natively_and_agrees_with_pytorch(tmp_path) -> None:
    layout = NAV_LAYOUT
    fields = []
    for kind in ("target", "support"):
        torch.manual_seed(1)
        net = build_network("navigation-box-mlp", layout, kind, hidden_dim=32).eval()
        fields.append(_navigation_field(net, tmp_path / f"{kind}.safetensors", kind))
    description = network_description(fields[1])
    assert options(description)["box_half_side"] == pytest.approx(navigation_box_half_side())
    _native_agreeing_on_probes(fields)
    # Without the box features the same parameters do not fit the network.
    plain = copy.deepcopy(description)
    options(plain)["box_half_side"] = None
    with pytest.raises(FieldFileError, match=r"obstacle_encoder\.0\.weight"):
        native_pair(network_description(fields[0]), plain)


def test_the_gated_network_runs_natively_and_agrees_with_pytorch(tmp_path) -> None:
    fields = []
    for kind, name in (("target", "navigation-box-mlp"), ("support", "navigation-gated-mlp")):
        torch.manual_seed(2)
        net = build_network(name, NAV_LAYOUT, kind, hidden_dim=16).eval()
        fields.append(_navigation_field(net, tmp_path / f"{kind}.safetensors", kind))
    description = network_description(fields[1])
    radius, extent = options(description)["boundary_gate"]
    assert (radius, extent) == pytest.approx(navigation_free_space())
    assert options(description)["gate_width"] == pytest.approx(NAVIGATION_GATE_WIDTH)
    assert options(network_description(fields[0]))["boundary_gate"] is None
    native = native_fields(*fields)
    assert isinstance(native, _core.NativeFields)
    # Free states (where the gate is at work) and probes (mostly outside the free space).
    free = sample_support_examples(num_layouts=4, per_layout=500, seed=4).states
    for states in (free, probe_states(24, 4000, seed=9)):
        assert max_relative_difference(native, *fields, states=states) <= NATIVE_TOLERANCE
    # The gate is part of the arithmetic: without it the same parameters give other scores.
    ungated = copy.deepcopy(description)
    options(ungated)["boundary_gate"] = None
    plain = native_pair(network_description(fields[0]), ungated)
    assert np.abs(plain(free) - native(free)).max() > 1e-3
    bad = copy.deepcopy(description)
    options(bad)["gate_width"] = 0.0
    with pytest.raises(FieldFileError, match="boundary_gate"):
        native_pair(network_description(fields[0]), bad)
    missing = copy.deepcopy(description)
    del options(missing)["gate_width"]
    with pytest.raises(FieldFileError, match="gate_width"):
        native_pair(network_description(fields[0]), missing)


def test_the_goal_skip_network_runs_natively_and_agrees_with_pytorch(tmp_path) -> None:
    fields = []
    for kind, name in (("target", "navigation-goal-mlp"), ("support", "navigation-gated-mlp")):
        torch.manual_seed(3)
        net = build_network(name, NAV_LAYOUT, kind, hidden_dim=16).eval()
        if kind == "target":
            with torch.no_grad():  # an untrained gain is small: make the skip count
                net.goal_gain.bias.fill_(3.0)
        fields.append(_navigation_field(net, tmp_path / f"{kind}.safetensors", kind))
    description = network_description(fields[0])
    assert options(description)["goal_skip"] is True
    assert options(network_description(fields[1]))["goal_skip"] is False
    native, states = _native_agreeing_on_probes(fields)
    # The skip is part of the arithmetic; without its flag its parameters are not read.
    skipless = copy.deepcopy(description)
    options(skipless)["goal_skip"] = False
    plain = native_pair(skipless, network_description(fields[1]))
    assert np.abs(plain(states) - native(states)).max() > 1e-2
    # A support network has no goal gain to read.
    support = copy.deepcopy(network_description(fields[1]))
    options(support)["goal_skip"] = True
    with pytest.raises(FieldFileError, match="goal_gain"):
        native_pair(description, support)
    with pytest.raises(InvalidInputError, match="goal_skip needs a target network"):
        build_network("navigation-mlp", NAV_LAYOUT, "support", goal_skip=True)


def test_the_posterior_gated_target_runs_natively_and_gates_its_mlp_at_the_posterior_mean(
    tmp_path,
) -> None:
    fields, nets = [], []
    for kind in ("target", "support"):
        torch.manual_seed(4)
        net = build_network("navigation-posterior-gated-mlp", NAV_LAYOUT, kind, hidden_dim=16)
        net = net.eval()
        if kind == "target":
            with torch.no_grad():  # an untrained gain is small: make the skip count
                net.goal_gain.bias.fill_(3.0)
        nets.append(net)
        fields.append(_navigation_field(net, tmp_path / f"{kind}.safetensors", kind))
    description = network_description(fields[0])
    assert options(description)["posterior_gate"] == pytest.approx(navigation_target_std())
    assert options(network_description(fields[1]))["posterior_gate"] is None
    native, _ = _native_agreeing_on_probes(fields)
    free = sample_support_examples(num_layouts=4, per_layout=500, seed=4).states.copy()
    rng = np.random.default_rng(0)
    free[:, 2:4] = free[:, :2] + rng.normal(0.0, 0.3, size=(len(free), 2))  # goals near
    assert max_relative_difference(native, *fields, states=free) <= NATIVE_TOLERANCE
    # The score is the MLP's part times the gate read at the posterior mean m (width c τ),
    # plus the goal skip k(t) (g − s_a): both parts of the same network, taken apart.
    net = nets[0]
    mlp_only = copy.deepcopy(net)
    mlp_only.posterior_gate = mlp_only.boundary_gate = False
    with torch.no_grad():
        mlp_only.goal_gain.weight.zero_()
        mlp_only.goal_gain.bias.zero_()
        states = torch.from_numpy(free)
        t = torch.full((len(free),), fields[0].t)
        std = marginal_std_tensor(t, net.sigma)[:, None]
        variance, target = std * std, net.target_variance
        mean = (variance * states[:, 2:4] + target * states[:, :2]) / (target + variance)
        tau = torch.sqrt(target * variance / (target + variance))
        u = net._clearance_at(mean, states) / (net.gate_width * tau)
        gate = torch.exp(-0.5 * u * u)
        skip = net.goal_gain(net.time_embed(t)) * (states[:, 2:4] - states[:, :2])
        expected = (mlp_only(states, t) * gate + skip / (std + net.std_eps)).numpy()
    assert 0.05 < float((gate < 0.1).float().mean()) < 0.95  # both kinds of states drawn
    np.testing.assert_allclose(fields[0](free), expected, rtol=1e-4, atol=1e-4)
    # The flag is part of the arithmetic.
    ungated = copy.deepcopy(description)
    options(ungated)["posterior_gate"] = None
    plain = native_pair(ungated, network_description(fields[1]))
    assert np.abs(plain(free) - native(free)).max() > 1e-3
    with pytest.raises(InvalidInputError, match="posterior_gate needs"):
        build_network("navigation-gated-mlp", NAV_LAYOUT, "target", posterior_gate=0.1)
    with pytest.raises(InvalidInputError, match="posterior_gate must be a positive"):
        build_network("navigation-posterior-gated-mlp", NAV_LAYOUT, "target", posterior_gate=0)


def test_the_posterior_mean_target_runs_natively_and_reads_the_boxes_from_m_alone(
    tmp_path,
) -> None:
    fields = []
    for kind in ("target", "support"):
        torch.manual_seed(5)
        net = build_network("navigation-posterior-mlp", NAV_LAYOUT, kind, hidden_dim=16).eval()
        if kind == "target":
            assert net.posterior_inputs and net.goal_encoder is None
            with torch.no_grad():
                net.goal_gain.bias.fill_(3.0)
        fields.append(_navigation_field(net, tmp_path / f"{kind}.safetensors", kind))
    assert options(network_description(fields[0]))["posterior_inputs"] is True
    assert options(network_description(fields[1]))["posterior_inputs"] is False
    native, _ = _native_agreeing_on_probes(fields)
    free = sample_support_examples(num_layouts=4, per_layout=500, seed=4).states.copy()
    rng = np.random.default_rng(1)
    free[:, 2:4] = free[:, :2] + rng.normal(0.0, 0.3, size=(len(free), 2))
    assert max_relative_difference(native, *fields, states=free) <= NATIVE_TOLERANCE
    # Moving the agent by δ and the goal by −δ σ_tar² / σ(t)² keeps the posterior mean m:
    # what the score has beyond the goal skip, σ(t) Φ − k (g − s_a), is the same.
    net = fields[0].module
    t = torch.full((len(free),), fields[0].t)
    with torch.no_grad():
        std = float(marginal_std_tensor(t[:1], net.sigma)[0])
        k = float(net.goal_gain(net.time_embed(t[:1]))[0, 0])
    moved = free.copy()
    delta = rng.normal(0.0, 0.05, size=(len(free), 2)).astype(np.float32)
    moved[:, :2] += delta
    moved[:, 2:4] -= delta * net.target_variance / std**2

    def beyond_skip(states: np.ndarray) -> np.ndarray:
        score = fields[0](states).astype(np.float64) * (std + net.std_eps)
        return score - k * (states[:, 2:4] - states[:, :2])

    np.testing.assert_allclose(beyond_skip(moved), beyond_skip(free), atol=2e-4)
    assert np.abs(fields[0](moved) - fields[0](free)).max() > 1e-2  # the skip did change
    described = copy.deepcopy(network_description(fields[0]))
    options(described)["posterior_gate"] = None
    with pytest.raises(FieldFileError, match="posterior inputs need the posterior gate"):
        native_pair(described, network_description(fields[1]))
    with pytest.raises(InvalidInputError, match="posterior_inputs needs posterior_gate"):
        build_network("navigation-goal-mlp", NAV_LAYOUT, "target", posterior_inputs=True)


def test_a_changed_network_of_the_same_name_is_not_taken_for_the_shipped_one(shipped) -> None:
    target, support, _ = shipped
    # Same name and parameters, other options: other arithmetic.
    description = network_description(target)
    described = copy.deepcopy(description)
    options(described)["box_half_side"] = None  # reads the boxes without their offsets
    options(described)["boundary_gate"] = None  # (the gates need them ...
    options(described)["posterior_gate"] = None  # ... the posterior gate the gate,
    options(described)["posterior_inputs"] = False  # and reading m the posterior gate)
    with pytest.raises(FieldFileError, match=r"obstacle_encoder\.0\.weight"):
        native_pair(described, network_description(support))

    class Shifted(torch.nn.Module):
        def __init__(self, inner: torch.nn.Module) -> None:
            super().__init__()
            self.inner = inner

        def forward(self, states: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            return self.inner(states, t) * 1.01

    edited = copy.copy(target)
    object.__setattr__(edited, "_module", Shifted(target.module))
    assert native_fields(edited, support) is None  # not the registered network at all
    native = native_pair(network_description(target), network_description(support))
    assert max_relative_difference(native, edited, support) > NATIVE_TOLERANCE


def test_plan_uses_the_native_path_by_default_and_reruns_bit_identically() -> None:
    kwargs = dict(planner="dualgf", num_episodes=8, seed=3, horizon=40)
    first = dualgf.plan("navigation-static", **kwargs)
    again = dualgf.plan("navigation-static", **kwargs)
    assert first.info["field_backend"] == "native"
    np.testing.assert_array_equal(first.states, again.states)
    python = dualgf.plan("navigation-static", field_backend="python", **kwargs)
    assert python.info["field_backend"] == "callbacks"
    # The same fields to float32 rounding: the first steps coincide to rounding.
    np.testing.assert_allclose(first.states[:5], python.states[:5], atol=1e-4)


def test_dualgf_plus_runs_on_the_native_path() -> None:
    result = dualgf.plan("navigation-dynamic", planner="dualgf-plus", num_episodes=4, horizon=30)
    assert result.info["field_backend"] == "native"
    assert np.isfinite(result.states).all()


def test_bad_input_is_named(shipped) -> None:
    target, support, native = shipped
    with pytest.raises(InvalidInputError, match="field_backend"):
        dualgf.plan("navigation-static", field_backend="gpu")
    with pytest.raises(DTypeError, match="float32"):
        native(np.zeros((2, target.dim), dtype=np.float64))
    with pytest.raises(ShapeError):
        native(np.zeros((2, target.dim + 1), dtype=np.float32))
    with pytest.raises(UnsupportedError, match="ScoreFields"):
        dualgf.plan(
            "navigation-static",
            fields=(lambda s: np.zeros((len(s), 2), np.float32),) * 2,
            field_backend="native",
        )
    description = network_description(target)
    other = network_description(support)
    broken = copy.deepcopy(description)
    del broken["parameters"]["fusion.2.bias"]
    with pytest.raises(FieldFileError, match=r"fusion\.2\.bias"):
        native_pair(broken, other)
    broken = copy.deepcopy(description)
    broken["parameters"]["fusion.0.weight"] = broken["parameters"]["fusion.0.weight"][:, :-1].copy()
    with pytest.raises(FieldFileError, match=r"fusion\.0\.weight"):
        native_pair(broken, other)
    broken = copy.deepcopy(description)
    broken["parameters"]["fusion.2.bias"] = np.full(
        broken["parameters"]["fusion.2.bias"].shape, np.nan, np.float32
    )
    with pytest.raises(FieldFileError, match="non-finite"):
        native_pair(broken, other)
    for key, value in (("agent_dim", "two"), ("t", 5.0), ("sigma", 1.0), ("network", None)):
        broken = copy.deepcopy(description)
        broken["metadata"][key] = value
        with pytest.raises(FieldFileError, match=key):
            native_pair(broken, other)
    with pytest.raises(FieldFileError, match="JSON"):
        _core.NativeFields("{", {}, json.dumps(other["metadata"]), other["parameters"])
    broken = copy.deepcopy(description)
    broken["parameters"]["fusion.2.bias"] = broken["parameters"]["fusion.2.bias"].astype(np.float64)
    with pytest.raises(FieldFileError, match="float32"):
        native_pair(broken, other)


def _resident_mb() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs Linux's /proc")
@pytest.mark.parametrize(("backend", "loads"), [("auto", 60), ("python", 200)])
def test_memory_stays_flat_however_many_fields_are_loaded_by_path(backend, loads) -> None:
    """Loading fields by path in a loop keeps nothing per call (the TorchScript path froze a
    fused module per construction: +3.4 MB a call). Fewer loads on the native path, whose
    agreement probe makes each call dearer."""
    from dualgf.shipped import shipped_field_path

    paths = tuple(str(shipped_field_path("navigation-static", k)) for k in ("target", "support"))

    def once() -> None:
        dualgf.plan(
            "navigation-static", fields=paths, num_episodes=1, horizon=2, field_backend=backend
        )

    for _ in range(10):  # warm-up: allocator pools, lazy imports
        once()
    before = _resident_mb()
    for _ in range(loads):
        once()
    assert _resident_mb() - before < 20.0
