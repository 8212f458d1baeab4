#!/usr/bin/env bash
# Install (from Debian's packages) what the real Rerun viewer needs on a machine without a
# screen or GPU: the virtual X display Xvfb and Mesa's software Vulkan driver (lavapipe),
# plus the X libraries the viewer's window toolkit loads at run time.
#
# Idempotent: installs only what is missing. Starts nothing: the viewer test starts Xvfb
# itself and stops it (tests/apps/test_viewer.py). Needs root to install (CI runs as root,
# without stdin); with everything present it needs nothing.
set -euo pipefail

PACKAGES=(xvfb mesa-vulkan-drivers libvulkan1 libxkbcommon-x11-0 libxcursor1 libxi6 libxrandr2
          libx11-xcb1 libegl1 libgl1)

log() { echo "ci_viewer: $*" >&2; }

missing=()
for package in "${PACKAGES[@]}"; do
  if [ "$(dpkg-query -W -f='${Status}' "$package" 2>/dev/null)" != "install ok installed" ]; then
    missing+=("$package")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  log "Xvfb and software Vulkan present"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  log "must run as root to install ${missing[*]}"
  exit 1
fi
log "installing ${missing[*]} from Debian's packages"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >&2
apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2 </dev/null
