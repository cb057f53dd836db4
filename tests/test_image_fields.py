"""Image-based DualGF (App. D.4): the pictures, the image networks, their fields and planners."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

import dualgf
from dualgf import _core, errors
from dualgf.envs import DualGFEnv
from dualgf.families.navigation.images import (
    IMAGE_SIZE,
    check_images,
    scene_image,
    state_images,
)
from dualgf.fields import build_network, load_field, train_field
from dualgf.planning import plan
from dualgf.shipped import shipped_field_path

LAYOUT = "*agent:2,goal:2,obstacle0:5,obstacle1:5,obstacle2:5,obstacle3:5"
FLOOR, BOX, GOAL, AGENT = (255, 255, 255), (31, 119, 180), (44, 160, 44), (255, 127, 14)


def _states(count: int = 8, seed: int = 0) -> np.ndarray:
    return dualgf.sample_initial_states("navigation-dynamic", count, seed=seed).states


def _pixel_of(xy: tuple[float, float]) -> tuple[int, int]:
    _, half = _core.navigation.image_view()
    pixel = 2 * half / IMAGE_SIZE
    return int((half - xy[1]) / pixel), int((xy[0] + half) / pixel)


@pytest.fixture(scope="module")
def image_fields(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A target and a support image field after a few training steps (small but real)."""
    folder = tmp_path_factory.mktemp("image-fields")
    paths = []
    for kind, examples in (
        ("target", dualgf.sample_target_examples("navigation-dynamic", 256, seed=0)),
        ("support", dualgf.sample_support_examples("navigation-dynamic", 4, 64, seed=0)),
    ):
        result = train_field(
            examples.states,
            agent_dim=2,
            task="navigation",
            kind=kind,
            layout=LAYOUT,
            seed=0,
            steps=3,
            batch_size=16,
            noise_draws=4,
            network="navigation-image",
            progress=False,
        )
        paths.append(result.export(folder / f"{kind}.safetensors"))
    return paths[0], paths[1]


# -- pictures -------------------------------------------------------------------------------


def test_pictures_show_the_scene_as_documented() -> None:
    scene = {
        "obstacles": np.array([[0.06, -0.05, 0.3, 0.05]], dtype=np.float32),
        "goal": np.array([-0.07, 0.08], dtype=np.float32),
        "agent": np.array([0.0, 0.07], dtype=np.float32),
    }
    image = scene_image(scene)
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert tuple(image[_pixel_of((0.06, -0.05))]) == BOX
    assert tuple(image[_pixel_of((-0.07, 0.08))]) == GOAL
    assert tuple(image[_pixel_of((0.0, 0.07))]) == AGENT
    assert tuple(image[_pixel_of((-0.05, -0.05))]) == FLOOR
    bare = scene_image(scene, goal=False, agent=False)
    assert tuple(bare[_pixel_of((-0.07, 0.08))]) == FLOOR
    assert tuple(bare[_pixel_of((0.0, 0.07))]) == FLOOR
    assert np.array_equal(scene_image(scene), image), "deterministic"


def test_state_pictures_leave_the_agent_out_and_the_goal_to_the_target() -> None:
    states = _states(4)
    moved = states.copy()
    moved[:, :2] = -moved[:, :2]
    assert np.array_equal(state_images(states, goal=True), state_images(moved, goal=True))
    with_goal, without = state_images(states, goal=True), state_images(states, goal=False)
    assert with_goal.shape == (4, 64, 64, 3)
    assert (with_goal != without).any(axis=(1, 2, 3)).all()


def test_env_render_is_the_core_picture_with_the_agent() -> None:
    env = DualGFEnv("tracking", render_mode="rgb_array")
    env.reset(seed=3)
    assert np.array_equal(env.render(), scene_image(env.scene()))


@pytest.mark.parametrize(
    ("states", "error"),
    [
        (np.full((2, 24), np.nan, dtype=np.float32), errors.NonFiniteError),
        (np.zeros((2, 23), dtype=np.float32), errors.ShapeError),
        (np.zeros((2, 24), dtype=np.float64), errors.DTypeError),
    ],
)
def test_bad_states_to_render_are_named(states: np.ndarray, error: type[Exception]) -> None:
    with pytest.raises(error, match="states"):
        state_images(states, goal=True)


def test_bad_scene_to_render_is_named() -> None:
    scene = {"obstacles": np.zeros((1, 4)), "goal": [np.nan, 0.0], "agent": [0.0, 0.0]}
    with pytest.raises(errors.DualGFError, match="goal"):
        scene_image(scene)


