//! # metaprim-host
//!
//! The `metaprim` binary's own room: the command line (`cli`) and the figures (`report`). The
//! rest of the host is in crates of its own, each a room whose manifest says what it may use
//! (see ARCHITECTURE.md): `metaprim-tasks` (the environments), `metaprim-learners` (the
//! learners), `metaprim-study` (the runner, protocols, checkpoints, result files),
//! `metaprim-link` (the board link) and `metaprim-episode` (the vocabulary below them). They are
//! re-exported here under their old names (`sim`, `learn`, `study`, `link`) for the binary and
//! the Python package.
#![deny(missing_docs)]

pub mod cli;
pub mod report;

pub use metaprim_learners as learn;
pub use metaprim_link as link;
pub use metaprim_study as study;
pub use metaprim_tasks as sim;
