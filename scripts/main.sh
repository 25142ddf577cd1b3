#!/usr/bin/env bash
# The main job: build the material library into a shader pack and describe it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo build --release --locked
./target/release/downpour build --out target/downpour/library.pack
./target/release/downpour inspect target/downpour/library.pack
