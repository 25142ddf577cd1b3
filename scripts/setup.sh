#!/usr/bin/env bash
# Installs what downpour needs on a Debian machine: the Vulkan loader, Mesa's lavapipe, the
# Khronos validation layer, SPIR-V tools (spirv-val), glslangValidator (the benchmark's
# baseline) and mdBook. Idempotent: does nothing when everything is there.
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
# mdBook, to build the book in CI (its includes and pages must resolve): a pinned version, built
# once into cargo's bin folder.
MDBOOK_VERSION=0.5.4
if ! mdbook --version 2>/dev/null | grep -q "v$MDBOOK_VERSION"; then
  echo "setup: installing mdbook $MDBOOK_VERSION" >&2
  cargo install mdbook --locked --version "$MDBOOK_VERSION" --no-default-features --features search --quiet
fi
