#!/usr/bin/env bash
# Installs the dependencies, builds `stacom` and runs the demo on the embedded defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2 --target stacom
./build/tools/stacom info
