#!/usr/bin/env bash
# The second Blender environment: bpy 4.2.0 with the real infinigen 1.15.5 (which pins that bpy),
# kept outside the checkout in a cache folder keyed by the pinned versions. Idempotent; prints the
# path of its python. infinigen is installed without its dependency tree (most of it is for
# rendering worlds), plus the few packages its node_wrangler import needs.
set -euo pipefail
BPY_VERSION="4.2.0"
INFINIGEN_VERSION="1.15.5"
CACHE="${PROC3D_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/proc3d}"
ENV="$CACHE/bpy-$BPY_VERSION-infinigen-$INFINIGEN_VERSION"
if [ ! -f "$ENV/.ready" ]; then
  mkdir -p "$CACHE"
  rm -rf "$ENV"
  python3 -m venv "$ENV" >&2
  PIP=("$ENV/bin/pip" install --quiet --disable-pip-version-check)
  "${PIP[@]}" "bpy==$BPY_VERSION" "numpy<2" >&2
  "${PIP[@]}" --no-deps "infinigen==$INFINIGEN_VERSION" >&2
  "${PIP[@]}" "numpy<2" gin-config "trimesh<3.23" tqdm "opencv-python-headless<4.9" matplotlib >&2
  "$ENV/bin/python" -c "from infinigen.core.nodes.node_wrangler import NodeWrangler, Nodes" >&2
  touch "$ENV/.ready"
fi
echo "$ENV/bin/python"
