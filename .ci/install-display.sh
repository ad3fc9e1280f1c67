#!/usr/bin/env bash
# Install what Arcade 3 needs to open a real window on a display-less Debian machine:
# an X virtual framebuffer (Xvfb, xvfb-run) and Mesa's software OpenGL (llvmpipe).
# Idempotent and quiet: packages already present are not downloaded again, and apt's
# chatter goes to a log that is printed only on failure.
#
# Usage (as root, or with sudo available):   .ci/install-display.sh
# Then run a windowed program with:          xvfb-run -a -s "-screen 0 1024x768x24" CMD
# Package list: /work/shared/notes/arcade.md (measured on Arcade 3.3.3).
set -euo pipefail

PACKAGES=(
  xvfb xauth
  libgl1-mesa-dri libglx-mesa0 libgl1 libegl1 libegl-mesa0 libgbm1 libgles2 libglu1-mesa
  libx11-6 libxext6 libxrender1 libxi6 libxrandr2 libxinerama1 libxcursor1 libxxf86vm1
  libfontconfig1 libfreetype6 fonts-dejavu-core
)

missing=()
for pkg in "${PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-display: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "install-display: run as root (sudo not found)" >&2; exit 1; }
  SUDO="sudo"
fi

log=$(mktemp -t install-display.XXXXXX.log)
trap 'rm -f "$log"' EXIT
export DEBIAN_FRONTEND=noninteractive
if ! { $SUDO apt-get update -qq && \
       $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
  echo "install-display: apt-get failed installing: ${missing[*]}" >&2
  cat "$log" >&2
  exit 1
fi
command -v Xvfb >/dev/null || { echo "install-display: Xvfb still missing" >&2; exit 1; }
echo "install-display: installed ${#missing[@]} packages: ${missing[*]}"
