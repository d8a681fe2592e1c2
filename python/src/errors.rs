//! Every error of the core, the host and the link as a Python exception of `metaprim.errors`
//! (defined in Python so that each can also derive from the built-in a user catches: a
//! `ShapeError` is a `ValueError`, a `LinkError` an `OSError`). Nothing here panics: a
//! conversion that cannot be made is a `MetaprimError` with the Rust message.

use metaprim_core::crkr::CrkrError;
use metaprim_core::dmp::{DmpError, FitError as CoreFitError};
use metaprim_learners::{LearnError, LinkError as HostLinkError};
use metaprim_link::ClientError;
use metaprim_tasks::TaskError;
use pyo3::PyErr;

pyo3::import_exception!(metaprim.errors, MetaprimError);
pyo3::import_exception!(metaprim.errors, ShapeError);
pyo3::import_exception!(metaprim.errors, NotFiniteError);
pyo3::import_exception!(metaprim.errors, NonPositiveCostError);
pyo3::import_exception!(metaprim.errors, BufferFullError);
pyo3::import_exception!(metaprim.errors, SampleIndexError);
pyo3::import_exception!(metaprim.errors, NumericalError);
pyo3::import_exception!(metaprim.errors, ConfigError);
pyo3::import_exception!(metaprim.errors, FitError);
pyo3::import_exception!(metaprim.errors, SnapshotError);
pyo3::import_exception!(metaprim.errors, LinkError);

/// A `ConfigError` naming what is wrong.
pub fn config(msg: impl Into<String>) -> PyErr {
    ConfigError::new_err(msg.into())
}

/// A `ShapeError` naming what is wrong.
pub fn shape(msg: impl Into<String>) -> PyErr {
    ShapeError::new_err(msg.into())
}

/// The exception of a CrKR error (`what` says which call, e.g. `"insert"`).
pub fn crkr(e: CrkrError, what: &str) -> PyErr {
    let m = format!("{what}: {e}");
    match e {
        CrkrError::NonPositiveCost => NonPositiveCostError::new_err(m),
        CrkrError::NotFinite => NotFiniteError::new_err(m),
        CrkrError::DimensionMismatch => ShapeError::new_err(m),
        CrkrError::Full => BufferFullError::new_err(m),
        CrkrError::IndexOutOfRange => SampleIndexError::new_err(m),
        CrkrError::NotPositiveDefinite => NumericalError::new_err(m),
        CrkrError::BadConfig | CrkrError::StorageTooSmall => ConfigError::new_err(m),
        _ => MetaprimError::new_err(m),
    }
}

/// The exception of a DMP error.
pub fn dmp(e: DmpError) -> PyErr {
    let m = e.to_string();
    match e {
        DmpError::NonFinite => NotFiniteError::new_err(m),
        DmpError::Diverged => NumericalError::new_err(m),
        _ => ConfigError::new_err(m),
    }
}

/// The exception of a DMP fitting error.
pub fn fit(e: CoreFitError) -> PyErr {
    let m = e.to_string();
    match e {
        CoreFitError::NonFinite => NotFiniteError::new_err(m),
        CoreFitError::InvalidConfig => ConfigError::new_err(m),
        _ => FitError::new_err(m),
    }
}

/// The exception of a task's refusal.
pub fn task(e: TaskError) -> PyErr {
    let m = format!("task: {e}");
    match e {
        TaskError::DimensionMismatch => ShapeError::new_err(m),
        TaskError::NotFinite => NotFiniteError::new_err(m),
        TaskError::NoOutcome => NumericalError::new_err(m),
        TaskError::Setup => ConfigError::new_err(m),
        _ => MetaprimError::new_err(m),
    }
}

/// The exception of a learner or link error (a board's refusals of bad input are already the
/// CrKR errors, see `metaprim_learners::remote::to_learn_error`).
pub fn learn(e: LearnError, what: &str) -> PyErr {
    match e {
        LearnError::Crkr(c) => crkr(c, what),
        LearnError::Task(t) => task(t),
        LearnError::Numeric(m) => NumericalError::new_err(format!("{what}: {m}")),
        LearnError::Config(c) => ConfigError::new_err(format!("{what}: {c}")),
        LearnError::Link(l) => link_error(&l, what),
        other => MetaprimError::new_err(format!("{what}: {other}")),
    }
}

fn link_error(e: &HostLinkError, what: &str) -> PyErr {
    LinkError::new_err(format!("{what}: board link: {e}"))
}

/// The exception of a failed request to a board.
pub fn client(e: ClientError, what: &str) -> PyErr {
    use metaprim_core::protocol::WireError;
    match e {
        ClientError::IncompatibleSnapshot { .. } => SnapshotError::new_err(format!("{what}: {e}")),
        ClientError::Board(WireError::NotConfigured) => ConfigError::new_err(format!(
            "{what}: the board is not configured: configure() its learner and load_limits() first (the board clamps every meta-parameter to the robot's limits and hands out none without them)"
        )),
        ClientError::Board(WireError::BadConfig) => {
            ConfigError::new_err(format!("{what}: the board refused the configuration"))
        }
        e => learn(metaprim_learners::remote::to_learn_error(e), what),
    }
}

/// A `LinkError` with a message.
pub fn link(msg: impl Into<String>) -> PyErr {
    LinkError::new_err(msg.into())
}

/// A `SnapshotError` with a message.
pub fn snapshot(msg: impl Into<String>) -> PyErr {
    SnapshotError::new_err(msg.into())
}

/// A `MetaprimError` with a message (a failed CLI command, say).
pub fn other(msg: impl Into<String>) -> PyErr {
    MetaprimError::new_err(msg.into())
}
