#!/usr/bin/env bash
# Builds the editor page: web/src -> proc3d/serve/static/editor.{js,css} (see web/build.mjs).
#
#   tools/web_build.sh           install the pinned npm packages (once) and build
#   tools/web_build.sh --check   build into a temp folder; exit 1 if the committed bundle differs
#
# node_modules lives outside the checkout, in a cache folder keyed by the lock file's sha256 (see
# cache_lib.sh), installed once with `npm ci`; a folder without .ready is reinstalled from scratch.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/cache_lib.sh

STATIC=proc3d/serve/static
LOCK_HASH="$(sha256sum web/package-lock.json | cut -c1-16)"

install() {
  mkdir -p "$1"
  cp web/package.json web/package-lock.json "$1/"
  npm ci --no-audit --no-fund --silent --prefix "$1"
}
cached "web-$LOCK_HASH" install
NODE_MODULES="$CACHED/node_modules"

case "${1:-}" in
  "")
    node web/build.mjs --node-modules "$NODE_MODULES" --outdir "$STATIC"
    ls -l "$STATIC"/editor.js "$STATIC"/editor.css | awk '{print $5, $NF}'
    ;;
  --check)
    OUT="$(mktemp -d)"
    trap 'rm -rf "$OUT"' EXIT
    node web/build.mjs --node-modules "$NODE_MODULES" --outdir "$OUT"
    status=0
    for file in editor.js editor.css; do
      if ! cmp -s "$OUT/$file" "$STATIC/$file"; then
        echo "$STATIC/$file differs from a fresh build of web/src; run: tools/web_build.sh" >&2
        status=1
      fi
    done
    exit "$status"
    ;;
  *)
    echo "usage: tools/web_build.sh [--check]" >&2
    exit 2
    ;;
esac
