#!/usr/bin/env bash
# Trains the room fields that ship (resumable: run the same command again after an
# interruption; each run checkpoints under data/ckpt/). The examples first:
#   python3 -m dualgf sample target --task room --count 6048 --seed 0 --out data/room-target.npz
#   python3 -m dualgf sample support --task room --layouts 100000 --seed 0 --out data/room-support.npz
# then, side by side on two cores (one torch thread each):
#   scripts/train_room_fields.sh target [STEPS]
#   scripts/train_room_fields.sh support [STEPS]
set -euo pipefail
cd "$(dirname "$0")/.."  # the repository root
train() {  # kind steps extra-options...
  local kind=$1 steps=$2
  shift 2
  nice -n 10 python3 -m dualgf train --examples "data/room-$kind.npz" \
    --out "python/dualgf/data/fields/room-$kind.safetensors" --steps "$steps" \
    --batch-size 256 --hidden 128 --seed 0 --threads 1 \
    --checkpoint "data/ckpt/room-$kind.ckpt" --resume --quiet "$@"
}
case "${1:-}" in
  # t ~ U(ε, 0.2) and U(ε, 0.05) with lr 1e-3 for the support, as the ball fields; the target
  # field ships at 24 000 steps (its held-out loss still fell at 4000), the support at 4000.
  target) train target "${2:-24000}" --t-max 0.2 ;;
  support) train support "${2:-4000}" --t-max 0.05 --lr 1e-3 ;;
  *) echo "usage: $0 target|support [STEPS]" >&2; exit 2 ;;
esac
