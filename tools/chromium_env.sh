#!/usr/bin/env bash
# Debian's Chromium, which the editor's browser tests drive through Playwright (never Playwright's
# own browser download, which cannot work here). A system package: installed once with apt, then
# checked with a real headless screenshot of a WebGL page in SwiftShader. Prints the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/cache_lib.sh
apt_command chromium chromium fonts-dejavu-core
bin=$(command -v chromium)
smoke=$(mktemp -d)
trap 'rm -rf "$smoke"' EXIT
cat > "$smoke/page.html" <<'HTML'
<canvas id=c width=64 height=64></canvas>
<script>
const gl = document.getElementById("c").getContext("webgl2");
document.title = gl ? "webgl:" + gl.getParameter(gl.VERSION) : "no-webgl";
if (gl) { gl.clearColor(1, 0, 0, 1); gl.clear(gl.COLOR_BUFFER_BIT); }
</script>
HTML
# --dump-dom shows the title the script set: WebGL must work, or the editor's view cannot.
dom=$(timeout 120 "$bin" --headless=new --no-sandbox --enable-unsafe-swiftshader --use-angle=swiftshader \
  --disable-background-networking --disable-component-update --disable-sync --no-first-run \
  --user-data-dir="$smoke/profile" --dump-dom "file://$smoke/page.html" 2> "$smoke/log" || true)
if ! grep -q "<title>webgl:" <<< "$dom"; then
  echo "chromium's smoke run found no WebGL (the editor's browser tests need it):" >&2
  tail -20 "$smoke/log" >&2
  exit 1
fi
echo "$bin"
