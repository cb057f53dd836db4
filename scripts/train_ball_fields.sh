#!/usr/bin/env bash
# Trains the ball fields that ship (resumable: run the same command again after an
# interruption; each run checkpoints every 500 steps under data/ckpt/).
#   scripts/train_ball_fields.sh targets [STEPS]   # the three target fields, one after another
#   scripts/train_ball_fields.sh support [STEPS]   # the support field (30 balls)
# The examples come from `dualgf sample` (see the README). One torch thread each, so the
# two commands can run side by side on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."  # the repository root
train() {  # name examples steps extra-options...
  local name=$1 examples=$2 steps=$3
  shift 3
  nice -n 10 python3 -m dualgf train --examples "$examples" --out "data/fields/$name.safetensors" \
    --steps "$steps" --batch-size 256 --hidden 64 --seed 0 --threads 1 \
    --checkpoint "data/ckpt/$name.ckpt" --resume --quiet "$@"
}
case "${1:-}" in
  targets)
    for t in clustering circling circling-clustering; do
      train "$t-target" "data/$t-target.npz" "${2:-4000}" --t-max 0.2
    done ;;
  support)
    # The family's support network (ball-pair) on uniform support examples
    # (`dualgf sample support --task clustering --layouts 100000`, procedure "uniform").
    # t ~ U(ε, 0.05): σ(0.05) = 0.26 (7 cm), so training noise stays at the scale of ball
    # contacts that the planner reads at t = 0.01; lr 1e-3 for the short CPU budget.
    train balls-support data/balls-support.npz "${2:-4000}" --t-max 0.05 --lr 1e-3 ;;
  *) echo "usage: $0 targets|support [STEPS]" >&2; exit 2 ;;
esac
