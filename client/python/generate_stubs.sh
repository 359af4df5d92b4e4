#!/usr/bin/env bash
# Generates the Python modules of the motion.v1 API from PROTO (default: proto/) into OUT (default:
# client/python/gen, git-ignored) with protoc and grpc_python_plugin (protobuf-compiler, protobuf-compiler-grpc). The
# examples import them from there; they need Debian's python3-grpcio and python3-protobuf.
# Debian's python3-grpc-tools is not used: its protoc predates proto3 `optional`.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/gen}"
proto="${2:-$here/../../proto}"
mkdir -p "$out"
protoc -I "$proto" --python_out="$out" --grpc_out="$out" \
  --plugin=protoc-gen-grpc="$(command -v grpc_python_plugin)" \
  "$proto/motion/v1/motion.proto" "$proto/motion/v1/models.proto"
echo "generated motion.v1 Python stubs in $out"
