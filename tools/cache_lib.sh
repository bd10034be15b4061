# Sourced by tools/*_env.sh: heavy tool environments live outside the checkout, in a cache folder
# keyed by their pinned versions, built once (a folder without .ready is rebuilt from scratch).
PROC3D_CACHE_DIR="${PROC3D_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/proc3d}"

# cached NAME BUILD: make $PROC3D_CACHE_DIR/NAME with `BUILD DIR` unless it is ready; sets CACHED.
cached() {
  CACHED="$PROC3D_CACHE_DIR/$1"
  if [ ! -f "$CACHED/.ready" ]; then
    mkdir -p "$PROC3D_CACHE_DIR"
    rm -rf "$CACHED"
    "$2" "$CACHED" >&2
    touch "$CACHED/.ready"
  fi
}

# new_venv DIR: a virtual environment at DIR; its quiet pip is "${PIP[@]}".
new_venv() {
  python3 -m venv "$1"
  PIP=("$1/bin/pip" install --quiet --disable-pip-version-check)
}

# apt_command CMD PACKAGE...: Debian's PACKAGEs, installed once with apt (root) unless CMD is on the
# PATH. System packages, not cached folders: after the first run this only checks.
apt_command() {
  local cmd="$1"
  shift
  if ! command -v "$cmd" > /dev/null; then
    if [ "$(id -u)" != 0 ]; then
      echo "$cmd is missing: run 'apt-get install $*' as root" >&2
      exit 1
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" > /dev/null
  fi
}
