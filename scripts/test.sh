#!/usr/bin/env bash
# The test suite, as CI runs it: formatting, lints, every test, then the book.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo fmt --all --check
cargo clippy --locked --workspace --all-targets -- -D warnings
cargo test --locked --workspace --all-targets
# The book builds, and mdBook reports nothing: a missing include file is only an error line.
log=$(mdbook build book -d target/book 2>&1)
if echo "$log" | grep -E '^ *(ERROR|WARN)' >&2; then
  echo "the book does not build cleanly" >&2
  exit 1
fi
