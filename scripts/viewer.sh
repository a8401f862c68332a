#!/usr/bin/env bash
# Watch progressive meshes stream into a web browser: builds the tools, precomputes the bundled
# sample (and any mesh or .pm files given), serves them and the three.js viewer (client/web/,
# pmstream-server --web) with pmstream-server, and prints the address to open. Runs until
# Ctrl-C, then stops the server.
# Usage: scripts/viewer.sh [MESH_OR_PM_FILE...]
#   PM_VIEWER_HOST  the address the server listens on (default 127.0.0.1; 0.0.0.0 to open the
#                   page from another machine)
#   PM_JOBS         build parallelism (default 2)
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
jobs=${PM_JOBS:-2}
host=${PM_VIEWER_HOST:-127.0.0.1}
build_dir=build
models_dir=out/viewer-models
server_log=out/viewer-server.log

# Background processes added to pids are stopped on exit, however the script ends.
source "$root/scripts/background.sh"
fail() { echo "viewer.sh: $*" >&2; exit 1; }

# wait_port LOG PATTERN: the port a server printed, once it has.
wait_port() {
  local log=$1 pattern=$2 pid=$3 port="" i
  for i in $(seq 150); do
    port=$(sed -n "s/$pattern/\\1/p" "$log" | head -n 1)
    [ -n "$port" ] && { echo "$port"; return; }
    kill -0 "$pid" 2>/dev/null || { cat "$log" >&2; fail "a server did not start (log: $log)"; }
    sleep 0.1
  done
  cat "$log" >&2
  fail "a server did not say its port within 15 s (log: $log)"
}

for f in "$@"; do [ -f "$f" ] || fail "no such file: $f"; done

scripts/setup.sh
echo "=== build ($build_dir)"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DPM_SANITIZE=OFF >/dev/null
cmake --build "$build_dir" -j"$jobs" --target pmstream-build pmstream-server

rm -rf "$models_dir"
mkdir -p "$models_dir"
echo "=== precompute: data/bunny-lowres.ply"
"$build_dir/server/pmstream-build" data/bunny-lowres.ply -o "$models_dir/bunny-lowres.pm" --quiet
first=bunny-lowres
for f in "$@"; do
  # The server builds mesh files itself (in the background, listed as "building" until then)
  # and serves .pm files as they are.
  cp "$f" "$models_dir/"
  first=$(basename "${f%.*}")
done

"$build_dir/server/pmstream-server" --models "$models_dir" --listen "$host:0" \
  --web client/web 2>"$server_log" &
pids+=($!)
server_port=$(wait_port "$server_log" '.*event=listening .*port=\([0-9][0-9]*\).*' "${pids[-1]}")

shown=$host
[ "$host" = 0.0.0.0 ] && shown=$(hostname -I 2>/dev/null | awk '{print $1}')
shown=${shown:-127.0.0.1}
cat <<MSG

pmstream-server: http://$shown:$server_port (models in $models_dir, log $server_log)
Open this page in a web browser (Ctrl-C here stops the server):

  http://$shown:$server_port/web/viewer/index.html?model=$first&rate=64000

The model shows as soon as its base mesh arrives and sharpens as the batches do; pick another
rate, a face limit or no geomorph in the panel and press Stream again. After a stream, the LOD
slider goes back to any batch received. (From another machine, forward the port, e.g.
ssh -L $server_port:127.0.0.1:$server_port this-host.)
MSG
wait "${pids[0]}"
