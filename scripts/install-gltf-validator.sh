#!/usr/bin/env bash
# Installs Khronos' glTF validator (npm package gltf-validator, pinned) for the scene.glb tests.
#   scripts/install-gltf-validator.sh [DIR]      (default DIR: build-cache/gltf-validator in the repo)
# Idempotent: does nothing when the pinned version is already in DIR. The tests look for it in
# $STACOM_GLTF_VALIDATOR_DIR, else in build-cache/gltf-validator (covered by .gitignore's /build*/), and
# skip with a message when node or the package is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
version=2.0.0-dev.3.10
dir=${1:-build-cache/gltf-validator}
package_json="$dir/node_modules/gltf-validator/package.json"

command -v node >/dev/null 2>&1 || { echo "install-gltf-validator: node not found (scripts/install-deps.sh installs nodejs)" >&2; exit 1; }
command -v npm >/dev/null 2>&1 || { echo "install-gltf-validator: npm not found (scripts/install-deps.sh installs npm)" >&2; exit 1; }

if [ -f "$package_json" ] && node -e "process.exit(require(process.argv[1]).version === process.argv[2] ? 0 : 1)" \
     "$(realpath "$package_json")" "$version"; then
  echo "install-gltf-validator: gltf-validator@$version already in $dir"
  exit 0
fi
mkdir -p "$dir"
npm install --prefix "$dir" --no-audit --no-fund --no-save --loglevel=error "gltf-validator@$version"
echo "install-gltf-validator: installed gltf-validator@$version into $dir"
