//! A learner, task or link behind a mutex, used without the GIL; and the polling that lets a
//! long call without the GIL be stopped by Ctrl-C.
//!
//! Every call locks *after* releasing the GIL: a thread that waits for the lock while holding
//! the GIL would deadlock with the thread inside, which needs the GIL to return (or to poll
//! for signals). Since no thread ever waits for one of these locks with the GIL held, a thread
//! holding a lock may take the GIL back for a moment to poll ([`Interrupt::poll`]).
//!
//! Signals: CPython runs its SIGINT handler (which raises `KeyboardInterrupt`) only on the main
//! thread, between bytecodes, so Rust code must call `PyErr_CheckSignals` itself
//! (`Python::check_signals`). [`Interrupt`] does so at most every [`POLL`], from inside the
//! call; [`interruptible`] does it beside a call that cannot poll (a study, a server).

use pyo3::prelude::*;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::errors;

/// How often a long call looks for a pending signal (Ctrl-C): well within the 100 ms a user
/// notices.
pub const POLL: Duration = Duration::from_millis(50);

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

/// Polls for signals from inside a call running without the GIL: [`Interrupt::poll`] is cheap
/// (a clock read) except every [`POLL`], when it takes the GIL and runs the pending signal
/// handlers; a `KeyboardInterrupt` they raise is returned, and the call should stop and
/// return it. Off the main thread the poll finds nothing (CPython runs handlers there only).
pub struct Interrupt {
    last: Instant,
}

impl Interrupt {
    /// Starts the clock.
    pub fn new() -> Self {
        Self {
            last: Instant::now(),
        }
    }

    /// `Err(KeyboardInterrupt)` (or what another signal handler raised) if a signal came.
    pub fn poll(&mut self) -> PyResult<()> {
        if self.last.elapsed() < POLL {
            return Ok(());
        }
        self.last = Instant::now();
        Python::attach(|py| py.check_signals())
    }
}

/// Runs `work` on a helper thread without the GIL while this thread polls for signals every
/// [`POLL`]. When a signal handler raises (Ctrl-C: `KeyboardInterrupt`), `stop` is called once
/// (it must make `work` return soon: a study writes its checkpoint and stops), `work` is
/// waited for, and its result is returned with the exception.
pub fn interruptible<R: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> R + Send,
    stop: impl Fn() + Send + Sync,
) -> PyResult<(R, Option<PyErr>)> {
    py.detach(|| interruptible_detached(work, stop))
}

/// [`interruptible`] called without the GIL (inside [`Locked::long`], say).
pub fn interruptible_detached<R: Send>(
    work: impl FnOnce() -> R + Send,
    stop: impl Fn() + Send + Sync,
) -> PyResult<(R, Option<PyErr>)> {
    std::thread::scope(|scope| {
        let worker = scope.spawn(work);
        let mut raised = None;
        let mut signals = Interrupt::new();
        while !worker.is_finished() {
            std::thread::sleep(Duration::from_millis(5));
            if raised.is_none() {
                if let Err(e) = signals.poll() {
                    stop();
                    raised = Some(e);
                }
            }
        }
        let r = worker
            .join()
            .map_err(|_| errors::other("the call panicked"))?;
        Ok((r, raised))
    })
}

impl Default for Interrupt {
    fn default() -> Self {
        Self::new()
    }
}
