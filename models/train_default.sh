#!/bin/bash
# Trains the shipped default model into OUT_DIR (models/README.md): 6,000 steps of
# models/default.toml, then two fine-tuning stages with the joint-speed loss (docs/MODEL.md,
# "Session 3"). A resumed stage at one thread continues bit-identically, so each stage is one
# command; copy OUT_DIR/manifest.json and OUT_DIR/weights.pt to models/default/.
set -euo pipefail
out=${1:?usage: models/train_default.sh OUT_DIR}
train=${MOTION_TRAIN:-build/release/model/tools/motion-train}
"$train" --config models/default.toml --threads 1 --out "$out"
"$train" --resume "$out" --out "$out" --steps 9000 --w-speed 10
"$train" --resume "$out" --out "$out" --steps 15000 --w-speed 30
