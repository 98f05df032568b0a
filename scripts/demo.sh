#!/usr/bin/env bash
# Installs the dependencies, builds `stacom` and runs `stacom generate` on the embedded default: a procedural box
# lifted and carried by two people (synthetic stand-in body, seeded random full-size weights: not a trained
# model, the log says so). Outputs in build/demo/out: motion.npz, scene.glb (open in Blender or three.js),
# preview.png.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2 --target stacom demo_weights
./build/tools/stacom info
./build/tools/stacom generate --output-dir build/demo/out
./build/tools/stacom inspect build/demo/out/motion.npz
