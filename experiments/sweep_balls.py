"""App. D.1 on Clustering: DualGF's λ_0 and c′ sweeps, adaptive against fixed λ (Figs. 6, 8, 9).

Runs on validation episodes (seeds from 1,000,000 on, disjoint from ``dualgf eval``'s) with
the shipped fields and prints, per setting, the final mean log pseudo-likelihood, the mean
PL, the coverage score and ACN (mean over episodes). The paper's claim: adaptive λ keeps
the PL of a small fixed λ with the ACN of a large one, and DualGF is robust to c′.

With ``--plus D ...`` it also runs DualGF+ (the family's settings, ``BALL_DUALGF_PLUS``)
at each barrier clearance ``d_safe = D`` (units of σ(t)), read per ball and from the whole
state (per ball only with ``--step-norm inf``), with the barrier off for reference; that
sweep chose the ball family's settings.

Run: ``python experiments/sweep_balls.py [--task clustering] [--episodes 50] [--plus 0.5 1 2]``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from dualgf.families.balls import BALL_DUALGF_PLUS
from dualgf.planners import DualGFParams, DualGFPlusParams
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields

VALIDATION_SEED = 1_000_000


def run(
    task: str, fields: object, params: DualGFParams | DualGFPlusParams, episodes: int
) -> dict[str, float]:
    planner = {"adaptive": "dualgf", "fixed": "dualgf-fixed", "zero": "dualgf-wo-sup"}
    return plan(
        task,
        planner="dualgf-plus" if isinstance(params, DualGFPlusParams) else planner[params.rule],
        fields=fields,
        params=params,
        num_episodes=episodes,
        seed=VALIDATION_SEED,
    ).summary()


def row(label: str, s: dict[str, float]) -> str:
    return (
        f"| {label} | {s['log_pl_final']:.1f} | {s['pl_final']:.3g} | {s['cs']:.3f} | "
        f"{s['acn']:.3f} | {s['sr']:.2f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="clustering")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--lambda0", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0, 4.0])
    parser.add_argument("--c-prime", type=float, nargs="+", default=[0.0, 2.0, 4.0, 8.0, 16.0])
    parser.add_argument("--step-norm", choices=["l2", "inf"], default="l2")
    parser.add_argument("--plus", type=float, nargs="*", default=[], help="DualGF+ d_safe values")
    parser.add_argument("--no-dualgf", action="store_true", help="skip DualGF's sweeps")
    args = parser.parse_args()
    fields = load_shipped_fields(args.task)
    header = (
        "| setting | log PL (last step) | PL (last step) | CS | ACN | SR |\n"
        "|---|---|---|---|---|---|"
    )
    print(f"{args.task}, {args.episodes} validation episodes, step norm {args.step_norm}\n")
    if args.plus:
        print("DualGF+ barrier clearance d_safe (units of σ(t)):\n")
        print(header)
        plus = replace(BALL_DUALGF_PLUS, step_norm=args.step_norm)
        off = replace(plus, barrier=False)
        print(row("DualGF+, no barrier", run(args.task, fields, off, args.episodes)))
        # The whole-state barrier keeps the Euclidean step length: l2 only.
        for per_ball in (True, False) if args.step_norm == "l2" else (True,):
            for safe in args.plus:
                params = replace(plus, safe_clearance=safe, object_barrier=per_ball)
                label = f"DualGF+, {'per-ball' if per_ball else 'whole-state'} d_safe = {safe}"
                print(row(label, run(args.task, fields, params, args.episodes)))
        print()
    if args.no_dualgf:
        return
    print("λ_0 sweep (c′ = 8, Fig. 6 / Fig. 8):\n")
    print(header)
    base = run(
        args.task,
        fields,
        DualGFParams(1.0, 8.0, rule="zero", step_norm=args.step_norm),
        args.episodes,
    )
    print(row("wo Sup (λ = 0)", base))
    for lam in args.lambda0:
        for rule in ("adaptive", "fixed"):
            params = DualGFParams(lam, 8.0, rule=rule, step_norm=args.step_norm)
            print(row(f"{rule}, λ_0 = {lam}", run(args.task, fields, params, args.episodes)))
    print("\nc′ sweep (λ_0 = 1, Fig. 9):\n")
    print(header)
    for c in args.c_prime:
        params = DualGFParams(1.0, c, step_norm=args.step_norm)
        print(row(f"c′ = {c}", run(args.task, fields, params, args.episodes)))


if __name__ == "__main__":
    main()
