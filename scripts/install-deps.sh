#!/usr/bin/env bash
# Installs the Debian 12 packages stacom.cpp needs to build, test and benchmark. Idempotent:
# apt-get skips what is already installed. Runs as root, or through sudo when available.
set -euo pipefail
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libode-dev libtinygltf-dev nlohmann-json3-dev zlib1g-dev libzip-dev
  doctest-dev libcli11-dev libstb-dev
  libopenblas-dev          # the GEMM peer in stacom-bench
  clang libclang-rt-14-dev # libFuzzer targets
  nodejs                   # Khronos' glTF validator (npm package gltf-validator)
  pybind11-dev python3-dev python3-numpy  # the stacom Python module and its test
)
# npm: Debian's npm package conflicts with nodejs builds that already bundle npm.
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
