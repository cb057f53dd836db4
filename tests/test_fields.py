"""Tests of dualgf.fields: SDE, DSM loss, network, training, checkpoints, field files."""

from __future__ import annotations

import json
import math
import os
import types
from pathlib import Path

import numpy as np
import pytest
import torch

from dualgf.errors import (
    DTypeError,
    DualGFError,
    FieldFileError,
    InvalidInputError,
    NonFiniteError,
    ShapeError,
)
from dualgf.families.navigation.networks import (
    NavigationScoreNet,
    box_offset,
    navigation_box_half_side,
    navigation_free_space,
)
from dualgf.fields import (
    FIELD_T,
    SIGMA,
    ScoreField,
    build_network,
    diffusion,
    dsm_loss_with_noise,
    export_field,
    load_field,
    marginal_std,
    read_field_metadata,
    sample_noise,
    train_field,
    train_field_from_examples,
)
from dualgf.fields.constants import T_EPS

NAV_LAYOUT = "agent:2,goal:2,obstacle0:5,obstacle1:5,obstacle2:5,obstacle3:5"
# A smaller layout for the training tests: same network structure, less compute.
SMALL_LAYOUT = "*agent:2,goal:2,obstacle0:5,obstacle1:5"


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Keep CPU use modest and timings stable; restore the thread count afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _gaussian_examples(
    n: int, rng: np.random.Generator, std: float, num_obstacles: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Agent ~ N(m, std² I) with the mean m stored in the goal slot; obstacles are noise."""
    mean = rng.uniform(-0.8, 0.8, (n, 2))
    agent = mean + std * rng.standard_normal((n, 2))
    obstacles = rng.uniform(-1.0, 1.0, (n, 5 * num_obstacles))
    return np.concatenate([agent, mean, obstacles], axis=1).astype(np.float32), mean


def _random_states(n: int, dim: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, dim)).astype(np.float32)


def _tiny_run(states: np.ndarray | None = None, **overrides):
    if states is None:
        states, _ = _gaussian_examples(1000, np.random.default_rng(3), 0.1)
    kwargs = dict(
        agent_dim=2,
        task="navigation",
        kind="target",
        layout=SMALL_LAYOUT,
        seed=7,
        steps=40,
        batch_size=128,
        hidden_dim=32,
        eval_every=10,
        progress=False,
    )
    kwargs.update(overrides)
    return train_field(states, **kwargs)


@pytest.fixture(scope="module")
def nav_field_file(tmp_path_factory) -> tuple[Path, NavigationScoreNet]:
    torch.manual_seed(0)
    model = NavigationScoreNet.from_layout(NAV_LAYOUT, "target").eval()
    path = tmp_path_factory.mktemp("fields") / "target.safetensors"
    export_field(
        model,
        path,
        task="navigation",
        kind="target",
        layout=NAV_LAYOUT,
        agent_dim=2,
        dim=24,
        extra={"note": "test"},
    )
    return path, model


# --- (a) SDE ---------------------------------------------------------------------


def test_marginal_std_values():
    assert marginal_std(0.01) == pytest.approx(0.1016, abs=1e-3)
    assert marginal_std(1.0) == pytest.approx(9.845, abs=1e-3)
    assert marginal_std(1e-3) == pytest.approx(0.0317, abs=1e-3)
    t = torch.tensor([1e-3, 0.01, 0.1, 1.0], dtype=torch.float64)
    expected = torch.sqrt((SIGMA ** (2 * t) - 1) / (2 * math.log(SIGMA)))
    torch.testing.assert_close(marginal_std(t), expected)
    assert diffusion(0.5) == pytest.approx(5.0)
    torch.testing.assert_close(diffusion(torch.tensor([0.0, 1.0])), torch.tensor([1.0, 25.0]))


# --- DSM loss --------------------------------------------------------------------


def test_dsm_loss_of_the_exact_score_matches_its_expectation():
    """For s_a ~ N(m, s²I) and the exact score, E[loss | t] = d_a · s² / (s² + σ(t)²)."""
    rng = np.random.default_rng(0)
    std, t_value, n = 0.1, 0.05, 200_000
    states = torch.from_numpy(_gaussian_examples(n, rng, std)[0])
    var = std**2 + marginal_std(t_value) ** 2

    def exact_score(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return -(x[:, :2] - x[:, 2:4]) / var

    gen = torch.Generator().manual_seed(0)
    _, z = sample_noise(n, 2, gen)
    t = torch.full((n,), t_value)
    loss = dsm_loss_with_noise(exact_score, states, t, z).item()
    assert loss == pytest.approx(2 * std**2 / var, rel=0.02)
    # A wrong score (ignoring the data spread) has a clearly larger loss.
    wrong = dsm_loss_with_noise(lambda x, t: -(x[:, :2] - x[:, 2:4]) / var * 2, states, t, z)
    assert wrong.item() > 1.5 * loss


def test_dsm_loss_perturbs_only_the_agent_part():
    seen = {}

    def spy(x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        seen["x"] = x
        return torch.zeros(x.shape[0], 2)

    states = torch.from_numpy(_random_states(64, 14))
    t, z = sample_noise(64, 2, torch.Generator().manual_seed(1))
    dsm_loss_with_noise(spy, states, t, z)
    torch.testing.assert_close(seen["x"][:, 2:], states[:, 2:], rtol=0, atol=0)
    assert not torch.equal(seen["x"][:, :2], states[:, :2])


# --- network ---------------------------------------------------------------------


def test_network_shapes_and_invariances():
    torch.manual_seed(0)
    states = torch.from_numpy(_random_states(16, 24))
    t = torch.rand(16) * 0.5 + 0.01
    for kind in ("target", "support"):
        net = NavigationScoreNet.from_layout(NAV_LAYOUT, kind).eval()
        out = net(states, t)
        assert out.shape == (16, 2)
        # Permuting the obstacles leaves the score unchanged.
        blocks = states[:, 4:].reshape(16, 4, 5)[:, [2, 0, 3, 1]].reshape(16, 20)
        permuted = torch.cat([states[:, :4], blocks], dim=1)
        torch.testing.assert_close(net(permuted, t), out, rtol=1e-5, atol=1e-5)
        # The support net ignores the goal; the target net does not.
        moved_goal = states.clone()
        moved_goal[:, 2:4] = -moved_goal[:, 2:4]
        same = torch.allclose(net(moved_goal, t), out)
        assert same == (kind == "support")
    with pytest.raises(InvalidInputError, match="segment"):
        NavigationScoreNet.from_layout("agent:2,wall:4", "target")


def test_box_offsets_are_the_offset_from_the_squares_nearest_point():
    # A square of half side 0.2 turned by 30°; points given in its frame.
    yaw = math.radians(30.0)
    sin, cos = torch.tensor([[math.sin(yaw)]]), torch.tensor([[math.cos(yaw)]])
    half = torch.tensor([[0.2]])
    cases = {  # box-frame point -> box-frame offset from the nearest point
        (0.5, 0.1): (0.3, 0.0),  # beside a face
        (-0.5, -0.6): (-0.3, -0.4),  # off a corner
        (0.1, -0.05): (0.0, 0.0),  # inside
    }
    for (bx, by), (ex, ey) in cases.items():
        got = box_offset(torch.tensor([[bx]]), torch.tensor([[by]]), half, sin, cos, 1e-12)[0]
        world = (cos * ex - sin * ey, sin * ex + cos * ey)
        torch.testing.assert_close(got[:2], torch.tensor([float(world[0]), float(world[1])]))
        torch.testing.assert_close(got[2], torch.tensor(math.hypot(ex, ey)), atol=1e-6, rtol=0)


def test_the_box_network_reads_the_sides_and_refuses_layouts_without_them():
    torch.manual_seed(0)
    net = build_network("navigation-box-mlp", NAV_LAYOUT, "support", hidden_dim=16).eval()
    base, slope = navigation_box_half_side()
    assert (net.half_side_base, net.half_side_slope) == (base, slope)
    # The side encoding maps [0.02, 0.06] m onto [-1, 1] (config.rs), in units of 0.11 m.
    assert base - slope == pytest.approx(0.01 / 0.11) and base + slope == pytest.approx(0.03 / 0.11)
    plain = NavigationScoreNet.from_layout(NAV_LAYOUT, "support", hidden_dim=16)
    assert not plain.box_offsets
    widths = [m.obstacle_encoder[0].in_features for m in (net, plain)]
    assert widths[0] == widths[1] + 3  # the offset (2) and its length
    with pytest.raises(InvalidInputError, match="box_half_side needs"):
        NavigationScoreNet.from_layout("agent:2,obstacle0:4", "support", box_half_side=(0.1, 0.1))
    with pytest.raises(InvalidInputError, match="finite"):
        NavigationScoreNet.from_layout(NAV_LAYOUT, "support", box_half_side=(math.nan, 0.1))


def test_the_gated_network_reads_the_clearance_and_vanishes_in_the_open():
    from dualgf.examples import sample_support_examples
    from dualgf.families.navigation.exact import clearance

    torch.manual_seed(0)
    net = build_network("navigation-gated-mlp", "*" + NAV_LAYOUT, "support", hidden_dim=16)
    radius, extent = navigation_free_space()
    # The agent centre's free square is the arena less the radius: [-1, 1]² normalised.
    assert radius == pytest.approx(0.015 / 0.11) and extent == pytest.approx(1.0)
    states = sample_support_examples(num_layouts=4, per_layout=300, seed=5).states
    scale = 0.11
    got = net._clearance(torch.from_numpy(states))[:, 0].detach().numpy() * scale
    np.testing.assert_allclose(got, clearance(states), atol=1e-6)
    # Noisy states inside a box or past a wall read 0, where the gate is open.
    noisy = states + np.random.default_rng(1).normal(0, 0.3, states.shape).astype(np.float32)
    noisy[:, 2:] = states[:, 2:]
    inside = net._clearance(torch.from_numpy(noisy))[:, 0].detach().numpy() * scale
    np.testing.assert_allclose(inside, np.maximum(clearance(noisy), 0.0), atol=1e-6)
    # The output is the ungated network's times exp(−(u/c)²/2).
    t = torch.full((len(states),), 0.01)
    with torch.no_grad():
        gated = net(torch.from_numpy(states), t)
        net.boundary_gate = False
        plain = net(torch.from_numpy(states), t)
        net.boundary_gate = True
    u = torch.from_numpy(got / scale)[:, None] / (net.gate_width * marginal_std(0.01))
    torch.testing.assert_close(gated, plain * torch.exp(-0.5 * u * u), rtol=1e-5, atol=1e-7)


def test_the_gate_is_checked():
    with pytest.raises(InvalidInputError, match="boundary_gate needs box_half_side"):
        NavigationScoreNet.from_layout(NAV_LAYOUT, "support", boundary_gate=(0.1, 1.0))
    box = navigation_box_half_side()
    for bad in ((math.nan, 1.0), (0.1, 0.0)):
        with pytest.raises(InvalidInputError, match="boundary_gate must be"):
            NavigationScoreNet.from_layout(
                NAV_LAYOUT, "support", box_half_side=box, boundary_gate=bad
            )
    for bad in (0.0, -1.0, math.inf, True, "2"):
        with pytest.raises(InvalidInputError, match="gate_width"):
            NavigationScoreNet.from_layout(
                NAV_LAYOUT, "support", box_half_side=box, boundary_gate=(0.1, 1.0), gate_width=bad
            )


@pytest.mark.parametrize(
    "name", ["navigation-mlp", "navigation-gated-mlp", "navigation-posterior-mlp"]
)
def test_a_field_file_rebuilds_the_network_from_its_name_and_options(tmp_path, name):
    """Format 2 stores weights and the registry name with every constructor option
    resolved: the loaded network gives the very same outputs, in a process whose task
    configuration could have other defaults."""
    torch.manual_seed(3)
    layout = "*" + NAV_LAYOUT
    net = build_network(name, layout, "target", hidden_dim=16).eval()
    path = export_field(
        net,
        tmp_path / "f.safetensors",
        task="navigation",
        kind="target",
        layout=layout,
        agent_dim=2,
        dim=24,
    )
    meta = read_field_metadata(path)
    assert meta["network"] == {"name": name, "options": net.options()}
    assert meta["format_version"] == 2
    field = load_field(path)
    states = _random_states(32, 24)
    with torch.inference_mode():
        expected = net(torch.from_numpy(states), torch.full((32,), FIELD_T)).numpy()
    np.testing.assert_array_equal(field(states), expected)
    # Training after loading does not touch the loaded copy (frozen parameters).
    assert not any(p.requires_grad for p in field.module.parameters())


# --- (b) learning a known score ----------------------------------------------------

# With the paper's t ~ U(1e-5, 1), only ~1% of the training samples have t <= 0.01, so a
# CPU test of a few hundred steps resolves the score at t = 0.1 well (relative error
# ~0.14) but at FIELD_T = 0.01 only roughly (~0.55 after 300 steps, ~0.24 after 800).
# So the paper setting is checked at t = 0.1, and FIELD_T itself with training times
# restricted to t ~ U(1e-5, 0.2) (``t_max``; error ~0.15 after 300 steps).
SCORE_TOLERANCE = 0.25  # relative L2 error of the score on held-out points


def _score_error(field: ScoreField, rng: np.random.Generator, std: float, t: float) -> float:
    n = 4000
    states, mean = _gaussian_examples(n, rng, 0.0)
    var = std**2 + marginal_std(t) ** 2
    # Held-out points drawn from the perturbed distribution p_t itself.
    states[:, :2] = (mean + math.sqrt(var) * rng.standard_normal((n, 2))).astype(np.float32)
    exact = -(states[:, :2] - mean) / var
    learned = field.evaluate(states, t)
    return float(np.linalg.norm(learned - exact) / np.linalg.norm(exact))


@pytest.mark.parametrize(
    ("t_max", "t_min", "t_check"),
    [(1.0, T_EPS, 0.1), (0.2, T_EPS, FIELD_T), (FIELD_T, FIELD_T, FIELD_T)],
)
def test_dsm_training_recovers_gaussian_score(tmp_path, t_max, t_min, t_check):
    """s_a ~ N(m, 0.1² I) with m in the goal slot: the score of p_t is −(x − m)/(s² + σ(t)²).
    The last case trains at the one level the planner reads (``t_min = t_max``)."""
    std = 0.1
    states, _ = _gaussian_examples(20_000, np.random.default_rng(0), std)
    common = dict(
        agent_dim=2,
        task="gauss",
        kind="target",
        layout=SMALL_LAYOUT,
        seed=0,
        t_max=t_max,
        t_min=t_min,
    )
    # A larger learning rate than the reference 2e-4, so that a short run converges.
    result = train_field(
        states,
        **common,
        steps=300,
        batch_size=512,
        hidden_dim=64,
        lr=2e-3,
        eval_every=50,
        progress=False,
    )
    untrained = train_field(states, **common, steps=1, hidden_dim=64, lr=1e-12, progress=False)
    assert result.steps_done == 300 and len(result.train_losses) == 300
    assert result.config["t_eps"] == t_min
    held = [loss for _, loss in result.held_out_losses]
    assert len(held) == 6
    if t_min < t_max:  # at one level the loss is mostly the noise's own variance
        assert held[-1] < held[0]

    rng = np.random.default_rng(1)
    error = _score_error(load_field(result.export(tmp_path / "g.pt")), rng, std, t_check)
    baseline = _score_error(load_field(untrained.export(tmp_path / "u.pt")), rng, std, t_check)
    assert error < SCORE_TOLERANCE, f"relative score error {error:.3f} at t={t_check}"
    assert baseline > 2 * SCORE_TOLERANCE, f"untrained net already has error {baseline:.3f}"


# --- (c) TorchScript round trip ----------------------------------------------------


def test_export_load_round_trip(nav_field_file):
    path, model = nav_field_file
    field = load_field(path, task="navigation", kind="target", layout=NAV_LAYOUT)
    assert (field.task, field.kind, field.layout) == ("navigation", "target", NAV_LAYOUT)
    assert (field.t, field.agent_dim, field.dim, field.sigma) == (FIELD_T, 2, 24, SIGMA)
    assert field.metadata["extra"] == {"note": "test"}
    assert field.metadata["format_version"] == 2
    assert read_field_metadata(path)["kind"] == "target"

    states = _random_states(257, 24)
    before = states.copy()
    out = field(states)
    assert out.dtype == np.float32 and out.shape == (257, 2) and out.flags.c_contiguous
    np.testing.assert_array_equal(states, before)
    with torch.inference_mode():
        expected = model(torch.from_numpy(states), torch.full((257,), FIELD_T)).numpy()
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(field(states[:1]), expected[:1], rtol=0, atol=1e-6)
    with torch.inference_mode():
        at_half = model(torch.from_numpy(states), torch.full((257,), 0.5)).numpy()
    np.testing.assert_allclose(field.evaluate(states, 0.5), at_half, rtol=0, atol=1e-6)


def test_training_result_export_records_training_info(tmp_path):
    result = _tiny_run(steps=3)
    field = load_field(result.export(tmp_path / "t.pt", extra={"run": "x"}))
    info = field.metadata["extra"]["training"]
    assert info["steps"] == 3 and info["seed"] == 7 and info["layout"] == SMALL_LAYOUT
    assert field.metadata["extra"]["run"] == "x"
    json.dumps(field.metadata)  # stays JSON


# --- (d) refusing the wrong file -----------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "values"),
    [
        ({"task": "tracking"}, ("navigation", "tracking")),
        ({"kind": "support"}, ("target", "support")),
        ({"layout": SMALL_LAYOUT}, (NAV_LAYOUT, SMALL_LAYOUT)),
    ],
)
def test_load_field_refuses_another_task_kind_or_layout(nav_field_file, kwargs, values):
    path, _ = nav_field_file
    with pytest.raises(FieldFileError) as info:
        load_field(path, **kwargs)
    for value in values:
        assert repr(value) in str(info.value)


def _safetensors_file(path: Path, metadata: dict | None, tensors: dict | None = None) -> Path:
    from safetensors.numpy import save_file

    tensors = {"w": np.zeros(2, np.float32)} if tensors is None else tensors
    save_file(tensors, str(path), metadata=metadata)
    return path


def test_load_field_refuses_non_field_files(tmp_path, nav_field_file):
    import pickle
    import zipfile

    marker = tmp_path / "ran"
    pickle_file = tmp_path / "state.safetensors"
    torch.save({"w": torch.zeros(2)}, pickle_file)  # a torch pickle (zip) renamed
    planted = tmp_path / "planted.safetensors"

    class Payload:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    planted.write_bytes(pickle.dumps(Payload()))
    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"not a field file at all")
    truncated = tmp_path / "truncated.safetensors"
    truncated.write_bytes(nav_field_file[0].read_bytes()[:300])
    huge_header = tmp_path / "huge.safetensors"
    huge_header.write_bytes((2**62).to_bytes(8, "little") + b"{}")
    foreign = _safetensors_file(tmp_path / "foreign.safetensors", {"other": "x"})
    no_meta = _safetensors_file(tmp_path / "nometa.safetensors", None)
    zipped = tmp_path / "archive.safetensors"
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.writestr("data.pkl", b"x")
    bad = (pickle_file, planted, garbage, truncated, huge_header, foreign, no_meta, zipped)
    for path in (*bad, tmp_path):
        with pytest.raises(FieldFileError, match="not a dualgf field file") as info:
            load_field(path)
        assert str(path) in str(info.value)
    assert not marker.exists()
    with pytest.raises(FileNotFoundError):
        load_field(tmp_path / "missing.safetensors")


def _rewritten(source: Path, path: Path, edit) -> Path:
    """``source`` with its metadata edited by ``edit(meta)`` (weights unchanged)."""
    from dualgf.fields.field_file import read_field_file

    meta, tensors = read_field_file(source)
    edit(meta)
    return _safetensors_file(path, {"dualgf": json.dumps(meta)}, tensors)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m.update(t=0.0), "'t'"),
        (lambda m: m.update(t=5), "'t'"),
        (lambda m: m.update(t="x"), "'t'"),
        (lambda m: m.update(sigma=1.0), "'sigma'"),
        (lambda m: m.update(dim="abc"), "'dim'"),
        (lambda m: m.update(agent_dim=0), "'agent_dim'"),
        (lambda m: m.update(kind="other"), "'kind'"),
        (lambda m: m.update(layout="agent"), "'layout'"),
        (lambda m: m.update(format_version=1), "format_version"),
        (lambda m: m.pop("network"), "'network'"),
        (lambda m: m["network"].update(name="no-such-net"), "no-such-net"),
        (lambda m: m["network"]["options"].update(hidden_dim=7), "hidden_dim|shape"),
        (lambda m: m["network"]["options"].update(bogus=1), "bogus"),
    ],
)
def test_malformed_metadata_is_a_field_file_error_naming_the_file(
    tmp_path, nav_field_file, edit, message
):
    path = _rewritten(nav_field_file[0], tmp_path / "bad.safetensors", edit)
    with pytest.raises(FieldFileError, match=message) as info:
        load_field(path)
    assert str(path) in str(info.value)


def test_wrong_weights_are_refused_by_name(tmp_path, nav_field_file):
    from dualgf.fields.field_file import read_field_file

    meta, tensors = read_field_file(nav_field_file[0])
    name = next(iter(tensors))
    for label, edited in (
        ("missing", {k: v for k, v in tensors.items() if k != name}),
        ("shape", {**tensors, name: np.zeros((3, 3), np.float32)}),
        ("unexpected", {**tensors, "extra.weight": np.zeros(2, np.float32)}),
    ):
        path = tmp_path / f"{label}.safetensors"
        _safetensors_file(path, {"dualgf": json.dumps(meta)}, edited)
        with pytest.raises(FieldFileError, match=label) as info:
            load_field(path)
        assert str(path) in str(info.value)
    path = _safetensors_file(
        tmp_path / "f64.safetensors",
        {"dualgf": json.dumps(meta)},
        {k: v.astype(np.float64) for k, v in tensors.items()},
    )
    with pytest.raises(FieldFileError, match="dtype"):
        load_field(path)
    nan = {**tensors, name: np.full_like(tensors[name], np.nan)}
    path = _safetensors_file(tmp_path / "nan.safetensors", {"dualgf": json.dumps(meta)}, nan)
    with pytest.raises(FieldFileError, match="non-finite"):
        load_field(path)


def test_a_format_1_file_is_refused_with_the_command_that_converts_it():
    legacy = Path(__file__).parent / "data" / "legacy" / "navigation-target.pt"
    with pytest.raises(FieldFileError, match="convert-field"):
        load_field(legacy)


# --- (e) checkpoint / resume -------------------------------------------------------


def test_resume_equals_uninterrupted_training(tmp_path):
    full = _tiny_run(steps=40)
    ckpt = tmp_path / "run.ckpt"
    first = _tiny_run(steps=20, checkpoint_path=ckpt)
    assert first.steps_done == 20 and ckpt.is_file()
    resumed = _tiny_run(steps=40, checkpoint_path=ckpt, resume=True)
    assert resumed.steps_done == 40
    assert resumed.train_losses == full.train_losses
    assert resumed.held_out_losses == full.held_out_losses
    full_state, resumed_state = full.model.state_dict(), resumed.model.state_dict()
    assert full_state.keys() == resumed_state.keys()
    for key, value in full_state.items():
        assert torch.equal(value, resumed_state[key]), key
    # Resuming with another configuration is refused, naming the difference.
    with pytest.raises(InvalidInputError, match="seed"):
        _tiny_run(steps=60, seed=8, checkpoint_path=ckpt, resume=True)
    with pytest.raises(InvalidInputError, match="checkpoint_path"):
        _tiny_run(resume=True)


def test_the_posterior_target_groups_by_layout_and_is_recorded():
    from dualgf.examples import sample_support_examples

    ex = sample_support_examples("navigation-static", 20, per_layout=100, seed=0)
    runs = {
        target: _tiny_run(
            ex.states,
            kind="support",
            layout=ex.layout,
            steps=30,
            batch_size=256,
            t_max=0.02,
            score_target=target,
        )
        for target in ("sample", "posterior")
    }
    assert "score_target" not in runs["sample"].config, "older checkpoints still resume"
    assert runs["posterior"].config["score_target"] == "posterior"
    # The posterior target has far less variance: its training loss is far lower (the
    # held-out loss is Eq. 16's, with drawn noise, for both).
    sample_loss = np.mean(runs["sample"].train_losses[-10:])
    posterior_loss = np.mean(runs["posterior"].train_losses[-10:])
    assert posterior_loss < 0.5 * sample_loss, (posterior_loss, sample_loss)
    assert all(np.isfinite(runs["posterior"].train_losses))


def test_train_field_from_examples_duck_typed():
    states, _ = _gaussian_examples(300, np.random.default_rng(0), 0.1)
    examples = types.SimpleNamespace(
        states=states, agent_dim=2, task="navigation", kind="support", layout=SMALL_LAYOUT
    )
    result = train_field_from_examples(
        examples, seed=0, steps=2, batch_size=64, hidden_dim=16, progress=False
    )
    assert result.config["kind"] == "support" and result.steps_done == 2
    with pytest.raises(DTypeError, match="layout"):
        train_field_from_examples(types.SimpleNamespace(states=states), seed=0, steps=1)


# --- (f) bad inputs ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "error", "match"),
    [
        ({"kind": "targt"}, InvalidInputError, "kind"),
        ({"steps": 0}, InvalidInputError, "steps"),
        ({"batch_size": 0}, InvalidInputError, "batch_size"),
        ({"seed": -1}, InvalidInputError, "seed"),
        ({"seed": True}, DTypeError, "seed"),
        ({"seed": 1.5}, DTypeError, "seed"),
        ({"agent_dim": 3}, InvalidInputError, "agent_dim"),
        ({"agent_dim": 14}, InvalidInputError, "agent_dim"),
        ({"layout": NAV_LAYOUT}, ShapeError, "layout"),
        ({"task": ""}, InvalidInputError, "task"),
        ({"held_out_fraction": 0.9}, InvalidInputError, "held_out_fraction"),
        ({"t_max": 0.0}, InvalidInputError, "t_max"),
        ({"t_min": 0.5, "t_max": 0.2}, InvalidInputError, "t_min"),
        ({"score_target": "mean"}, InvalidInputError, "score_target"),
    ],
)
def test_train_field_rejects_bad_arguments(overrides, error, match):
    with pytest.raises(error, match=match):
        _tiny_run(**overrides)


def test_train_field_rejects_bad_states():
    good, _ = _gaussian_examples(50, np.random.default_rng(0), 0.1)
    kwargs = dict(agent_dim=2, task="navigation", kind="target", layout=SMALL_LAYOUT, seed=0)
    nan = good.copy()
    nan[3, 5] = np.nan
    cases = [
        (nan, NonFiniteError),
        (np.full((4, 14), 1e300), NonFiniteError),  # overflows float32
        (good[:, 0], ShapeError),
        (good[None], ShapeError),
        (good.astype(np.int32), DTypeError),
        (good.tolist(), DTypeError),
    ]
    for states, error in cases:
        with pytest.raises(error):
            train_field(states, **kwargs, steps=1, progress=False)
    # All of them are dualgf errors.
    with pytest.raises(DualGFError):
        train_field(nan, **kwargs, steps=1, progress=False)


def test_score_field_rejects_bad_batches(nav_field_file):
    field = load_field(nav_field_file[0])
    good = _random_states(4, 24)
    with pytest.raises(DTypeError, match="float32"):
        field(good.astype(np.float64))
    with pytest.raises(DTypeError, match="ndarray"):
        field(torch.from_numpy(good))
    with pytest.raises(ShapeError, match="24"):
        field(good[:, :20].copy())
    with pytest.raises(ShapeError):
        field(good[0])
    with pytest.raises(InvalidInputError, match="contiguous"):
        field(np.asfortranarray(good))


def test_export_field_rejects_bad_arguments(tmp_path):
    class Unregistered(torch.nn.Module):
        def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            return x[:, :2]

    model = NavigationScoreNet.from_layout(SMALL_LAYOUT, "target")
    kwargs = dict(task="navigation", kind="target", layout=SMALL_LAYOUT, agent_dim=2, dim=14)
    with pytest.raises(InvalidInputError, match="kind"):
        export_field(model, tmp_path / "a.pt", **{**kwargs, "kind": "other"})
    with pytest.raises(ShapeError, match="layout"):
        export_field(model, tmp_path / "b.pt", **{**kwargs, "dim": 24})
    with pytest.raises(InvalidInputError, match="sigma"):
        export_field(model, tmp_path / "c.pt", **kwargs, sigma=10.0)
    with pytest.raises(InvalidInputError, match="JSON"):
        export_field(model, tmp_path / "d.pt", **kwargs, extra={"x": object()})
    with pytest.raises(InvalidInputError, match="registered network"):
        export_field(Unregistered(), tmp_path / "e.safetensors", **kwargs)
    assert not list(tmp_path.iterdir())


def test_the_python_backend_plans_as_plain_callbacks_do() -> None:
    import dualgf

    target, support = dualgf.load_shipped_fields("navigation-dynamic")
    a = dualgf.plan("navigation-static", num_episodes=8, seed=0, field_backend="python")
    b = dualgf.plan(
        "navigation-static", fields=(lambda s: target(s), lambda s: support(s)), num_episodes=8
    )
    assert a.info["field_backend"] == "callbacks" and b.info["field_backend"] == "callbacks"
    assert np.array_equal(a.states, b.states)
    with pytest.raises(InvalidInputError, match="'python'"):
        dualgf.plan("navigation-static", num_episodes=1, field_backend="torchscript")


def test_the_weight_average_is_exported_resumes_and_is_recorded(tmp_path):
    plain = _tiny_run(steps=30)
    averaged = _tiny_run(steps=30, ema_rate=0.9)
    assert "ema_rate" not in plain.config, "older checkpoints still resume"
    assert averaged.config["ema_rate"] == 0.9
    # The same optimiser path (same seed, same batches and noise), another model returned:
    # the average of the iterates, which lags the last one.
    assert averaged.train_losses == plain.train_losses
    changed = [
        not torch.equal(a, b)
        for a, b in zip(
            averaged.model.state_dict().values(), plain.model.state_dict().values(), strict=True
        )
    ]
    assert any(changed)
    # θ̄ after k steps is a convex combination of θ_0..θ_k: rate 0 would give plain's.
    assert averaged.held_out_losses != plain.held_out_losses
    # Interrupted and resumed, the average comes back bit for bit.
    ckpt = tmp_path / "ema.ckpt"
    _tiny_run(steps=20, ema_rate=0.9, checkpoint_path=ckpt)
    resumed = _tiny_run(steps=30, ema_rate=0.9, checkpoint_path=ckpt, resume=True)
    for key, value in averaged.model.state_dict().items():
        assert torch.equal(value, resumed.model.state_dict()[key]), key
    assert resumed.held_out_losses == averaged.held_out_losses
    # A run with another rate does not resume from it, and the rate is checked.
    with pytest.raises(InvalidInputError, match="ema_rate"):
        _tiny_run(steps=30, ema_rate=0.5, checkpoint_path=ckpt, resume=True)
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(InvalidInputError, match="ema_rate"):
            _tiny_run(steps=5, ema_rate=bad)
