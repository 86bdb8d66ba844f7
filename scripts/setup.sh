#!/usr/bin/env bash
# Installs what shadel needs on Debian 12 (bookworm), idempotently: checks first, installs only
# what is missing. Needs: lavapipe with ray queries (Mesa from bookworm-backports), the Vulkan
# loader, glslc, spirv-tools, validation layers, Xvfb and the X libraries the viewer loads, and a
# Rust toolchain (cargo).
set -euo pipefail

log() { printf '[setup] %s\n' "$*" >&2; }

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    log "not root and no sudo: install the packages listed in scripts/setup.sh by hand"; exit 1
  fi
fi

have_pkg() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

# Mesa >= 24 is needed: bookworm's own Mesa 22.3 lavapipe has no VK_KHR_ray_query.
mesa_ok() {
  have_pkg mesa-vulkan-drivers || return 1
  local v; v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers)
  dpkg --compare-versions "$v" ge 24 
}

APT_UPDATED=0
apt_update() { if [ "$APT_UPDATED" -eq 0 ]; then $SUDO apt-get update -qq; APT_UPDATED=1; fi; }

if command -v apt-get >/dev/null 2>&1; then
  # An apt source for bookworm-backports with the mirror and keyring of the system's bookworm source.
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    uri=$(grep -rhs -A3 "^Types: deb" /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/ && /debian\/?$/ {print $2; exit}')
    [ -n "$uri" ] || uri=$(awk '/^deb .*debian\/? bookworm / {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
    [ -n "$uri" ] || uri="http://deb.debian.org/debian"
    key=/usr/share/keyrings/debian-archive-keyring.gpg
    log "adding bookworm-backports ($uri)"
    printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: %s\n' "$uri" "$key" \
      | $SUDO tee /etc/apt/sources.list.d/shadel-backports.sources >/dev/null
    APT_UPDATED=0
  fi
  if ! mesa_ok; then
    apt_update
    log "installing lavapipe (mesa-vulkan-drivers) from bookworm-backports"
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers >/dev/null
  fi
  missing=()
  # The viewer's window (winit loads the X libraries at run time) and a virtual X server for
  # its tests (xvfb-run needs xauth).
  for p in libvulkan1 libvulkan-dev glslc spirv-tools vulkan-tools vulkan-validationlayers \
           xvfb xauth libx11-xcb1 libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6; do
    have_pkg "$p" || missing+=("$p")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    apt_update
    log "installing ${missing[*]}"
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
else
  log "no apt-get: make sure a Vulkan 1.3 driver with VK_KHR_ray_query, glslc and validation layers are installed"
fi

if ! command -v cargo >/dev/null 2>&1; then
  if [ -x "$HOME/.cargo/bin/cargo" ]; then export PATH="$HOME/.cargo/bin:$PATH"; else
    log "cargo not found: install Rust (rustup) first"; exit 1
  fi
fi
# The test command checks formatting and lints.
for tool in fmt clippy; do
  if ! cargo "$tool" --version >/dev/null 2>&1; then
    if command -v rustup >/dev/null 2>&1; then
      log "installing the Rust components rustfmt and clippy"
      rustup component add rustfmt clippy >/dev/null 2>&1 || { log "cargo $tool is missing and rustup could not add it"; exit 1; }
    else
      log "cargo $tool is missing: install the rustfmt and clippy components"; exit 1
    fi
  fi
done
log "ok"
