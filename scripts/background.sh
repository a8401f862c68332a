# Sourced by the scripts that start servers (demo.sh, viewer.sh): the background processes
# whose pids they add to `pids` are stopped on exit, however the script ends.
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
