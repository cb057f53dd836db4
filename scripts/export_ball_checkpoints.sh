#!/usr/bin/env bash
# Export the latest checkpoint of each ball training as a field file (a copy of the
# checkpoint is resumed for 0 further steps, so the running job is not disturbed).
cd "$(dirname "$0")/.."  # the repository root
for name in clustering-target circling-target circling-clustering-target balls-support; do
  ckpt="data/ckpt/$name.ckpt"; [ -f "$ckpt" ] || continue
  cp "$ckpt" "/tmp/$name.ckpt"
  step=$(python3 -c "import torch; print(torch.load('/tmp/$name.ckpt', weights_only=True)['step'])")
  examples="data/${name%-target}-target.npz"; [ "$name" = balls-support ] && examples=data/balls-support.npz
  python3 -m dualgf train --examples "$examples" --out "python/dualgf/data/fields/$name.pt" \
    --steps "$step" --batch-size 256 --hidden 64 --t-max 0.2 --seed 0 --threads 1 \
    --checkpoint "/tmp/$name.ckpt" --resume --quiet
done
