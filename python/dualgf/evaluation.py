"""``dualgf eval``: every planner on every task over several seeds, as the paper's tables.

For each (task, planner, seed) the episodes ``seed + i``, ``i < episodes``, start from the
same initial states for every planner (§5.2). Each finished run is written at once to
``<out>/runs/<task>__<planner>__seed<seed>.json``, so an interrupted evaluation keeps what it
finished and resumes from there. The tables (mean ± std over seeds) go to
``<out>/results.md`` and ``<out>/results.csv``.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dualgf._files import atomic_output
from dualgf._validation import check_count, check_field_backend, check_seed
from dualgf.errors import DTypeError, FieldFileError, InvalidInputError, UnsupportedError
from dualgf.families import FAMILIES, family_of
from dualgf.families.base import TaskFamily
from dualgf.planners import (
    LEARNED_PLANNERS,
    PLANNERS,
    default_params,
)
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields, runnable_planners, shipped_policy_path
from dualgf.tasks import TASKS, get_task

__all__ = ["DEFAULT_SEEDS", "METRICS", "EvalReport", "RunMetrics", "evaluate"]

#: Five evaluation seeds (§5.2: "5 random seeds"), 1000 apart so that their episodes
#: (seeds ``s + i``) never overlap for up to 1000 episodes.
DEFAULT_SEEDS: tuple[int, ...] = (0, 1000, 2000, 3000, 4000)

#: The Navigation metrics of a run, in table order (other families name theirs in
#: ``TaskFamily.tables``).
METRICS: tuple[str, ...] = ("trs", "sr", "tr", "acn", "ms_per_step")

_FORMAT_VERSION = 2


@dataclass(frozen=True)
class RunMetrics:
    """The metrics of one (task, planner, seed) run of ``episodes`` episodes.

    ``metrics`` holds the family's summary (Navigation: ``trs``, ``sr``, ``tr``, ``acn``,
    ``ms_per_step``; Ball Rearrangement: ``pl_start``, ``pl_final``, ``acn``, ``sr_<N>``,
    ``ms_per_step``, ...); each is also readable as an attribute (``run.sr``).
    """

    task: str
    planner: str
    seed: int
    episodes: int
    horizon: int
    metrics: dict[str, float | None]
    wall_seconds: float

    def __getattr__(self, name: str) -> float | None:
        metrics = self.__dict__.get("metrics", {})
        if name in metrics:
            return metrics[name]
        raise AttributeError(name)

    @property
    def key(self) -> str:
        """The run's file name stem."""
        return run_key(self.task, self.planner, self.seed)


def run_key(task: str, planner: str, seed: int) -> str:
    """``<task>__<planner>__seed<seed>``."""
    return f"{task}__{planner}__seed{seed}"


@dataclass
class EvalReport:
    """Per-seed runs and where the tables were written."""

    runs: list[RunMetrics]
    markdown_path: Path
    csv_path: Path
    #: The results pages written (``evaluate(..., pages=...)``).
    pages: list[Path] = field(default_factory=list)

    def aggregate(self, task: str, planner: str, metric: str) -> tuple[float, float, int]:
        """``(mean, std, seeds)`` of a metric over the seeds (TR over seeds where defined)."""
        return _aggregate(self.runs, task, planner, metric)


def _aggregate(
    runs: Sequence[RunMetrics], task: str, planner: str, metric: str
) -> tuple[float, float, int]:
    values = [r.metrics.get(metric) for r in runs if r.task == task and r.planner == planner]
    values = [v for v in values if v is not None]
    if not values:
        return math.nan, math.nan, 0
    return float(np.mean(values)), float(np.std(values)), len(values)


def _check_names(values: object, known: Sequence[str], what: str) -> list[str]:
    if isinstance(values, str) or not isinstance(values, Sequence):
        raise DTypeError(f"{what} must be a list of names, got {values!r}")
    if not values:
        raise InvalidInputError(f"{what} must not be empty")
    for v in values:
        if v not in known:
            raise InvalidInputError(f"unknown {what[:-1]} {v!r}; known: {', '.join(known)}")
    return list(values)


def _check_writable(out: Path) -> None:
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as err:
        raise InvalidInputError(f"cannot write to the output folder {str(out)!r}: {err}") from err


def _write_json(path: Path, payload: dict[str, Any]) -> None:
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(payload, indent=1))


