#!/usr/bin/env bash
# The Khronos glTF validator (npm), installed once into a cache folder outside the checkout, keyed
# by its pinned version. Idempotent; prints the folder holding node_modules/gltf-validator.
set -euo pipefail
VERSION="2.0.0-dev.3.10"
CACHE="${PROC3D_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/proc3d}"
DIR="$CACHE/gltf-validator-$VERSION"
if [ ! -f "$DIR/.ready" ]; then
  mkdir -p "$DIR"
  npm install --silent --no-audit --no-fund --prefix "$DIR" "gltf-validator@$VERSION" >&2
  touch "$DIR/.ready"
fi
echo "$DIR"
