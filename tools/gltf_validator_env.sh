#!/usr/bin/env bash
# The Khronos glTF validator (npm), installed once into a cache folder outside the checkout (see
# cache_lib.sh). Idempotent; prints the folder holding node_modules/gltf-validator.
set -euo pipefail
source "$(dirname "$0")/cache_lib.sh"
VERSION="2.0.0-dev.3.10"

build() {
  npm install --silent --no-audit --no-fund --prefix "$1" "gltf-validator@$VERSION"
}
cached "gltf-validator-$VERSION" build
echo "$CACHED"