def _reference_metrics(
    task: str, name: str, episodes: int, seed: int, steps: int
) -> dict[str, float | None]:
    """The metrics of the family's reference row ``name``: planned on the evaluation's
    episodes where the row plans (``TaskFamily.reference_plan``), else the family's own."""
    family = family_of(task)
    how = family.reference_plan(name, task)
    if how is None:
        return family.reference_metrics(name, task, episodes, seed, steps)
    result = plan(
        task,
        planner=how.planner,
        fields=how.fields,
        params=how.params,
        num_episodes=episodes,
        seed=seed,
        horizon=steps,
    )
    summary = result.summary()
    summary.pop("episodes", None)
    return summary


def _params(planner: str, task: str, step_norm: str | None) -> Any:
    """The planner's settings on ``task``: the family's defaults, or those it chose for the
    controller ``step_norm`` where the planner takes it."""
    return default_params(planner, task, step_norm)


def _settings(
    planner: str,
    task: str,
    fields: Any,
    step_norm: str | None = None,
    field_backend: str = "auto",
) -> dict[str, Any]:
    """What a run depends on besides its seed: the task's world (every constant of its
    physics, samplers and reward), planner settings, the fields' training and how they are
    evaluated."""
    world = json.dumps(dict(get_task(task).config), sort_keys=True).encode()
    settings: dict[str, Any] = {"world": hashlib.sha256(world).hexdigest()}
    if planner in family_of(task).references:
        return {
            "reference": planner,
            **settings,
            **family_of(task).reference_settings(planner, task),
        }
    settings["params"] = repr(_params(planner, task, step_norm))
    if planner in LEARNED_PLANNERS:
        # The policy file itself: a retrained policy is a new run.
        policy = shipped_policy_path(planner, task).read_bytes()
        settings["policy"] = hashlib.sha256(policy).hexdigest()
    if fields is not None:
        settings["field_backend"] = field_backend
        # The whole training record (examples' hash, settings, losses, time), so that a
        # field retrained on the same examples with other settings is a new field.
        settings["fields"] = [
            hashlib.sha256(
                json.dumps(f.metadata.get("extra", {}).get("training", {}), sort_keys=True).encode()
            ).hexdigest()
            for f in fields
        ]
    return settings


def _load_run(
    path: Path, episodes: int, horizon: int, settings: dict[str, Any]
) -> RunMetrics | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    try:
        if data.get("format_version") != _FORMAT_VERSION or data.get("settings") != settings:
            return None
        run = RunMetrics(**data["run"])
    except (AttributeError, KeyError, TypeError):
        return None  # a damaged or foreign file: run again
    return run if (run.episodes, run.horizon) == (episodes, horizon) else None


@dataclass(frozen=True)
class _Job:
    """One run of :func:`evaluate`: a planner (or reference row) on a task for one seed."""

    task: str
    planner: str
    seed: int
    episodes: int
    steps: int
    step_norm: str | None
    field_backend: str
    settings: dict[str, Any]


def _uses_fields(planner: str) -> bool:
    return planner.startswith("dualgf") or planner in ("targf-orca", "targf-sac")


#: The shipped fields loaded in this process, by file names (each worker loads its own).
_LOADED_FIELDS: dict[tuple[str, ...], Any] = {}


def _shipped_fields(task: str, planner: str) -> Any:
    """The shipped fields a planner (or reference row: the state fields) plans with."""
    spec = PLANNERS.get(planner)
    family, field_set = family_of(task), "state" if spec is None else spec.field_set
    key = tuple(family.shipped_field(task, kind, field_set) for kind in ("target", "support"))
    if key not in _LOADED_FIELDS:
        _LOADED_FIELDS[key] = load_shipped_fields(task, field_set)
    return _LOADED_FIELDS[key]


