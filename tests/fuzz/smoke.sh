#!/usr/bin/env bash
# Fuzz smoke test: builds the fuzz preset (clang-14, libFuzzer + ASan + UBSan) and runs each
# reader's fuzzer for a few seconds, seeded with the shipped CMU files. Fails on any crash.
# Usage: tests/fuzz/smoke.sh [seconds per fuzzer (default 10)] [build dir (default build/fuzz)]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
seconds="${1:-10}"
build="$(realpath -m "${2:-$root/build/fuzz}")"  # absolute: the fuzzers run from a scratch folder
data="${MOTION_DATA_DIR:-$root/../shared/data}/cmu"
[ -f "$data/index.tsv" ] || { echo "smoke.sh: no CMU data at $data" >&2; exit 1; }

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 -DMOTION_FUZZ=ON \
  -DMOTION_DATA_DIR="$(dirname "$data")" > "$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" --target fuzz_bvh fuzz_asf fuzz_amc -j2

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
run() {  # name, seed dirs...: new inputs go to a scratch corpus, never into the data
  local name="$1"; shift
  mkdir -p "$work/$name"
  echo "== $name: ${seconds}s, seeds $*"
  (cd "$work" && "$build/tests/fuzz/$name" "$work/$name" "$@" -max_total_time="$seconds" -max_len=16384 \
     -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 2>&1 | tail -n 40)  # pipefail: a crash fails
}
run fuzz_bvh "$data/mb/07" "$data/daz/07" "$data/other/16"
run fuzz_asf "$data/asfamc/07" "$data/asfamc/09"
run fuzz_amc "$data/asfamc/07"
echo "fuzz smoke: all three readers survived"
