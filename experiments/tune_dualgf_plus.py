"""Choose DualGF+'s barrier and follower clearances and its lookahead per task on
validation episodes.

A grid of ``safe_clearance`` (the barrier's ``d_safe``) × ``follow_clearance`` (the
follower's ``d_f``), both in units of the fields' noise σ(t), × ``lookahead`` (the imagined
steps that choose the follower's course), on validation episodes whose seeds (from
1,000,000 on) are disjoint from the evaluation seeds (from 0), with the shipped fields. For
each task it names the setting that maximises ``SR + SR∧reached`` (ties: the higher TRS):
an episode should be collision-free and end at its goal (Tracking: reach at least one), and
SR alone would reward an agent that never moves. The other settings stay at the defaults of
:class:`dualgf.planners.DualGFPlusParams`; the settings chosen are the defaults in
``dualgf/families/navigation.py``. The clearances were chosen with no lookahead, the
lookahead then at those clearances, and the circling window (``circling_window``, 0: off)
last:

    python experiments/tune_dualgf_plus.py --lookahead 0
    python experiments/tune_dualgf_plus.py --safe 1.0 --follow 1.1 --lookahead 0 30 50 \
        --tasks navigation-static      # likewise dynamic (1.2 / 1.3), Tracking (1.0 / 1.6)
    python experiments/tune_dualgf_plus.py --safe 1.2 --follow 1.3 --lookahead 50 \
        --circling 0 10 12 15 20 --tasks navigation-dynamic    # likewise the others

then the follower's gain and the barrier rate at those settings, and in the dynamic task the
clearances again with them:

    python experiments/tune_dualgf_plus.py --safe 1.2 --follow 1.3 --lookahead 50 --circling 12 \
        --follow-gain 0.5 0.8 1.0 1.2 --barrier-rate 0.5 0.7 1.0 \
        --tasks navigation-dynamic      # likewise static (1.0 / 1.1, K 30), Tracking (W_o 0)
    python experiments/tune_dualgf_plus.py --safe 1.0 1.1 1.2 1.3 --follow 1.2 1.3 1.5 \
        --lookahead 50 --circling 12 --follow-gain 0.8 1.0 --barrier-rate 0.7 1.0 \
        --tasks navigation-dynamic

Run: ``python experiments/tune_dualgf_plus.py [--episodes 200] [--support F]`` (``--target``,
``--support``: candidate field files in place of the shipped ones; ``--exact``: the exact
fields of App. D.8; ``--support-t``: the noise levels at which the support field is read,
``support_t``, ``0`` for the field's own). The settings of the exact-field reference row
(``dualgf-plus-exact-tuned``) were first chosen at k = α = 0.5 with

    python experiments/tune_dualgf_plus.py --exact --support-t 0.002 0.003 0.004 0.006 \
        --safe 1.2 1.6 2.0 --follow 1.4 1.8 2.2 --lookahead 50 --circling 12 \
        --tasks navigation-dynamic       # static: --lookahead 30; Tracking: --circling 0

(static kept that choice: every level up to 0.004 solved all 200 episodes), then in the
dynamic task and Tracking again together with the follower's gain and the barrier rate:

    python experiments/tune_dualgf_plus.py --exact --support-t 0.004 0.005 --safe 1.4 1.6 1.8 \
        --follow 1.6 1.8 2.0 --lookahead 50 --circling 12 --follow-gain 1.0 1.2 \
        --barrier-rate 0.7 1.0 --tasks navigation-dynamic    # stopped after 8 settings at
                                                             # 0.005, each below 0.004's
    python experiments/tune_dualgf_plus.py --exact --support-t 0.003 0.004 --safe 1.0 1.2 \
        --follow 1.2 1.4 1.6 --lookahead 50 --circling 12 --follow-gain 1.0 1.2 \
        --barrier-rate 1.0 --tasks navigation-dynamic
    python experiments/tune_dualgf_plus.py --exact --support-t 0.003 --safe 1.4 --follow 1.6 1.8 \
        --lookahead 50 --circling 12 --follow-gain 1.0 1.2 --barrier-rate 1.0 \
        --tasks navigation-dynamic
    python experiments/tune_dualgf_plus.py --exact --support-t 0.004 0.005 --safe 1.6 2.0 \
        --follow 1.8 2.2 --lookahead 50 --circling 0 --follow-gain 1.0 1.2 \
        --barrier-rate 0.7 1.0 --tasks tracking
    python experiments/tune_dualgf_plus.py --exact --support-t 0.003 0.004 --safe 1.2 1.4 \
        --follow 1.4 1.6 1.8 --lookahead 50 --circling 0 --follow-gain 1.0 \
        --barrier-rate 0.7 1.0 --tasks tracking

and the two best of each task on 500 further episodes (seeds from 2,000,000): the better
over all 700 validation episodes is the row's setting.
"""