def _run_job(job: _Job, out: Path) -> RunMetrics:
    """Runs one job and writes its run file (in this process or a Ray worker)."""
    task, planner, seed, episodes, steps = job.task, job.planner, job.seed, job.episodes, job.steps
    start = time.perf_counter()
    if planner in family_of(task).references:
        metrics = _reference_metrics(task, planner, episodes, seed, steps)
    else:
        result = plan(
            task,
            planner=planner,
            fields=None if planner in LEARNED_PLANNERS or not _uses_fields(planner)
            else _shipped_fields(task, planner),
            params=_params(planner, task, job.step_norm),
            num_episodes=episodes,
            seed=seed,
            horizon=steps,
            field_backend=job.field_backend,
        )  # fmt: skip
        summary = result.summary()
        summary.pop("episodes", None)
        metrics = {k: (None if v is None else float(v)) for k, v in summary.items()}
    run = RunMetrics(task, planner, seed, episodes, steps, metrics, time.perf_counter() - start)
    path = out / "runs" / f"{run_key(task, planner, seed)}.json"
    _write_json(
        path, {"format_version": _FORMAT_VERSION, "settings": job.settings, "run": asdict(run)}
    )
    return run


def _run_jobs_on_ray(
    todo: list[tuple[int, _Job]],
    out: Path,
    finished: Any,
    workers: int | None,
    address: str | None,
) -> None:
    """The jobs as Ray tasks, one core each (a local cluster of ``workers`` cores, or the
    cluster at ``address``); every run file is written by its worker, as in one process."""
    try:
        import ray
    except ImportError:
        raise UnsupportedError(
            "a sharded evaluation runs on Ray: pip install 'dualgf[distributed]'"
        ) from None
    from dualgf.sweeps.runner import check_address, start_ray

    if address is not None:
        check_address(address)
    owned = start_ray(ray, workers, address)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_run_job_in_worker)
        refs = {task.remote(job, str(out)): index for index, job in todo}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                finished(refs.pop(ref), ray.get(ref))
    finally:
        if owned:
            ray.shutdown()


def _run_job_in_worker(job: _Job, out: str) -> RunMetrics:
    """:func:`_run_job` in a Ray worker: one torch thread (the workers share the cores)."""
    import torch

    torch.set_num_threads(1)
    return _run_job(job, Path(out))


