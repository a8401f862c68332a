#!/usr/bin/env bash
# The pmstream demo, end to end: installs what is missing, builds, precomputes the bundled
# sample (data/bunny-lowres.ply) into a progressive mesh, serves it with pmstream-server on a
# free local port, streams it to pmstream-client through a bandwidth cap (so the progression is
# visible), writes LOD snapshots and a rate-distortion table, stops the server and says where
# everything is. Leaves nothing running.
# Usage: scripts/demo.sh    (no arguments; PM_JOBS sets the build parallelism, default 2;
#                            PM_DEMO_SECONDS the streaming time to aim for, default 6)
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
jobs=${PM_JOBS:-2}
stream_seconds=${PM_DEMO_SECONDS:-6}
# Paths relative to the repository root (the working folder from here on), for short messages.
build_dir=build
out_dir=out
models_dir="$out_dir/models"
sample=data/bunny-lowres.ply
model_id=bunny-lowres
model="$models_dir/$model_id.pm"
build_tool="$build_dir/server/pmstream-build"
server_tool="$build_dir/server/pmstream-server"
client_tool="$build_dir/client/pmstream-client"
server_log="$out_dir/server.log"

# Background processes added to pids are stopped on exit, however the script ends.
source "$root/scripts/background.sh"

step() { printf '\n=== %s\n' "$*"; }
fail() { echo "demo.sh: $*" >&2; exit 1; }

# A plain HTTP GET with bash's /dev/tcp (no curl on a fresh machine): prints the body.
http_get() {
  local port=$1 path=$2
  exec 3<>"/dev/tcp/127.0.0.1/$port"
  printf 'GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n' "$path" >&3
  sed '1,/^\r$/d' <&3
  exec 3<&-
}

step_setup() {
  step "setup: Debian packages"
  scripts/setup.sh
}

step_build() {
  step "build: pmstream-build, pmstream-server and pmstream-client (Release, $build_dir)"
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DPM_SANITIZE=OFF >/dev/null
  cmake --build "$build_dir" -j"$jobs" --target pmstream-build pmstream-server pmstream-client
}

step_precompute() {
  step "precompute: $sample -> $model"
  rm -rf "$models_dir"
  mkdir -p "$models_dir"
  "$build_tool" "$sample" -o "$model"
}

step_info() {
  step "info: $model (the rate-distortion table: what each batch of splits costs and buys)"
  "$client_tool" info "$model" | tee "$out_dir/$model_id-rate-distortion.txt"
}

# Starts the server on a free port (port 0) and reads the port from its "listening" log line.
port=""
step_serve() {
  step "serve: pmstream-server --models $models_dir (log: $server_log)"
  "$server_tool" --models "$models_dir" --listen 127.0.0.1:0 --threads 2 2>"$server_log" &
  pids+=($!)
  local i
  for i in $(seq 100); do
    port=$(sed -n 's/.*event=listening .*port=\([0-9][0-9]*\).*/\1/p' "$server_log" | head -n 1)
    [ -n "$port" ] && break
    kill -0 "${pids[-1]}" 2>/dev/null || { cat "$server_log" >&2; fail "the server did not start"; }
    sleep 0.1
  done
  [ -n "$port" ] || { cat "$server_log" >&2; fail "the server did not say its port within 10 s"; }
  echo "listening on 127.0.0.1:$port"
  # The server validates its models after it starts listening: wait for "models_loaded" so that
  # the list shows the model's figures rather than "loading".
  for i in $(seq 100); do
    grep -q 'event=models_loaded' "$server_log" && break
    sleep 0.1
  done
  echo "GET /v1/models:"
  http_get "$port" /v1/models
  echo
}

# Streams the model over WebSocket at a cap that makes the transfer take about
# $stream_seconds seconds, writing snapshots as the LODs arrive.
step_fetch() {
  local size rate url
  size=$(stat -c %s "$model")
  rate=$(( size / stream_seconds ))
  [ "$rate" -ge 1000 ] || rate=1000
  url="ws://127.0.0.1:$port/v1/stream/$model_id"
  step "fetch: $url at $rate bytes/s ($size bytes in all), snapshots at 1 5 25 100 % of the faces"
  rm -f "$out_dir/$model_id"-*pct.ply "$out_dir/$model_id.ply"
  "$client_tool" fetch "$url" --rate "$rate" --snapshots 1,5,25,100 -o "$out_dir/$model_id.ply"
}

# The streamed mesh must be the very mesh the file decodes to.
step_verify() {
  step "verify: the streamed mesh is byte-identical to decoding the file"
  "$client_tool" decode "$model" -o "$out_dir/$model_id-from-file.ply" >/dev/null
  if cmp -s "$out_dir/$model_id.ply" "$out_dir/$model_id-from-file.ply"; then
    echo "ok: $out_dir/$model_id.ply == decode $model"
  else
    fail "$out_dir/$model_id.ply differs from decode $model"
  fi
}

# The same model as a plain file, as a web server or CDN would deliver it: the first tenth of
# its bytes (an HTTP Range request) is already a coarse mesh, and the whole file the full one.
step_http() {
  local url="http://127.0.0.1:$port/v1/models/$model_id.pm" tenth
  tenth=$(( $(stat -c %s "$model") / 10 ))
  step "http: GET $url, as from a web server or CDN: the first $tenth bytes, then all of it"
  "$client_tool" fetch "$url" --bytes "$tenth" -o "$out_dir/$model_id-first-tenth.ply" | tail -n 3
  "$client_tool" fetch "$url" --quiet -o "$out_dir/$model_id-by-http.ply"
  cmp -s "$out_dir/$model_id-by-http.ply" "$out_dir/$model_id-from-file.ply" ||
    fail "the downloaded mesh differs from decode $model"
  echo "ok: the downloaded mesh == decode $model"
}

step_stop() {
  step "stop: the server (SIGTERM), and what it logged"
  echo "server metrics (excerpt):"
  http_get "$port" /metrics | grep -E '^pmstream_(sessions|bytes|batches)[a-z_]*(\{| )' | head -n 8 || true
  kill -TERM "${pids[-1]}"
  wait "${pids[-1]}" || fail "the server exited with an error (see $server_log)"
  pids=()
  grep -E 'event=(listening|session_end|stopped)' "$server_log" || true
}

step_summary() {
  step "outputs (in $out_dir/)"
  ls -l "$model" "$out_dir/$model_id.ply" "$out_dir/$model_id"-*pct.ply "$out_dir/$model_id-first-tenth.ply" \
    "$out_dir/$model_id-rate-distortion.txt" "$server_log"
  echo
  echo "Open the .ply files in any mesh viewer (MeshLab, Blender) to compare the LODs."
  echo "To watch a model stream into a web browser: scripts/viewer.sh"
}

step_setup
step_build
step_precompute
step_info
step_serve
step_fetch
step_verify
step_http
step_stop
step_summary
