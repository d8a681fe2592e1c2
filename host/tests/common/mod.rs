//! Helpers shared by the CLI tests: run the `metaprim` binary, make a temporary directory that
//! outlives the test (for inspecting results after a failure), and check that bad input exits
//! with status 2 and a message.

// Each test crate uses its own subset.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `metaprim` binary built for these tests with `args`.
pub fn metaprim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(args)
        .output()
        .expect("run metaprim")
}

/// A fresh temporary directory whose name starts with `name`, kept after the test.
pub fn tmp(name: &str) -> PathBuf {
    tempfile::Builder::new()
        .prefix(name)
        .tempdir()
        .expect("tempdir")
        .keep()
}

/// Every argument list in `cases` makes `metaprim` exit with status 2 and a message on stderr
/// that contains `message` (e.g. `"error"`; `""` for any message).
pub fn assert_bad_input(cases: &[Vec<&str>], message: &str) {
    for args in cases {
        let o = metaprim(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !err.is_empty() && err.contains(message),
            "{args:?}: no message: {err}"
        );
    }
}

/// `curve.csv` and `summary.json` of two result directories are byte-identical.
pub fn assert_same_files(a: &std::path::Path, b: &std::path::Path) {
    for f in ["curve.csv", "summary.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} of {} and {} differ",
            a.display(),
            b.display()
        );
    }
}
