"""What one sweep trial does, with the project's own functions: train fields on a number of
examples with the recipe of the field that ships (App. D.2), read fields at other noise
levels (App. D.3), and plan validation episodes with given planner settings (App. D.1)."""

from __future__ import annotations

import functools
import hashlib
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from dualgf.errors import FieldFileError, UnsupportedError
from dualgf.planners import PLANNERS, DualGFParams, DualGFPlusParams, default_params
from dualgf.shipped import shipped_field_path
from dualgf.tasks import get_task

__all__ = ["VALIDATION_SEED", "run_trial", "trial_key"]

#: First seed of the sweeps' episodes (ours: disjoint from ``dualgf eval``'s seeds, 0-4099,
#: so a sweep tunes on validation episodes only).
VALIDATION_SEED = 1_000_000
#: Episodes of a trial unless the spec says otherwise.
DEFAULT_EPISODES = 50
#: The training options a trained field takes over from the field that ships.
_RECIPE = (
    "batch_size",
    "lr",
    "hidden_dim",
    "t_max",
    "network",
    "score_target",
    "ema_rate",
    "noise_draws",
)


def trial_key(task: str, trial: str, settings: dict[str, Any]) -> str:
    """The trial's key: a hash of its settings, the task's constants (its world) and the
    shipped fields it starts from, so a trial runs again when any of them changes."""
    info = get_task(task)
    planner = settings["planner"]
    field_set = PLANNERS[planner].field_set
    fields = []
    for kind in ("target", "support"):
        try:
            path = shipped_field_path(task, kind, field_set)
        except (UnsupportedError, FieldFileError):  # no shipped field of that set
            fields.append(None)
            continue
        fields.append(_file_hash(path, path.stat().st_mtime_ns))
    payload = {
        "task": task,
        "trial": trial,
        "settings": settings,
        "world": dict(info.config),
        "fields": fields,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]


@functools.lru_cache(maxsize=32)
def _file_hash(path: Path, mtime_ns: int) -> str:
    """The sha256 of a file (read once per version: every trial of a sweep keys on it)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _train(task: str, kind: str, count: int, settings: dict[str, Any], folder: Path) -> Path:
    """A ``kind`` field trained on ``count`` examples with the shipped field's recipe (its
    recorded training options); resumable from its checkpoint in ``folder``."""
    from dualgf.examples import sample_support_examples, sample_target_examples
    from dualgf.fields import load_field, train_field_from_examples
    from dualgf.registry import family_of

    family = family_of(task)
    shipped = load_field(shipped_field_path(task, kind), kind=kind)
    recipe = shipped.metadata.get("extra", {}).get("training", {})
    seed = int(settings.get("train_seed", 0))
    if kind == "target":
        examples = sample_target_examples(task, count, seed=seed)
    else:
        group = get_task(task).support_group
        examples = sample_support_examples(task, max(1, count // group), seed=seed)
    options = {k: recipe[k] for k in _RECIPE if k in recipe}
    steps = int(settings.get("train_steps", recipe.get("steps", 4000)))
    checkpoint = folder / f"{kind}.ckpt"
    result = train_field_from_examples(
        examples,
        task=family.field_task(task, kind),
        seed=seed,
        steps=steps,
        checkpoint_path=checkpoint,
        resume=checkpoint.exists(),
        progress=False,
        num_threads=1,
        **options,
    )
    return result.export(
        folder / f"{kind}.safetensors",
        any_count=kind == "support" and family.support_any_count,
        extra={"sweep_examples": count},
    )


def _params(planner: str, task: str, settings: dict[str, Any]) -> Any:
    params = default_params(planner, task)
    changes = {k: float(settings[k]) for k in ("lambda0", "c_prime") if k in settings}
    if changes and not isinstance(params, DualGFParams | DualGFPlusParams):
        raise UnsupportedError(f"planner {planner!r} has no λ_0 or c′")
    return replace(params, **changes) if changes else params


def run_trial(task: str, trial: str, settings: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Runs one trial (``folder`` holds its artifacts) and returns its metrics: the
    family's summary of the episodes, and the seconds spent training and planning."""
    import torch

    from dualgf.fields import load_field
    from dualgf.planning import plan
    from dualgf.shipped import load_shipped_fields

    folder.mkdir(parents=True, exist_ok=True)
    planner = settings["planner"]
    started = time.perf_counter()
    # One torch thread per trial: trials run side by side, one per core.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        fields: list[Any] | None = None
        if planner.startswith("dualgf") or planner == "targf-orca":
            fields = list(load_shipped_fields(task, PLANNERS[planner].field_set))
        if trial == "train-evaluate":
            for index, kind in enumerate(("target", "support")):
                count = settings.get(f"{kind}_examples")
                if count is not None:
                    assert fields is not None
                    path = _train(task, kind, int(count), settings, folder)
                    fields[index] = load_field(path, kind=kind)
        trained = time.perf_counter()
        if fields is not None:
            for index, kind in enumerate(("target", "support")):
                level = settings.get(f"{kind}_t")
                if level is not None:
                    fields[index] = fields[index].at_noise_level(float(level))
        result = plan(
            task,
            planner=planner,
            fields=None if fields is None else tuple(fields),
            params=_params(planner, task, settings),
            num_episodes=int(settings.get("episodes", DEFAULT_EPISODES)),
            seed=int(settings.get("seed", VALIDATION_SEED)),
            horizon=settings.get("horizon"),
        )
        summary = result.summary()
    finally:
        torch.set_num_threads(previous)
    finished = time.perf_counter()
    return {
        **{k: (None if v is None else float(v)) for k, v in summary.items()},
        "train_seconds": trained - started,
        "plan_seconds": finished - trained,
    }
