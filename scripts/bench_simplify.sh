#!/usr/bin/env bash
# Builds and runs the simplification benchmark (bench/) on bunny, fandisk and knot-1m.
#
#   scripts/bench_simplify.sh [MESH_DIR] [pm_bench_simplify options...]
#
# MESH_DIR defaults to $PMSTREAM_TEST_MESHES. Options go to pm_bench_simplify unchanged
# (e.g. --json, --skip-openmesh, --samples N). Set PM_BENCH_MESHES to choose other files
# (space-separated names inside MESH_DIR) and PM_BENCH_BUILD_DIR for the build folder.
# Builds with -j2 at most: the machine is shared.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mesh_dir="${PMSTREAM_TEST_MESHES:-}"
if [[ $# -gt 0 && "$1" != -* ]]; then
  mesh_dir="$1"
  shift
fi
if [[ -z "$mesh_dir" || ! -d "$mesh_dir" ]]; then
  echo "usage: $0 [MESH_DIR] [options]  (or set PMSTREAM_TEST_MESHES)" >&2
  exit 2
fi
build="${PM_BENCH_BUILD_DIR:-$repo/build-bench}"
meshes=(${PM_BENCH_MESHES:-bunny.ply fandisk.ply knot-1m.ply})

cmake -S "$repo" -B "$build" -DCMAKE_BUILD_TYPE=Release -DPM_BUILD_BENCH=ON \
  -DPM_BUILD_TESTS=OFF > /dev/null
cmake --build "$build" -j2 --target pm_bench_simplify > /dev/null

paths=()
for m in "${meshes[@]}"; do paths+=("$mesh_dir/$m"); done

# Context for the record (stderr, so that --json output stays clean).
{
  echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')"
  echo "machine: $(nproc) cores, $cpu"
  echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  dirty="$(git -C "$repo" status --porcelain -- common 2>/dev/null | wc -l)"
  echo "commit: $(git -C "$repo" rev-parse --short HEAD 2>/dev/null || echo unknown)" \
    "($dirty uncommitted changes under common/)"
  echo "command: pm_bench_simplify ${meshes[*]} $*"
} >&2
"$build/bench/pm_bench_simplify" "${paths[@]}" "$@"
