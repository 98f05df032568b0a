#!/usr/bin/env bash
# Installs the dependencies, configures, builds and runs the whole test suite.
#   scripts/test.sh [BUILD_DIR] [extra cmake args...]
# e.g. scripts/test.sh build-asan -DSTACOM_SANITIZE=ON
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build}
shift || true
bash scripts/install-deps.sh
# The scene.glb tests use Khronos' validator from npm; without it they skip with a message.
bash scripts/install-gltf-validator.sh || echo "test.sh: WARNING: gltf-validator not installed; the glTF validation tests will skip" >&2
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build_dir" -j2
ctest --test-dir "$build_dir" --output-on-failure -j2
