//! # metaprim for Python
//!
//! The extension module `metaprim._native` behind the Python package `metaprim`: the core's CrKR
//! learner ([`crkr`]) and DMPs ([`dmp`]), the host's tasks ([`tasks`]), its command line and
//! studies ([`cli`]), its tuning ([`tune`]) and its board link ([`board`]), with numpy arrays in and out
//! ([`arrays`]) and a Python exception for every error ([`errors`]). Nothing is reimplemented:
//! every number comes from `metaprim-core` or `metaprim-host`. Calls that take time run without
//! the GIL ([`locked`]).

mod arrays;
mod board;
mod cli;
mod crkr;
mod dmp;
mod errors;
mod locked;
mod tasks;
mod tune;

use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<crkr::PyCrkr>()?;
    m.add_class::<dmp::PyDmp>()?;
    m.add_class::<tasks::PyTask>()?;
    m.add_class::<board::PyBoard>()?;
    m.add_class::<board::PyBoardServer>()?;
    m.add_class::<tune::PyTuner>()?;
    m.add_function(wrap_pyfunction!(tune::tune_study, m)?)?;
    m.add_function(wrap_pyfunction!(tasks::py_derive_seed, m)?)?;
    m.add_function(wrap_pyfunction!(cli::py_cli, m)?)?;
    let streams = PyDict::new(m.py());
    for (k, v) in tasks::stream_tags() {
        streams.set_item(k, v)?;
    }
    m.add("STREAMS", streams)?;
    m.add("MAX_CAPACITY", crkr::MAX_CAPACITY)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
