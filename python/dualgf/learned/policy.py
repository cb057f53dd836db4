"""Trained policies as files, and running them on a batch of episodes.

A policy file is a zip of two entries: ``dualgf.json`` (the format, the method, the task and
its state layout, the training steps and seed) and ``actor.pth`` (the state dict of the SB3
actor, the only part planning needs; the critics, optimisers and replay buffer stay in the
run's checkpoint); a method that reads the target field (TarGF(SAC): its reward and base
action) adds a third, ``target.safetensors``, the field file it was trained with, so the policy acts
with its own field whatever field the package ships later (``dualgf.json`` then names its
SHA-256 and where it came from; a file without it acts with the shipped field).
:func:`load_policy` reads the metadata first and refuses a file made for another task,
layout or method before any weights are read; the actor is rebuilt with the
method's architecture and loaded strictly, so a damaged or foreign file is an error too.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dualgf._files import atomic_output
from dualgf.errors import FieldFileError, PolicyFileError
from dualgf.tasks import TaskInfo, get_task

from .methods import Setup, get_method

__all__ = [
    "POLICY_ENTRY",
    "POLICY_FORMAT",
    "LoadedPolicy",
    "convert_policy",
    "load_policy",
    "save_policy",
]

#: The metadata entry inside a policy zip.
POLICY_ENTRY: str = "dualgf.json"
#: Its ``format`` value, and the format version (bump on incompatible changes).
POLICY_FORMAT: str = "dualgf-policy"
POLICY_FORMAT_VERSION: int = 1


#: The actor's entry inside a policy zip.
ACTOR_ENTRY: str = "actor.pth"
#: The entry of the target field a method was trained with, where it reads one.
TARGET_ENTRY: str = "target.safetensors"
#: That entry in policies written before field files of format 2 (a TorchScript field file);
#: ``dualgf convert-field`` converts such a policy.
LEGACY_TARGET_ENTRY: str = "target.pt"


def save_policy(
    model: Any,
    path: str | os.PathLike[str],
    metadata: dict[str, Any],
    target_file: str | os.PathLike[str] | None = None,
) -> Path:
    """Writes the actor of ``model`` (an SB3 SAC) with ``metadata`` (method, task, ...), and
    the target field file ``target_file`` the method read, if any."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"format": POLICY_FORMAT, "format_version": POLICY_FORMAT_VERSION, **metadata}
    target = None if target_file is None else Path(target_file).read_bytes()
    if target is not None:
        record["target_field"] = {
            "sha256": hashlib.sha256(target).hexdigest(),
            "source": Path(target_file).name,  # type: ignore[arg-type]
        }
    weights = io.BytesIO()
    torch.save(model.actor.state_dict(), weights)
    with atomic_output(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(POLICY_ENTRY, json.dumps(record, indent=1, sort_keys=True))
        archive.writestr(ACTOR_ENTRY, weights.getvalue())
        if target is not None:
            archive.writestr(TARGET_ENTRY, target)
    return path


def read_policy_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``dualgf.json`` entry of a policy file, checked for format."""
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"no policy file at {path}")
    try:
        with zipfile.ZipFile(path) as archive:
            record = json.loads(archive.read(POLICY_ENTRY))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as err:
        raise PolicyFileError(f"{path} is not a dualgf policy file ({err})") from err
    if not isinstance(record, dict):
        raise PolicyFileError(
            f"{path} is not a dualgf policy file ({POLICY_ENTRY} is a JSON "
            f"{type(record).__name__}, not an object)"
        )
    if record.get("format") != POLICY_FORMAT:
        raise PolicyFileError(
            f"{path} is not a dualgf policy file (format {record.get('format')!r})"
        )
    if record.get("format_version") != POLICY_FORMAT_VERSION:
        raise PolicyFileError(
            f"{path} has policy format version {record.get('format_version')}, "
            f"this dualgf reads {POLICY_FORMAT_VERSION}"
        )
    return record


def convert_policy(old: str | os.PathLike[str], new: str | os.PathLike[str]) -> Path:
    """A policy file whose target field is of format 1 (``target.pt``, TorchScript) with that
    field converted to format 2 (:func:`dualgf.fields.legacy.convert_field`: its weights read
    without running code), every other entry copied as it is and the record's SHA-256 updated
    (the old one kept as ``converted_from_sha256``). Returns the path written."""
    from dualgf.fields.legacy import convert_field

    old, new = Path(old), Path(new)
    record = read_policy_metadata(old)
    with zipfile.ZipFile(old) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    if LEGACY_TARGET_ENTRY not in entries:
        raise PolicyFileError(f"{old} carries no target field of format 1: nothing to convert")
    with tempfile.TemporaryDirectory() as folder:
        legacy = Path(folder) / LEGACY_TARGET_ENTRY
        legacy.write_bytes(entries.pop(LEGACY_TARGET_ENTRY))
        converted = convert_field(legacy, Path(folder) / TARGET_ENTRY).read_bytes()
    record["target_field"] = {
        **record.get("target_field", {}),
        "sha256": hashlib.sha256(converted).hexdigest(),
        "converted_from_sha256": record.get("target_field", {}).get("sha256"),
    }
    entries[POLICY_ENTRY] = json.dumps(record, indent=1, sort_keys=True).encode()
    entries[TARGET_ENTRY] = converted
    with atomic_output(new) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    return new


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


def policy_from_model(model: Any, method: str, setup: Setup) -> LoadedPolicy:
    """A model being trained on ``setup``, as a :class:`LoadedPolicy` (for evaluation
    during training)."""
    return LoadedPolicy(
        method, setup.info.name, {}, model.policy, get_method(method).base_action(setup)
    )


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
            raise PolicyFileError(
                f"{path} is a policy for {key} {record.get(key)!r}, not {expected!r}"
            )
    spec = get_method(method)
    policy = build_policy(info)
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if LEGACY_TARGET_ENTRY in names:
                raise PolicyFileError(
                    f"{path} carries a target field of format 1 (TorchScript), which this dualgf "
                    f"no longer loads: convert the policy with `dualgf convert-field {path} "
                    "NEW.zip`"
                )
            state = torch.load(io.BytesIO(archive.read(ACTOR_ENTRY)), weights_only=True)
            target = archive.read(TARGET_ENTRY) if TARGET_ENTRY in names else None
        policy.actor.load_state_dict(state, strict=True)
    except FieldFileError:
        raise
    except Exception as err:  # a damaged archive or weights of another architecture
        raise PolicyFileError(f"{path}: the actor could not be loaded ({err})") from err
    policy.set_training_mode(False)
    seed = record.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PolicyFileError(f"{path}: key 'seed' must be an integer >= 0, got {seed!r}")
    if target is None:
        return LoadedPolicy(method, info.name, record, policy, spec.base_action(Setup(info, seed)))
    carried = record.get("target_field", {})
    expected = carried.get("sha256") if isinstance(carried, dict) else None
    if hashlib.sha256(target).hexdigest() != expected:
        raise PolicyFileError(f"{path}: its target field does not match the SHA-256 it records")
    with tempfile.TemporaryDirectory() as folder:
        field_file = Path(folder) / TARGET_ENTRY
        field_file.write_bytes(target)
        setup = Setup(info, seed, target_file=field_file)
        setup.target_field  # noqa: B018 -- loaded while the file exists
        base_action = spec.base_action(setup)
    return LoadedPolicy(method, info.name, record, policy, base_action)


def build_policy(info: TaskInfo) -> Any:
    """An untrained SB3 SAC policy with the methods' architecture for ``info``'s task."""
    from stable_baselines3.sac.policies import SACPolicy

    from dualgf.envs import task_spaces

    from .methods import SAC_SETTINGS, policy_kwargs

    observation_space, action_space = task_spaces(info)
    rate = float(SAC_SETTINGS["learning_rate"])
    return SACPolicy(observation_space, action_space, lambda _: rate, **policy_kwargs(info))
