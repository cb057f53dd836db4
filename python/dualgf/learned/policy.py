"""Trained policies as files, and running them on a batch of episodes.

A policy file is a zip of two entries: ``dualgf.json`` (the format, the method, the task and
its state layout, the training steps and seed) and ``actor.pth`` (the state dict of the SB3
actor, the only part planning needs; the critics, optimisers and replay buffer stay in the
run's checkpoint). :func:`load_policy` reads the metadata first and refuses a file made for
another task, layout or method before any weights are read; the actor is rebuilt with the
method's architecture and loaded strictly, so a damaged or foreign file is an error too.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dualgf.errors import FieldFileError
from dualgf.tasks import TaskInfo, get_task

from .methods import Setup, get_method

__all__ = ["POLICY_ENTRY", "POLICY_FORMAT", "LoadedPolicy", "load_policy", "save_policy"]

#: The metadata entry inside a policy zip.
POLICY_ENTRY: str = "dualgf.json"
#: Its ``format`` value, and the format version (bump on incompatible changes).
POLICY_FORMAT: str = "dualgf-policy"
POLICY_FORMAT_VERSION: int = 1


#: The actor's entry inside a policy zip.
ACTOR_ENTRY: str = "actor.pth"


def save_policy(model: Any, path: str | os.PathLike[str], metadata: dict[str, Any]) -> Path:
    """Writes the actor of ``model`` (an SB3 SAC) with ``metadata`` (method, task, ...)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    record = {"format": POLICY_FORMAT, "format_version": POLICY_FORMAT_VERSION, **metadata}
    weights = io.BytesIO()
    torch.save(model.actor.state_dict(), weights)
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(POLICY_ENTRY, json.dumps(record, indent=1, sort_keys=True))
        archive.writestr(ACTOR_ENTRY, weights.getvalue())
    os.replace(tmp, path)
    return path


def read_policy_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``dualgf.json`` entry of a policy file, checked for format."""
    path = Path(path)
    if not path.is_file():
        raise FieldFileError(f"no policy file at {path}")
    try:
        with zipfile.ZipFile(path) as archive:
            record = json.loads(archive.read(POLICY_ENTRY))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as err:
        raise FieldFileError(f"{path} is not a dualgf policy file ({err})") from err
    if record.get("format") != POLICY_FORMAT:
        raise FieldFileError(
            f"{path} is not a dualgf policy file (format {record.get('format')!r})"
        )
    if record.get("format_version") != POLICY_FORMAT_VERSION:
        raise FieldFileError(
            f"{path} has policy format version {record.get('format_version')}, "
            f"this dualgf reads {POLICY_FORMAT_VERSION}"
        )
    return record


@dataclass
class LoadedPolicy:
    """A policy ready to act: ``act(states)`` gives the commands (m/s), the method's base
    action included."""

    method: str
    task: str
    metadata: dict[str, Any]
    model: Any
    base_action: Any

    def act(self, states: np.ndarray) -> np.ndarray:
        """Deterministic commands for ``states`` ``(B, d)``."""
        with torch.inference_mode():
            actions, _ = self.model.predict(states, deterministic=True)
        actions = np.asarray(actions, dtype=np.float32)
        if self.base_action is not None:
            actions = actions + self.base_action(states)
        return np.ascontiguousarray(actions, dtype=np.float32)


def policy_from_model(model: Any, method: str, info: TaskInfo, seed: int = 0) -> LoadedPolicy:
    """A model being trained, as a :class:`LoadedPolicy` (for evaluation during training)."""
    setup = Setup(info, seed)
    return LoadedPolicy(method, info.name, {}, model.policy, get_method(method).base_action(setup))


def load_policy(path: str | os.PathLike[str], *, method: str, task: str) -> LoadedPolicy:
    """Loads a policy file for ``method`` on ``task``; refuses one made for another task,
    state layout or method."""
    record = read_policy_metadata(path)
    info = get_task(task)
    for key, expected in (
        ("method", method),
        ("task", info.name),
        ("layout", info.layout.signature),
    ):
        if record.get(key) != expected:
            raise FieldFileError(
                f"{path} is a policy for {key} {record.get(key)!r}, not {expected!r}"
            )
    spec = get_method(method)
    policy = build_policy(info)
    try:
        with zipfile.ZipFile(path) as archive:
            state = torch.load(io.BytesIO(archive.read(ACTOR_ENTRY)), weights_only=True)
        policy.actor.load_state_dict(state, strict=True)
    except Exception as err:  # a damaged archive or weights of another architecture
        raise FieldFileError(f"{path}: the actor could not be loaded ({err})") from err
    policy.set_training_mode(False)
    setup = Setup(info, int(record.get("seed", 0)))
    return LoadedPolicy(method, info.name, record, policy, spec.base_action(setup))


def build_policy(info: TaskInfo) -> Any:
    """An untrained SB3 SAC policy with the methods' architecture for ``info``'s task."""
    from stable_baselines3.sac.policies import SACPolicy

    from dualgf.envs import task_spaces

    from .methods import SAC_SETTINGS, policy_kwargs

    observation_space, action_space = task_spaces(info)
    rate = float(SAC_SETTINGS["learning_rate"])
    return SACPolicy(observation_space, action_space, lambda _: rate, **policy_kwargs(info))
