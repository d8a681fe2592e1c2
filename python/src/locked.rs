//! A learner, task or link behind a mutex, used without the GIL.
//!
//! Every call locks *after* releasing the GIL: a thread that waits for the lock while holding
//! the GIL would deadlock with the thread inside, which needs the GIL to return.

use pyo3::prelude::*;
use std::sync::Mutex;

use crate::errors;

/// A value used from Python threads one at a time, with the GIL released.
pub struct Locked<T>(Mutex<T>);

impl<T: Send> Locked<T> {
    /// Wraps `value`.
    pub fn new(value: T) -> Self {
        Self(Mutex::new(value))
    }

    /// Runs `f` on the value with the GIL released (other Python threads proceed meanwhile).
    pub fn long<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut T) -> R + Send) -> PyResult<R> {
        py.detach(|| match self.0.lock() {
            Ok(mut g) => Ok(f(&mut g)),
            Err(_) => Err(()),
        })
        .map_err(|()| poisoned())
    }

    /// The value.
    pub fn into_inner(self) -> PyResult<T> {
        self.0.into_inner().map_err(|_| poisoned())
    }
}

fn poisoned() -> PyErr {
    errors::other("an earlier call panicked inside this object; create a new one")
}
