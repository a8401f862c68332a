#!/usr/bin/env bash
# The pmstream demo: builds the tools, precomputes the bundled sample (data/bunny-lowres.ply)
# into a progressive mesh, prints what is in it, and decodes LOD snapshots at 1 %, 5 %, 25 %
# and 100 % of the faces into out/*.ply.
# Usage: scripts/demo.sh    (no arguments; PM_JOBS sets the build parallelism, default 2)
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
jobs=${PM_JOBS:-2}
# Paths relative to the repository root (the working folder from here on), for short messages.
build_dir=build
out_dir=out
sample=data/bunny-lowres.ply
model="$out_dir/bunny-lowres.pm"
build_tool="$build_dir/server/pmstream-build"
client_tool="$build_dir/client/pmstream-client"

# Background processes (the streaming server, later) register here and are stopped on exit,
# however the script ends, so the demo never leaves anything running.
pids=()
cleanup() {
  local pid
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
}
trap cleanup EXIT
trap 'exit 130' INT TERM

step() { printf '\n=== %s\n' "$*"; }

step_setup() {
  step "setup: Debian packages"
  scripts/setup.sh
}

step_build() {
  step "build: pmstream-build and pmstream-client (Release, $build_dir)"
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DPM_SANITIZE=OFF >/dev/null
  cmake --build "$build_dir" -j"$jobs" --target pmstream-build pmstream-client
}

step_precompute() {
  step "precompute: $(basename "$sample") -> $model"
  mkdir -p "$out_dir"
  "$build_tool" "$sample" -o "$model"
}

step_info() {
  step "info: $model"
  "$client_tool" info "$model"
}

# Decodes snapshots at a share of the full face count.
step_decode() {
  step "decode: LOD snapshots"
  local full pct faces out
  full=$("$client_tool" info "$model" --json |
         sed -n 's/^ *"full_faces": \([0-9][0-9]*\).*/\1/p' | head -n 1)
  if [ -z "$full" ]; then
    echo "demo.sh: could not read full_faces from 'pmstream-client info --json'" >&2
    return 1
  fi
  for pct in 1 5 25 100; do
    out="$out_dir/bunny-lowres-${pct}pct.ply"
    if [ "$pct" = 100 ]; then
      # No limit: the full mesh, checked against the checksum in the header.
      "$client_tool" decode "$model" -o "$out"
    else
      faces=$(( full * pct / 100 ))
      [ "$faces" -ge 1 ] || faces=1
      "$client_tool" decode "$model" --faces "$faces" -o "$out"
    fi
  done
}

# Later steps (start the server, stream to the client) go here, registering any background
# process with: some_command & pids+=($!)

step_summary() {
  step "outputs (in $out_dir/)"
  ls -l "$out_dir"/bunny-lowres.pm "$out_dir"/bunny-lowres-*pct.ply
  echo
  echo "Open the .ply files in any mesh viewer (MeshLab, Blender) to compare the LODs."
}

step_setup
step_build
step_precompute
step_info
step_decode
step_summary
