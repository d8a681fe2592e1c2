//! `metaprim._native.cli(args)`: the `metaprim` command line run in process, without the GIL
//! (what `metaprim.study` calls). The same code as the binary, so the same seed writes the same
//! files.

use clap::Parser;
use metaprim_host::cli::{self, Cli};
use pyo3::prelude::*;

use crate::errors;

/// Runs `metaprim ARGS...` in this process (the GIL released while it runs). A bad option
/// raises ConfigError with clap's message; a failing command raises MetaprimError with the
/// message the binary prints before exiting with code 2. `--help` prints the help.
#[pyfunction]
#[pyo3(name = "cli")]
pub fn py_cli(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    let argv = std::iter::once("metaprim".to_string()).chain(args);
    let parsed = match Cli::try_parse_from(argv) {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            print!("{e}");
            return Ok(());
        }
        Err(e) => return Err(errors::config(e.to_string())),
    };
    py.detach(|| cli::run(parsed)).map_err(errors::other)
}
