//! Helpers shared by the CLI tests: run the `metaprim` binary, make a temporary directory that
//! outlives the test (for inspecting results after a failure), and check that bad input exits
//! with status 2 and a message.

// Each test crate uses its own subset.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// A one-run, 50-shot cannon study with fixed kernel widths (a second or so).
pub const QUICK: [&str; 7] = [
    "cannon",
    "--runs",
    "1",
    "--shots",
    "50",
    "--bandwidths",
    "0.5,1.2",
];

/// [`QUICK`] into `out`, with `extra` arguments.
pub fn cannon_to(out: &std::path::Path, extra: &[&str]) -> Output {
    let mut args: Vec<&str> = QUICK.to_vec();
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    metaprim(&args)
}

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
    assert_same_named_files(a, b, &["curve.csv", "summary.json"]);
}

/// The files named `files` of two result directories are byte-identical.
pub fn assert_same_named_files(a: &std::path::Path, b: &std::path::Path, files: &[&str]) {
    for f in files {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} of {} and {} differ",
            a.display(),
            b.display()
        );
    }
}

/// A simulated board on TCP (`metaprim link serve --listen 127.0.0.1:0`), killed on drop; its
/// stdout stays open so that the server never writes to a closed pipe.
pub struct Served {
    child: std::process::Child,
    /// The port it listens on.
    pub port: u16,
    _stdout: std::io::BufReader<std::process::ChildStdout>,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts a [`Served`] board and reads its port from the first line it prints.
pub fn serve() -> Served {
    use std::io::BufRead as _;
    let mut child = Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(["link", "serve", "--listen", "127.0.0.1:0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start link serve");
    let mut line = String::new();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    out.read_line(&mut line).unwrap();
    let port = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("127.0.0.1:"))
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"));
    Served {
        child,
        port,
        _stdout: out,
    }
}
