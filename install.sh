#!/usr/bin/env bash
# Install DexMove into ./.venv on a Debian/Ubuntu machine (idempotent: safe to run again).
#
#   1. system libraries for MuJoCo offscreen rendering (EGL, OSMesa), Open3D (libusb, OpenMP)
#      with apt-get, only those not yet installed (sudo is used only when not root);
#   2. a virtualenv .venv (python3 -m venv), if there is none;
#   3. PyTorch, if it does not import in the venv yet: $DEXMOVE_TORCH_SPEC, default torch==2.13.0
#      (the CPU build; a plain "torch" requirement would pull a multi-GB CUDA build);
#   4. DexMove itself, editable, with the dev tools: pip install -e '.[dev]'.
#
# Environment: PYTHON (default python3), DEXMOVE_TORCH_SPEC (pip arguments, e.g.
# "torch==2.13.0 --index-url <a PyTorch wheel index>" for a CUDA build).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")"

PYTHON="${PYTHON:-python3}"
VENV=".venv"
TORCH_SPEC="${DEXMOVE_TORCH_SPEC:-torch==2.13.0}"
APT_PACKAGES=(libegl1 libgl1 libosmesa6 libusb-1.0-0 libgomp1)

log() { printf '[install] %s\n' "$*"; }
die() { printf '[install] error: %s\n' "$*" >&2; exit 1; }

is_installed() {  # a Debian package is installed
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'
}

# --- 1. system libraries --------------------------------------------------------------------
if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
    log "no dpkg/apt-get here: install the equivalents of ${APT_PACKAGES[*]} yourself; continuing"
else
    missing=()
    for pkg in "${APT_PACKAGES[@]}"; do
        is_installed "$pkg" || missing+=("$pkg")
    done
    if ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1 && ! is_installed python3-venv; then
        missing+=(python3-venv)  # Debian's python3 ships venv without ensurepip
    fi
    if [ "${#missing[@]}" -eq 0 ]; then
        log "system packages already installed: ${APT_PACKAGES[*]}"
    else
        SUDO=()
        if [ "$(id -u)" -ne 0 ]; then
            command -v sudo >/dev/null 2>&1 || die "need root or sudo to install: ${missing[*]}"
            SUDO=(sudo)
        fi
        log "apt-get update"
        "${SUDO[@]}" apt-get update
        available=()
        for pkg in "${missing[@]}"; do
            if apt-cache show "$pkg" >/dev/null 2>&1; then
                available+=("$pkg")
            else
                log "warning: Debian package $pkg is not available here; skipping it"
            fi
        done
        if [ "${#available[@]}" -gt 0 ]; then
            log "apt-get install ${available[*]}"
            "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${available[@]}"
        fi
    fi
fi

# --- 2. virtualenv ----------------------------------------------------------------------------
"$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
    || die "DexMove needs Python >= 3.11; $PYTHON is $("$PYTHON" -c 'import sys; print(sys.version.split()[0])')"
if [ -x "$VENV/bin/python" ]; then
    log "using the existing virtualenv $VENV ($("$VENV/bin/python" -c 'import sys; print(sys.version.split()[0])'))"
else
    log "creating the virtualenv $VENV with $PYTHON"
    "$PYTHON" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip)

# --- 3. PyTorch (before DexMove, so that its torch requirement is already met) ---------------
if "$VENV/bin/python" -c 'import torch' >/dev/null 2>&1; then
    log "torch $("$VENV/bin/python" -c 'import torch; print(torch.__version__)') already installed"
else
    read -r -a torch_args <<< "$TORCH_SPEC"
    log "pip install ${torch_args[*]}"
    "${PIP[@]}" install "${torch_args[@]}"
fi

# --- 4. DexMove -------------------------------------------------------------------------------
# Always re-run: it is quick when everything is there, and it refreshes the editable install's
# package map when packages were added.
log "pip install -e '.[dev]'"
"${PIP[@]}" install --quiet -e '.[dev]'

log "done: run .venv/bin/dexmove --help (or .venv/bin/dexmove doctor to check this machine)"
