//! `metaprim.tune`'s native side (issue 27.7): the Rust tune owns the plan and the choice,
//! Python only maps the studies (in process, or as Ray tasks).
//!
//! - `Tuner(args)`: the plan of `metaprim tune ARGS...` (every option, the space and every
//!   trial's study checked) and its output directory, prepared and locked as the binary does
//!   (`metaprim_host::cli::tune::Tuner::open`); `.studies()` lists every (trial, tuning seed)
//!   study as `(trial, seed, task, argv)`; `.finish(objectives)` writes `trials.csv` and
//!   `tuned.json` from their objectives (in the order of `.studies()`) and returns
//!   `tuned.json`'s text, releasing the lock.
//! - `tune_study(task, argv)`: runs one study (a trial on one seed) in process without the GIL
//!   and returns its objective (`metaprim_host::cli::tune::run_study`): what a Ray worker calls;
//!   it needs nothing but its arguments.
//!
//! The binary's `metaprim tune` runs the same plan through the same functions, so the same
//! options give the same `tuned.json` with every backend.

use metaprim_host::cli::tune::{run_study, Plan, TuneError, Tuner};
use metaprim_host::cli::{Cli, Command};
use pyo3::prelude::*;

use crate::errors;

/// One study of a tune as `Tuner.studies()` lists it: `(trial, seed, task, argv)`.
type Study = (usize, u64, String, Vec<String>);

fn error(e: TuneError) -> PyErr {
    match e {
        TuneError::Option(_) | TuneError::Space { .. } | TuneError::Study { .. } => {
            errors::config(e.to_string())
        }
        e => errors::other(e.to_string()),
    }
}

/// A tune's plan and its locked output directory.
#[pyclass(name = "Tuner", module = "metaprim._native")]
pub struct PyTuner {
    inner: Option<Tuner>,
}

#[pymethods]
impl PyTuner {
    /// Plans `metaprim tune ARGS...` (`args` without the program name, from `"tune"` on) and
    /// prepares its `--out`; a bad option raises ConfigError, an unusable directory
    /// MetaprimError.
    #[new]
    fn new(py: Python<'_>, args: Vec<String>) -> PyResult<Self> {
        let argv = std::iter::once("metaprim".to_string()).chain(args);
        let cli = <Cli as clap::Parser>::try_parse_from(argv)
            .map_err(|e| errors::config(e.to_string()))?;
        let Command::Tune(a) = cli.command else {
            return Err(errors::config(
                "Tuner takes the arguments of `metaprim tune`",
            ));
        };
        let tuner = py.detach(|| {
            let plan = Plan::new(&a)?;
            Tuner::open(plan, a.force)
        });
        Ok(Self {
            inner: Some(tuner.map_err(error)?),
        })
    }

    /// Every study of the tune, trial-major: `(trial, seed, task, argv)`, `argv` the study's
    /// command line for `tune_study`.
    fn studies(&self) -> PyResult<Vec<Study>> {
        let t = self.tuner()?;
        let p = &t.plan;
        Ok(p.studies()
            .into_iter()
            .map(|(k, s)| (k, s, p.task.clone(), p.study_argv(k, s)))
            .collect())
    }

    /// Writes `trials.csv` and `tuned.json` from the studies' objectives (in the order of
    /// `studies()`), returns `tuned.json`'s text and releases the directory's lock.
    fn finish(&mut self, py: Python<'_>, objectives: Vec<f64>) -> PyResult<String> {
        let t = self.tuner()?;
        let v = py.detach(|| t.finish(&objectives)).map_err(error)?;
        self.inner = None;
        serde_json::to_string_pretty(&v).map_err(|e| errors::other(e.to_string()))
    }

    /// The output directory.
    #[getter]
    fn out(&self) -> PyResult<String> {
        Ok(self.tuner()?.plan.out.display().to_string())
    }
}

impl PyTuner {
    fn tuner(&self) -> PyResult<&Tuner> {
        self.inner
            .as_ref()
            .ok_or_else(|| errors::other("this Tuner is finished"))
    }
}

/// Runs one study of a tune (`argv` from `Tuner.studies()`) in process without the GIL and
/// returns its objective; a finished study already in its directory is read, not run again.
#[pyfunction]
pub fn tune_study(py: Python<'_>, task: String, argv: Vec<String>) -> PyResult<f64> {
    py.detach(|| run_study(&task, &argv)).map_err(error)
}
