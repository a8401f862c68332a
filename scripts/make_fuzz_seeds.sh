#!/usr/bin/env bash
# Writes the fuzzers' seed corpora: OUT_DIR/pm_decode/ (.pm streams built from small meshes and
# data/bunny-lowres.ply, plus partial, truncated and padded variants), OUT_DIR/mesh_read/
# (small OBJ, PLY, STL, glTF and GLB files) and OUT_DIR/ws_frames/ (WebSocket server byte
# streams). Seeds are generated, never committed.
# Usage: scripts/make_fuzz_seeds.sh OUT_DIR [BUILD_DIR]
#   BUILD_DIR is a PM_BUILD_FUZZERS build folder (default build-fuzz); its pm_fuzz_seeds target
#   is built if needed. OUT_DIR is emptied first.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ $# -lt 1 ] || [ $# -gt 2 ] || [ "$1" = -h ] || [ "$1" = --help ]; then
  sed -n '2,7s/^# \{0,1\}//p' "$0"
  [ $# -ge 1 ] && { [ "$1" = -h ] || [ "$1" = --help ]; } && exit 0
  exit 2
fi
out=$1
build=${2:-$root/build-fuzz}
if [ ! -f "$build/CMakeCache.txt" ]; then
  echo "make_fuzz_seeds.sh: $build is not configured (scripts/fuzz.sh configures it)" >&2
  exit 1
fi

cmake --build "$build" -j"${PM_JOBS:-2}" --target pm_fuzz_seeds >/dev/null
rm -rf "$out"
mkdir -p "$out"
"$build/tests/fuzz/pm_fuzz_seeds" "$out" "$root/data/bunny-lowres.ply"
