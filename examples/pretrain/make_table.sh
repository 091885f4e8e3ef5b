#!/usr/bin/env bash
# Remakes every number of docs/pretraining.md (2-core CPU: about 2 h in all, most of it rendering).
# Run from the repository root. DATA and CKPT default to /work/data and /work/ckpt; RUNS holds the scores.
set -euo pipefail
DATA=${DATA:-/work/data}; CKPT=${CKPT:-/work/ckpt}; RUNS=${RUNS:-/work/runs}
mkdir -p "$DATA" "$CKPT" "$RUNS"
gen() { nice -n 10 python generate.py --frames 40 --resolution 200x160 --spp 1 --quiet --out "$DATA/$1" "${@:2}"; }
gen test_mixed --n 20 --preset mixed --seed 1000
gen train_mixed --n 200 --preset mixed --seed 0
# rigid-cadaver seed 2000: video case_7/2 has no keypoint on visible tissue in frame 0; generate reports it
# and exits non-zero after rendering the other 49 (no config.yaml): training takes their folders
gen train_rigid --n 50 --preset rigid-cadaver --seed 2000 || true
gen test_handheld --n 16 --preset handheld-abdomen --seed 3000
gen test_heart --n 16 --preset beating-heart --seed 4000
gen train_mixed_no_optics --n 50 --preset examples/pretrain/mixed_no_optics.yaml --seed 0
# the clean ablation: both arms from one fixed commit (the generator kept changing during the first renders)
mkdir -p /work/wt_abl && git archive 86866b9 | tar -x -C /work/wt_abl
cp examples/pretrain/mixed_no_optics.yaml /work/wt_abl/no_optics.yaml
(cd /work/wt_abl && for arm in on off; do p=mixed; [ $arm = off ] && p=/work/wt_abl/no_optics.yaml
  nice -n 10 python generate.py --frames 40 --resolution 200x160 --spp 1 --quiet --n 24 --seed 0 --preset $p \
    --out "$DATA/abl_optics_$arm"; done)

train() { /usr/bin/time -f "$1 wall %e s" nice -n 10 python -m examples.pretrain.train --out "$CKPT/$1.pt" --iters 800 "${@:2}"; }
for s in 0 1; do
  train mixed10_s$s "$DATA/train_mixed" --videos 10 --seed $s
  train mixed50_s$s "$DATA/train_mixed" --videos 50 --seed $s
  train mixed200_s$s "$DATA/train_mixed" --videos 200 --seed $s
done
train rigid49_s0 "$DATA"/train_rigid/test/case_*/* --seed 0
for s in 0 1; do train no_optics50_s$s "$DATA/train_mixed_no_optics" --seed $s; done
for s in 0 1; do train abl_on24_s$s "$DATA/abl_optics_on" --seed $s; train abl_off24_s$s "$DATA/abl_optics_off" --seed $s; done
for s in 0 1 2 3; do  # the untrained net: the init train() starts from under --seed s
  python -c "from examples.pretrain.model import random_net, save_checkpoint; save_checkpoint('$CKPT/random_s$s.pt', random_net($s), {})"
done

ev() {  # ev TEST NAME TRACKER [CHECKPOINT]
  SYNTHSURG_UDT_CHECKPOINT=${4:-random} nice -n 10 python -m synthsurg evaluate "$DATA/$1" --tracker "$3" \
    --json "$RUNS/$1.$2.json" --quiet > /dev/null
}
UDT=examples.pretrain.udt_tracker:UDTTracker
for t in test_mixed test_handheld test_heart; do
  ev $t csrt csrt; ev $t kcf kcf
  for s in 0 1 2 3; do ev $t random_s$s $UDT "$CKPT/random_s$s.pt"; done
done
nice -n 10 python -m synthsurg evaluate "$DATA/test_mixed" --tracker csrt --events --quiet | tail -10
SYNTHSURG_UDT_CHECKPOINT="$CKPT/mixed50_s0.pt" nice -n 10 python -m synthsurg evaluate "$DATA/test_mixed" --tracker $UDT \
  --events --quiet | tail -10
for m in mixed10_s0 mixed10_s1 mixed50_s0 mixed50_s1 mixed200_s0 mixed200_s1 no_optics50_s0 no_optics50_s1 \
    abl_on24_s0 abl_off24_s0 abl_on24_s1 abl_off24_s1; do
  ev test_mixed $m $UDT "$CKPT/$m.pt"
done
for t in test_handheld test_heart; do
  for m in rigid49_s0 mixed50_s0 mixed50_s1 mixed200_s0 mixed200_s1 no_optics50_s0 no_optics50_s1; do ev $t $m $UDT "$CKPT/$m.pt"; done
done
python -m examples.pretrain.heldout_loss "$DATA/test_mixed" "$CKPT"/random_s?.pt "$CKPT"/mixed*_s?.pt \
  "$CKPT"/rigid49_s0.pt "$CKPT"/no_optics50_s?.pt "$CKPT"/abl_o*.pt
python -m examples.pretrain.heldout_loss "$DATA/test_handheld" "$CKPT"/random_s[01].pt "$CKPT"/mixed200_s0.pt \
  "$CKPT"/rigid49_s0.pt
for f in "$RUNS"/*.json; do python -m examples.pretrain.table "$(basename "$f" .json)=$f" | tail -1; done
cp "$CKPT/mixed200_s0.pt" examples/pretrain/udt.pt
python -m examples.pretrain.real_clip /work/shared/reference/real_stereo_clip --checkpoint examples/pretrain/udt.pt \
  --out docs/pretraining_real_clip.png
