#!/usr/bin/env bash
# Installs the Blender side of sarnet's cross-check (`sarnet crosscheck`,
# `sarnet bench render --vs-blender`, the tests/crosscheck_* tests):
#   - the system libraries Blender's bpy module links to (Debian packages
#     libx11-6 libxext6 libxrender1 libxfixes3 libxi6 libxkbcommon0 libsm6
#     libgl1, installed with apt-get when a library is missing);
#   - a CPython 3.11 virtual environment at <repo>/.venv (the bpy wheels on
#     PyPI are built for exactly one Python version: 3.11 for bpy 5.0.1);
#   - bpy 5.0.1 from PyPI into it (about 1 GB; numpy comes with it).
# Safe to run again: it installs only what is missing and checks the pinned
# version. Run as root or with sudo when system libraries are missing.
#
# Environment:
#   SARNET_BLENDER_VENV  where the virtual environment goes (default <repo>/.venv;
#                        then point SARNET_BLENDER_PYTHON at its bin/python)
#   PYTHON               the Python 3.11 to create it with (default: python3.11,
#                        else python3 if it is 3.11)
set -euo pipefail

BPY_VERSION=5.0.1
PY_VERSION=3.11

log() { echo "setup_blender: $*" >&2; }
die() { log "$*"; exit 1; }

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${SARNET_BLENDER_VENV:-$root/.venv}"

as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else
        die "need root to run: $*"
    fi
}

apt_updated=0
apt_install() {
    command -v apt-get >/dev/null || die "missing $*, and no apt-get: install them with your package manager"
    if [ "$apt_updated" -eq 0 ]; then
        as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq
        apt_updated=1
    fi
    log "installing $*"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

# 1. System libraries: the shared objects bpy's __init__.so and its bundled
#    libraries need (readelf -d), with the Debian 12 packages that hold them.
missing=()
# (Read once: `ldconfig -p | grep -q` would fail under pipefail when grep
# stops early and ldconfig gets SIGPIPE.)
known_libs="$(ldconfig -p 2>/dev/null || true)"
for pair in libX11.so.6:libx11-6 libXext.so.6:libxext6 libXrender.so.1:libxrender1 \
    libXfixes.so.3:libxfixes3 libXi.so.6:libxi6 libxkbcommon.so.0:libxkbcommon0 \
    libSM.so.6:libsm6 libGL.so.1:libgl1; do
    soname="${pair%%:*}"
    if ! grep -qF "$soname " <<<"$known_libs"; then missing+=("${pair##*:}"); fi
done
if [ "${#missing[@]}" -gt 0 ]; then apt_install "${missing[@]}"; else log "system libraries present"; fi

# 2. A Python 3.11 for the environment.
is_py311() { "$1" -c "import sys; sys.exit(sys.version_info[:2] != (3, 11))" 2>/dev/null; }
find_python() {
    for p in "${PYTHON:-}" python3.11 python3; do
        if [ -n "$p" ] && command -v "$p" >/dev/null && is_py311 "$p"; then command -v "$p"; return 0; fi
    done
    return 1
}

# 3. The virtual environment (kept if it exists; it may hold other tools).
if [ -x "$venv/bin/python" ]; then
    is_py311 "$venv/bin/python" || die "$venv holds Python $("$venv/bin/python" -V 2>&1), but bpy $BPY_VERSION needs $PY_VERSION: remove $venv and run again"
    log "virtual environment $venv present"
else
    python="$(find_python)" || {
        apt_install python3 python3-venv
        python="$(find_python)" || die "no Python $PY_VERSION found (set PYTHON to one)"
    }
    log "creating $venv with $python"
    if ! "$python" -m venv "$venv"; then
        # Debian's python3 needs python3-venv for ensurepip.
        rm -rf "$venv"
        apt_install python3-venv
        "$python" -m venv "$venv"
    fi
fi

# 4. bpy at the pinned version.
installed="$("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("bpy"))' 2>/dev/null || true)"
if [ "$installed" = "$BPY_VERSION" ]; then
    log "bpy $BPY_VERSION present"
else
    log "installing bpy==$BPY_VERSION into $venv (about 1 GB)${installed:+, replacing $installed}"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "bpy==$BPY_VERSION"
fi

# 5. Blender must start headless.
version="$("$venv/bin/python" -c 'import bpy; print(bpy.app.version_string)' 2>/dev/null | tail -n 1)" ||
    die "bpy does not import with $venv/bin/python; run it by hand to see which library is missing"
[ "$version" = "$BPY_VERSION" ] || die "bpy reports Blender $version, expected $BPY_VERSION"
log "ready: $venv/bin/python has Blender $version"
