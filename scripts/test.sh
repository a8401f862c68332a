#!/usr/bin/env bash
# The pmstream test command: installs missing packages, builds Release into build/ and runs
# every test, then builds with AddressSanitizer + UBSan into build-asan/ and runs them again,
# then fuzzes the .pm decoder and the mesh parsers for a bounded time (scripts/fuzz.sh).
# Usage: scripts/test.sh [--no-asan] [--no-fuzz]
# Environment: PMSTREAM_TEST_MESHES (the real-mesh corpus; defaults to ../shared/meshes beside
# the repository when that folder exists, else corpus tests skip), PM_JOBS (default 2).
set -uo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
jobs=${PM_JOBS:-2}
asan=1
fuzz=1
for arg in "$@"; do
  case "$arg" in
    --no-asan) asan=0 ;;
    --no-fuzz) fuzz=0 ;;
    -h|--help) sed -n '2,6s/^# \{0,1\}//p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done

if [ -z "${PMSTREAM_TEST_MESHES:-}" ] && [ -d "$root/../shared/meshes" ]; then
  PMSTREAM_TEST_MESHES=$(cd "$root/../shared/meshes" && pwd)
  export PMSTREAM_TEST_MESHES
fi
# Sanitizer reports should say where, and stop the test that triggered them.
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}

start=$(date +%s)
results=()
failed=0
total_passed=0
total_failed=0

elapsed() { local s=$(( $(date +%s) - $1 )); printf '%dm%02ds' $((s / 60)) $((s % 60)); }

# run_stage NAME BUILD_DIR CMAKE_ARGS...: configure, build and ctest one build folder, with
# the ctest arguments in ctest_extra (set per stage).
ctest_extra=()
run_stage() {
  local name=$1 dir=$2
  shift 2
  local t0 log summary
  t0=$(date +%s)
  echo "=== $name: configure $dir"
  if ! cmake -S "$root" -B "$dir" -DPM_BUILD_TESTS=ON "$@"; then
    results+=("$name: FAILED (configure)"); failed=1; return
  fi
  echo "=== $name: build (-j$jobs)"
  if ! cmake --build "$dir" -j"$jobs"; then
    results+=("$name: FAILED (build)"); failed=1; return
  fi
  echo "=== $name: ctest"
  log="$dir/ctest-summary.log"
  local ok=0
  (cd "$dir" && ctest --output-on-failure -j"$jobs" --no-tests=error "${ctest_extra[@]}") 2>&1 |
    tee "$log" && ok=1
  # ctest's "N% tests passed, F tests failed out of T": add this stage to the totals.
  local line
  line=$(grep -E 'tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -1)
  if [ -n "$line" ]; then
    local f t
    f=$(echo "$line" | sed -E 's/.*passed, ([0-9]+) tests? failed out of ([0-9]+).*/\1/')
    t=$(echo "$line" | sed -E 's/.*failed out of ([0-9]+).*/\1/')
    total_passed=$((total_passed + t - f))
    total_failed=$((total_failed + f))
  fi
  if [ "$ok" = 1 ]; then
    summary=$(grep -E 'tests passed' "$log" | tail -1)
    results+=("$name: ok, ${summary:-tests passed} ($(elapsed "$t0"))")
  else
    summary=$(grep -E 'tests passed|tests failed' "$log" | tail -1)
    results+=("$name: FAILED, ${summary:-ctest failed} ($(elapsed "$t0"))")
    failed=1
  fi
}

echo "=== setup"
if ! "$root/scripts/setup.sh"; then
  echo "test.sh: FAILED: scripts/setup.sh could not install the packages" >&2
  exit 1
fi
echo "PMSTREAM_TEST_MESHES=${PMSTREAM_TEST_MESHES:-(unset: corpus tests skip)}"

run_stage release "$root/build" -DCMAKE_BUILD_TYPE=Release -DPM_SANITIZE=OFF
if [ "$asan" = 1 ]; then
  # -O1 -g1: the sanitizers still see every access, and the Beast units compile in about
  # 60 % of the -O2 -g time (the stage is mostly compile time; its tests take about 4 minutes).
  # The six Beast session units go further, to -O0 (pm_sanitized_at_O0 in CMakeLists.txt).
  # pm_web_decoder tests JavaScript, which the sanitizers do not see; under them it only runs
  # the tools it calls (covered by their own tests here) slower: 2 minutes for nothing.
  ctest_extra=(-E '^pm_web_decoder$')
  run_stage asan "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPM_SANITIZE=ON \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
fi
if [ "$fuzz" = 1 ]; then
  t0=$(date +%s)
  echo "=== fuzz: scripts/fuzz.sh 60"
  if "$root/scripts/fuzz.sh" 60; then
    results+=("fuzz: ok, no findings ($(elapsed "$t0"))")
  else
    results+=("fuzz: FAILED ($(elapsed "$t0"))")
    failed=1
  fi
fi

echo
for r in "${results[@]}"; do echo "  $r"; done
if [ "$failed" = 0 ]; then
  echo "test.sh: PASSED in $(elapsed "$start")"
else
  echo "test.sh: FAILED in $(elapsed "$start")"
fi
# The closing line: test cases of every ctest stage together.
echo "tests: $total_passed passed, $total_failed failed"
exit "$failed"