from __future__ import annotations

import argparse
import itertools

from common_args import (
    NAVIGATION_TASKS,
    add_field_arguments,
    add_seed_argument,
    fields_from,
    validation_seed,
)

from dualgf.planners import DualGFPlusParams
from dualgf.planning import plan

TASKS = NAVIGATION_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--safe", type=float, nargs="+", default=[0.6, 0.8, 1.0, 1.2, 1.4])
    parser.add_argument("--follow", type=float, nargs="+", default=[1.1, 1.3, 1.6])
    parser.add_argument("--lookahead", type=int, nargs="+", default=[0, 30, 50])
    parser.add_argument("--circling", type=int, nargs="+", default=[0])
    parser.add_argument("--follow-gain", type=float, nargs="+", default=[0.5])
    parser.add_argument("--barrier-rate", type=float, nargs="+", default=[0.5])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    add_field_arguments(parser)
    parser.add_argument("--exact", action="store_true", help="the exact fields (App. D.8)")
    parser.add_argument(
        "--support-t", type=float, nargs="+", default=[0.0], help="support_t (0: the field's)"
    )
    add_seed_argument(parser)
    args = parser.parse_args()
    seed = validation_seed(parser, args)
    fields: object = "exact" if args.exact else fields_from(args)
    print(
        "| t_sup | d_safe | d_f | K | W_o | k | α | "
        + " | ".join(f"{t} SR / SR∧reached / TRS" for t in args.tasks)
        + " |"
    )
    print("|---|---|---|---|---|---|---|" + "---|" * len(args.tasks))
    Row = tuple[float, float, float, DualGFPlusParams]  # SR, SR∧reached, TRS, settings
    scores: dict[str, list[Row]] = {t: [] for t in args.tasks}
    grid = itertools.product(
        args.support_t,
        args.safe,
        args.follow,
        args.lookahead,
        args.circling,
        args.follow_gain,
        args.barrier_rate,
    )
    for support_t, safe, follow, lookahead, circling, gain, rate in grid:
        if follow <= safe:
            continue  # the follower must keep outside the barrier's layer
        if circling > 0 and lookahead == 0:
            continue  # circling is answered by the lookahead
        params = DualGFPlusParams(
            safe_clearance=safe,
            follow_clearance=follow,
            lookahead=lookahead,
            circling_window=circling,
            follow_gain=gain,
            barrier_rate=rate,
            support_t=support_t or None,
        )
        cells = []
        for task in args.tasks:
            s = plan(
                task,
                planner="dualgf-plus",
                fields=fields,
                params=params,
                num_episodes=args.episodes,
                seed=seed,
            ).summary()
            cells.append(f"{s['sr']:.3f} / {s['sr_reached']:.3f} / {s['trs']:.1f}")
            scores[task].append((s["sr"], s["sr_reached"], s["trs"], params))
        print(
            f"| {support_t or 'own'} | {safe} | {follow} | {lookahead} | {circling} | {gain} "
            f"| {rate} | " + " | ".join(cells) + " |",
            flush=True,
        )
    print()
    for task, rows in scores.items():
        # Ties (common where every setting solves every episode) go to the higher TRS; the
        # sum is rounded so that equal episode counts tie exactly.
        sr, sr_reached, _, p = max(rows, key=lambda r: (round(r[0] + r[1], 9), r[2]))
        print(
            f"{task}: support_t = {p.support_t or 'own'}, d_safe = {p.safe_clearance}, "
            f"d_f = {p.follow_clearance}, K = {p.lookahead}, W_o = {p.circling_window}, "
            f"k = {p.follow_gain}, α = {p.barrier_rate} "
            f"(SR {sr:.3f}, SR∧reached {sr_reached:.3f})"
        )


if __name__ == "__main__":
    main()
