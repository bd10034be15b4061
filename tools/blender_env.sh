#!/usr/bin/env bash
# The Blender environment: a venv with the bpy wheel, kept outside the checkout (it is ~1 GB) in a
# cache folder keyed by its pinned versions, so a fresh clone reuses it. Idempotent; prints the
# path of its python. PROC3D_CACHE overrides the cache folder.
set -euo pipefail
BPY_VERSION="${BPY_VERSION:-5.0.1}"
NUMPY_VERSION="1.26.4"
CACHE="${PROC3D_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/proc3d}"
ENV="$CACHE/bpy-$BPY_VERSION-numpy-$NUMPY_VERSION"
if [ ! -f "$ENV/.ready" ]; then
  mkdir -p "$CACHE"
  rm -rf "$ENV"
  python3 -m venv "$ENV" >&2
  "$ENV/bin/pip" install --quiet --disable-pip-version-check "bpy==$BPY_VERSION" "numpy==$NUMPY_VERSION" >&2
  "$ENV/bin/python" -c "import bpy; assert bpy.app.version_string.startswith('$BPY_VERSION')" >&2
  touch "$ENV/.ready"
fi
echo "$ENV/bin/python"
