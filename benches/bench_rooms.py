"""Room Rearrangement timings: one env step of an 8-object room in our rapier env against
PyBullet 3.2.7 on the same room with the same velocity commands, and batched room planning
(B = 256 rooms of mixed object counts).

PyBullet is set up as TarGF's room proxy simulator (``ProxySimulator``,
reference-environments.md §6): every object a box of half extents (width / 2, depth / 2,
0.25) and mass 10 on a plane, lateral, spinning and rolling friction 0, restitution 0.01,
walls as four planes at the room's bounds, gravity (0, 0, −10), time step 1/240 s. An env
step scales the commands as the reference does (the positional and the angular parts each to
at most 4), sets every object's velocity with ``resetBaseVelocity``, runs 8 sub-steps, each
followed by the reference's ``regularize_state`` (z = 0.25, roll = pitch = 0), counts object
pairs in contact after each sub-step and reads the poses back. The reference counts contacts
with one ``getContactPoints(a, b)`` per object pair (28 per sub-step for 8 objects); we also
time one ``getContactPoints()`` per sub-step and no contact query at all.

Both sides run the same episodes of 100 steps from the same start (a shuffled 8-object test
room of our env), their timings interleaved episode by episode so that both see the same
machine load. Our times include the Python call of ``VecEnv.step``.

Run: ``python benches/bench_rooms.py [--quick]`` (needs ``pip install ".[bench]"``). Prints
Markdown tables.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np
import pybullet as p
from step_timing import Contender, Timer, interleaved, record_bullet_contacts

import dualgf
from dualgf.planning import plan

TASK = "room"
HORIZON = 100  # steps per episode (the room's, A.3)
V_MAX = OMEGA_MAX = 4.0  # m/s, rad/s (reference: max_vel 4)
HEIGHT = 0.5  # m, the proxy boxes' height
MASS = 10.0  # kg
RESTITUTION = 0.01
SUBSTEPS = 8
TIME_STEP = 1 / 240  # s


class BulletRoom:
    """The reference proxy scene in a PyBullet DIRECT client; ``contacts`` is how it counts
    them: ``"pairs"`` (the reference: one query per object pair), ``"all"`` (one query per
    sub-step) or ``"none"``."""

    def __init__(self, scene: dict[str, np.ndarray], contacts: str) -> None:
        self.cid = cid = p.connect(p.DIRECT)
        self.contacts = contacts
        n = int(scene["counts"][0])
        self.start = np.asarray(scene["poses"][0, :n], dtype=np.float64)
        sizes = np.asarray(scene["sizes"][0, :n], dtype=np.float64)
        bx, by = (float(v) for v in scene["half_extents"][0])
        p.setGravity(0, 0, -10, physicsClientId=cid)
        p.setTimeStep(TIME_STEP, physicsClientId=cid)
        floor = p.createMultiBody(
            0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid
        )
        for normal, point in (
            ((1, 0, 0), (-bx, 0, 0)),
            ((-1, 0, 0), (bx, 0, 0)),
            ((0, 1, 0), (0, -by, 0)),
            ((0, -1, 0), (0, by, 0)),
        ):
            plane = p.createCollisionShape(p.GEOM_PLANE, planeNormal=normal, physicsClientId=cid)
            wall = p.createMultiBody(0, plane, basePosition=point, physicsClientId=cid)
            self._frictionless(wall)
        self._frictionless(floor)
        self.objects = []
        for w, d in sizes:
            box = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=(w / 2, d / 2, HEIGHT / 2), physicsClientId=cid
            )
            body = p.createMultiBody(
                MASS, box, basePosition=(0, 0, HEIGHT / 2), physicsClientId=cid
            )
            self._frictionless(body)
            self.objects.append(body)
        self.object_set = set(self.objects)
        self.pairs = [(self.objects[i], self.objects[j]) for i in range(n) for j in range(i + 1, n)]
        self.reset()

    def _frictionless(self, body: int) -> None:
        p.changeDynamics(
            body,
            -1,
            lateralFriction=0,
            spinningFriction=0,
            rollingFriction=0,
            restitution=RESTITUTION,
            physicsClientId=self.cid,
        )

    def reset(self) -> None:
        for body, (x, y, yaw) in zip(self.objects, self.start, strict=True):
            self._place(body, x, y, yaw)
            p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=self.cid)

    def _place(self, body: int, x: float, y: float, yaw: float) -> None:
        quaternion = p.getQuaternionFromEuler((0, 0, yaw))
        p.resetBasePositionAndOrientation(
            body, (x, y, HEIGHT / 2), quaternion, physicsClientId=self.cid
        )

    def _regularize(self) -> None:
        """The reference's ``regularize_state``: back on the floor, upright."""
        for body in self.objects:
            (x, y, _), q = p.getBasePositionAndOrientation(body, physicsClientId=self.cid)
            self._place(body, x, y, p.getEulerFromQuaternion(q)[2])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, int]:
        """One env step: returns the poses (n, 3) and the object pairs that touched."""
        cid = self.cid
        a = action.reshape(-1, 3)[: len(self.objects)]
        v_scale = min(1.0, V_MAX / (float(np.abs(a[:, :2]).max()) + 1e-7))
        w_scale = min(1.0, OMEGA_MAX / (float(np.abs(a[:, 2]).max()) + 1e-7))
        for body, (vx, vy, w) in zip(self.objects, a.tolist(), strict=True):
            p.resetBaseVelocity(
                body, (vx * v_scale, vy * v_scale, 0), (0, 0, w * w_scale), physicsClientId=cid
            )
        touched: set[tuple[int, int]] = set()
        for _ in range(SUBSTEPS):
            p.stepSimulation(physicsClientId=cid)
            self._regularize()
            record_bullet_contacts(p, cid, self.contacts, self.pairs, self.object_set, touched)
        poses = []
        for body in self.objects:
            (x, y, _), q = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            poses.append((x, y, p.getEulerFromQuaternion(q)[2]))
        return np.array(poses), len(touched)

    def close(self) -> None:
        p.disconnect(physicsClientId=self.cid)


