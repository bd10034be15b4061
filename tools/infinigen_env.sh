#!/usr/bin/env bash
# The second Blender environment: bpy 4.2.0 with the real infinigen 1.15.5 (which pins that bpy),
# cached outside the checkout (see cache_lib.sh). Idempotent; prints the path of its python.
# infinigen is installed without its dependency tree (most of it is for rendering worlds), plus
# the few packages its node_wrangler import needs.
set -euo pipefail
source "$(dirname "$0")/cache_lib.sh"
BPY_VERSION="4.2.0"
INFINIGEN_VERSION="1.15.5"

build() {
  new_venv "$1"
  "${PIP[@]}" "bpy==$BPY_VERSION" "numpy<2"
  "${PIP[@]}" --no-deps "infinigen==$INFINIGEN_VERSION"
  "${PIP[@]}" "numpy<2" gin-config "trimesh<3.23" tqdm "opencv-python-headless<4.9" matplotlib
  "$1/bin/python" -c "from infinigen.core.nodes.node_wrangler import NodeWrangler, Nodes"
}
cached "bpy-$BPY_VERSION-infinigen-$INFINIGEN_VERSION" build
echo "$CACHED/bin/python"
