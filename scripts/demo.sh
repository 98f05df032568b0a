#!/usr/bin/env bash
# Installs the dependencies, builds `stacom` and runs the demo on the embedded defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2 --target stacom demo_weights
./build/tools/stacom info
# Until the release networks and the generate command land (issues 4-5), the demo inspects (and
# validates) the weights file the build makes with the deterministic test-weight generator.
./build/tools/stacom inspect build/demo/test-mlp.npz
