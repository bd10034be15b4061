#!/usr/bin/env bash
# OpenSCAD from Debian (2021.01 on bookworm), which the openscad round trips render with. A system
# package, not a cached folder: installed once with apt, then only checked. Prints the binary.
set -euo pipefail
if ! command -v openscad > /dev/null; then
  if [ "$(id -u)" != 0 ]; then
    echo "openscad is missing: run 'apt-get install openscad' as root" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends openscad > /dev/null
fi
command -v openscad