@pytest.mark.parametrize(
    ("images", "error", "match"),
    [
        (np.zeros((2, 32, 32, 3), np.uint8), errors.ShapeError, "64, 64, 3"),
        (np.zeros((2, 64, 64, 4), np.uint8), errors.ShapeError, "RGB"),
        (np.zeros((2, 3, 64, 64), np.uint8), errors.ShapeError, "channels last"),
        (np.zeros((2, 64, 64, 3), np.int32), errors.DTypeError, "uint8 or float32"),
        (np.full((2, 64, 64, 3), np.nan, np.float32), errors.NonFiniteError, "non-finite"),
        (np.full((2, 64, 64, 3), 2.0, np.float32), errors.DTypeError, r"\[0, 1\]"),
        ([[0]], errors.DTypeError, "numpy"),
        (np.zeros((3, 64, 64, 3), np.uint8), errors.ShapeError, "3 images for 2"),
    ],
)
def test_bad_images_are_named(images: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        check_images(images, batch=2)


# -- networks and fields ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "network", ["navigation-image", "navigation-image-gated", "navigation-image-d4"]
)
@pytest.mark.parametrize("kind", ["target", "support"])
def test_a_state_is_scored_as_its_picture_is(network: str, kind: str) -> None:
    torch.manual_seed(0)
    net = build_network(network, LAYOUT, kind).eval()
    states = _states(6)
    with torch.inference_mode():
        from_states = net(torch.from_numpy(states), torch.full((6,), 0.01)).numpy()
    pictures = state_images(states, goal=kind == "target")
    from_pictures = net.score_images(pictures, np.ascontiguousarray(states[:, :2]), 0.01)
    np.testing.assert_allclose(from_states, from_pictures, rtol=1e-5, atol=1e-5)


def test_the_encoding_cache_gives_what_a_fresh_encoding_gives() -> None:
    torch.manual_seed(1)
    net = build_network("navigation-image", LAYOUT, "target").eval()
    states = torch.from_numpy(_states(5))
    t = torch.full((5,), 0.01)
    with torch.inference_mode():
        net(states, t)
        changed = states.clone()
        changed[2, 2:4] = torch.tensor([0.3, -0.2])  # Tracking re-draws one goal
        changed[:, :2] += 0.05  # every agent moves
        cached = net(changed, t)
    with torch.no_grad():  # no cache outside inference mode: each distinct scene encoded
        fresh = net(changed, t)
    torch.testing.assert_close(cached, fresh, rtol=1e-5, atol=1e-5)


def test_the_picture_clearance_is_the_scene_clearance() -> None:
    from dualgf.families.navigation.images import VIEW_HALF_EXTENT, picture_clearances

    states = _states(3, seed=4)
    maps = picture_clearances(state_images(states, goal=False))
    assert maps.shape == (3, 64, 64) and maps.dtype == np.float32
    # Pixel centres of the arena's floor: the clearance to the walls and boxes, as the core's
    # exact geometry gives it (the disc of radius 0 touching nothing), within a pixel.
    pixel = 2 * VIEW_HALF_EXTENT / IMAGE_SIZE
    rows, cols = np.meshgrid(np.arange(8, 56, 4), np.arange(8, 56, 4), indexing="ij")
    xy = np.stack(
        [-VIEW_HALF_EXTENT + (cols + 0.5) * pixel, VIEW_HALF_EXTENT - (rows + 0.5) * pixel], -1
    ).reshape(-1, 2)
    scale = dualgf.get_task("navigation-static").position_scale
    radius = dualgf.get_task("navigation-static").config["agent_radius"]
    for i in range(3):
        probe = np.repeat(states[i : i + 1], len(xy), axis=0)
        probe[:, :2] = xy / scale
        exact = _core.navigation.clearance(np.ascontiguousarray(probe)) + radius
        got = maps[i][rows.ravel(), cols.ravel()]
        free = exact > 0
        assert np.abs(got[free] - exact[free]).max() < 1.01 * pixel


def test_the_support_picture_ignores_the_goal() -> None:
    torch.manual_seed(2)
    net = build_network("navigation-image", LAYOUT, "support").eval()
    states = torch.from_numpy(_states(3))
    other = states.clone()
    other[:, 2:4] = -other[:, 2:4]
    with torch.no_grad():
        torch.testing.assert_close(
            net(states, torch.full((3,), 0.01)), net(other, torch.full((3,), 0.01))
        )


def test_image_fields_round_trip_and_train_with_noise_draws(
    image_fields: tuple[Path, Path],
) -> None:
    target = load_field(image_fields[0], kind="target")
    meta = target.metadata
    assert meta["network"]["name"] == "navigation-image"
    assert meta["extra"]["training"]["noise_draws"] == 4
    states = _states(4)
    out = target(states)
    assert out.shape == (4, 2) and np.isfinite(out).all()
    agents = np.ascontiguousarray(states[:, :2])
    np.testing.assert_allclose(
        target.evaluate_images(state_images(states, goal=True), agents), out, rtol=1e-5, atol=1e-5
    )


