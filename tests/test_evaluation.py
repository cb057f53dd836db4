"""``dualgf eval``: tables, metrics against hand computations, resume, bad input."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from dualgf import errors
from dualgf.evaluation import evaluate
from dualgf.planning import plan

NAVIGATION_TASKS = ["navigation-static", "navigation-dynamic", "tracking"]
SMALL = {
    "tasks": ["tracking"],
    "planners": ["prm", "dualgf-wo-sup"],
    "seeds": [0, 50],
    "references": False,
}


def test_small_evaluation_tables_and_metrics(tmp_path) -> None:
    report = evaluate(**SMALL, episodes=4, horizon=12, out=tmp_path, progress=False)
    assert len(report.runs) == 4
    # Hand computation of each metric from the raw episodes.
    per_seed = []
    for seed in SMALL["seeds"]:
        r = plan("tracking", planner="dualgf-wo-sup", num_episodes=4, seed=seed, horizon=12)
        success = r.collisions.sum(axis=0) == 0
        returns = r.rewards.sum(axis=0, dtype=np.float64)
        per_seed.append((np.mean(success * returns), success.mean(), r.collisions.mean()))
    trs, sr, acn = np.array(per_seed).T
    mean, std, n = report.aggregate("tracking", "dualgf-wo-sup", "trs")
    assert n == 2 and mean == pytest.approx(trs.mean()) and std == pytest.approx(trs.std())
    assert report.aggregate("tracking", "dualgf-wo-sup", "sr")[0] == pytest.approx(sr.mean())
    assert report.aggregate("tracking", "dualgf-wo-sup", "acn")[0] == pytest.approx(acn.mean())

    md = report.markdown_path.read_text()
    assert "### Table 1" in md and "### Table 4" in md
    assert "| prm | " in md and "tracking TRS" in md and " ± " in md
    with report.csv_path.open() as f:
        rows = list(csv.DictReader(f))
    assert {r["metric"] for r in rows} == {
        "trs",
        "sr",
        "tr",
        "acn",
        "ms_per_step",
        "reached",
        "sr_reached",
        "settled",
    }
    row = next(r for r in rows if r["planner"] == "dualgf-wo-sup" and r["metric"] == "sr")
    assert float(row["mean"]) == pytest.approx(sr.mean(), rel=1e-5) and row["seeds"] == "2"


def test_finished_runs_are_kept_and_resumed(tmp_path) -> None:
    evaluate(**SMALL, episodes=2, horizon=5, out=tmp_path, progress=False)
    runs = sorted((tmp_path / "runs").glob("*.json"))
    assert len(runs) == 4
    # Simulate an interruption: one run is lost, another is marked so that a re-run shows.
    runs[0].unlink()
    data = json.loads(runs[1].read_text())
    data["run"]["metrics"]["sr"] = 0.123
    runs[1].write_text(json.dumps(data))
    report = evaluate(**SMALL, episodes=2, horizon=5, out=tmp_path, progress=False)
    assert runs[0].exists(), "the lost run was run again"
    assert 0.123 in [r.sr for r in report.runs], "the finished run was read, not re-run"
    fresh = evaluate(**SMALL, episodes=2, horizon=5, out=tmp_path, progress=False, resume=False)
    assert 0.123 not in [r.sr for r in fresh.runs]


def test_a_run_of_another_world_is_run_again(tmp_path, monkeypatch) -> None:
    """A run made before a constant of the task changed (its reward, say) is not reused."""
    import dataclasses

    import dualgf.evaluation as evaluation

    evaluate(**SMALL, episodes=2, horizon=5, out=tmp_path, progress=False)
    run = sorted((tmp_path / "runs").glob("*.json"))[0]
    data = json.loads(run.read_text())
    data["run"]["metrics"]["sr"] = 0.123
    run.write_text(json.dumps(data))
    info = evaluation.get_task("tracking")
    changed = dataclasses.replace(info, config={**info.config, "tracking_goal_bonus": 2.0})
    monkeypatch.setattr(evaluation, "get_task", lambda task: changed)
    report = evaluate(**SMALL, episodes=2, horizon=5, out=tmp_path, progress=False)
    assert 0.123 not in [r.sr for r in report.runs], "the stale run was run again"


def test_bad_arguments_fail_before_any_work(tmp_path) -> None:
    out = tmp_path / "o"
    with pytest.raises(errors.InvalidInputError, match="planner"):
        evaluate(["tracking"], ["rrt"], out=out)
    with pytest.raises(errors.InvalidInputError, match="task"):
        evaluate(["maze"], out=out)
    with pytest.raises(errors.InvalidInputError, match="episodes"):
        evaluate(episodes=0, out=out)
    with pytest.raises(errors.InvalidInputError, match="seeds"):
        evaluate(seeds=[], out=out)
    with pytest.raises(errors.InvalidInputError, match="empty"):
        evaluate(tasks=[], out=out)
    assert not out.exists()
    blocked = tmp_path / "file"
    blocked.write_text("")
    with pytest.raises(errors.InvalidInputError, match="cannot write"):
        evaluate(out=blocked / "sub")


def test_ball_tasks_get_their_own_tables_and_the_oracle_row(tmp_path) -> None:
    report = evaluate(
        ["clustering"],
        ["dualgf-wo-sup", "targf-orca", "prm"],
        [0, 1],
        episodes=2,
        horizon=3,
        out=tmp_path,
        progress=False,
    )
    planners = {r.planner for r in report.runs}
    assert planners == {"dualgf-wo-sup", "targf-orca", "oracle", "dualgf-pair-exact"}, (
        "prm does not serve balls"
    )
    md = report.markdown_path.read_text()
    assert "clustering CS" in md and "| oracle |" in md and "Table 1" not in md
    oracle = [r for r in report.runs if r.planner == "oracle"]
    assert all(r.cs is not None and r.log_pl_final > -1e6 for r in oracle)
    # The Oracle's perturbed examples look far more like targets than the random starts.
    start = next(r for r in report.runs if r.planner == "targf-orca").log_pl_start
    assert oracle[0].log_pl_final > start + 50


def test_navigation_evaluation_has_exact_field_reference_rows(tmp_path) -> None:
    report = evaluate(
        ["navigation-static"],
        ["dualgf-wo-sup"],
        [0],
        episodes=3,
        horizon=6,
        out=tmp_path,
        progress=False,
    )
    assert {r.planner for r in report.runs} == {
        "dualgf-wo-sup",
        "dualgf-exact",
        "dualgf-settle-exact",
        "dualgf-plus-exact",
        "dualgf-plus-exact-tuned",
    }
    assert all(r.horizon == 6 for r in report.runs)
    assert "| dualgf-settle-exact |" in report.markdown_path.read_text()
    assert "dualgf-exact" in report.csv_path.read_text()


def test_a_task_no_planner_serves_is_an_error_before_any_work(tmp_path) -> None:
    from dualgf.errors import UnsupportedError

    with pytest.raises(UnsupportedError, match="serves task"):
        evaluate(["clustering"], ["prm"], [0], episodes=1, out=tmp_path, progress=False)
    assert not (tmp_path / "runs").exists()


def test_the_results_pages_take_the_tables_and_the_papers(tmp_path) -> None:
    from dualgf.evaluation import PAGE_BEGIN, PAGE_END

    pages = tmp_path / "pages"
    pages.mkdir()
    page = pages / "navigation.md"
    page.write_text(f"# Results\n\nprose before\n\n{PAGE_BEGIN}\nold tables\n{PAGE_END}\n\nafter\n")
    run = dict(
        tasks=NAVIGATION_TASKS,
        planners=["dualgf-wo-sup"],
        seeds=[0],
        episodes=2,
        horizon=5,
        out=tmp_path / "out",
        progress=False,
        references=False,
        pages=pages,
    )
    report = evaluate(**run)
    assert report.pages == [page]
    text = page.read_text()
    assert text.startswith("# Results\n\nprose before\n\n" + PAGE_BEGIN + "\n")
    assert text.endswith(PAGE_END + "\n\nafter\n") and "old tables" not in text
    assert "| dualgf-wo-sup | " in text
    # The paper's row follows ours (Table 1: TRS, SR of DualGF wo Sup, each task).
    assert "| *paper DualGF (wo Sup)* | *0.0 ± 0.0* | *0.07 ± 0.01* | *0.9 ± 0.1* |" in text
    # Written again from the kept runs, the page is the same but for the timings.
    evaluate(**run)
    same = [line for line in page.read_text().splitlines() if "ms per step" not in line]
    assert same[:12] == [line for line in text.splitlines() if "ms per step" not in line][:12]


def test_a_page_without_its_markers_fails_before_any_work(tmp_path) -> None:
    pages = tmp_path / "pages"
    pages.mkdir()
    (pages / "navigation.md").write_text("# Results\n\nno markers\n")
    run = dict(episodes=2, out=tmp_path / "out", progress=False)
    with pytest.raises(errors.InvalidInputError, match="must hold the lines"):
        evaluate(NAVIGATION_TASKS, ["dualgf-wo-sup"], [0], **run, pages=pages)
    assert not (tmp_path / "out").exists()
    with pytest.raises(errors.InvalidInputError, match="cannot read the results page"):
        evaluate(NAVIGATION_TASKS, ["dualgf-wo-sup"], [0], **run, pages=tmp_path / "nowhere")


def test_the_progress_bar_takes_a_reference_row_without_sr(tmp_path) -> None:
    # The Oracle plans no episode, so it has no SR to show.
    report = evaluate(
        ["circling"], ["dualgf-wo-sup"], [0], episodes=2, horizon=3, out=tmp_path, progress=True
    )
    assert {"dualgf-wo-sup", "oracle"} <= {r.planner for r in report.runs}
    assert "sr" not in next(r for r in report.runs if r.planner == "oracle").metrics