def evaluate(
    tasks: Sequence[str] = TASKS,
    planners: Sequence[str] = tuple(PLANNERS),
    seeds: Sequence[int] = DEFAULT_SEEDS,
    *,
    episodes: int = 100,
    out: str | os.PathLike[str] = "out/eval",
    horizon: int | None = None,
    resume: bool = True,
    progress: bool = True,
    step_norm: str | None = None,
    references: bool = True,
    field_backend: str = "auto",
    pages: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    address: str | None = None,
) -> EvalReport:
    """Runs every planner on every task for every seed and writes the tables.

    Arguments are all checked before any work is done. With ``resume``, runs whose files
    exist (same episodes, horizon and settings) are read instead of run again.
    ``step_norm`` (``"l2"`` or ``"inf"``) overrides the DualGF planners' controller (see
    :class:`dualgf.planners.DualGFParams`); by default each family's setting is used.
    ``references`` adds each family's reference rows (Navigation: DualGF with exact fields;
    Ball Rearrangement: the Oracle). ``field_backend`` is :func:`dualgf.plan`'s. With
    ``pages`` (a folder of results pages, ``docs/reproduction``), each family whose every
    task ran has its tables, and the paper's beside them, written into ``<family>.md``
    there (:func:`write_pages`). With ``workers`` (cores of a local Ray cluster) or
    ``address`` (a Ray cluster's ``host:port``) the runs are sharded over Ray workers, one
    core each; every run is the one a single process makes for the same seeds.
    """
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidInputError(f"workers must be an int >= 1, got {workers!r}")
    if step_norm not in (None, "l2", "inf"):
        raise InvalidInputError(f"step_norm must be 'l2' or 'inf', got {step_norm!r}")
    field_backend = check_field_backend(field_backend)
    tasks = _check_names(tasks, TASKS, "tasks")
    planners = _check_names(planners, tuple(PLANNERS), "planners")
    # A task that none of the planners asked for serves is an error before any work (its
    # tables would be empty); planners of other families are left out of a task's rows.
    unserved = [t for t in tasks if not any(p in family_of(t).planners for p in planners)]
    if unserved:
        raise UnsupportedError(
            f"none of the planners {', '.join(planners)} serves task(s) {', '.join(unserved)}"
        )
    if isinstance(seeds, str | int) or not isinstance(seeds, Sequence) or not seeds:
        raise InvalidInputError(f"seeds must be a non-empty list of ints, got {seeds!r}")
    seeds = [check_seed(s, "seed") for s in seeds]
    episodes = check_count(episodes, "episodes")
    if horizon is not None:
        horizon = check_count(horizon, "horizon")
    if pages is not None:
        # Checked before any work: a page that cannot take the tables fails now.
        for _, page in _pages(tasks, pages):
            _page_parts(page)
            if not os.access(page, os.W_OK) or not os.access(page.parent, os.W_OK):
                raise InvalidInputError(f"cannot write the results page {str(page)!r}")
    out = Path(out)
    _check_writable(out)
    # A learned baseline runs where its policy ships; asked for by name, a missing one is
    # an error before any work, left out of the default list with a warning.
    missing = [
        (t, p)
        for t in tasks
        for p in planners
        if p in family_of(t).planners and p not in runnable_planners(t)
    ]
    if missing and tuple(planners) != tuple(PLANNERS):
        raise FieldFileError(
            "no shipped policy for "
            + ", ".join(f"{p} on {t}" for t, p in missing)
            + "; train them with `dualgf train-baseline`"
        )
    if missing:
        warnings.warn(
            "leaving out learned baselines without a shipped policy: "
            + ", ".join(f"{p} on {t}" for t, p in missing),
            stacklevel=2,
        )
    # Each family runs the planners that serve it, and its reference rows (the Oracle).
    jobs = [
        (t, p, s)
        for t in tasks
        for p in [*planners, *(family_of(t).references if references else ())]
        if (p in family_of(t).planners or p in family_of(t).references) and (t, p) not in missing
        for s in seeds
    ]
    _LOADED_FIELDS.clear()  # the files may have changed since the last call
    todo: list[tuple[int, _Job]] = []
    kept: dict[int, RunMetrics] = {}
    for index, (task, planner, seed) in enumerate(jobs):
        steps = get_task(task).horizon if horizon is None else horizon
        path = out / "runs" / f"{run_key(task, planner, seed)}.json"
        fields = _shipped_fields(task, planner) if _uses_fields(planner) else None
        settings = _settings(planner, task, fields, step_norm, field_backend)
        run = _load_run(path, episodes, steps, settings) if resume and path.exists() else None
        if run is not None:
            kept[index] = run
        else:
            job = _Job(task, planner, seed, episodes, steps, step_norm, field_backend, settings)
            todo.append((index, job))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), initial=len(kept), desc="eval", unit="run")

    def finished(index: int, run: RunMetrics) -> None:
        kept[index] = run
        if bar is not None:
            bar.update(1)
            # A reference row may have no SR (the Oracle plans no episode).
            sr = run.metrics.get("sr")
            bar.set_postfix_str(
                f"{run.task} {run.planner}" + ("" if sr is None else f" SR {sr:.2f}")
            )

    try:
        if workers is None and address is None:
            for index, job in todo:
                finished(index, _run_job(job, out))
        else:
            _run_jobs_on_ray(todo, out, finished, workers, address)
    finally:
        if bar is not None:
            bar.close()
    runs = [kept[i] for i in range(len(jobs))]
    md, csv_path = _write_tables(runs, tasks, planners, out)
    written = [] if pages is None else write_pages(runs, tasks, planners, pages)
    return EvalReport(runs=runs, markdown_path=md, csv_path=csv_path, pages=written)


def _cell(runs: Sequence[RunMetrics], task: str, planner: str, metric: str, digits: int) -> str:
    mean, std, n = _aggregate(runs, task, planner, metric)
    if n == 0:
        return "–"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


#: The lines around the tables ``dualgf eval --pages`` writes into a family's page.
PAGE_BEGIN = "<!-- dualgf eval: begin (written by `dualgf eval --pages`; do not edit) -->"
PAGE_END = "<!-- dualgf eval: end -->"


def _paper_cell(family: TaskFamily, planner: str, task: str, metric: str) -> str:
    value = family.paper_results[planner][1].get((task, metric))
    if value is None:
        return ""
    digits = family.metric_digits[metric]
    return f"*{value[0]:.{digits}f} ± {value[1]:.{digits}f}*"


