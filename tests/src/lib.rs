//! Cross-crate integration tests of metaprim live in `tests/tests/`; this library holds the
//! helpers they share.
#![deny(missing_docs)]

use std::path::PathBuf;

/// The repository's reference data (`tests/data/`: CrKR and cannon vectors; its README says
/// where they came from). Nothing in the workspace reads a path outside the repository.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}
