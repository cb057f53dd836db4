#!/usr/bin/env bash
# Background training of the ball fields (resumable: re-run the same command).
cd "$(dirname "$0")/.."  # the repository root
train() {  # name examples steps
  nice -n 10 python3 -m dualgf train --examples "$2" --out "data/fields/$1.pt" --steps "$3" \
    --batch-size 256 --hidden 64 --t-max 0.2 --seed 0 --threads 1 \
    --checkpoint "data/ckpt/$1.ckpt" --resume --quiet
}
if [ "$1" = support ]; then
  train balls-support data/balls-support.npz "${2:-6000}"
else
  for t in clustering circling circling-clustering; do
    train "$t-target" "data/$t-target.npz" "${2:-4000}"
  done
fi
