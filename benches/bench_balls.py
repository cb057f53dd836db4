"""Ball Rearrangement timings: one env step of 21 balls in our rapier env against PyBullet 3.2.7
on the same scene with the same velocity commands, and batched ball planning (B = 256).

PyBullet is set up as the authors' reference env (EbOR): gravity (0, 0, −10), 1/200 s time
step, 4 ``stepSimulation`` calls per 0.02 s env step, balls of radius 0.025 m on a plane
(friction 0, restitution 0) between four walls at ±0.3 m (friction 0, restitution 1); class 0
mass 10, restitution 0.1, classes 1 and 2 mass 0.1, restitution 0.99; lateral, rolling and
spinning friction 100. Each env step sets every ball's velocity with ``resetBaseVelocity``
after the reference's joint scale, runs the 4 sub-steps, counts ball–ball contacts after
each sub-step and reads the 21 positions back. The reference counts contacts with one
``getContactPoints(a, b)`` call per ball pair (210 per sub-step); we also time one
``getContactPoints()`` call per sub-step and no contact query at all.

Both sides run the same episodes of 100 steps from the same start (our env's scene), their
timings interleaved episode by episode so that both see the same machine load. Our times
include the Python call of ``VecEnv.step`` (argument checks, the reward, the state array).

Run: ``python benches/bench_balls.py [--quick]`` (needs ``pip install ".[bench]"``). Prints a
Markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np
import pybullet as p
from step_timing import Contender, Timer, interleaved, record_bullet_contacts, timed_episode

import dualgf
import dualgf.planning
from dualgf import analytic, errors

TASK = "clustering"
HORIZON = 100  # steps per episode (Clustering)
V_MAX = 0.3  # m/s
RADIUS = 0.025  # m
WALL = 0.3  # m
MASSES = (10.0, 0.1, 0.1)
RESTITUTIONS = (0.1, 0.99, 0.99)
FRICTION = 100.0
SUBSTEPS = 4


# --- PyBullet, as the reference env ---


class BulletBalls:
    """The reference scene in a PyBullet DIRECT client; ``contacts`` is how it counts them:
    ``"pairs"`` (the reference: one query per ball pair), ``"all"`` (one query per sub-step)
    or ``"none"``."""

    def __init__(self, positions: np.ndarray, classes: np.ndarray, contacts: str) -> None:
        self.cid = p.connect(p.DIRECT)
        self.contacts = contacts
        self.start = np.asarray(positions, dtype=np.float64)
        cid = self.cid
        p.setGravity(0, 0, -10, physicsClientId=cid)
        p.setTimeStep(1 / 200, physicsClientId=cid)
        floor = p.createMultiBody(
            0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid
        )
        p.changeDynamics(floor, -1, lateralFriction=0, restitution=0, physicsClientId=cid)
        half = 0.05  # wall half-thickness, outside the arena (as ours)
        for centre, extents in (
            ((WALL + half, 0, 0.1), (half, WALL + 2 * half, 0.1)),
            ((-WALL - half, 0, 0.1), (half, WALL + 2 * half, 0.1)),
            ((0, WALL + half, 0.1), (WALL + 2 * half, half, 0.1)),
            ((0, -WALL - half, 0.1), (WALL + 2 * half, half, 0.1)),
        ):
            box = p.createCollisionShape(p.GEOM_BOX, halfExtents=extents, physicsClientId=cid)
            wall = p.createMultiBody(0, box, basePosition=centre, physicsClientId=cid)
            p.changeDynamics(wall, -1, lateralFriction=0, restitution=1, physicsClientId=cid)
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=RADIUS, physicsClientId=cid)
        self.balls = []
        for (x, y), k in zip(self.start, classes, strict=True):
            ball = p.createMultiBody(
                MASSES[k], sphere, basePosition=(x, y, RADIUS), physicsClientId=cid
            )
            p.changeDynamics(
                ball,
                -1,
                lateralFriction=FRICTION,
                rollingFriction=FRICTION,
                spinningFriction=FRICTION,
                restitution=RESTITUTIONS[k],
                physicsClientId=cid,
            )
            self.balls.append(ball)
        self.ball_set = set(self.balls)
        n = len(self.balls)
        self.pairs = [(self.balls[i], self.balls[j]) for i in range(n) for j in range(i + 1, n)]

    def reset(self) -> None:
        for ball, (x, y) in zip(self.balls, self.start, strict=True):
            p.resetBasePositionAndOrientation(
                ball, (x, y, RADIUS), (0, 0, 0, 1), physicsClientId=self.cid
            )
            p.resetBaseVelocity(ball, (0, 0, 0), (0, 0, 0), physicsClientId=self.cid)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, int]:
        """One env step: returns the positions (N, 2) and the ball pairs that touched."""
        cid = self.cid
        scale = min(1.0, V_MAX / (float(np.abs(action).max()) + 1e-7))
        for ball, (vx, vy) in zip(self.balls, action.reshape(-1, 2).tolist(), strict=True):
            p.resetBaseVelocity(ball, (vx * scale, vy * scale, 0), physicsClientId=cid)
        touched: set[tuple[int, int]] = set()
        for _ in range(SUBSTEPS):
            p.stepSimulation(physicsClientId=cid)
            record_bullet_contacts(p, cid, self.contacts, self.pairs, self.ball_set, touched)
        positions = np.array(
            [p.getBasePositionAndOrientation(b, physicsClientId=cid)[0][:2] for b in self.balls]
        )
        return positions, len(touched)

    def close(self) -> None:
        p.disconnect(physicsClientId=self.cid)


def single_env(episodes: int, seed: int) -> tuple[dict[str, Timer], np.ndarray]:
    """Ours and the three PyBullet variants, interleaved episode by episode."""
    env = dualgf._core.VecEnv(TASK, 1, seed)
    scenes = env.scenes()
    positions, classes = scenes["positions"][0], scenes["classes"][0]
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-V_MAX, V_MAX, size=(episodes, HORIZON, 2 * len(classes)))
    actions = actions.astype(np.float32)

    def ours_step(a: np.ndarray) -> int:
        return int(env.step(a[None])[2][0])

    bullets = {c: BulletBalls(positions, classes, c) for c in ("pairs", "all", "none")}
    contenders: list[Contender] = [("ours", lambda: env.reset_to_scenes(scenes), ours_step)]
    for name, world in bullets.items():
        contenders.append((name, world.reset, lambda a, w=world: w.step(a.astype(np.float64))[1]))
    timers = interleaved(contenders, actions)
    for world in bullets.values():
        world.close()
    return timers, positions


def batched_env(batch: int, episodes: int, seed: int) -> Timer:
    """Our env at ``batch`` environments per ``step`` call; the times are per call."""
    env = dualgf._core.VecEnv(TASK, batch, seed)
    scenes = env.scenes()
    rng = np.random.default_rng(seed + 1)
    t = Timer()
    for ep in range(episodes + 1):
        actions = rng.uniform(-V_MAX, V_MAX, size=(HORIZON, batch, env.action_dim))
        actions = actions.astype(np.float32)
        timed_episode(
            lambda: env.reset_to_scenes(scenes),
            lambda a: int(env.step(a)[2].sum()),
            actions,
            t if ep > 0 else Timer(),
        )
    return t


def ball_fields() -> tuple[tuple, str]:
    try:
        fields = dualgf.planning.load_shipped_fields(TASK)
    except errors.FieldFileError:
        return (
            analytic.clustering_mode_score,
            analytic.repulsion_score,
        ), "analytic numpy fields (no shipped ball fields)"
    import torch

    torch.set_num_threads(1)
    for f in fields:
        f.warm_up(256)
    return fields, "shipped fields, torch.set_num_threads(1)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer steps (a smoke test)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    episodes, batched_episodes = (2, 1) if args.quick else (20, 3)
    batch, plan_batch = 256, 256

    load_before = os.getloadavg()
    timers, _ = single_env(episodes, args.seed)
    ours = timers["ours"]
    batched = batched_env(batch, batched_episodes, args.seed)

    fields, fields_note = ball_fields()
    plans = {}
    for planner in ("dualgf", "targf-orca"):
        kwargs = dict(planner=planner, fields=fields, num_episodes=plan_batch, seed=args.seed)
        dualgf.planning.plan(TASK, horizon=2, **kwargs)  # warm-up
        plans[planner] = dualgf.planning.plan(TASK, horizon=20, **kwargs)
    load_after = os.getloadavg()

    steps = len(ours.seconds)
    rows = [
        (
            f"ours (rapier), B = 1, Python call included ({steps} steps)",
            f"{ours.median_ms():.4f} / {ours.mean_ms():.4f} ms",
            "1",
            f"{np.mean(ours.collisions):.2f}",
        )
    ]
    labels = {
        "pairs": "PyBullet, getContactPoints per ball pair (the reference)",
        "all": "PyBullet, one getContactPoints() per sub-step",
        "none": "PyBullet, no contact query",
    }
    for key, label in labels.items():
        t = timers[key]
        rows.append(
            (
                label,
                f"{t.median_ms():.4f} / {t.mean_ms():.4f} ms",
                f"{t.median_ms() / ours.median_ms():.1f} × / {t.mean_ms() / ours.mean_ms():.1f} ×",
                f"{np.mean(t.collisions):.2f}" if key != "none" else "—",
            )
        )
    per_env = Timer()
    per_env.seconds = [s / batch for s in batched.seconds]
    rows.append(
        (
            f"ours, B = {batch} in one step call, per env-step "
            f"({len(batched.seconds)} calls, median call {batched.median_ms():.2f} ms)",
            f"{per_env.median_ms():.4f} / {per_env.mean_ms():.4f} ms",
            f"ref. {timers['pairs'].median_ms() / per_env.median_ms():.0f} × / "
            f"{timers['pairs'].mean_ms() / per_env.mean_ms():.0f} × (B = 1 / this: "
            f"{ours.median_ms() / per_env.median_ms():.2f})",
            f"{np.mean(batched.collisions) / batch:.2f}",
        )
    )

    print(
        f"dualgf {dualgf.__version__}, pybullet 3.2.7 (API {p.getAPIVersion()}), "
        f"{platform.machine()}, {os.cpu_count()} cores; load average (1, 5, 15 min) "
        f"{', '.join(f'{x:.2f}' for x in load_before)} before, "
        f"{', '.join(f'{x:.2f}' for x in load_after)} after"
    )
    print()
    print("One env step of 21 balls (0.02 s, 4 sub-steps), same scene and commands:")
    print()
    print(
        "| contender | per step, median / mean | PyBullet / ours, median / mean | contacts/step |"
    )
    print("|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print()
    print(f"Batched planning, {TASK}, B = {plan_batch} episodes, horizon 20; {fields_note}:")
    print()
    print("| planner | planner per env-step | physics per env-step | whole step per env-step |")
    print("|---|---|---|---|")
    for planner, r in plans.items():
        pol = r.policy_seconds.mean() / plan_batch * 1e3
        sim = r.simulation_seconds.mean() / plan_batch * 1e3
        print(f"| {planner} | {pol:.4f} ms | {sim:.4f} ms | {pol + sim:.4f} ms |")


if __name__ == "__main__":
    main()