def eight_object_room(seed: int) -> tuple[object, dict[str, np.ndarray]]:
    """Our env at the first seed from ``seed`` on whose test start holds 8 objects."""
    for s in range(seed, seed + 664):
        env = dualgf._core.VecEnv(TASK, 1, s)
        scenes = env.scenes()
        if int(scenes["counts"][0]) == 8:
            return env, scenes
    raise RuntimeError("no 8-object test room")


def single_env(episodes: int, seed: int) -> dict[str, Timer]:
    """Ours and the three PyBullet variants, interleaved episode by episode."""
    env, scenes = eight_object_room(seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-V_MAX, V_MAX, size=(episodes, HORIZON, env.action_dim))
    actions = actions.astype(np.float32)

    def ours_step(a: np.ndarray) -> int:
        return int(env.step(a[None])[2][0])

    bullets = {c: BulletRoom(scenes, c) for c in ("pairs", "all", "none")}
    contenders: list[Contender] = [("ours", lambda: env.reset_to_scenes(scenes), ours_step)]
    for name, world in bullets.items():
        contenders.append((name, world.reset, lambda a, w=world: w.step(a.astype(np.float64))[1]))
    timers = interleaved(contenders, actions)
    for world in bullets.values():
        world.close()
    return timers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer steps (a smoke test)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=256, help="rooms per planning call")
    args = parser.parse_args()
    episodes = 2 if args.quick else 20

    load_before = os.getloadavg()
    timers = single_env(episodes, args.seed)
    ours = timers["ours"]
    plans = {}
    for planner in ("dualgf", "dualgf-wo-sup"):
        plan(TASK, planner=planner, num_episodes=args.batch, seed=args.seed, horizon=2)
        plans[planner] = plan(
            TASK, planner=planner, num_episodes=args.batch, seed=args.seed, horizon=20
        )
    counts = np.bincount(plans["dualgf"].scenes["counts"], minlength=9)[3:]
    load_after = os.getloadavg()

    print(
        f"dualgf {dualgf.__version__}, pybullet (API {p.getAPIVersion()}), "
        f"{platform.machine()}, {os.cpu_count()} cores; load average (1, 5, 15 min) "
        f"{', '.join(f'{x:.2f}' for x in load_before)} before, "
        f"{', '.join(f'{x:.2f}' for x in load_after)} after"
    )
    print()
    print(
        f"One env step of an 8-object room (1/30 s, {SUBSTEPS} sub-steps), same room and commands:"
    )
    print()
    print(
        "| contender | per step, median / mean | PyBullet / ours, median / mean | contacts/step |"
    )
    print("|---|---|---|---|")
    print(
        f"| ours (rapier), B = 1, Python call included ({len(ours.seconds)} steps) | "
        f"{ours.median_ms():.4f} / {ours.mean_ms():.4f} ms | 1 | {np.mean(ours.collisions):.2f} |"
    )
    labels = {
        "pairs": "PyBullet, getContactPoints per object pair (the reference)",
        "all": "PyBullet, one getContactPoints() per sub-step",
        "none": "PyBullet, no contact query",
    }
    for key, label in labels.items():
        t = timers[key]
        contacts = f"{np.mean(t.collisions):.2f}" if key != "none" else "—"
        print(
            f"| {label} | {t.median_ms():.4f} / {t.mean_ms():.4f} ms | "
            f"{t.median_ms() / ours.median_ms():.1f} × / {t.mean_ms() / ours.mean_ms():.1f} × | "
            f"{contacts} |"
        )
    print()
    print(
        f"Batched room planning, B = {args.batch} rooms (objects 3..8: {counts.tolist()}), "
        "horizon 20, shipped fields (PyTorch, called once per step on the batch):"
    )
    print()
    print("| planner | planner per env-step | physics per env-step | whole step per env-step |")
    print("|---|---|---|---|")
    for planner, r in plans.items():
        pol = r.policy_seconds.mean() / args.batch * 1e3
        sim = r.simulation_seconds.mean() / args.batch * 1e3
        print(f"| {planner} | {pol:.4f} ms | {sim:.4f} ms | {pol + sim:.4f} ms |")


if __name__ == "__main__":
    main()
