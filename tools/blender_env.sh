#!/usr/bin/env bash
# The Blender environment: a venv with the bpy wheel (~1 GB), cached outside the checkout (see
# cache_lib.sh) so a fresh clone reuses it. Idempotent; prints the path of its python.
set -euo pipefail
source "$(dirname "$0")/cache_lib.sh"
BPY_VERSION="${BPY_VERSION:-5.0.1}"
NUMPY_VERSION="1.26.4"

build() {
  new_venv "$1"
  "${PIP[@]}" "bpy==$BPY_VERSION" "numpy==$NUMPY_VERSION"
  "$1/bin/python" -c "import bpy; assert bpy.app.version_string.startswith('$BPY_VERSION')"
}
cached "bpy-$BPY_VERSION-numpy-$NUMPY_VERSION" build
echo "$CACHED/bin/python"
