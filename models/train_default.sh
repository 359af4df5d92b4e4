#!/bin/bash
# Trains the shipped default model into OUT_DIR (models/README.md): 6,000 steps of
# models/default.toml, two fine-tuning stages with the joint-speed loss (docs/MODEL.md,
# "Session 3"), three of recovery training ("Session 4"), then three with the root's path
# predicted without being read back, recovery matched on the body and trial-balanced sampling
# ("Session 6"), two with the root's height predicted without being read back ("Session 7"),
# then four that each start new optimisers and a new recovery pool from the weights so far
# ("Session 8"). A resumed stage at one thread continues bit-identically, so each stage is one
# command; copy OUT_DIR/manifest.json and OUT_DIR/weights.pt to models/default/.
set -euo pipefail
out=${1:?usage: models/train_default.sh OUT_DIR}
train=${MOTION_TRAIN:-build/release/model/tools/motion-train}
"$train" --config models/default.toml --threads 1 --out "$out"
"$train" --resume "$out" --out "$out" --steps 9000 --w-speed 10
"$train" --resume "$out" --out "$out" --steps 15000 --w-speed 30
"$train" --resume "$out" --out "$out" --steps 18000 --recovery 0.5 --recovery-chain false
"$train" --resume "$out" --out "$out" --steps 24000 --recovery 0.75
"$train" --resume "$out" --out "$out" --steps 30000 --recovery-chain true --w-speed 60
"$train" --resume "$out" --out "$out" --steps 33000 --lr-vae 3e-4 --root-path output \
  --recovery-match body --sampling trials
"$train" --resume "$out" --out "$out" --steps 36000 --w-speed 120
"$train" --resume "$out" --out "$out" --steps 39000 --lr-vae 1.5e-4
"$train" --resume "$out" --out "$out" --steps 42000 --root-height output
"$train" --resume "$out" --out "$out" --steps 45000
for steps in 48000 51000 54000 57000; do
  "$train" --from "$out" --out "$out" --steps "$steps"
done
