//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The repository root (integration tests run with it as the working directory too).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A folder under `tests/`.
pub fn corpus_dir(name: &str) -> PathBuf {
    repo().join("tests").join(name)
}

/// The `downpour` binary built for this test run.
pub fn bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_downpour"))
}

/// `DOWNPOUR_BLESS=1` accepts the current output as the new expectation.
pub fn blessing() -> bool {
    std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1")
}
