#!/usr/bin/env bash
# Installs, with apt-get, the Debian packages fabrics needs that are missing; silent when all are
# present. Idempotent. Usage: tools/install_deps.sh [extra-package ...]
set -euo pipefail
pkgs=(build-essential cmake libeigen3-dev libfcl-dev libccd-dev liburdfdom-dev nlohmann-json3-dev libyaml-cpp-dev catch2 libbenchmark-dev libopenmpi-dev openmpi-bin "$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install_deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
