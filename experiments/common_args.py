"""Command-line options the Navigation experiments share: candidate field files in place of the
shipped ones, and the first validation seed.

Validation seeds start at 1,000,000, disjoint from the evaluation's (0 to 4099), so that a
setting chosen on them is not chosen on the episodes it is reported on.
"""

from __future__ import annotations

import argparse
from typing import Any

from dualgf.fields import load_field
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import tasks_of

#: The first validation seed; the evaluation's seeds lie below it.
VALIDATION_SEED = 1_000_000

#: The Navigation family's tasks, in the paper's order (the studies here run on them).
NAVIGATION_TASKS: tuple[str, ...] = tasks_of("navigation")


def add_field_arguments(parser: argparse.ArgumentParser) -> None:
    """``--target F`` / ``--support F``: field files to use in place of the shipped ones."""
    parser.add_argument("--target", default=None, help="target field file (default: shipped)")
    parser.add_argument("--support", default=None, help="support field file (default: shipped)")


def fields_from(args: argparse.Namespace, task: str = "navigation-dynamic") -> tuple[Any, Any]:
    """The ``(target, support)`` fields ``args`` name, the shipped ones (of ``task``'s
    family) where they name none."""
    target, support = load_shipped_fields(task)
    if args.target is not None:
        target = load_field(args.target, kind="target")
    if args.support is not None:
        support = load_field(args.support, kind="support")
    return target, support


def add_seed_argument(parser: argparse.ArgumentParser) -> None:
    """``--seed S``: the first validation seed (for a confirmation on further episodes)."""
    parser.add_argument(
        "--seed", type=int, default=VALIDATION_SEED, help="first validation seed (≥ 1,000,000)"
    )


def validation_seed(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """``args.seed``, refused (a usage error) if it is an evaluation seed."""
    if args.seed < VALIDATION_SEED:
        parser.error(f"--seed must be a validation seed (≥ {VALIDATION_SEED})")
    return int(args.seed)
