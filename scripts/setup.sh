#!/usr/bin/env bash
# Installs the Debian 12 packages pmstream needs, and only those that are missing.
# Usage: scripts/setup.sh [--bench]    (--bench adds the comparison libraries of bench/)
# Idempotent: when everything is installed it changes nothing and needs no network or root.
set -euo pipefail

packages=(build-essential cmake pkg-config libboost-dev libdraco-dev draco nlohmann-json3-dev
          libgtest-dev libssl-dev
          # the server tests' load-balancer check (docker/nginx.conf on loopback)
          nginx
          # the fuzzer and the sanitizer build
          clang libclang-rt-14-dev
          # the reference-decoder tests (scripts/pm_reference.py, tests/tools/)
          python3
          # the browser test (tests/tools/browser_test.py: a web page using the server)
          chromium)
# libeigen3-dev: bench/CMakeLists.txt needs it for CGAL's Garland-Heckbert policies.
# nginx, wrk, python3: bench/server_bench.py (the streaming server against nginx + wrk).
bench=(libmeshoptimizer-dev libopenmesh-dev libcgal-dev libeigen3-dev nginx wrk python3)

for arg in "$@"; do
  case "$arg" in
    --bench) packages+=("${bench[@]}") ;;
    -h|--help) sed -n '2,4s/^# \{0,1\}//p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown argument '$arg' (expected --bench)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  # dpkg -s succeeds for removed-but-configured packages too; check the status line itself.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup.sh: all ${#packages[@]} packages are installed"
  exit 0
fi

echo "setup.sh: installing ${missing[*]}"
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null; then
    echo "setup.sh: not root and no sudo; install these as root: ${missing[*]}" >&2
    exit 1
  fi
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update
# Check apt's plan first: it must never install Boost 1.81 (whose packages conflict with the
# default 1.74 that libcgal-dev needs, so apt would remove CGAL) and never remove anything.
plan=$("${sudo[@]}" apt-get install -s --no-install-recommends "${missing[@]}")
if grep -qE '^Inst libboost[^ ]*1\.81' <<<"$plan"; then
  echo "setup.sh: refusing: apt wants to install Boost 1.81 packages for: ${missing[*]}" >&2
  exit 1
fi
if grep -q '^Remv ' <<<"$plan"; then
  echo "setup.sh: refusing: installing ${missing[*]} would remove:" >&2
  grep '^Remv ' <<<"$plan" >&2
  exit 1
fi
"${sudo[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
