"""Learned baselines on Stable-Baselines3 (dualgf.learned); each trains a few hundred steps."""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

import dualgf
from dualgf import _core
from dualgf.errors import FieldFileError, InvalidInputError, UnsupportedError
from dualgf.families import family_of
from dualgf.fields import load_field
from dualgf.learned import METHODS, RustVecEnv, TaskReward, load_policy, train_baseline
from dualgf.learned.methods import Setup, get_method
from dualgf.learned.rce import RCE
from dualgf.learned.rewards import PseudoLikelihoodReward
from dualgf.learned.training import VALIDATION_SEED
from dualgf.shipped import shipped_policy_path

#: Settings that let a few hundred steps include updates.
QUICK = {"learning_starts": 64, "batch_size": 32}


def test_the_vec_env_resets_in_the_same_step_with_the_terminal_observation() -> None:
    env = RustVecEnv("navigation-static", 3, seed=50, reward=TaskReward(collision_penalty=2.0))
    obs = first = env.reset()
    # Episode k starts from seed 50 + k, as plan() would start it.
    np.testing.assert_array_equal(
        obs, dualgf.sample_initial_states("navigation-static", 3, 50).states
    )
    horizon = dualgf.get_task("navigation-static").horizon
    still = np.zeros((3, 2), np.float32)
    for t in range(horizon):
        obs, rewards, dones, infos = env.step(still)
        assert rewards.dtype == np.float32
        assert (dones if t == horizon - 1 else ~dones).all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    # Held still, each agent ended where it started.
    for i in range(3):
        np.testing.assert_array_equal(infos[i]["terminal_observation"][:2], first[i][:2])
    assert infos[1]["episode"]["l"] == horizon
    np.testing.assert_array_equal(
        obs, dualgf.sample_initial_states("navigation-static", 3, 53).states
    )
    assert env.next_seed == 56


def test_task_reward_subtracts_the_collision_penalty() -> None:
    from dualgf.learned.vec_env import Transitions

    batch = Transitions(
        np.zeros((2, 4), np.float32),
        np.zeros((2, 2), np.float32),
        np.zeros((2, 4), np.float32),
        np.array([0.5, 0.25], np.float32),
        np.array([0, 2], np.uint32),
    )
    np.testing.assert_allclose(TaskReward(collision_penalty=1.0)(batch), [0.5, -1.75])
    with pytest.raises(InvalidInputError, match="collision_penalty"):
        TaskReward(collision_penalty=-1.0)


#: Each method on a task of every family that serves it.
METHOD_TASKS = [
    (method, task)
    for method in METHODS
    for task in ("navigation-static", "circling", "room")
    if method in family_of(task).planners
]


def test_every_method_serves_a_family() -> None:
    assert {m for m, _ in METHOD_TASKS} == set(METHODS)
    assert ("heuristic-sac", "circling") in METHOD_TASKS
    assert ("targf-sac", "circling") in METHOD_TASKS


