"""The bad-input probe (issue 33): bad or hostile values through every public entry point,
for every task of every family (the cases grow with the families), each of which must
raise a named ``DualGFError`` (which also derives from the matching built-in), never a raw
``ValueError``, ``KeyError``, ``AttributeError``, ``TypeError`` or ``EOFError``, a panic, a
hang or a silent result. Files are probed in ``test_bad_files.py``, the command line in
``test_cli.py``, Ctrl-C in ``test_interrupt.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

import dualgf
from dualgf import errors
from dualgf.planners import (
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    PotentialFieldParams,
    PRMParams,
    TarGFORCAParams,
)

#: Values that are not counts (zero, negative, fractional, boolean, text, huge); and None
#: where a count is required.
BAD_COUNTS = [0, -1, 1.5, True, "3", 10**30]
REQUIRED = [*BAD_COUNTS, None]
#: Values that are not seeds.
BAD_SEEDS = [-1, 2**64, 1.0, "0", None, True]
#: Values that are not real numbers of a setting, or not finite, or beyond float32.
BAD_NUMBERS = [math.nan, math.inf, -math.inf, 1e39, "1", None, True]


def _cases_for(task: str) -> Iterator[tuple[str, Callable[[], Any]]]:
    """(name, call) pairs of bad calls about ``task``."""
    plan = dualgf.plan
    for n in REQUIRED:
        yield f"num_episodes={n!r}", lambda n=n: plan(task, num_episodes=n, horizon=1)
        yield f"target count={n!r}", lambda n=n: dualgf.sample_target_examples(task, n)
        yield f"initial count={n!r}", lambda n=n: dualgf.sample_initial_states(task, n)
        yield f"support layouts={n!r}", lambda n=n: dualgf.sample_support_examples(task, n)
        yield f"vector env num_envs={n!r}", lambda n=n: dualgf.DualGFVectorEnv(task, n)
    for n in BAD_COUNTS:  # None: the task's own
        yield f"horizon={n!r}", lambda n=n: plan(task, horizon=n)
        yield f"support per_layout={n!r}", lambda n=n: dualgf.sample_support_examples(task, 2, n)
    for s in BAD_SEEDS:
        yield f"seed={s!r}", lambda s=s: plan(task, seed=s, horizon=1)
        yield f"target seed={s!r}", lambda s=s: dualgf.sample_target_examples(task, 2, s)
    for p in ["nope", 3, None, ["dualgf"], "DualGF"]:
        yield f"planner={p!r}", lambda p=p: plan(task, planner=p, horizon=1)
    for b in ["torchscript", "x", None, 1]:
        yield f"field_backend={b!r}", lambda b=b: plan(task, field_backend=b, horizon=1)
    for f in [42, "exact-ish", iter([None, None]), [None, None], [1, 2], ["/no/a", "/no/b"]]:
        yield f"fields={f!r}", lambda f=f: plan(task, fields=f, horizon=1)
    yield "fields of one", lambda: plan(task, fields=[dualgf.load_shipped_fields(task)[0]])
    yield "procedure", lambda: dualgf.sample_support_examples(task, 2, procedure="x")
    # Settings of another planner, or of a planner that does not serve the family.
    yield "PRMParams to dualgf", lambda: plan(task, params=PRMParams(), horizon=1)
    yield (
        "DualGFParams to prm",
        lambda: plan(task, planner="prm", params=DualGFParams(0, 0), horizon=1),
    )
    yield (
        "fields to a learned planner",
        lambda: plan(task, planner="sac", fields="exact", params=LearnedParams(), horizon=1),
    )
    yield "a wrong rule", lambda: plan(task, params=DualGFParams(1, 0, rule="fixed"), horizon=1)
    # Environments: actions of the wrong shape, type or value.
    for name, action in [
        ("shape", np.zeros(1)),
        ("text", np.array(["a"])),
        ("nan", None),
    ]:
        yield f"env action {name}", lambda a=action: _step(task, a)
    yield "env render mode", lambda: dualgf.DualGFEnv(task, render_mode="human")
    yield "env reset scene", lambda: dualgf.DualGFEnv(task).reset(options={"scene": 42})


def _step(task: str, action: np.ndarray | None) -> None:
    env = dualgf.DualGFEnv(task)
    env.reset(seed=0)
    if action is None:
        action = np.full(env.action_space.shape, np.nan)
    env.step(action)


def _general_cases() -> Iterator[tuple[str, Callable[[], Any]]]:
    """Bad calls that concern no task in particular."""
    for t in ["nope", 3, None, "", "NAVIGATION-STATIC"]:
        yield f"task={t!r}", lambda t=t: dualgf.get_task(t)
        yield f"plan {t!r}", lambda t=t: dualgf.plan(t)
        yield f"sample {t!r}", lambda t=t: dualgf.sample_target_examples(t, 2)
        yield f"family_of {t!r}", lambda t=t: dualgf.family_of(t)
        yield f"env {t!r}", lambda t=t: dualgf.DualGFEnv(t)
    yield "scene of the wrong type", lambda: dualgf.plan(42)
    yield "user scene, no start", lambda: dualgf.plan({"goal": [0, 0], "obstacles": []})
    yield (
        "user scene, nan start",
        lambda: dualgf.plan({"start": [math.nan, 0], "goal": [0.1, 0.1], "obstacles": []}),
    )
    yield (
        "user scene for a ball task",
        lambda: dualgf.plan(
            {"start": [0, 0], "goal": [0.1, 0.1], "obstacles": []}, task="clustering"
        ),
    )
    for name in ("lambda0", "c_prime", "mu_lambda", "lambda_grad_clip"):
        for v in BAD_NUMBERS:
            kwargs = {"lambda0": 1.0, "c_prime": 0.0, name: v}
            yield f"DualGFParams {name}={v!r}", lambda k=kwargs: DualGFParams(**k)
            yield f"DualGFPlusParams {name}={v!r}", lambda k=kwargs: DualGFPlusParams(**k)
    yield (
        "negative lambda0 planned",
        lambda: dualgf.plan("navigation-static", params=DualGFParams(-1.0, 0.0), horizon=1),
    )
    for name in ("lookahead", "stall_window", "follow_timeout", "circling_window"):
        for v in [-1, 10**9, 2.0, None]:
            yield f"DualGFPlusParams {name}={v!r}", lambda n=name, v=v: DualGFPlusParams(**{n: v})
    for v in [0.0, -1.0, 2.0, math.nan, "0.1"]:
        yield f"support_t={v!r}", lambda v=v: DualGFPlusParams(support_t=v)
    for name, values in [
        ("num_samples", [0, -1, 10**6, 2.5, None]),
        ("k_neighbours", [0, 10**6, 1.5, None]),
        ("max_edge_length", [0.0, -1.0, *BAD_NUMBERS]),
    ]:
        for v in values:
            yield f"PRMParams {name}={v!r}", lambda n=name, v=v: PRMParams(**{n: v})
    for name in ("zeta", "eta", "q_star"):
        for v in [-1.0, 0.0, *BAD_NUMBERS]:
            yield (
                f"PotentialFieldParams {name}={v!r}",
                lambda n=name, v=v: PotentialFieldParams(**{n: v}),
            )
    for name, values in [
        ("neighbours", [0, -1, 10**6, 1.5, None]),
        ("time_horizon", [0.0, *BAD_NUMBERS]),
        ("radius", [-1.0, *BAD_NUMBERS]),
        ("infeasible", ["x", None]),
    ]:
        for v in values:
            yield f"TarGFORCAParams {name}={v!r}", lambda n=name, v=v: TarGFORCAParams(**{n: v})
    for path in ["/no/such.npz", "/proc", "/dev/null", __file__]:
        yield f"load_examples {path}", lambda p=path: dualgf.load_examples(p)
        yield f"load_field {path}", lambda p=path: dualgf.fields.load_field(p)
        yield (
            f"policy {path}",
            lambda p=path: dualgf.plan(
                "navigation-static", planner="sac", params=LearnedParams(policy=p), horizon=1
            ),
        )
    yield "vector env step shape", lambda: _vector_step(np.zeros((3, 2)))
    yield "vector env step nan", lambda: _vector_step(np.full((2, 2), np.nan))


def _vector_step(actions: np.ndarray) -> None:
    env = dualgf.DualGFVectorEnv("navigation-static", 2)
    env.reset(seed=0)
    env.step(actions)


#: A missing file is Python's own FileNotFoundError (an OSError, as ``open`` raises).
MISSING = (errors.DualGFError, FileNotFoundError)

CASES = dict(_general_cases())
for _task in dualgf.TASKS:
    CASES.update({f"{_task}: {name}": call for name, call in _cases_for(_task)})


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_a_named_error(case: str) -> None:
    expected = MISSING if "/no/" in case else errors.DualGFError
    with pytest.raises(expected) as raised:
        CASES[case]()
    assert str(raised.value), "the error names nothing"


def test_the_probe_covers_every_task_and_grows_with_them() -> None:
    per_task = len(list(_cases_for("navigation-static")))
    assert len(CASES) >= len(dualgf.TASKS) * per_task
    assert len(CASES) >= 380, len(CASES)
