#!/usr/bin/env bash
# Installs the Debian 12 packages pmstream needs, and only those that are missing.
# Usage: scripts/setup.sh [--bench]    (--bench adds the comparison libraries of bench/)
# Then installs the browser client's npm packages (client/web: three.js) with `npm ci`.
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

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# The browser client (client/web: its tests and the viewer) needs node and npm. Any install
# will do (Debian's nodejs and npm packages, or another one already on the machine).
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  packages+=(nodejs npm)
fi

# npm ci when client/web's lock file changed since the last install (a stamp beside it).
install_web() {
  local web="$root/client/web" stamp="$root/client/web/node_modules/.pmstream-lock"
  if cmp -s "$web/package-lock.json" "$stamp"; then
    echo "setup.sh: client/web's npm packages are installed"
    return
  fi
  echo "setup.sh: npm ci in client/web"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
  cp "$web/package-lock.json" "$stamp"
}

missing=()
for p in "${packages[@]}"; do
  # dpkg -s succeeds for removed-but-configured packages too; check the status line itself.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup.sh: all ${#packages[@]} packages are installed"
  install_web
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
install_web
