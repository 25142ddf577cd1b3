#!/usr/bin/env bash
# Installs what downpour needs on a Debian machine: the Vulkan loader, Mesa's lavapipe, the
# Khronos validation layer, SPIR-V tools (spirv-val) and glslangValidator (the benchmark's
# baseline). Idempotent: does nothing when everything is there.
set -euo pipefail
packages=(libvulkan1 mesa-vulkan-drivers vulkan-validationlayers spirv-tools glslang-tools cmake g++ python3)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
command -v cargo >/dev/null || { echo "setup: cargo is missing; install Rust with rustup" >&2; exit 1; }
