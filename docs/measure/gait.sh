#!/usr/bin/env bash
# Gait numbers of a model's rollouts (docs/HISTORY.md, the mb stages): 16 sequences x 600 frames
# (20 s) of one label from the model's test-split seeds, their means over 0-4 / 4-10 / 10-20 s.
# Usage (from the checkout, after deploy/build.sh): docs/measure/gait.sh MODEL_DIR walk|run [SEED]
# Real clips the same way: /usr/bin/python3 docs/measure/gait.py ../shared/data/cmu/mb/09/09_01.bvh ...
set -euo pipefail
model=${1:?usage: docs/measure/gait.sh MODEL_DIR LABEL [SEED]}
label=${2:?usage: docs/measure/gait.sh MODEL_DIR LABEL [SEED]}
seed=${3:-11}
here=$(dirname "$0")
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
OMP_NUM_THREADS=1 "$here/../../build/release/model/tools/motion-generate" --model "$model" --count 16 \
  --frames 600 --seed-label "$label" --seed "$seed" --out "$out" --threads 1 > /dev/null
/usr/bin/python3 "$here/gait.py" --mean "$out"/*.bvh