def family_tables(
    runs: Sequence[RunMetrics],
    family: TaskFamily,
    tasks: Sequence[str],
    planners: Sequence[str],
    *,
    paper: bool = False,
) -> list[str]:
    """The markdown lines of ``family``'s evaluation tables over ``runs`` (its tasks among
    ``tasks``, its planners among ``planners``, then its reference rows that ran); with
    ``paper``, each planner the paper reports is followed by the paper's row, in italics."""
    ftasks = [t for t in tasks if t in family.tasks]
    fplanners = [p for p in planners if p in family.planners] + [
        p for p in family.references if any(r.planner == p for r in runs)
    ]
    lines = []
    for title, metrics in family.tables:
        header = ["planner"] + [f"{t} {family.metric_titles[m]}" for t in ftasks for m in metrics]
        lines += [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for p in fplanners:
            cells = [_cell(runs, t, p, m, family.metric_digits[m]) for t in ftasks for m in metrics]
            lines.append(f"| {p} | " + " | ".join(cells) + " |")
            if paper and p in family.paper_results:
                papers = [_paper_cell(family, p, t, m) for t in ftasks for m in metrics]
                if any(papers):
                    name = family.paper_results[p][0]
                    lines.append(f"| *paper {name}* | " + " | ".join(papers) + " |")
        lines.append("")
    return lines


def _summary_line(runs: Sequence[RunMetrics]) -> str:
    n_seeds = len({r.seed for r in runs})
    n_eps = runs[0].episodes if runs else 0
    return (
        f"Mean ± std over {n_seeds} seeds × {n_eps} episodes. ms per step: the planner's wall "
        "time per step of a batch of all episodes, divided by the batch size."
    )


def _pages(tasks: Sequence[str], pages: str | os.PathLike[str]) -> list[tuple[TaskFamily, Path]]:
    """The families whose every task is in ``tasks``, each with its results page."""
    return [
        (family, Path(pages) / f"{family.name}.md")
        for family in FAMILIES.values()
        if all(t in tasks for t in family.tasks)
    ]


def _page_parts(page: Path) -> tuple[str, str]:
    """The text of ``page`` before its generated block and after it."""
    try:
        text = page.read_text()
    except OSError as err:
        raise InvalidInputError(f"cannot read the results page {str(page)!r}: {err}") from err
    if text.count(PAGE_BEGIN) != 1 or text.count(PAGE_END) != 1:
        raise InvalidInputError(
            f"the results page {str(page)!r} must hold the lines {PAGE_BEGIN!r} and "
            f"{PAGE_END!r} once each"
        )
    head, rest = text.split(PAGE_BEGIN)
    _, tail = rest.split(PAGE_END)
    return head, tail


def write_pages(
    runs: Sequence[RunMetrics],
    tasks: Sequence[str],
    planners: Sequence[str],
    pages: str | os.PathLike[str],
) -> list[Path]:
    """Writes each family's tables, the paper's beside them, into its results page
    ``pages/<family>.md``, between :data:`PAGE_BEGIN` and :data:`PAGE_END`. A family is
    written only when every one of its tasks ran; returns the pages written."""
    written = []
    for family, page in _pages(tasks, pages):
        head, tail = _page_parts(page)
        body = [_summary_line(runs), "", *family_tables(runs, family, tasks, planners, paper=True)]
        with atomic_output(page) as tmp:
            tmp.write_text(head + PAGE_BEGIN + "\n" + "\n".join(body) + PAGE_END + tail)
        written.append(page)
    return written


def _write_tables(
    runs: Sequence[RunMetrics], tasks: Sequence[str], planners: Sequence[str], out: Path
) -> tuple[Path, Path]:
    """One set of tables per family (each family names its tables and metrics)."""
    lines = [_summary_line(runs), ""]
    for family in FAMILIES.values():
        if any(t in family.tasks for t in tasks):
            lines += family_tables(runs, family, tasks, planners)
    md = out / "results.md"
    with atomic_output(md) as tmp:
        tmp.write_text("\n".join(lines))
    csv_path = out / "results.csv"
    with atomic_output(csv_path) as tmp, tmp.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["task", "planner", "metric", "mean", "std", "seeds"])
        # The planners asked for, then the reference rows that ran (Oracle, exact fields).
        rows = list(dict.fromkeys([*planners, *(r.planner for r in runs)]))
        for t in tasks:
            for p in rows:
                names = sorted(
                    {m for r in runs if (r.task, r.planner) == (t, p) for m in r.metrics}
                )
                for m in names:
                    mean, std, n = _aggregate(runs, t, p, m)
                    writer.writerow([t, p, m, f"{mean:.6g}", f"{std:.6g}", n])
    return md, csv_path
