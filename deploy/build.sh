#!/usr/bin/env bash
# Installs what is missing (deploy/setup.sh), then configures and builds the release preset.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
