"""Running a sweep: its trials as Ray tasks (one core and one torch thread each) on this
machine or a cluster, each trial's result written as it finishes, so an interrupted sweep
resumes where it stopped; a failed trial is recorded with its error and the others go on.

Results folder::

    <out>/sweep.json            the sweep's name and fingerprint (another sweep's folder is refused)
    <out>/trials/<key>.json     one trial: settings, status ("ok" or "failed"), metrics or error
    <out>/trials/<key>/         its artifacts (trained field files, checkpoints)
    <out>/results.md, .csv      every finished trial, one row each
"""

from __future__ import annotations

import csv
import json
import os
import socket
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualgf._files import atomic_output
from dualgf.errors import DualGFError, InvalidInputError, UnsupportedError

from .spec import SweepSpec, load_spec
from .trials import run_trial, trial_key

__all__ = ["SweepReport", "TrialRecord", "check_address", "run_sweep", "start_ray"]

#: Version of the files a sweep writes.
_FORMAT_VERSION = 1


class SweepError(DualGFError):
    """A sweep that cannot start (a results folder of another sweep, no Ray, no cluster)."""


@dataclass
class TrialRecord:
    """One trial's outcome."""

    key: str
    settings: dict[str, Any]
    status: str
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str = ""
    wall_seconds: float = 0.0


@dataclass
class SweepReport:
    """What :func:`run_sweep` did: every trial's record (the ones found finished included),
    how many ran now, and the wall times."""

    spec: SweepSpec
    folder: Path
    records: list[TrialRecord]
    ran: int
    wall_seconds: float
    ray_start_seconds: float | None

    @property
    def failed(self) -> list[TrialRecord]:
        """The trials that raised (run again by the next call)."""
        return [r for r in self.records if r.status != "ok"]

    def rows(self, metrics: Sequence[str]) -> list[dict[str, Any]]:
        """The finished trials as rows: the grid's settings, then ``metrics``."""
        keys = list(self.spec.grid)
        return [
            {**{k: r.settings[k] for k in keys}, **{m: r.metrics.get(m) for m in metrics}}
            for r in self.records
            if r.status == "ok"
        ]


def check_address(address: str) -> None:
    """Refuses a cluster address that does not answer (``host:port``, Ray's GCS port), before
    any trial starts; ``"auto"`` (Ray finds a local cluster) is left to Ray."""
    if address == "auto":
        return
    host, _, port = address.rpartition(":")
    if address.startswith("ray://"):
        host, _, port = address[len("ray://") :].rpartition(":")
    if not host or not port.isdigit():
        raise SweepError(f"a cluster address is host:port (Ray's GCS), got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=5.0):
            pass
    except OSError as exc:
        raise SweepError(f"the cluster at {address!r} does not answer: {exc}") from None


def _claim(out: Path, spec: SweepSpec) -> None:
    """Marks ``out`` as this sweep's folder, or refuses it if another sweep's."""
    marker = out / "sweep.json"
    mine = {"format_version": _FORMAT_VERSION, "name": spec.name, "fingerprint": spec.fingerprint()}
    if marker.exists():
        try:
            theirs = json.loads(marker.read_text())
        except (OSError, ValueError):
            raise SweepError(f"{marker} is not a sweep's marker; use another --out") from None
        if {k: theirs.get(k) for k in mine} != mine:
            raise SweepError(
                f"{out} holds the results of sweep {theirs.get('name')!r} "
                f"({theirs.get('fingerprint')}), not of {spec.name!r} ({mine['fingerprint']}); "
                "use another --out"
            )
        return
    if out.exists() and any(out.iterdir()):
        raise SweepError(f"{out} is not empty and holds no sweep; use another --out")
    out.mkdir(parents=True, exist_ok=True)
    _write_json(marker, mine)


def _write_json(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(payload, indent=1, sort_keys=True))


def _load(path: Path) -> TrialRecord | None:
    try:
        data = json.loads(path.read_text())
        if data.get("format_version") != _FORMAT_VERSION:
            return None
        return TrialRecord(**data["record"])
    except (OSError, ValueError, KeyError, TypeError):
        return None  # damaged: run it again


def _execute(task: str, trial: str, settings: dict[str, Any], folder: str) -> dict[str, Any]:
    """One trial, as a Ray task or in this process: its metrics, or the error it raised."""
    started = time.perf_counter()
    try:
        metrics = run_trial(task, trial, settings, Path(folder))
        return {"status": "ok", "metrics": metrics, "wall_seconds": time.perf_counter() - started}
    except Exception as exc:  # a failed trial is recorded; the others go on
        return {
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}",
            "wall_seconds": time.perf_counter() - started,
        }


