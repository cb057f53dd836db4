"""``train_baseline``: train a learned baseline with checkpoints, a learning curve and a
policy file.

A run lives in one directory:

* ``checkpoint.zip`` (the SB3 model), ``replay_buffer.pkl`` and ``state.pt`` (the
  environments' next episode seed, discriminators, reward statistics, random states),
  written together every ``checkpoint_every`` steps and at the end; ``resume=True``
  continues from them and refuses to start when any is missing or damaged;
* ``manifest.json``: the SHA-256 of those three files and an HMAC of them with this user's
  run key (``~/.config/dualgf/run-key``, made on first use; ``DUALGF_RUN_KEY`` names another
  file). SB3 unpickles its checkpoint and replay buffer, and an unpickled file can run code,
  so a run folder is trusted data: ``resume=True`` checks the manifest *before* anything is
  read, and refuses a folder this user's program did not write, or one whose files changed
  since. ``state.pt`` holds tensors and plain values only and is read with
  ``weights_only=True``.
* ``curve.csv``: every ``eval_every`` steps, the policy's metrics on ``eval_episodes``
  validation episodes (seeds from :data:`VALIDATION_SEED`, disjoint from the evaluation's),
  the wall time and the environment steps per second; ``curve.png`` draws it;
* ``policy.zip``: the final policy, for ``plan(..., params=LearnedParams(policy=...))``.

Training episodes start from seeds ``TRAINING_SEED + seed · 10⁸ + k``, disjoint from the
evaluation (0–4099) and validation seeds.
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import json
import os
import secrets
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from dualgf._files import deferred_interrupt
from dualgf._validation import check_count, check_seed
from dualgf.errors import FieldFileError, InvalidInputError
from dualgf.families import get_family
from dualgf.tasks import get_task

from .curves import plot_learning_curves
from .methods import NUM_ENVS, Method, Setup, get_method
from .policy import policy_from_model, save_policy
from .vec_env import RustVecEnv

__all__ = ["TRAINING_SEED", "VALIDATION_SEED", "TrainBaselineResult", "train_baseline"]

#: First training episode seed (ours): far above the evaluation and validation seeds.
#: (Room Rearrangement starts episodes seeded from here on from its training rooms,
#: ``dualgf_sim::rooms::env::TRAINING_SEEDS_FROM``, so these episodes never see a test room.)
TRAINING_SEED: int = 10**9
#: First validation episode seed, as the planners' settings were chosen on (experiments/tune_*.py).
VALIDATION_SEED: int = 1_000_000
#: The paper's budget (App. C.4: "0.5 million" training steps for every method).
PAPER_STEPS: int = 500_000

_FILES = ("checkpoint.zip", "replay_buffer.pkl", "state.pt")
#: The run folder's manifest: the files' SHA-256 and their HMAC with the run key.
MANIFEST = "manifest.json"
#: The environment variable naming the run key's file.
RUN_KEY_ENV = "DUALGF_RUN_KEY"


def run_key() -> bytes:
    """This user's key for run manifests (32 random bytes in a file only the user reads,
    made on first use)."""
    default = Path(os.environ.get("XDG_CONFIG_HOME", Path.home() / ".config")) / "dualgf"
    path = Path(os.environ.get(RUN_KEY_ENV, default / "run-key"))
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as out:
            out.write(secrets.token_bytes(32))
    key = path.read_bytes()
    if len(key) < 16:
        raise InvalidInputError(f"the run key {path} is too short ({len(key)} bytes)")
    return key


def _digests(files: dict[str, Path]) -> dict[str, str]:
    return {name: hashlib.sha256(path.read_bytes()).hexdigest() for name, path in files.items()}


def _signature(digests: dict[str, str]) -> str:
    message = json.dumps(digests, sort_keys=True).encode()
    return hmac.new(run_key(), message, hashlib.sha256).hexdigest()


def check_manifest(out: Path) -> None:
    """Refuse a run folder whose manifest is missing, not signed with this user's run key, or
    whose files changed since it was written; reads nothing but JSON and bytes."""
    try:
        manifest = json.loads((out / MANIFEST).read_text())
        digests, signature = manifest["sha256"], manifest["hmac"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise FieldFileError(
            f"cannot resume {out}: no valid {MANIFEST} ({err}); a run folder is only "
            "resumed when this program wrote it (its files are unpickled)"
        ) from None
    if not (isinstance(digests, dict) and isinstance(signature, str)) or set(digests) != set(
        _FILES
    ):
        raise FieldFileError(f"cannot resume {out}: its {MANIFEST} is malformed")
    if not hmac.compare_digest(_signature(digests), signature):
        raise FieldFileError(
            f"cannot resume {out}: its {MANIFEST} is not signed with this user's run key, so "
            "the folder was not written by this program here; its files are not read"
        )
    changed = [
        name
        for name, digest in _digests({n: out / n for n in _FILES}).items()
        if not hmac.compare_digest(digest, str(digests[name]))
    ]
    if changed:
        raise FieldFileError(
            f"cannot resume {out}: {', '.join(changed)} changed since the checkpoint; they are "
            "not read"
        )


@dataclass
class TrainBaselineResult:
    """What a finished run left: the directory, the policy file, the curve, the steps."""

    out: Path
    policy: Path
    curve: Path
    steps: int
    wall_seconds: float


class _Progress(BaseCallback):
    """Evaluates on validation episodes, writes the curve, checkpoints, shows tqdm."""

    def __init__(self, run: _Run, progress: bool) -> None:
        super().__init__()
        self.run = run
        self.bar = None
        self.progress = progress

    def _on_training_start(self) -> None:
        if self.progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=self.run.steps,
                initial=self.model.num_timesteps,
                desc=f"{self.run.method.name} {self.run.task}",
                unit="step",
            )

    def _on_step(self) -> bool:
        n = self.model.num_timesteps
        if self.bar is not None:
            self.bar.update(n - self.bar.n)
        if n >= self.run.next_eval:
            self.run.evaluate(self.model)
            self.run.next_eval += self.run.eval_every
        if n >= self.run.next_checkpoint:
            self.run.checkpoint(self.model)
            self.run.next_checkpoint += self.run.checkpoint_every
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


class _Run:
    def __init__(
        self,
        method: Method,
        task: str,
        seed: int,
        steps: int,
        out: Path,
        eval_every: int,
        eval_episodes: int,
        checkpoint_every: int,
        target_file: Path | None = None,
    ) -> None:
        self.method, self.task, self.seed, self.steps, self.out = method, task, seed, steps, out
        self.info = get_task(task)
        self.eval_every, self.eval_episodes = eval_every, eval_episodes
        self.checkpoint_every = checkpoint_every
        self.next_eval = eval_every
        self.next_checkpoint = checkpoint_every
        self.wall_before = 0.0  # wall seconds of earlier sessions of this run
        self.started = time.perf_counter()
        self.setup = Setup(self.info, seed, target_file=target_file)
        self._target_sha256: str | None = None
        self.env = RustVecEnv(
            task,
            NUM_ENVS,
            seed=TRAINING_SEED + seed * 10**8,
            reward=method.reward(self.setup),
            base_action=method.base_action(self.setup),
        )

    @property
    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.started

    def metadata(self, model: Any) -> dict[str, Any]:
        return {
            "method": self.method.name,
            "title": self.method.title,
            "task": self.info.name,
            "layout": self.info.layout.signature,
            "steps": int(model.num_timesteps),
            "seed": self.seed,
            "wall_seconds": round(self.wall, 1),
        }

    def evaluate(self, model: Any) -> None:
        from dualgf.planners import LearnedParams
        from dualgf.planning import plan

        policy = policy_from_model(model, self.method.name, self.setup)
        result = plan(
            self.task,
            planner=self.method.name,
            params=LearnedParams(policy=policy),
            num_episodes=self.eval_episodes,
            seed=VALIDATION_SEED,
        )
        summary = result.summary()
        row = {
            "steps": int(model.num_timesteps),
            "wall_seconds": round(self.wall, 2),
            "env_steps_per_second": round(model.num_timesteps / max(self.wall, 1e-9), 1),
            **{k: (None if v is None else float(v)) for k, v in summary.items() if k != "episodes"},
        }
        path = self.out / "curve.csv"
        new = not path.exists()
        # One row appended whole (a row cut by Ctrl-C would break the curve on resume).
        with deferred_interrupt(), path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            if new:
                writer.writeheader()
            writer.writerow(row)

    def checkpoint(self, model: Any) -> None:
        """The model, the replay buffer and the rest, each written aside and then moved in
        place, so an interruption leaves the previous checkpoint whole."""
        partial = {name: self.out / name.replace(".", ".partial.", 1) for name in _FILES}
        manifest = self.out / (MANIFEST + ".partial")
        try:
            model.save(partial["checkpoint.zip"])
            model.save_replay_buffer(partial["replay_buffer.pkl"])
            torch.save(self.extra_state(model), partial["state.pt"])
            digests = _digests(partial)
            manifest.write_text(json.dumps({"sha256": digests, "hmac": _signature(digests)}))
        except BaseException:
            # Interrupted or failed while writing: the previous checkpoint stands alone.
            for path in (*partial.values(), manifest):
                path.unlink(missing_ok=True)
            raise
        # Ctrl-C held back while the files move: the manifest and the files change together.
        with deferred_interrupt():
            for name, path in partial.items():
                os.replace(path, self.out / name)
            # Last: until it is in place, the files and the old manifest disagree (refused).
            os.replace(manifest, self.out / MANIFEST)

    def target_sha256(self) -> str | None:
        """The SHA-256 of the target field file the method reads, if it reads one (the
        file is hashed once: the run reads no other)."""
        if not self.setup.reads_target:
            return None
        if self._target_sha256 is None:
            self._target_sha256 = hashlib.sha256(self.setup.target_path.read_bytes()).hexdigest()
        return self._target_sha256

    def extra_state(self, model: Any) -> dict[str, Any]:
        state: dict[str, Any] = {
            "method": self.method.name,
            "task": self.task,
            "seed": self.seed,
            "steps": self.steps,
            "next_seed": self.env.next_seed,
            "next_eval": self.next_eval,
            "next_checkpoint": self.next_checkpoint,
            "wall_seconds": float(self.wall),
            "reward": _plain(getattr(self.env.reward, "state", lambda: None)()),
            "target_sha256": self.target_sha256(),
        }
        discriminator = getattr(model, "discriminator", None)
        if discriminator is not None:
            state["discriminator"] = discriminator.state_dict()
            state["discriminator_optimizer"] = discriminator.optimizer.state_dict()
        return state


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars as Python numbers (``torch.load(weights_only=True)``
    reads tensors and plain values only)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def train_baseline(
    method: str,
    task: str,
    *,
    steps: int = PAPER_STEPS,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    eval_every: int = 10_000,
    eval_episodes: int = 20,
    checkpoint_every: int = 10_000,
    resume: bool = False,
    progress: bool = True,
    settings: dict[str, Any] | None = None,
    target: str | os.PathLike[str] | None = None,
) -> TrainBaselineResult:
    """Trains ``method`` on ``task`` for ``steps`` environment steps (see the module doc).

    Args:
        method: ``sac``, ``targf-sac``, ``gail``, ``rce`` or ``heuristic-sac``.
        task: a task whose family serves ``method`` (Navigation/Tracking: the first four;
            Ball Rearrangement: ``targf-sac`` and ``heuristic-sac``).
        steps: environment steps in total (the paper: 0.5 M).
        seed: the run's seed (networks, exploration, training episodes).
        out: the run directory (default ``runs/learned/{method}-{task}-s{seed}``).
        eval_every, eval_episodes: the learning curve's period and validation episodes.
        checkpoint_every: steps between checkpoints.
        resume: continue the run in ``out`` (an error if its checkpoint is missing or
            damaged); without it, a directory that holds a checkpoint is refused. A run
            resumed for more ``steps`` than its replay buffer holds gets a buffer of
            ``steps`` transitions, its old ones kept.
        progress: a tqdm bar.
        settings: overrides of :data:`dualgf.learned.SAC_SETTINGS` for a new run (a resumed
            run keeps its own).
        target: the target field file of the methods that read one (TarGF(SAC)); default
            the shipped one. The policy file carries it; a resumed run must be given the
            field it started with.
    """
    spec = get_method(method)
    info = get_task(task)
    get_family(info.family).check_planner(spec.name)
    seed = check_seed(seed)
    steps = check_count(steps, "steps")
    eval_every = check_count(eval_every, "eval_every")
    eval_episodes = check_count(eval_episodes, "eval_episodes")
    checkpoint_every = check_count(checkpoint_every, "checkpoint_every")
    out = Path(out) if out is not None else Path("runs/learned") / f"{method}-{info.name}-s{seed}"
    present = [name for name in _FILES if (out / name).exists()]
    if not resume and present:
        raise InvalidInputError(
            f"{out} already holds a run ({', '.join(present)}); pass resume=True "
            "(--resume) to continue it, or choose another directory"
        )
    if resume and len(present) < len(_FILES):
        missing = [name for name in _FILES if name not in present]
        raise FieldFileError(f"cannot resume {out}: missing {', '.join(missing)}")
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    target_file = None
    if target is not None:
        target_file = Path(target)
        if not target_file.is_file():
            raise FieldFileError(f"no target field file at {target_file}")
    run = _Run(
        spec,
        info.name,
        seed,
        steps,
        out,
        eval_every,
        eval_episodes,
        checkpoint_every,
        target_file,
    )
    if resume:
        model = _restore(run, spec)
    else:
        model = spec.build(run.env, run.setup, buffer_size=steps, settings=settings)
        (out / "curve.csv").unlink(missing_ok=True)
    remaining = steps - model.num_timesteps
    if remaining > 0:
        model.learn(remaining, callback=_Progress(run, progress), reset_num_timesteps=not resume)
    run.checkpoint(model)
    target_file = run.setup.target_path if run.setup.reads_target else None
    policy = save_policy(model, out / "policy.zip", run.metadata(model), target_file)
    _plot_curve(out / "curve.csv", out / "curve.png", spec.title, info.name)
    return TrainBaselineResult(out, policy, out / "curve.csv", int(model.num_timesteps), run.wall)


def _restore(run: _Run, spec: Method) -> Any:
    out = run.out
    check_manifest(out)  # before anything is unpickled
    try:
        state = torch.load(out / "state.pt", weights_only=True)
        model = spec.algorithm.load(out / "checkpoint.zip", env=run.env, device="cpu")
        model.load_replay_buffer(out / "replay_buffer.pkl")
    except Exception as err:  # a damaged file of any of the three
        raise FieldFileError(f"cannot resume {out}: a checkpoint file is damaged ({err})") from err
    for key, value in (("method", spec.name), ("task", run.task), ("seed", run.seed)):
        if state.get(key) != value:
            raise FieldFileError(f"{out} is a run of {key} {state.get(key)!r}, not {value!r}")
    _grow_replay_buffer(model, run.steps)
    # The env built the method's reward and base action, so the target is read by now.
    saved, current = state.get("target_sha256"), run.target_sha256()
    if saved is not None and saved != current:
        raise FieldFileError(
            f"cannot resume {out}: it was trained with another target field (SHA-256 "
            f"{saved[:12]}…, now {run.setup.target_path} with {str(current)[:12]}…)"
        )
    if current is not None and "target_sha256" not in state:
        warnings.warn(
            f"{out}'s checkpoint predates the record of its target field, so it cannot be "
            f"checked; resuming with {run.setup.target_path}",
            stacklevel=3,
        )
    spec.attach(model, run.setup)
    discriminator = getattr(model, "discriminator", None)
    if discriminator is not None:
        discriminator.load_state_dict(state["discriminator"])
        discriminator.optimizer.load_state_dict(state["discriminator_optimizer"])
    if state["reward"] is not None:
        run.env.reward.load_state(state["reward"])
    run.env.restart_episodes(state["next_seed"])
    run.next_eval, run.next_checkpoint = state["next_eval"], state["next_checkpoint"]
    run.wall_before = float(state["wall_seconds"])
    return model


#: The replay buffer's arrays (SB3's ``ReplayBuffer``), copied when it grows.
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _grow_replay_buffer(model: Any, steps: int) -> None:
    """A run resumed for more steps than its buffer holds gets a buffer of ``steps``
    transitions (as a new run of that length would), the old transitions copied oldest
    first."""
    old = model.replay_buffer
    if steps <= old.buffer_size * old.n_envs:
        return
    new = type(old)(
        steps,
        old.observation_space,
        old.action_space,
        device=old.device,
        n_envs=old.n_envs,
        optimize_memory_usage=old.optimize_memory_usage,
        handle_timeout_termination=old.handle_timeout_termination,
    )
    if old.full:
        order = (np.arange(old.buffer_size) + old.pos) % old.buffer_size
    else:
        order = np.arange(old.pos)
    for name in _BUFFER_ARRAYS:
        source = getattr(old, name, None)
        if source is not None and getattr(new, name, None) is not None:
            getattr(new, name)[: len(order)] = source[order]
    new.pos = len(order) % new.buffer_size
    new.full = len(order) == new.buffer_size
    model.replay_buffer = new
    model.buffer_size = steps


def _plot_curve(csv_path: Path, png_path: Path, method: str, task: str) -> None:
    if csv_path.exists():
        metrics = get_family(get_task(task).family).curve_metrics
        plot_learning_curves({task: {method: csv_path}}, png_path, metrics)
