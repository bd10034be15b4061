#!/usr/bin/env bash
# OpenSCAD from Debian (2021.01 on bookworm), which the openscad round trips render with. A system
# package, not a cached folder: installed once with apt, then only checked. Prints the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/cache_lib.sh
apt_command openscad openscad
command -v openscad
