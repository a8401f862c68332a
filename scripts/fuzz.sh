#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang, ASan and UBSan into build-fuzz/, makes
# their seed corpora, replays tests/fuzz/regressions/, then runs each fuzzer for SECONDS on a
# fresh copy of its seeds. Fails on any crash, sanitizer report, leak, timeout or OOM, and
# prints the path of the input that triggered it.
# Usage: scripts/fuzz.sh [SECONDS]   (per fuzzer; default 60 when CI=true, else 300)
# Environment: PM_JOBS (build parallelism, default 2), CXX (default clang++).
set -uo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
if [ "${CI:-}" = true ]; then seconds=60; else seconds=300; fi
case "${1:-}" in
  -h|--help) sed -n '2,7s/^# \{0,1\}//p' "$0"; exit 0 ;;
  '') ;;
  *[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number, not '$1'" >&2; exit 2 ;;
  *) seconds=$1 ;;
esac
jobs=${PM_JOBS:-2}
build=$root/build-fuzz
work=$build/fuzz-work
fuzzers=(pm_decode mesh_read ws_frames)
start=$(date +%s)
elapsed() { echo "$(( $(date +%s) - start ))s"; }

if [ -x "$root/scripts/setup.sh" ] && ! "$root/scripts/setup.sh"; then
  echo "fuzz.sh: FAILED: scripts/setup.sh could not install the packages" >&2
  exit 1
fi
cxx=${CXX:-clang++}
if ! command -v "$cxx" >/dev/null; then
  echo "fuzz.sh: FAILED: $cxx not found (the fuzzers need clang and libclang-rt-14-dev)" >&2
  exit 1
fi

echo "=== fuzz: configure $build"
if ! cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release \
     -DPM_BUILD_FUZZERS=ON -DPM_BUILD_TESTS=OFF >/dev/null; then
  echo "fuzz.sh: FAILED (configure)" >&2
  exit 1
fi
echo "=== fuzz: build (-j$jobs)"
targets=()
for f in "${fuzzers[@]}"; do targets+=("${f}_fuzzer"); done
if ! cmake --build "$build" -j"$jobs" --target "${targets[@]}" pm_fuzz_seeds; then
  echo "fuzz.sh: FAILED (build)" >&2
  exit 1
fi
echo "=== fuzz: seeds (built in $(elapsed))"
rm -rf "$work"
mkdir -p "$work"
if ! "$root/scripts/make_fuzz_seeds.sh" "$work/seeds" "$build"; then
  echo "fuzz.sh: FAILED (seeds)" >&2
  exit 1
fi

# Leaks are findings; UBSan stops at its first report (the build has -fno-sanitize-recover).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
failed=0
results=()
for f in "${fuzzers[@]}"; do
  bin=$build/tests/fuzz/${f}_fuzzer
  dir=$work/$f
  mkdir -p "$dir/artifacts"
  cp -r "$work/seeds/$f" "$dir/corpus"
  common=(-timeout=10 -rss_limit_mb=2048 -artifact_prefix="$dir/artifacts/"
          -dict="$root/tests/fuzz/$f.dict")

  # Inputs that once crashed must stay fixed: each file is run once.
  regressions=()
  if [ -d "$root/tests/fuzz/regressions/$f" ]; then
    while IFS= read -r -d '' r; do regressions+=("$r"); done \
      < <(find "$root/tests/fuzz/regressions/$f" -type f ! -name '*.md' -print0 | sort -z)
  fi
  if [ ${#regressions[@]} -gt 0 ]; then
    echo "=== fuzz: $f: ${#regressions[@]} regression inputs"
    if ! "$bin" "${common[@]}" "${regressions[@]}" >"$dir/regressions.log" 2>&1; then
      tail -n 60 "$dir/regressions.log"
      echo "fuzz.sh: $f fails on a regression input: see the log above ($dir/regressions.log)"
      results+=("$f: FAILED on tests/fuzz/regressions/$f")
      failed=1
      continue
    fi
  fi

  echo "=== fuzz: $f for ${seconds}s (log: $dir/fuzz.log)"
  # The outer timeout is a safety net only: -max_total_time ends the run.
  timeout --signal=KILL $((seconds + 300)) "$bin" "${common[@]}" -max_total_time="$seconds" \
    -print_final_stats=1 "$dir/corpus" >"$dir/fuzz.log" 2>&1
  rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/fuzz.log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$dir/fuzz.log")
  if [ "$rc" -ne 0 ]; then
    grep -v -e '^#' -e 'Uses: ' "$dir/fuzz.log" | tail -n 80
    echo "fuzz.sh: $f FAILED (exit $rc). Inputs that triggered it:"
    find "$dir/artifacts" -type f -printf '  %p\n'
    echo "  reproduce: $bin <input>"
    results+=("$f: FAILED (exit $rc)")
    failed=1
  else
    inputs=$(find "$dir/corpus" -type f | wc -l)
    results+=("$f: ok, ${execs:-?} runs, ${rate:-?} exec/s, corpus of $inputs inputs")
  fi
done

echo
for r in "${results[@]}"; do echo "  $r"; done
if [ "$failed" = 0 ]; then
  echo "fuzz.sh: PASSED in $(elapsed)"
else
  echo "fuzz.sh: FAILED in $(elapsed)"
fi
exit "$failed"
