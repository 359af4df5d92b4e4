#!/usr/bin/env bash
# Installs what is missing (deploy/setup.sh), then configures and builds the release preset.
set -euo pipefail
cd "$(dirname "$0")/.."
# ccache keys on paths relative to the checkout, so a clone elsewhere reuses the cache.
export CCACHE_BASEDIR="$PWD"
# Debug info would otherwise put the working directory into every cache key.
export CCACHE_NOHASHDIR=1
bash deploy/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
