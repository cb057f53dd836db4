#!/usr/bin/env bash
# The image-conditioned Navigation fields (App. D.4) that ship, from the state-based fields'
# examples (docs/families/navigation.md#image-based-dualgf). Resumable: run the same command
# again after an interruption. `scripts/train_image_fields.sh target|support [steps]`.
set -euo pipefail
kind=${1:?target or support}
steps=${2:-16000}
case $kind in
  target)
    # The weights' moving average (score_sde's evaluation weights).
    extra=(--ema-rate 0.999 --network navigation-image)
    examples=data/nav8-target.npz
    [ -f $examples ] || python3 -m dualgf sample target --count 100000 --seed 0 --out $examples ;;
  support)
    # The posterior target: 1000 agents share each layout, so the regression target's
    # sampling noise can be averaged out (dualgf.fields.loss.posterior_noise). No moving
    # average: at this learning rate the support network's averaged weights scored worse
    # than predicting zero after 3500 steps (held-out 2.16 against 2.01; the last iterate 1.86).
    # (`--network navigation-image-gated` trains the support network with the boundary gate
    # read off the picture; at this budget it planned worse on validation episodes:
    # docs/concepts/image-fields.md.)
    extra=(--score-target posterior --network navigation-image)
    examples=data/nav8-support.npz
    [ -f $examples ] || python3 -m dualgf sample support --layouts 200 --per-layout 1000 --seed 1 --out $examples ;;
  *) echo "kind must be target or support" >&2; exit 2 ;;
esac
ckpt=data/ckpt/navigation-image-$kind.ckpt
resume=()
[ -f $ckpt ] && resume=(--resume)
python3 -m dualgf train --examples $examples \
  --out python/dualgf/data/fields/navigation-image-$kind.safetensors \
  --steps "$steps" --batch-size 64 --noise-draws 32 --hidden 128 \
  --t-max 0.02 --lr 1e-3 --seed 0 --threads 1 --checkpoint $ckpt "${extra[@]}" "${resume[@]}"
