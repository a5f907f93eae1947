#!/usr/bin/env bash
# Installs, with apt-get, the Debian packages fabrics needs that are missing, and three.js (the
# rollout viewer's, pinned in tools/package.json) with npm; silent when all are present. Idempotent.
# Usage: tools/install_deps.sh [extra-package ...] [--optional package ...]
#   packages after --optional are tried on their own; if they cannot be installed, a warning says
#   so and the script goes on (the tests that need them are then skipped, saying why).
set -euo pipefail
cd "$(dirname "$0")/.."
pkgs=(build-essential cmake libeigen3-dev libfcl-dev libccd-dev liburdfdom-dev nlohmann-json3-dev libyaml-cpp-dev catch2
      libbenchmark-dev libopenmpi-dev openmpi-bin libompl-dev
      python3-dev pybind11-dev python3-numpy python3-pytest python3-setuptools python3-wheel python3-pip)
optional=()
while [ $# -gt 0 ]; do
  if [ "$1" = "--optional" ]; then
    shift
    optional+=("$@")
    break
  fi
  pkgs+=("$1")
  shift
done
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
missing_of() {
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}
updated=0
apt_install() {
  [ "$updated" -eq 1 ] || { $SUDO apt-get update -qq; updated=1; }
  $SUDO apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}
mapfile -t missing < <(missing_of "${pkgs[@]}")
if [ ${#missing[@]} -gt 0 ]; then
  echo "install_deps: installing ${missing[*]}"
  apt_install "${missing[@]}"
fi
# three.js for the rollout viewer (fabrics-eval --record, fabrics-view).
if [ ! -f tools/node_modules/three/build/three.min.js ]; then
  if ! command -v npm >/dev/null; then
    echo "install_deps: installing nodejs npm (for three.js)"
    apt_install nodejs npm || true
  fi
  if command -v npm >/dev/null; then
    echo "install_deps: npm ci --prefix tools (three.js for the rollout viewer)"
    (cd tools && npm ci --no-audit --no-fund --loglevel=error) || echo "install_deps: warning: npm ci failed: the rollout viewer and its tests are unavailable"
  else
    echo "install_deps: warning: no npm: the rollout viewer and its tests are unavailable"
  fi
fi
if [ ${#optional[@]} -gt 0 ]; then
  mapfile -t missing < <(missing_of "${optional[@]}")
  for p in "${missing[@]}"; do
    echo "install_deps: installing $p (optional)"
    apt_install "$p" || echo "install_deps: warning: could not install $p; the tests that need it are skipped"
  done
fi
