"""The picture commands write PNGs."""

from __future__ import annotations

from dualgf.cli import main
from dualgf.families.navigation.figures import plot_fields, plot_lambda, plot_trajectories


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_field_trajectory_and_lambda_pictures(tmp_path) -> None:
    assert _is_png(plot_fields("navigation-dynamic", tmp_path / "f.png", resolution=12))
    assert _is_png(plot_trajectories("tracking", tmp_path / "t.png", episodes=2))
    assert _is_png(plot_lambda(tmp_path / "l.png", episodes=2))


def test_plan_command_writes_the_main_picture(tmp_path) -> None:
    out = tmp_path / "plan.png"
    assert main(["plan", "--task", "navigation-static", "--horizon", "20", "--out", str(out)]) == 0
    assert _is_png(out)


def test_heuristic_sac_picture_compares_the_shipped_policies_with_dualgf(tmp_path) -> None:
    from dualgf.families.balls.figures import plot_heuristic_comparison
    from dualgf.shipped import runnable_planners

    # The Circling policies ship, so Fig. 18 is drawn without training.
    assert {"heuristic-sac", "targf-sac"} <= set(runnable_planners("circling"))
    assert "heuristic-sac" not in runnable_planners("clustering")
    path = plot_heuristic_comparison(tmp_path / "fig18.png", episodes=2)
    assert path.exists() and path.stat().st_size > 1000
