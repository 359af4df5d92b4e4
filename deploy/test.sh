#!/usr/bin/env bash
# Sets up, builds and runs every test: a short libFuzzer smoke run of each file reader, the
# GoogleTest suites through ctest (two at a time on two cores; torch tests use one thread), then
# Blender importing a retargeted BVH in a step of its own, limited to 5 minutes (~7 s measured).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
bash tests/fuzz/smoke.sh 10
ctest --preset release -j 2
timeout 300 bash tests/blender/run.sh
