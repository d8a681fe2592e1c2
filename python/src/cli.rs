//! `metaprim._native.cli(args)`: the `metaprim` command line run in process, without the GIL
//! (what `metaprim.study` calls). The same code as the binary, so the same seed writes the same
//! files.
//!
//! Ctrl-C: the command runs on a helper thread while the calling thread polls for signals
//! ([`crate::locked::interruptible`]). A `KeyboardInterrupt` stores SIGINT in the host's study
//! stop flag (`checkpoint::embedded_signal_flag`; the package installs no signal handler of
//! its own, Python's stays in charge), so a resumable study (`cannon`, `darts`,
//! `table-tennis`, `throw-game`) writes its checkpoint and stops within an episode, as the
//! binary does on SIGINT; the `KeyboardInterrupt` then says where the checkpoint is. A command
//! that does not checkpoint (`plot`, ...) runs to its end before the `KeyboardInterrupt`.

use metaprim_host::cli::{self, Cli};
use metaprim_study::checkpoint;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use std::sync::atomic::Ordering;

use crate::errors;
use crate::locked;

/// SIGINT's number, what the binary's handler stores in the stop flag.
const SIGINT: usize = 2;

/// Runs `metaprim ARGS...` in this process (the GIL released while it runs). A bad option
/// raises ConfigError with clap's message; a failing command raises MetaprimError with the
/// message the binary prints before exiting with code 2; Ctrl-C raises KeyboardInterrupt
/// after a resumable study wrote its checkpoint. `--help` prints the help.
#[pyfunction]
#[pyo3(name = "cli")]
pub fn py_cli(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    let argv = std::iter::once("metaprim".to_string())
        .chain(args)
        .map(std::ffi::OsString::from)
        .collect();
    // The binary's parse: a study's `--resume DIR` alone takes the command recorded there.
    let parsed: Cli = match cli::parse(argv) {
        Ok(Ok(c)) => c,
        Ok(Err(e)) if !e.use_stderr() => {
            print!("{e}");
            return Ok(());
        }
        Ok(Err(e)) => return Err(errors::config(e.to_string())),
        Err(e) => return Err(errors::config(e)),
    };
    let flag = checkpoint::embedded_signal_flag();
    flag.store(0, Ordering::SeqCst);
    let (r, raised) = locked::interruptible(
        py,
        || cli::run(parsed),
        || flag.store(SIGINT, Ordering::SeqCst),
    )?;
    flag.store(0, Ordering::SeqCst);
    match (r, raised) {
        (Ok(()), None) => Ok(()),
        (Err(e), None) => Err(errors::other(e)),
        // The study's own message says where its checkpoint is and how to resume.
        (Err(e), Some(k)) if k.is_instance_of::<PyKeyboardInterrupt>(py) => {
            Err(PyKeyboardInterrupt::new_err(e))
        }
        (_, Some(k)) => Err(k),
    }
}
