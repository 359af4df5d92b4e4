#!/usr/bin/env bash
# Installs everything the build, tests and benchmarks need on Debian 12 (run as root). blender
# is for tests/blender/run.sh only (~80 MB, about a minute to install, measured).
# Idempotent: re-running only re-checks.
set -euo pipefail

packages=(
  cmake g++ make ninja-build ccache pkg-config git
  libtorch-dev libopenblas0-openmp
  libgrpc++-dev libgrpc-dev protobuf-compiler protobuf-compiler-grpc libprotobuf-dev
  libspdlog-dev libfmt-dev prometheus-cpp-dev libmicrohttpd-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev
  libpng-dev zlib1g-dev
  python3-numpy
  python3-grpcio python3-protobuf python3-yaml
  prometheus curl
  clang-14 libclang-rt-14-dev
  blender
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages present"
fi

# libtorch links libblas.so.3 through Debian's alternatives; it must be OpenBLAS
# (the reference BLAS is ~10x slower for the network's matrix products).
blas=$(readlink -f "$(ldconfig -p | awk '/libblas.so.3 .*x86-64/ {print $NF; exit}')")
case "$blas" in
  *openblas*) echo "setup: libblas.so.3 -> $blas (OpenBLAS)" ;;
  *) echo "setup: libblas.so.3 -> $blas is not OpenBLAS; selecting it"
     alt=$(update-alternatives --list libblas.so.3-x86_64-linux-gnu | grep openblas | head -n1)
     update-alternatives --set libblas.so.3-x86_64-linux-gnu "$alt"
     echo "setup: libblas.so.3 -> $(readlink -f "$alt")" ;;
esac

# The Khronos glTF validator for the glb tests (tests/gltf/validate.js), from npm's registry into
# tests/gltf/node_modules at the version tests/gltf/package.json pins; skipped once it is there.
# Debian's npm brings its nodejs; a machine whose node comes from elsewhere (its own npm inside,
# which Debian's npm conflicts with) keeps it.
if ! command -v npm >/dev/null; then
  echo "setup: installing npm"
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends npm
fi
gltf_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/gltf"
want=$(sed -n 's/.*"gltf-validator": *"\([^"]*\)".*/\1/p' "$gltf_dir/package.json")
have=$(sed -n 's/^ *"version": *"\([^"]*\)".*/\1/p' "$gltf_dir/node_modules/gltf-validator/package.json" 2>/dev/null || true)
if [ "$have" = "$want" ]; then
  echo "setup: gltf-validator $have present"
else
  echo "setup: installing gltf-validator $want into $gltf_dir/node_modules"
  npm install --prefix "$gltf_dir" --no-audit --no-fund --no-save --loglevel=error "gltf-validator@$want"
fi
