"""Sweep specifications: a TOML file naming a grid of trials, checked before any trial runs.

A spec holds a ``[sweep]`` table (``name``, ``task``, ``trial``: ``"evaluate"`` or
``"train-evaluate"``, ``description``), a ``[fixed]`` table of settings every trial shares and a
``[grid]`` table of lists, one trial per combination (their product, in the order the keys
are written)::

    [sweep]
    name = "d3-target-noise"
    task = "clustering"
    trial = "evaluate"

    [fixed]
    planner = "dualgf-fixed"
    episodes = 50

    [grid]
    target_t = [0.01, 0.001]
    lambda0 = [1.0, 4.0]

Every setting a trial reads is listed in :data:`SETTINGS` with its type; an unknown key, a
value of the wrong type, an empty grid or a setting given twice is a ``SweepSpecError``
naming it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from dualgf.errors import InvalidInputError
from dualgf.planners import PLANNERS
from dualgf.tasks import TASKS

__all__ = [
    "SETTINGS",
    "TRIAL_KINDS",
    "SweepSpec",
    "SweepSpecError",
    "load_spec",
    "parse_spec",
    "shipped_spec_path",
    "shipped_specs",
]


class SweepSpecError(InvalidInputError):
    """A sweep specification that cannot run (the message names the key and the problem)."""


#: What a trial does: plan with given fields and settings, or train fields first.
TRIAL_KINDS: tuple[str, ...] = ("evaluate", "train-evaluate")

#: ``setting -> (types, what it is)``: every setting a trial reads.
SETTINGS: Mapping[str, tuple[tuple[type, ...], str]] = {
    "planner": ((str,), "the planner (dualgf.planners.PLANNERS)"),
    "episodes": ((int,), "episodes per trial"),
    "seed": ((int,), "base seed of the episodes (validation seeds: from 1,000,000)"),
    "horizon": ((int,), "steps per episode (default: the task's)"),
    "lambda0": ((int, float), "λ_0 (DualGFParams.lambda0)"),
    "c_prime": ((int, float), "c′ (DualGFParams.c_prime)"),
    "target_t": ((int, float), "noise level the target field is read at (App. D.3)"),
    "support_t": ((int, float), "noise level the support field is read at (App. D.3)"),
    "target_examples": ((int,), "target examples the target field is trained on (App. D.2)"),
    "support_examples": ((int,), "support examples the support field is trained on (App. D.2)"),
    "train_steps": ((int,), "training steps of each trained field"),
    "train_seed": ((int,), "seed of the examples and the training"),
}
#: Settings that make a ``train-evaluate`` trial train a field.
TRAINING_SETTINGS = ("target_examples", "support_examples", "train_steps", "train_seed")
#: Keys of the ``[sweep]`` table.
_SWEEP_KEYS: dict[str, type] = {
    "name": str,
    "task": str,
    "trial": str,
    "description": str,
    "metrics": list,
}


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep: its name, task, trial kind, shared settings and grid."""

    name: str
    task: str
    trial: str
    description: str
    fixed: Mapping[str, Any]
    grid: Mapping[str, tuple[Any, ...]]
    #: The metrics its figure draws (the family's summary keys); empty: none chosen.
    metrics: tuple[str, ...] = ()

    def trials(self) -> list[dict[str, Any]]:
        """Every trial's settings: ``fixed`` with one combination of the grid each."""
        keys = list(self.grid)
        return [
            {**self.fixed, **dict(zip(keys, values, strict=True))}
            for values in itertools.product(*(self.grid[k] for k in keys))
        ]

    def fingerprint(self) -> str:
        """A hash of what the sweep is (name, task, trial kind, fixed settings, grid keys), so
        a results folder of another sweep is told apart; the grid's values may grow."""
        payload = {
            "name": self.name,
            "task": self.task,
            "trial": self.trial,
            "fixed": dict(self.fixed),
            "grid_keys": list(self.grid),
        }
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def _check_value(key: str, value: Any, where: str) -> Any:
    if key not in SETTINGS:
        known = ", ".join(sorted(SETTINGS))
        raise SweepSpecError(f"{where}: unknown setting {key!r}; known settings: {known}")
    types, _ = SETTINGS[key]
    if isinstance(value, bool) or not isinstance(value, types):
        names = " or ".join(t.__name__ for t in types)
        raise SweepSpecError(f"{where}: {key} must be {names}, got {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise SweepSpecError(f"{where}: {key} must be finite, got {value!r}")
    if key == "planner" and value not in PLANNERS:
        raise SweepSpecError(f"{where}: unknown planner {value!r}")
    if key in ("target_t", "support_t") and not 0.0 < value <= 1.0:
        raise SweepSpecError(f"{where}: {key} must be in (0, 1], got {value!r}")
    positive = ("episodes", "horizon", "target_examples", "support_examples", "train_steps")
    if key in positive and value < 1:
        raise SweepSpecError(f"{where}: {key} must be >= 1, got {value!r}")
    if key in ("seed", "train_seed") and value < 0:
        raise SweepSpecError(f"{where}: {key} must be >= 0, got {value!r}")
    return value


def parse_spec(data: Mapping[str, Any], source: str = "spec") -> SweepSpec:
    """A spec from its parsed TOML tables, checked (``source`` names it in errors)."""
    unknown = set(data) - {"sweep", "fixed", "grid"}
    if unknown:
        raise SweepSpecError(
            f"{source}: unknown table(s) {sorted(unknown)}; a spec has [sweep], [fixed], [grid]"
        )
    sweep = data.get("sweep")
    if not isinstance(sweep, Mapping):
        raise SweepSpecError(f"{source}: needs a [sweep] table with name, task and trial")
    for key, value in sweep.items():
        if key not in _SWEEP_KEYS:
            raise SweepSpecError(f"{source}: [sweep] has an unknown key {key!r}")
        wanted = _SWEEP_KEYS[key]
        if not isinstance(value, wanted) or (
            wanted is list and not (value and all(isinstance(m, str) for m in value))
        ):
            what = "a non-empty list of strings" if wanted is list else "a string"
            raise SweepSpecError(f"{source}: [sweep] {key} must be {what}, got {value!r}")
    for key in ("name", "task", "trial"):
        if key not in sweep:
            raise SweepSpecError(f"{source}: [sweep] needs {key!r}")
    if sweep["task"] not in TASKS:
        raise SweepSpecError(f"{source}: unknown task {sweep['task']!r}; known: {', '.join(TASKS)}")
    if sweep["trial"] not in TRIAL_KINDS:
        raise SweepSpecError(
            f"{source}: trial must be one of {', '.join(TRIAL_KINDS)}, got {sweep['trial']!r}"
        )
    fixed = data.get("fixed", {})
    grid = data.get("grid")
    if not isinstance(fixed, Mapping):
        raise SweepSpecError(f"{source}: [fixed] must be a table")
    if not isinstance(grid, Mapping) or not grid:
        raise SweepSpecError(f"{source}: needs a non-empty [grid] table of lists")
    checked_fixed = {k: _check_value(k, v, f"{source} [fixed]") for k, v in fixed.items()}
    checked_grid: dict[str, tuple[Any, ...]] = {}
    for key, values in grid.items():
        if key in checked_fixed:
            raise SweepSpecError(f"{source}: {key!r} is in both [fixed] and [grid]")
        if not isinstance(values, list) or not values:
            raise SweepSpecError(f"{source} [grid]: {key} must be a non-empty list, got {values!r}")
        checked = tuple(_check_value(key, v, f"{source} [grid]") for v in values)
        if len(set(checked)) != len(checked):
            raise SweepSpecError(f"{source} [grid]: {key} lists a value twice")
        checked_grid[key] = checked
    settings = {**checked_fixed, **checked_grid}
    if "planner" not in settings:
        raise SweepSpecError(f"{source}: needs a planner in [fixed] or [grid]")
    training = [k for k in TRAINING_SETTINGS if k in settings]
    if sweep["trial"] == "evaluate" and training:
        raise SweepSpecError(
            f"{source}: an 'evaluate' sweep trains nothing; {training} need trial = "
            "'train-evaluate'"
        )
    if sweep["trial"] == "train-evaluate" and not (
        "target_examples" in settings or "support_examples" in settings
    ):
        raise SweepSpecError(
            f"{source}: a 'train-evaluate' sweep needs target_examples or support_examples"
        )
    return SweepSpec(
        name=sweep["name"],
        task=sweep["task"],
        trial=sweep["trial"],
        description=sweep.get("description", ""),
        fixed=checked_fixed,
        grid=checked_grid,
        metrics=tuple(sweep.get("metrics", ())),
    )


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """The spec in the TOML file ``path`` (or a shipped one by name: ``"d3-target-noise"``,
    :func:`dualgf.sweeps.shipped_specs`), checked."""
    file = Path(path)
    if not file.exists() and os.sep not in str(path) and not str(path).endswith(".toml"):
        file = shipped_spec_path(str(path))
    try:
        data = tomllib.loads(file.read_text())
    except FileNotFoundError:
        raise SweepSpecError(f"no sweep spec at {str(path)!r}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SweepSpecError(f"{file}: not a TOML file ({exc})") from None
    return parse_spec(data, str(file))


def shipped_specs() -> tuple[str, ...]:
    """The names of the specs that ship (``dualgf/sweeps/specs/*.toml``)."""
    folder = Path(str(resources.files("dualgf.sweeps") / "specs"))
    return tuple(sorted(p.stem for p in folder.glob("*.toml")))


def shipped_spec_path(name: str) -> Path:
    """The file of the shipped spec ``name``."""
    if name not in shipped_specs():
        raise SweepSpecError(
            f"no sweep spec file {name!r} and no shipped spec of that name; shipped: "
            f"{', '.join(shipped_specs())}"
        )
    return Path(str(resources.files("dualgf.sweeps") / "specs" / f"{name}.toml"))
