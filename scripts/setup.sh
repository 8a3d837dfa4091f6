#!/usr/bin/env bash
# Installs what sarnet needs on a Debian machine (run as root, or with sudo):
#   - a Vulkan driver: Mesa's lavapipe (mesa-vulkan-drivers) when no Vulkan
#     driver is installed, so the renderer works without a GPU;
#   - checks that a Rust toolchain is there;
#   - the Blender cross-check's Python environment (.venv with bpy from PyPI,
#     pinned; see scripts/setup_blender.sh). SARNET_SKIP_BLENDER=1 skips it;
#   - numpy and safetensors (pinned) in that venv, for reading shards.
# Safe to run again: it installs only what is missing.
set -euo pipefail

log() { echo "setup: $*" >&2; }

as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else
        log "need root to run: $*"; exit 1
    fi
}

apt_updated=0
apt_install() {
    if [ "$apt_updated" -eq 0 ]; then
        as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq
        apt_updated=1
    fi
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

have_vulkan_driver() {
    # Read ldconfig's list once: `ldconfig -p | grep -q` fails under pipefail
    # when grep stops early and ldconfig gets SIGPIPE.
    local libs
    libs="$(ldconfig -p 2>/dev/null || true)"
    compgen -G '/usr/share/vulkan/icd.d/*.json' >/dev/null || compgen -G '/etc/vulkan/icd.d/*.json' >/dev/null || return 1
    grep -qF 'libvulkan.so.1 ' <<<"$libs"
}

if have_vulkan_driver; then
    log "Vulkan driver present"
elif command -v apt-get >/dev/null; then
    log "installing mesa-vulkan-drivers (lavapipe) and libvulkan1"
    apt_install mesa-vulkan-drivers libvulkan1
else
    log "no Vulkan driver and no apt-get: install your distribution's Mesa Vulkan drivers"
    exit 1
fi

if ! command -v cargo >/dev/null; then
    log "cargo not found: install Rust 1.95 or newer (https://rustup.rs)"
    exit 1
fi
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "${SARNET_SKIP_BLENDER:-0}" != 1 ]; then
    "$root/scripts/setup_blender.sh"
fi

# numpy + safetensors in the same venv, for the Python tools that read
# dataset shards (and the test that runs the README's loading lines).
venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv" || { apt_install python3-venv && python3 -m venv "$venv"; }
fi
if ! "$venv/bin/python" -c "import numpy, safetensors" 2>/dev/null; then
    log "installing numpy and safetensors into $venv"
    "$venv/bin/pip" install -q "numpy==1.26.4" "safetensors==0.8.0"
fi
log "ready"
