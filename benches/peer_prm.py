"""Our PRM against OMPL's PRM and RRT-Connect on the same scenes, with the same robot.

Time to first solution, success and path length per planner, on initial scenes of
Navigation (dynamic). OMPL plans for the agent centre in the square it can reach, with our
exact disc-vs-box check as its state-validity callback, called from C++ into Python for
every state (that overhead is part of OMPL's times; our PRM checks in Rust, and checks
edges exactly as swept discs where OMPL samples states along them). Our PRM builds its whole
roadmap (500 or 2000 samples) before its query; OMPL's planners stop at the first solution.

Needs the optional dependency group: ``pip install ".[peer]"`` (OMPL 2.x). Run:
``python benches/peer_prm.py [--scenes 50] [--timeout 1.0]``. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dualgf
from dualgf import _core
from dualgf.planners import PRMParams
from dualgf.planning import plan


def ompl_solve(planner_name: str, obstacles: np.ndarray, start, goal, timeout: float, seed: int):
    """(seconds, solved, path length in metres) of one OMPL query."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.RNG.setSeed(seed)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    reach = dualgf.get_task("navigation-dynamic").position_scale
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-reach)
    bounds.setHigh(reach)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    point = np.zeros((1, 2), dtype=np.float32)

    def valid(state) -> bool:
        point[0, 0], point[0, 1] = state[0], state[1]
        return bool(_core.navigation.collision_free(obstacles, point)[0])

    setup.setStateValidityChecker(valid)
    # States along an edge are checked every 0.5 % of the space's extent (1.1 mm).
    setup.getSpaceInformation().setStateValidityCheckingResolution(0.005)
    s, g = space.allocState(), space.allocState()
    s[0], s[1] = float(start[0]), float(start[1])
    g[0], g[1] = float(goal[0]), float(goal[1])
    setup.setStartAndGoalStates(s, g)
    planner = og.PRM if planner_name == "OMPL PRM" else og.RRTConnect
    setup.setPlanner(planner(setup.getSpaceInformation()))
    begin = time.perf_counter()
    setup.solve(timeout)
    seconds = time.perf_counter() - begin
    solved = bool(setup.haveExactSolutionPath())
    length = setup.getSolutionPath().length() if solved else float("nan")
    return seconds, solved, length


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--timeout", type=float, default=1.0, help="OMPL time limit, s")
    parser.add_argument(
        "--repeats", type=int, default=1, help="runs over the same scenes (spread of medians)"
    )
    args = parser.parse_args()
    try:
        import ompl  # noqa: F401
    except ImportError:
        raise SystemExit('OMPL is not installed: pip install ".[peer]"') from None

    rows: dict[str, list[tuple[float, bool, float]]] = {}
    medians: dict[str, list[float]] = {}
    for repeat in range(args.repeats):
        # Our PRM: one plan (build + query) per episode; a 1-step episode times exactly that.
        for samples in (500, 2000):
            name = f"dualgf PRM ({samples})"
            r = plan(
                "navigation-dynamic",
                planner="prm",
                params=PRMParams(num_samples=samples),
                num_episodes=args.scenes,
                seed=0,
                horizon=1,
            )
            p = r.info["planning"]
            lengths = p["path_lengths"]
            rows[name] = [
                (p["planning_seconds"][i], not p["failures"][i], lengths[i])
                for i in range(args.scenes)
            ]
        scenes = r.scenes
        for planner_name in ("OMPL PRM", "OMPL RRT-Connect"):
            rows[planner_name] = [
                ompl_solve(
                    planner_name,
                    scenes["obstacles"][i],
                    scenes["agents"][i],
                    scenes["goals"][i],
                    args.timeout,
                    seed=i + 1 + 1000 * repeat,
                )
                for i in range(args.scenes)
            ]
        for name, results in rows.items():
            medians.setdefault(name, []).append(float(np.median([r[0] for r in results]) * 1e3))

    # Scenes solved by every planner, to compare path lengths on the same problems.
    common = [i for i in range(args.scenes) if all(rows[n][i][1] for n in rows)]
    print(
        f"{args.scenes} Navigation (dynamic) scenes (seeds 0..{args.scenes - 1}), "
        "agent radius 0.015 m"
    )
    print()
    print(
        "| planner | validity check | time to first solution (median / mean) | success "
        "| path length (m, scenes all solved) | median over scenes per run: min / median / max "
        f"of {args.repeats} |"
    )
    print("|---|---|---|---|---|---|")
    for name, results in rows.items():
        seconds = np.array([r[0] for r in results]) * 1e3
        success = np.mean([r[1] for r in results])
        length = np.mean([results[i][2] for i in common]) if common else float("nan")
        check = (
            "Python callback (state samples)"
            if name.startswith("OMPL")
            else "Rust (exact capsules)"
        )
        runs = np.array(medians[name])
        print(
            f"| {name} | {check} | {np.median(seconds):.2f} / {seconds.mean():.2f} ms | "
            f"{success:.2f} | {length:.4f} | {runs.min():.2f} / {np.median(runs):.2f} / "
            f"{runs.max():.2f} ms |"
        )


if __name__ == "__main__":
    main()