def run_sweep(
    spec: SweepSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    address: str | None = None,
    serial: bool = False,
    progress: bool = True,
) -> SweepReport:
    """Runs the trials of ``spec`` (a :class:`SweepSpec`, a TOML file or a shipped spec's
    name) not finished in ``out``, and writes the results.

    ``serial``: one after another in this process (no Ray). Otherwise on Ray: a local
    cluster of ``workers`` cores (default: every core) or the cluster at ``address``
    (``host:port``; the package must be installed on its nodes), one core per trial.
    Everything is checked before any trial starts: the spec, the folder (another sweep's is
    refused) and the address.
    """
    spec = spec if isinstance(spec, SweepSpec) else load_spec(spec)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidInputError(f"workers must be an int >= 1, got {workers!r}")
    if serial and (workers is not None or address is not None):
        raise InvalidInputError("serial runs in this process: no workers or address")
    if address is not None:
        check_address(address)
    out = Path(out)
    _claim(out, spec)
    started = time.perf_counter()
    trials = [(trial_key(spec.task, spec.trial, s), s) for s in spec.trials()]
    records: dict[str, TrialRecord] = {}
    pending = []
    for key, settings in trials:
        found = _load(out / "trials" / f"{key}.json")
        if found is not None and found.status == "ok":
            records[key] = found
        else:
            pending.append((key, settings))

    def record(key: str, settings: dict[str, Any], outcome: dict[str, Any]) -> None:
        rec = TrialRecord(key=key, settings=settings, **outcome)
        records[key] = rec
        _write_json(
            out / "trials" / f"{key}.json",
            {"format_version": _FORMAT_VERSION, "record": rec.__dict__},
        )

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(trials), initial=len(records), desc=spec.name, unit="trial")
    ray_start = None
    try:
        if serial:
            for key, settings in pending:
                record(
                    key,
                    settings,
                    _execute(spec.task, spec.trial, settings, str(out / "trials" / key)),
                )
                if bar is not None:
                    bar.update(1)
        elif pending:
            ray_start = _run_on_ray(spec, out, pending, record, bar, workers, address)
    finally:
        if bar is not None:
            bar.close()
    report = SweepReport(
        spec=spec,
        folder=out,
        records=[records[k] for k, _ in trials if k in records],
        ran=len(pending),
        wall_seconds=time.perf_counter() - started,
        ray_start_seconds=ray_start,
    )
    _write_tables(report)
    return report


def _run_on_ray(
    spec: SweepSpec,
    out: Path,
    pending: list[tuple[str, dict[str, Any]]],
    record: Any,
    bar: Any,
    workers: int | None,
    address: str | None,
) -> float:
    """The pending trials as Ray tasks; returns the seconds Ray took to start."""
    try:
        import ray
    except ImportError:
        raise UnsupportedError(
            "sweeps run on Ray: pip install 'dualgf[distributed]' (or run with serial=True / "
            "--serial)"
        ) from None
    start = time.perf_counter()
    owned = start_ray(ray, workers, address)
    ray_start = time.perf_counter() - start
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_execute)
        refs = {
            task.remote(spec.task, spec.trial, settings, str(out / "trials" / key)): (key, settings)
            for key, settings in pending
        }
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                key, settings = refs.pop(ref)
                try:
                    outcome = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died: record it, go on
                    outcome = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
                record(key, settings, outcome)
                if bar is not None:
                    bar.update(1)
    finally:
        if owned:
            ray.shutdown()
    return ray_start


def start_ray(ray: Any, workers: int | None, address: str | None) -> bool:
    """Starts Ray (a local cluster of ``workers`` cores, or joins ``address``) unless this
    process already runs it; returns whether it started it (and should shut it down)."""
    if ray.is_initialized():
        return False
    options: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        # One core a task: the core's rayon pool and torch's OpenMP in each worker keep to one
        # thread, or the trials' threads oversubscribe the cores they share.
        "runtime_env": {"env_vars": dict(WORKER_THREADS)},
    }
    if address is None:
        options["num_cpus"] = workers or os.cpu_count() or 1
    ray.init(address=address, **options)
    return True


#: The thread settings of every Ray worker (one core per task).
WORKER_THREADS: dict[str, str] = {"RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def _write_tables(report: SweepReport) -> None:
    """``results.md`` and ``results.csv``: every finished trial, its grid settings and
    metrics (those every trial has)."""
    done = [r for r in report.records if r.status == "ok"]
    metrics = sorted(set.intersection(*(set(r.metrics) for r in done))) if done else []
    rows = report.rows(metrics)
    keys = list(report.spec.grid)
    with atomic_output(report.folder / "results.csv") as tmp, tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[*keys, *metrics])
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        f"# Sweep {report.spec.name} ({report.spec.task})",
        "",
        report.spec.description,
        "",
        "| " + " | ".join([*keys, *metrics]) + " |",
        "|" + "---|" * (len(keys) + len(metrics)),
    ]
    for row in rows:
        cells = [_cell(row[k]) for k in [*keys, *metrics]]
        lines.append("| " + " | ".join(cells) + " |")
    for r in report.failed:
        lines.append(f"\nfailed: {r.settings}: {r.error.splitlines()[0] if r.error else '?'}")
    with atomic_output(report.folder / "results.md") as tmp:
        tmp.write_text("\n".join(lines) + "\n")


def _cell(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
