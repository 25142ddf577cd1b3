#!/usr/bin/env bash
# The main job: build the material library into a shader pack, describe it, and render the
# ToyShop street corner with it on the default Vulkan device (lavapipe when there is no GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo build --release --locked
./target/release/downpour build --out target/downpour/library.pack
./target/release/downpour inspect target/downpour/library.pack
out=target/downpour/toyshop
./target/release/downpour render scenes/toyshop/scene.toml --pack target/downpour/library.pack \
    --frames 3 --size 320x180 --out "$out"
echo "ToyShop frames: $out/frame_0000.png to $out/frame_0002.png"
echo "render report:  $out/report.md (and $out/report.json)"
# The book's gallery: one frame of each of the corner's shots, named after the chapter's figures.
./target/release/downpour render scenes/toyshop/scene.toml --pack target/downpour/library.pack \
    --shot all --size 640x360 --out book/src/gallery
echo "gallery:        book/src/gallery/shots.md"