@pytest.mark.parametrize(("method", "task"), METHOD_TASKS)
def test_every_method_trains_saves_and_plans(method: str, task: str, tmp_path, monkeypatch) -> None:
    if task == "room":  # a few examples for GAIL and RCE (drawing 20 000 takes a minute)
        monkeypatch.setattr(
            family_of(task), "learned_example_counts", {"target": 64, "support": 64}
        )
    result = train_baseline(
        method,
        task,
        steps=320,
        out=tmp_path,
        eval_every=160,
        eval_episodes=2,
        checkpoint_every=160,
        progress=False,
        settings=QUICK,
    )
    rows = (tmp_path / "curve.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert header[:3] == ["steps", "wall_seconds", "env_steps_per_second"]
    assert {key for key, _ in family_of(task).curve_metrics} <= set(header)
    assert len(rows) == 3 and (tmp_path / "curve.png").exists()
    policy = load_policy(result.policy, method=method, task=task)
    assert policy.metadata["steps"] == result.steps >= 320
    run = dualgf.plan(
        task,
        planner=method,
        params=dualgf.LearnedParams(policy=result.policy),
        num_episodes=3,
        seed=VALIDATION_SEED,
        horizon=20,
    )
    info = run.task_info
    assert run.states.shape == (21, 3, info.layout.dim) and np.isfinite(run.actions).all()
    assert run.actions.shape == (20, 3, info.layout.agent_dim)
    # The policy's action and a base action (TarGF(SAC)) are each within the speed limit.
    assert np.abs(run.actions).max() <= 2 * info.v_max + 1e-6


def test_a_method_is_refused_on_a_family_it_does_not_serve(tmp_path) -> None:
    with pytest.raises(UnsupportedError, match="does not serve the 'balls' family"):
        train_baseline("gail", "circling", steps=10, out=tmp_path, progress=False)
    with pytest.raises(UnsupportedError, match="does not serve the 'navigation' family"):
        train_baseline("heuristic-sac", "tracking", steps=10, out=tmp_path, progress=False)
    with pytest.raises(UnsupportedError, match="does not serve"):
        dualgf.plan("tracking", planner="heuristic-sac", num_episodes=1)


def test_heuristic_reward_is_the_normalised_pseudo_likelihood_increment() -> None:
    from dualgf.learned.vec_env import Transitions

    before = dualgf.sample_initial_states("circling", 4, 3).states
    after = dualgf.sample_target_examples("circling", 4, 3).states
    reward = PseudoLikelihoodReward("circling", collision_penalty=0.5)
    batch = Transitions(
        before,
        np.zeros((4, 42), np.float32),
        after,
        np.zeros(4, np.float32),
        np.array([0, 1, 0, 3], np.uint32),
    )
    values = reward(batch)
    increment = _core.balls.likelihoods("circling", after) - _core.balls.likelihoods(
        "circling", before
    )
    assert (increment > 0).all()  # circles are likelier circles than random starts
    expected = (increment - increment.mean()) / (increment.std() + 1e-8) - 0.5 * np.array(
        [0, 1, 0, 3]
    )
    np.testing.assert_allclose(values, expected, rtol=1e-5, atol=1e-5)


def test_families_set_the_collision_penalty() -> None:
    assert family_of("navigation-static").collision_penalty("navigation-static") == 1.0
    # The reference SAC's λ_col per ball collision, 3 (Circling) and 5, per pair of 21 balls.
    assert family_of("circling").collision_penalty("circling") == pytest.approx(6 / 21)
    assert family_of("clustering").collision_penalty("clustering") == pytest.approx(10 / 21)
    # TarGF's room SAC: λ_col / λ_sim = 1 / 5 per object collision, per pair of 8 slots.
    assert family_of("room").collision_penalty("room") == pytest.approx(2 / 40)


def test_ball_features_keep_every_ball_apart_and_read_the_layout() -> None:
    from dualgf.envs import task_spaces
    from dualgf.families.balls.features import BallFeatures

    info = dualgf.get_task("circling")
    space, _ = task_spaces(info)
    features = BallFeatures(space, info.layout.signature)
    states = torch.as_tensor(dualgf.sample_initial_states("circling", 5, 0).states)
    out = features(states)
    assert out.shape == (5, features.features_dim)
    # Moving one ball changes its own node features and not only a pooled summary.
    moved = states.clone()
    moved[:, 0] += 0.1
    assert not torch.allclose(features(moved)[:, 42 : 42 + 16], out[:, 42 : 42 + 16])
    with pytest.raises(InvalidInputError, match="ball layout"):
        BallFeatures(space, dualgf.get_task("tracking").layout.signature)


def test_room_features_read_present_objects_only_and_keep_slots_apart() -> None:
    from dualgf.envs import task_spaces
    from dualgf.families.rooms.features import RoomFeatures

    info = dualgf.get_task("room")
    space, _ = task_spaces(info)
    features = RoomFeatures(space, info.layout.signature)
    states = torch.as_tensor(dualgf.sample_initial_states("room", 16, 0).states)
    out = features(states)
    assert out.shape == (16, features.features_dim) and torch.isfinite(out).all()
    # Whatever a padding slot holds (its presence entry 0), the features are the same.
    present = states[:, 3 + 6 :: 7]
    assert (present < 0.5).any(), "some rooms have fewer than 8 objects"
    noisy = states.clone()
    for slot in range(8):
        columns = slice(3 + 7 * slot, 3 + 7 * slot + 6)
        pad = present[:, slot] < 0.5
        noisy[pad, columns] = torch.rand(int(pad.sum()), 6)
    torch.testing.assert_close(features(noisy), out)
    # Moving one object changes its own slot's features.
    moved = states.clone()
    moved[:, 3] += 0.1
    slot0 = slice(3 + 8 * 5, 3 + 8 * 5 + 16)
    assert not torch.allclose(features(moved)[:, slot0], out[:, slot0])
    with pytest.raises(InvalidInputError, match="room"):
        RoomFeatures(space, dualgf.get_task("tracking").layout.signature)


def _sign(out: Path) -> None:
    """A manifest for the run folder ``out`` as it is now, signed with this user's key."""
    from dualgf.learned.training import _FILES, MANIFEST, _digests, _signature

    digests = _digests({name: out / name for name in _FILES})
    (out / MANIFEST).write_text(json.dumps({"sha256": digests, "hmac": _signature(digests)}))


def test_a_run_folder_runs_no_code_when_resumed(tmp_path) -> None:
    """A pickle that would run ``os.system`` planted in each file of a run folder: nothing
    runs. The SB3 files are unpickled only when the signed manifest vouches for them;
    ``state.pt`` is read with ``weights_only=True`` even then."""
    import pickle

    from dualgf.learned.training import MANIFEST

    kwargs = dict(eval_every=1000, checkpoint_every=100, progress=False, settings=QUICK)
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    out = tmp_path / "run"
    train_baseline("sac", "navigation-static", steps=100, out=out, **kwargs)
    originals = {
        name: (out / name).read_bytes()
        for name in ("checkpoint.zip", "replay_buffer.pkl", "state.pt")
    }
    for name in originals:
        for signed in (False, True):
            for other, data in originals.items():
                (out / other).write_bytes(data)
            (out / name).write_bytes(pickle.dumps(Payload()))
            if signed:  # even a manifest that vouches for the planted file
                _sign(out)
            if signed and name != "state.pt":
                continue  # a signed SB3 pickle is trusted by design (README: run folders)
            with pytest.raises(FieldFileError):
                train_baseline(
                    "sac", "navigation-static", steps=200, out=out, resume=True, **kwargs
                )
            assert not marker.exists(), (name, signed)
    # A manifest signed with another key (another user's, or forged) is refused.
    for other, data in originals.items():
        (out / other).write_bytes(data)
    _sign(out)
    manifest = json.loads((out / MANIFEST).read_text())
    manifest["hmac"] = "0" * 64
    (out / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(FieldFileError, match="not signed"):
        train_baseline("sac", "navigation-static", steps=200, out=out, resume=True, **kwargs)
    (out / MANIFEST).unlink()
    with pytest.raises(FieldFileError, match="manifest"):
        train_baseline("sac", "navigation-static", steps=200, out=out, resume=True, **kwargs)
    assert not marker.exists()


def test_a_run_resumes_and_refuses_what_it_cannot_resume(tmp_path) -> None:
    kwargs = dict(eval_every=200, eval_episodes=2, checkpoint_every=200, progress=False)
    train_baseline("gail", "navigation-static", steps=200, out=tmp_path, settings=QUICK, **kwargs)
    with pytest.raises(InvalidInputError, match="already holds a run"):
        train_baseline("gail", "navigation-static", steps=400, out=tmp_path, **kwargs)
    resumed = train_baseline(
        "gail", "navigation-static", steps=400, out=tmp_path, resume=True, **kwargs
    )
    assert resumed.steps >= 400
    assert len((tmp_path / "curve.csv").read_text().splitlines()) == 3
    # The buffer grew to the new budget and kept what it held (the first 200 steps).
    from stable_baselines3.common.save_util import load_from_pkl

    buffer = load_from_pkl(tmp_path / "replay_buffer.pkl")
    assert buffer.buffer_size * buffer.n_envs >= 400 - buffer.n_envs
    assert buffer.pos * buffer.n_envs >= resumed.steps - buffer.n_envs
    assert np.abs(buffer.observations[: buffer.pos]).sum() > 0
    with pytest.raises(FieldFileError, match="is a run of method"):
        train_baseline("sac", "navigation-static", steps=600, out=tmp_path, resume=True, **kwargs)
    (tmp_path / "checkpoint.zip").write_bytes(b"not a zip")
    with pytest.raises(FieldFileError, match=r"checkpoint\.zip changed since the checkpoint"):
        train_baseline("gail", "navigation-static", steps=600, out=tmp_path, resume=True, **kwargs)
    (tmp_path / "replay_buffer.pkl").unlink()
    with pytest.raises(FieldFileError, match=r"missing replay_buffer\.pkl"):
        train_baseline("gail", "navigation-static", steps=600, out=tmp_path, resume=True, **kwargs)
    with pytest.raises(FieldFileError, match="missing checkpoint"):
        train_baseline("sac", "navigation-static", out=tmp_path / "new", resume=True, **kwargs)


@pytest.mark.parametrize("seed", [0, 3])
def test_training_episodes_start_at_the_training_seeds_once_a_model_is_built(
    seed, tmp_path
) -> None:
    from dualgf.learned.training import TRAINING_SEED, _Run

    method = get_method("sac")
    run = _Run(method, "navigation-static", seed, 100, tmp_path, 1000, 2, 1000)
    method.build(run.env, run.setup, buffer_size=100, settings=QUICK)  # SB3 calls env.seed
    assert run.env.next_seed == TRAINING_SEED + seed * 10**8
    run.env.reset()
    assert run.env.next_seed == TRAINING_SEED + seed * 10**8 + run.env.num_envs


def test_the_same_seed_trains_the_same_policy(tmp_path) -> None:
    kwargs = dict(steps=200, eval_every=1000, checkpoint_every=1000, progress=False, settings=QUICK)
    a = train_baseline("sac", "navigation-static", out=tmp_path / "a", **kwargs)
    b = train_baseline("sac", "navigation-static", out=tmp_path / "b", **kwargs)
    pa = load_policy(a.policy, method="sac", task="navigation-static").model
    pb = load_policy(b.policy, method="sac", task="navigation-static").model
    for x, y in zip(pa.actor.state_dict().values(), pb.actor.state_dict().values(), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)


def test_policy_files_for_another_task_method_or_damaged_are_refused(tmp_path) -> None:
    result = train_baseline(
        "sac", "navigation-static", steps=100, out=tmp_path, eval_every=1000, progress=False
    )
    with pytest.raises(FieldFileError, match="task 'navigation-static', not 'tracking'"):
        load_policy(result.policy, method="sac", task="tracking")
    with pytest.raises(FieldFileError, match="method 'sac', not 'rce'"):
        load_policy(result.policy, method="rce", task="navigation-static")
    with pytest.raises(FieldFileError, match="task"):
        dualgf.plan("tracking", planner="sac", params=dualgf.LearnedParams(policy=result.policy))
    with pytest.raises(InvalidInputError, match="takes no fields"):
        dualgf.plan("navigation-static", planner="targf-sac", fields="exact")
    damaged = tmp_path / "damaged.zip"
    with zipfile.ZipFile(result.policy) as src, zipfile.ZipFile(damaged, "w") as dst:
        dst.writestr("dualgf.json", src.read("dualgf.json"))
        dst.writestr("actor.pth", b"garbage")
    with pytest.raises(FieldFileError, match="actor could not be loaded"):
        load_policy(damaged, method="sac", task="navigation-static")
    (tmp_path / "text.zip").write_text("no zip")
    with pytest.raises(FieldFileError, match="not a dualgf policy file"):
        load_policy(tmp_path / "text.zip", method="sac", task="navigation-static")
    with pytest.raises(FieldFileError, match="no policy file"):
        load_policy(tmp_path / "absent.zip", method="sac", task="navigation-static")
    with pytest.raises(InvalidInputError, match="unknown SAC settings"):
        train_baseline("sac", "navigation-static", steps=10, out=tmp_path / "x", settings={"lr": 1})


class _Line(gym.Env):
    """A point on [-1, 1] moved by its action; success examples sit at x = 0.8."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-0.1, 0.1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = np.array([self.np_random.uniform(-0.5, 0.5)], np.float32)
        self.t = 0
        return self.x.copy(), {}

    def step(self, action):
        self.x = np.clip(self.x + np.asarray(action, np.float32), -1.0, 1.0).astype(np.float32)
        self.t += 1
        return self.x.copy(), 0.0, False, self.t >= 30, {}


def test_rce_learns_to_reach_its_success_examples_on_a_line() -> None:
    env = DummyVecEnv([_Line])
    env.seed(0)
    model = RCE(
        "MlpPolicy",
        env,
        gamma=0.95,
        learning_starts=200,
        batch_size=64,
        buffer_size=5000,
        ent_coef="auto_0.1",  # the logits are O(1); α = 1 would dominate this short run
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    examples = np.random.default_rng(0).normal(0.8, 0.02, (500, 1)).astype(np.float32)
    model.set_examples(examples, seed=0)
    model.learn(3000)
    # From anywhere on the line the learned policy heads for x = 0.8 and stays near it.
    for start in (-0.5, 0.0, 0.5, 0.95):
        x = np.array([start], np.float32)
        for _ in range(40):
            action, _ = model.predict(x, deterministic=True)
            x = np.clip(x + action, -1.0, 1.0)
        assert abs(float(x[0]) - 0.8) < 0.15, (start, float(x[0]))
    # and it is the classifier that says so: success is likelier near the examples.
    xs = torch.tensor([[-0.5], [0.8]])
    with torch.no_grad():
        actions, _ = model.predict(xs.numpy(), deterministic=True)
        logits = torch.cat(model.critic(xs, torch.as_tensor(actions)), 1).min(1)[0]
    assert logits[1] > logits[0] + 0.5


def test_setup_draws_the_shipped_fields_example_sets() -> None:
    setup = Setup(dualgf.get_task("navigation-static"), 0)
    np.testing.assert_array_equal(
        setup.examples("target")[:5],
        dualgf.sample_target_examples("navigation-static", 100_000, 0).states[:5],
    )


def _other_target(folder: Path) -> Path:
    """A target field other than the shipped one: the shipped file with its weights scaled."""
    from dualgf.fields.field_file import read_field_file, write_field_file
    from dualgf.shipped import shipped_field_path

    meta, tensors = read_field_file(shipped_field_path("navigation-static", "target"))
    return write_field_file(
        folder / "target.safetensors", meta, {k: 1.5 * v for k, v in tensors.items()}
    )


def test_targf_sac_carries_the_target_field_it_was_trained_with(tmp_path) -> None:
    other_target = _other_target(tmp_path / "other")
    kwargs = dict(eval_every=1000, checkpoint_every=160, progress=False, settings=QUICK)
    result = train_baseline(
        "targf-sac", "navigation-static", steps=160, out=tmp_path, target=other_target, **kwargs
    )
    digest = hashlib.sha256(other_target.read_bytes()).hexdigest()
    policy = load_policy(result.policy, method="targf-sac", task="navigation-static")
    assert policy.metadata["target_field"] == {"sha256": digest, "source": "target.safetensors"}
    # Its base action reads that field, not the shipped one.
    states = dualgf.sample_target_examples(
        "navigation-static", 8, VALIDATION_SEED
    ).states  # near goals: tanh unsaturated
    info = dualgf.get_task("navigation-static")
    own = info.v_max * np.tanh(load_field(other_target)(states))
    shipped = info.v_max * np.tanh(dualgf.load_shipped_fields("navigation-static")[0](states))
    np.testing.assert_allclose(policy.base_action(states), own, rtol=1e-5, atol=1e-6)
    assert np.abs(own - shipped).max() > 1e-3
    # A resumed run must read the field it started with; the other methods carry none.
    with pytest.raises(FieldFileError, match="another target field"):
        train_baseline(
            "targf-sac", "navigation-static", steps=320, out=tmp_path, resume=True, **kwargs
        )
    # A checkpoint written before the record resumes with a warning, not silently.
    state = torch.load(tmp_path / "state.pt", weights_only=True)
    del state["target_sha256"]
    torch.save(state, tmp_path / "state.pt")
    _sign(tmp_path)  # as the older program would have written it
    with pytest.warns(UserWarning, match="predates the record of its target field"):
        train_baseline(
            "targf-sac", "navigation-static", steps=160, out=tmp_path, resume=True, **kwargs
        )
    with pytest.raises(FieldFileError, match="no target field file"):
        train_baseline(
            "targf-sac",
            "navigation-static",
            steps=10,
            out=tmp_path / "x",
            target=tmp_path / "absent.safetensors",
            **kwargs,
        )
    # A policy whose field does not match its record is refused.
    tampered = tmp_path / "tampered.zip"
    with zipfile.ZipFile(result.policy) as src, zipfile.ZipFile(tampered, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            dst.writestr(name, data + b"\0" if name == "target.safetensors" else data)
    with pytest.raises(FieldFileError, match="does not match the SHA-256"):
        load_policy(tampered, method="targf-sac", task="navigation-static")


def test_every_shipped_targf_sac_policy_carries_its_target_field() -> None:
    for task in ("navigation-static", "navigation-dynamic", "tracking", "circling"):
        path = shipped_policy_path("targf-sac", task)
        with zipfile.ZipFile(path) as archive:
            digest = hashlib.sha256(archive.read("target.safetensors")).hexdigest()
        assert (
            load_policy(path, method="targf-sac", task=task).metadata["target_field"]["sha256"]
            == digest
        )
    with zipfile.ZipFile(shipped_policy_path("sac", "tracking")) as archive:
        assert "target.safetensors" not in archive.namelist()
