"""Sweeps (``dualgf sweep``) and the sharded evaluation: specs checked before any trial, trials
resumed and skipped, failures recorded; on Ray when it is installed."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dualgf.evaluation import evaluate
from dualgf.sweeps import shipped_specs
from dualgf.sweeps.runner import SweepError, run_sweep
from dualgf.sweeps.spec import SweepSpecError, load_spec, parse_spec

HAS_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(not HAS_RAY, reason="ray is not installed (dualgf[distributed])")


@pytest.fixture(scope="module")
def ray_cluster() -> object:
    """One local Ray cluster of two cores for the module's Ray tests (its workers import
    the package once); the runners use a running cluster and leave it running."""
    import ray

    from dualgf.sweeps.runner import WORKER_THREADS

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": dict(WORKER_THREADS)},
    )
    yield ray
    ray.shutdown()


#: Timings, which differ from run to run.
TIMES = ("ms_per_step", "plan_seconds", "train_seconds")


def _spec(**grid: list[object]) -> dict[str, object]:
    fixed: dict[str, object] = {"episodes": 3, "horizon": 8}
    if "planner" not in grid:
        fixed["planner"] = "dualgf-fixed"
    return {
        "sweep": {"name": "tiny", "task": "navigation-static", "trial": "evaluate"},
        "fixed": fixed,
        "grid": grid or {"lambda0": [4.0, 16.0]},
    }


def _untimed(records: list[object]) -> list[dict[str, object]]:
    return [{k: v for k, v in r.metrics.items() if k not in TIMES} for r in records]  # type: ignore[attr-defined]


def test_every_shipped_spec_parses() -> None:
    names = shipped_specs()
    assert {"d2-target-examples", "d2-support-examples", "d3-target-noise"} <= set(names)
    for name in names:
        spec = load_spec(name)
        assert spec.trials(), name
        # The paper's ablations are on Clustering (App. D.1-D.3).
        assert spec.task == "clustering" or not name.startswith("d"), name


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda s: s["fixed"].update(lambda_zero=1.0), "unknown setting 'lambda_zero'"),
        (lambda s: s["fixed"].update(episodes="many"), "episodes must be int"),
        (lambda s: s["fixed"].update(episodes=True), "episodes must be int"),
        (lambda s: s.update(grid={}), "non-empty"),
        (lambda s: s["grid"].update(lambda0=[]), "non-empty list"),
        (lambda s: s["grid"].update(episodes=[2]), "both"),
        (lambda s: s["grid"].update(target_t=[0.0]), r"\(0, 1\]"),
        (lambda s: s["sweep"].update(task="nowhere"), "unknown task"),
        (lambda s: s["sweep"].update(trial="dream"), "trial must be"),
        (lambda s: s["fixed"].update(target_examples=10), "trains nothing"),
        (lambda s: s.update(extra={}), "unknown table"),
        (lambda s: s["fixed"].update(planner="oracle-of-delphi"), "unknown planner"),
    ],
)
def test_malformed_specs_are_named(change: object, match: str) -> None:
    spec = json.loads(json.dumps(_spec()))
    change(spec)  # type: ignore[operator]
    with pytest.raises(SweepSpecError, match=match):
        parse_spec(spec)


def test_a_spec_that_is_not_toml_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\nname = ")
    with pytest.raises(SweepSpecError, match="not a TOML"):
        load_spec(bad)
    with pytest.raises(SweepSpecError, match="no sweep spec"):
        load_spec(tmp_path / "missing.toml")


def test_a_sweep_runs_resumes_and_skips_finished_trials(tmp_path: Path) -> None:
    spec = parse_spec(_spec())
    first = run_sweep(spec, tmp_path, serial=True, progress=False)
    assert first.ran == 2 and not first.failed
    assert (tmp_path / "results.md").exists() and (tmp_path / "results.csv").exists()
    # An interruption after the first trial: its result is kept, the other runs again.
    files = sorted((tmp_path / "trials").glob("*.json"))
    files[1].unlink()
    again = run_sweep(spec, tmp_path, serial=True, progress=False)
    assert again.ran == 1
    assert _untimed(again.records) == _untimed(first.records)
    assert run_sweep(spec, tmp_path, serial=True, progress=False).ran == 0


def test_a_failing_trial_is_reported_and_the_others_finish(tmp_path: Path) -> None:
    spec = parse_spec(_spec(planner=["dualgf-fixed", "prm"], lambda0=[4.0]))
    report = run_sweep(spec, tmp_path, serial=True, progress=False)
    assert len(report.records) == 2
    (failed,) = report.failed
    assert failed.settings["planner"] == "prm" and "λ_0" in failed.error
    assert "failed" in (tmp_path / "results.md").read_text()
    # A failed trial is run again by the next call.
    assert run_sweep(spec, tmp_path, serial=True, progress=False).ran == 1


def test_a_folder_of_another_sweep_is_refused(tmp_path: Path) -> None:
    run_sweep(parse_spec(_spec()), tmp_path, serial=True, progress=False)
    other = _spec()
    other["sweep"]["name"] = "other"  # type: ignore[index]
    with pytest.raises(SweepError, match="holds the results of sweep 'tiny'"):
        run_sweep(parse_spec(other), tmp_path, serial=True, progress=False)
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not empty"):
        run_sweep(parse_spec(_spec()), stranger, serial=True, progress=False)


def test_an_unreachable_address_is_refused_before_any_trial(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="does not answer"):
        run_sweep(parse_spec(_spec()), tmp_path, address="127.0.0.1:9", progress=False)
    with pytest.raises(SweepError, match="host:port"):
        run_sweep(parse_spec(_spec()), tmp_path, address="nowhere", progress=False)
    assert not (tmp_path / "trials").exists()


@needs_ray
def test_a_sweep_on_ray_gives_the_serial_results(tmp_path: Path, ray_cluster: object) -> None:
    spec = parse_spec(_spec())
    serial = run_sweep(spec, tmp_path / "serial", serial=True, progress=False)
    on_ray = run_sweep(spec, tmp_path / "ray", workers=2, progress=False)
    assert on_ray.ray_start_seconds is not None and not on_ray.failed
    assert _untimed(on_ray.records) == _untimed(serial.records)


@needs_ray
def test_the_sharded_evaluation_equals_the_serial_one(tmp_path: Path, ray_cluster: object) -> None:
    kwargs = {
        "tasks": ["navigation-static", "tracking"],
        "planners": ["dualgf", "potential-field"],
        "seeds": [0, 1000],
        "episodes": 4,
        "horizon": 10,
        "progress": False,
        "references": False,
    }
    serial = evaluate(out=tmp_path / "serial", **kwargs)
    sharded = evaluate(out=tmp_path / "sharded", workers=2, **kwargs)

    def metrics(report: object) -> list[tuple[str, str, int, dict[str, object]]]:
        return [
            (r.task, r.planner, r.seed, {k: v for k, v in r.metrics.items() if k != "ms_per_step"})
            for r in report.runs  # type: ignore[attr-defined]
        ]

    assert metrics(sharded) == metrics(serial)
