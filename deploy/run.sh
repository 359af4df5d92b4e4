#!/usr/bin/env bash
# Sets up, builds and starts motion-server with the shipped model on localhost
# (gRPC on 127.0.0.1:50051, Prometheus metrics on 127.0.0.1:9464). Extra flags go to the server.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
bin=build/release
echo
echo "motion-server: gRPC on 127.0.0.1:50051, metrics on http://127.0.0.1:9464/metrics"
echo "  try: $bin/client/motionctl --server 127.0.0.1:50051 stream --frames 300 --out walk.bvh"
echo "       $bin/client/motionctl --server 127.0.0.1:50051 health"
echo
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
exec "$bin/server/motion-server" --listen 127.0.0.1:50051 --metrics 127.0.0.1:9464 --inference-threads 2 \
  --models-root models --default-model default "$@"
