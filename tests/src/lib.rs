//! Cross-crate integration tests of metaprim live in `tests/tests/`; this library holds the
//! helpers they share.
#![deny(missing_docs)]

use std::path::PathBuf;

/// The `shared/` folder beside the repository (reference vectors, the paper).
pub fn shared_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared")
}