def test_a_state_field_refuses_images() -> None:
    field = load_field(shipped_field_path("navigation-static", "target"), kind="target")
    with pytest.raises(errors.UnsupportedError, match="reads states, not images"):
        field.evaluate_images(np.zeros((1, 64, 64, 3), np.uint8), np.zeros((1, 2), np.float32))


def test_noise_draws_are_checked() -> None:
    with pytest.raises(errors.InvalidInputError, match="noise_draws"):
        train_field(
            _states(8), agent_dim=2, task="navigation", kind="target", layout=LAYOUT, seed=0,
            steps=1, noise_draws=0, progress=False,
        )  # fmt: skip


# -- planners ---------------------------------------------------------------------------------


def test_dualgf_image_plans_with_image_fields(image_fields: tuple[Path, Path]) -> None:
    result = plan(
        "tracking", planner="dualgf-image", fields=image_fields, num_episodes=3, horizon=10
    )
    assert result.states.shape == (11, 3, 24)
    assert np.isfinite(result.states).all()
    assert result.info["fields"]["target"]["network"]["name"] == "navigation-image"


def test_planners_refuse_fields_of_the_other_kind(image_fields: tuple[Path, Path]) -> None:
    state_fields = tuple(shipped_field_path("navigation-static", k) for k in ("target", "support"))
    with pytest.raises(errors.FieldFileError, match="image fields"):
        plan("navigation-static", planner="dualgf-image", fields=state_fields, horizon=2)
    with pytest.raises(errors.FieldFileError, match="image network"):
        plan("navigation-static", planner="dualgf", fields=image_fields, horizon=2)


def test_other_families_have_no_image_fields() -> None:
    with pytest.raises(errors.UnsupportedError, match="image"):
        plan("clustering", planner="dualgf-image", horizon=2)
    with pytest.raises(errors.UnsupportedError, match="image"):
        dualgf.families.get_family("balls").shipped_field("clustering", "target", "image")


def test_the_shipped_image_fields_plan() -> None:
    result = plan("navigation-dynamic", planner="dualgf-image", num_episodes=2, horizon=5)
    assert result.info["fields"]["support"]["network"]["name"] == "navigation-image"
    assert np.isfinite(result.states).all()


# -- native evaluation ------------------------------------------------------------------------


def test_the_core_evaluates_image_fields_as_pytorch_does(image_fields: tuple[Path, Path]) -> None:
    from dualgf.fields.native import max_relative_difference, native_fields

    target, support = (
        load_field(p, kind=k) for p, k in zip(image_fields, ("target", "support"), strict=True)
    )
    native = native_fields(target, support)
    assert native is not None, "the core implements the image networks"
    states = _states(40, seed=5)
    assert max_relative_difference(native, target, support, states=states) < 1e-4
    moved = states.copy()
    moved[:, :2] *= 0.5  # the same scenes, from the cache
    assert max_relative_difference(native, target, support, states=moved) < 1e-4
    bad = states[:2].copy()
    bad[0, 7] = np.nan
    with pytest.raises(errors.DualGFError, match="non-finite"):
        native(bad)


@pytest.mark.parametrize("network", ["navigation-image-d4", "navigation-image-gated"])
def test_the_core_evaluates_the_other_image_networks(network: str, tmp_path: Path) -> None:
    from dualgf.fields import export_field
    from dualgf.fields.native import max_relative_difference, native_fields

    torch.manual_seed(3)
    paths = []
    for kind in ("target", "support"):
        net = build_network(network, LAYOUT, kind)
        paths.append(
            export_field(
                net,
                tmp_path / f"{kind}.safetensors",
                task="navigation",
                kind=kind,
                layout=LAYOUT,
                agent_dim=2,
                dim=24,
            )
        )
    target, support = (
        load_field(p, kind=k) for p, k in zip(paths, ("target", "support"), strict=True)
    )
    native = native_fields(target, support)
    assert native is not None
    assert max_relative_difference(native, target, support, states=_states(20)) < 1e-4


def test_native_and_python_image_planning_agree(image_fields: tuple[Path, Path]) -> None:
    runs = [
        plan(
            "tracking",
            planner="dualgf-image",
            fields=image_fields,
            num_episodes=3,
            horizon=20,
            field_backend=backend,
        )
        for backend in ("native", "python")
    ]
    assert runs[0].info["field_backend"] == "native"
    np.testing.assert_allclose(runs[0].states, runs[1].states, atol=1e-4)
