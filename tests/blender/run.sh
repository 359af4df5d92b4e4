#!/usr/bin/env bash
# Blender imports a retargeted BVH onto the rig's bone names: motion-server with the shipped
# model streams onto the mixamo preset through motionctl, and headless Blender (Debian's blender,
# deploy/setup.sh) reads the file with its own BVH importer (import_check.py). Run by
# deploy/test.sh in a step of its own under a time limit; needs a release build.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/release
dir=$(mktemp -d)
server=
trap '[ -n "$server" ] && kill "$server" 2>/dev/null; rm -rf "$dir"' EXIT
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
OMP_NUM_THREADS=1 "$bin/server/motion-server" --listen "127.0.0.1:$port" --inference-threads 1 \
  --models-root models --default-model default >"$dir/server.log" 2>&1 &
server=$!
for _ in $(seq 100); do
  "$bin/client/motionctl" --server "127.0.0.1:$port" health >/dev/null 2>&1 && break
  sleep 0.2
done
"$bin/client/motionctl" --server "127.0.0.1:$port" stream --frames 120 --rng-seed 3 --target-rig mixamo \
  --out "$dir/mixamo.bvh"
blender -b --factory-startup --python tests/blender/import_check.py -- "$dir/mixamo.bvh" mixamorig: 22 \
  >"$dir/blender.log" 2>&1 || true
grep "blender test:" "$dir/blender.log" || { tail -30 "$dir/blender.log"; exit 1; }
grep -q "blender test: ok" "$dir/blender.log"
