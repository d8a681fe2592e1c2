//! # metaprim-learners
//!
//! The learners, each one file behind the one [`Learner`] trait, and their registry. This crate
//! depends on no task or runner crate: what a learner knows of its task comes as plain data
//! ([`TaskInfo`]), and the runner (`metaprim-study`) drives it.
//!
//! A learner is a type implementing [`Learner`]: the *policy side* of Algorithm 1 (paper sec.
//! 2.3). It samples meta-parameters for a state, observes the outcome of the episode, and predicts
//! its mean policy for evaluation. The study runner (`metaprim-study`) implements Algorithm 1's
//! loop; it knows neither the task's nor the learner's insides. The registry is [`Algo`] (the
//! `--algo` choices), [`LearnerSpec`] (a learner and its options, as `summary.json` records
//! them) and [`make_learner`]; adding a learner is one file here plus its [`Algo`] variant, its
//! arm in [`make_learner`] and its flag group's lines in [`LearnerArgs`] (README lists every
//! place). Each learner's file owns its flags (a `clap::Args` group of `Option`s and their
//! checks); [`LearnerArgs::resolve`] is the one route a setting takes, and [`options`] says
//! where each came from (`summary.json`'s `"settings"`) and reads a settings file.
//!
//! Each learner owns its own random generator (seeded when it is built), exactly as a board that
//! holds the policy would: this is the seam for a *remote* learner that forwards `sample`,
//! `observe` and `predict` over a link to a controller board (the protocol issue adds it as one
//! more file here implementing [`Learner`]; see [`Learner`]'s docs for what it must preserve).
//!
//! - [`crkr`]: Cost-regularized Kernel Regression, the core's `Crkr` at f64 or f32.
//! - [`remote`]: the same CrKR living on a board behind a link (loopback, serial, TCP, QEMU).
//! - [`rwr`]: reward-weighted regression on a 5x5 RBF policy (Peters and Schaal 2008a).
//! - [`ccmaes`]: contextual CMA-ES on the same kind of policy (Abdolmaleki et al. 2017), the
//!   second modern baseline.
//! - [`creps`]: contextual relative entropy policy search on a Gaussian policy linear in state
//!   features (Deisenroth, Neumann and Peters 2013), the modern baseline.
//! - [`fd`]: finite-difference policy gradient on the same RBF policy (Peters and Schaal 2008b).
//! - [`gpr`]: supervised Gaussian process regression on demonstrations (paper Fig. 5).
//! - [`space`]: what of each learner may be tuned (`metaprim tune`'s search spaces).
//! - [`rbf`]: the shared parametric RBF policy; [`gp`]: dense kernel regression (nalgebra).

#![deny(missing_docs)]

pub mod ccmaes;
pub mod creps;
pub mod crkr;
pub mod fd;
pub mod gp;
pub mod gpr;
pub mod options;
pub mod rbf;
pub mod remote;
pub mod rwr;
mod settings;

pub use settings::{LearnerArgs, Resolved, SharedArgs};

pub mod space;

use core::fmt;
use metaprim_core::crkr::CrkrError;
pub use metaprim_episode::{derive_seed, stream};
use metaprim_episode::{Outcome, Sample, TaskError};
use serde::{Deserialize, Serialize};

/// The learners a study can run (`--algo`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Algo {
    /// Cost-regularized Kernel Regression (paper sec. 2.3).
    Crkr,
    /// Reward-weighted regression on an RBF policy (Peters and Schaal 2008a).
    Rwr,
    /// Finite-difference policy gradient on the same RBF policy (Peters and Schaal 2008b).
    Fd,
    /// GP regression on demonstrations of the CrKR prior (paper Fig. 5).
    GprPrior,
    /// GP regression on demonstrations of a final CrKR policy (paper Fig. 5).
    GprFinal,
    /// Contextual REPS on a Gaussian policy linear in state features (Deisenroth et al. 2013).
    Creps,
    /// Contextual CMA-ES on the same kind of policy (Abdolmaleki et al. 2017).
    Ccmaes,
}

impl Algo {
    /// The name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Crkr => "crkr",
            Self::Rwr => "rwr",
            Self::Fd => "fd",
            Self::GprPrior => "gpr-prior",
            Self::GprFinal => "gpr-final",
            Self::Creps => "creps",
            Self::Ccmaes => "ccmaes",
        }
    }

    /// Whether the learner is, or is taught by, CrKR (so CrKR's options apply to it).
    pub fn uses_crkr(self) -> bool {
        matches!(self, Self::Crkr | Self::GprPrior | Self::GprFinal)
    }
}

/// The scalar type the CrKR learner computes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Scalar {
    /// f64 (host default).
    #[default]
    F64,
    /// f32 (the board's scalar).
    F32,
}

pub use gpr::GprOptions;

/// A learner and all its options: what [`make_learner`] builds and `summary.json` records.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LearnerSpec {
    /// The learner.
    pub algo: Algo,
    /// CrKR's scalar.
    pub scalar: Scalar,
    /// Choose CrKR's bandwidths by cross-validation before the runs (against the task's optimum;
    /// see the study crate's `cross_validate`), instead of `crkr.bandwidths` as given.
    pub cv: bool,
    /// CrKR options (also the teacher of the GPR learners).
    pub crkr: crkr::CrkrOptions,
    /// RWR options.
    pub rwr: rwr::RwrConfig,
    /// FD options.
    pub fd: fd::FdConfig,
    /// GPR options.
    pub gpr: GprOptions,
    /// C-REPS options.
    pub creps: creps::CrepsConfig,
    /// C-CMA-ES options.
    pub ccmaes: ccmaes::CcmaesConfig,
}

impl LearnerSpec {
    /// `algo` with every learner's own defaults (its options structs' `Default`), before any
    /// task's tuning: what a setting's source `default` means ([`options::Source`]).
    pub fn own_defaults(algo: Algo) -> Self {
        Self {
            algo,
            scalar: Scalar::F64,
            cv: false,
            crkr: crkr::CrkrOptions::default(),
            rwr: rwr::RwrConfig::default(),
            fd: fd::FdConfig::default(),
            gpr: GprOptions::default(),
            creps: creps::CrepsConfig::default(),
            ccmaes: ccmaes::CcmaesConfig::default(),
        }
    }

    /// The default `algo` column of a study: the learner's name (`crkr`, `crkr-f32`, `rwr`,
    /// `rwr-buffer`, `fd`, `gpr-prior`, `gpr-final`).
    pub fn label(&self) -> String {
        match (self.algo, self.scalar, &self.rwr.shots) {
            (Algo::Crkr, Scalar::F32, _) => "crkr-f32".into(),
            (Algo::Rwr, _, rwr::ShotSet::Buffer { .. }) => "rwr-buffer".into(),
            (a, _, _) => a.as_str().into(),
        }
    }

    /// The options of the chosen learner only, for `summary.json`.
    pub fn to_json(&self) -> serde_json::Value {
        fn j<T: Serialize>(x: &T) -> serde_json::Value {
            // The option structs hold numbers, strings and enums only: this cannot fail.
            serde_json::to_value(x).unwrap_or_default()
        }
        let mut v = serde_json::json!({ "algo": self.algo, "scalar": self.scalar });
        match self.algo {
            Algo::Rwr => v["rwr"] = j(&self.rwr),
            Algo::Fd => v["fd"] = j(&self.fd),
            Algo::Creps => v["creps"] = j(&self.creps),
            Algo::Ccmaes => v["ccmaes"] = j(&self.ccmaes),
            a => {
                v["bandwidths_cross_validated"] = self.cv.into();
                if self.cv {
                    v["bandwidths_from"] = "optimum".into();
                } else if self.crkr.bandwidth_pilot.is_some() {
                    v["bandwidths_from"] = "samples".into();
                }
                v["crkr"] = j(&self.crkr);
                if a != Algo::Crkr {
                    v["gpr"] = j(&self.gpr);
                }
            }
        }
        v
    }
}

/// What a learner may know of its task (the study crate's `task_info` builds it from a task).
#[derive(Clone, Debug, PartialEq)]
pub struct TaskInfo {
    /// The task's name.
    pub name: &'static str,
    /// The state range, one `(low, high)` per state dimension.
    pub state_bounds: Vec<(f64, f64)>,
    /// The meta-parameter dimension.
    pub meta_dim: usize,
    /// The demonstrations; the first is the initial example.
    pub demonstrations: Vec<Sample>,
    /// The meta-parameter limits (the robot's).
    pub meta_limits: Vec<(f64, f64)>,
}

impl TaskInfo {
    /// The initial example (s⁰, γ⁰, C⁰): the first demonstration.
    pub fn initial(&self) -> Result<&Sample, LearnError> {
        self.demonstrations
            .first()
            .ok_or(LearnError::Config(ConfigError::NoDemonstration {
                task: self.name,
            }))
    }
}

/// Runs a teacher learner for a number of episodes on the study's task (for `gpr-final`).
pub type Teach<'a> = dyn FnMut(&mut dyn Learner, u64) -> Result<(), LearnError> + 'a;

/// The in-process CrKR learner, clamping what it hands out to the task's limits as a board does
/// ([`crkr::CrkrLearner::with_limits`]).
fn make_crkr(
    opts: &crkr::CrkrOptions,
    scalar: Scalar,
    task: &TaskInfo,
    seed: u64,
) -> Result<Box<dyn Learner>, LearnError> {
    fn build<T: metaprim_core::Real + Send + 'static>(
        opts: &crkr::CrkrOptions,
        task: &TaskInfo,
        seed: u64,
    ) -> Result<Box<dyn Learner>, LearnError> {
        let l = crkr::CrkrLearner::<T>::new(opts, &task.demonstrations, seed)?
            .with_limits(&task.meta_limits)?;
        Ok(Box::new(match opts.bandwidth_pilot {
            Some(n) => l.with_pilot(n, &task.state_bounds)?,
            None => l,
        }))
    }
    match scalar {
        Scalar::F64 => build::<f64>(opts, task, seed),
        Scalar::F32 => build::<f32>(opts, task, seed),
    }
}

/// Builds the learner `spec` for `task`, with its generator seeded by `seed`. CrKR (and the GPR
/// learners' CrKR teacher) starts from all the task's demonstrations; RWR, FD and C-REPS start
/// from the first one's meta-parameters. The GPR learners'
/// CrKR teacher is seeded by `teacher_seed`; `gpr-final`'s teacher first learns through `teach`.
pub fn make_learner(
    spec: &LearnerSpec,
    task: &TaskInfo,
    seed: u64,
    teacher_seed: u64,
    teach: &mut Teach<'_>,
) -> Result<Box<dyn Learner>, LearnError> {
    let init = task.initial()?;
    Ok(match spec.algo {
        Algo::Crkr => make_crkr(&spec.crkr, spec.scalar, task, seed)?,
        Algo::Rwr => Box::new(rwr::Rwr::new(
            spec.rwr.clone(),
            &task.state_bounds,
            &init.meta,
            seed,
        )?),
        Algo::Fd => Box::new(fd::Fd::new(
            spec.fd.clone(),
            &task.state_bounds,
            &init.meta,
            seed,
        )?),
        Algo::Ccmaes => Box::new(ccmaes::Ccmaes::new(
            spec.ccmaes.clone(),
            &task.state_bounds,
            &init.meta,
            seed,
        )?),
        Algo::Creps => Box::new(creps::Creps::new(
            spec.creps.clone(),
            &task.state_bounds,
            &init.meta,
            seed,
        )?),
        Algo::GprPrior | Algo::GprFinal => {
            let mut teacher = make_crkr(&spec.crkr, spec.scalar, task, teacher_seed)?;
            if spec.algo == Algo::GprFinal {
                teach(teacher.as_mut(), spec.gpr.teacher_shots)?;
            }
            Box::new(gpr::Gpr::new(
                spec.algo.as_str(),
                teacher,
                spec.crkr.bandwidths.clone(),
                spec.gpr.noise,
                init.meta.clone(),
            )?)
        }
    })
}

/// Why a learner or a run failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum LearnError {
    /// The CrKR learner refused an operation.
    Crkr(CrkrError),
    /// The task refused to run an episode.
    Task(TaskError),
    /// A linear solve failed (matrix not positive definite) or produced non-finite numbers.
    Numeric(&'static str),
    /// A learner or a study was configured with options it cannot use.
    Config(ConfigError),
    /// The link to the board holding the policy failed.
    Link(LinkError),
    /// A study's checkpoint could not be written or read back (the message says which file and
    /// why).
    Checkpoint(String),
    /// The study was stopped by a signal (SIGINT or SIGTERM, the number) after its checkpoint
    /// was brought up to date.
    Interrupted(i32),
}

/// Why a learner's or a study's configuration is unusable.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// An option of `learner` is outside its range (`option` names it and the range).
    OutOfRange {
        /// The learner (`"crkr"`, `"rwr"`, ...).
        learner: &'static str,
        /// The option and its allowed range, as the docs spell it.
        option: &'static str,
    },
    /// A per-dimension option does not match the task's dimension.
    WrongLength {
        /// The option.
        option: &'static str,
        /// The task's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The task has no demonstration to start from.
    NoDemonstration {
        /// The task.
        task: &'static str,
    },
    /// Cross-validating bandwidths needs the task's per-state optimum, which it does not know.
    NoOptimum {
        /// The task.
        task: &'static str,
    },
    /// The demonstrations do not all have the same state and meta-parameter dimensions.
    InconsistentDemonstrations,
    /// A study needs at least one run and one episode.
    EmptyStudy,
    /// Only CrKR runs on a board.
    NotOnBoard {
        /// The learner asked for.
        algo: &'static str,
    },
    /// The board is smaller than the study needs.
    BoardTooSmall {
        /// What does not fit (`"capacity"`, `"state dimension"`, ...).
        what: &'static str,
        /// What the study asks for.
        asked: usize,
        /// What the board has.
        board: usize,
    },
    /// Active learning ranks states by a predictive variance, which this learner does not give.
    NoVariance,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::OutOfRange { learner, option } => {
                write!(f, "{learner}: {option}")
            }
            Self::WrongLength {
                option,
                expected,
                got,
            } => write!(f, "{option} has {got} values, the task needs {expected}"),
            Self::NoDemonstration { task } => write!(f, "{task} has no demonstration"),
            Self::NoOptimum { task } => write!(
                f,
                "{task} has no per-state optimum to cross-validate bandwidths against: give --bandwidths"
            ),
            Self::InconsistentDemonstrations => {
                f.write_str("the demonstrations have different dimensions")
            }
            Self::EmptyStudy => f.write_str("runs and episodes must be at least 1"),
            Self::NotOnBoard { algo } => write!(f, "only CrKR runs on a board, not {algo}"),
            Self::BoardTooSmall { what, asked, board } => {
                write!(f, "the study's {what} {asked} exceeds the board's {board}")
            }
            Self::NoVariance => f.write_str(
                "active learning (--active) needs a learner with a predictive variance (crkr)",
            ),
        }
    }
}

/// Why the link to a board failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum LinkError {
    /// The link could not be opened (the transport's message: a path, an address, QEMU).
    Open(String),
    /// A request failed: the board refused it, or the link lost it past its retries.
    Client(metaprim_link::ClientError),
    /// The handshake failed.
    Handshake(metaprim_link::ClientError),
    /// The one shared board is in use by another run.
    Busy,
    /// The board answered a sample without the host's random source.
    NoRng,
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open(m) => f.write_str(m),
            Self::Client(e) => write!(f, "{e}"),
            Self::Handshake(e) => write!(f, "handshake: {e}"),
            Self::Busy => f.write_str("the board is busy with another run"),
            Self::NoRng => f.write_str("the board's sample reply lacks the random source"),
        }
    }
}

impl fmt::Display for LearnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Crkr(e) => write!(f, "CrKR: {e}"),
            Self::Task(e) => write!(f, "task: {e}"),
            Self::Numeric(m) => write!(f, "numerical failure: {m}"),
            Self::Config(e) => write!(f, "bad configuration: {e}"),
            Self::Link(e) => write!(f, "board link: {e}"),
            Self::Checkpoint(m) => write!(f, "checkpoint: {m}"),
            Self::Interrupted(sig) => write!(f, "interrupted by signal {sig}"),
        }
    }
}

impl From<ConfigError> for LearnError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl core::error::Error for LearnError {}

impl From<CrkrError> for LearnError {
    fn from(e: CrkrError) -> Self {
        Self::Crkr(e)
    }
}

impl From<TaskError> for LearnError {
    fn from(e: TaskError) -> Self {
        Self::Task(e)
    }
}

/// The policy side of Algorithm 1: a stochastic policy π(γ|s) that improves from outcomes.
///
/// Contract (what the runner, and a remote implementation, rely on):
/// - Deterministic: the same construction (including its seed) and the same call sequence give
///   the same numbers. All randomness comes from a generator the learner owns.
/// - `sample` is called exactly once per episode, followed by exactly one `observe` of that
///   episode's outcome (whether or not the learner uses it: every shot counts). A sample seen
///   again in hindsight at another state comes through `observe_hindsight`, never `observe`.
/// - `predict` is the deterministic mean policy γ̄(s) used for evaluation; it must not change
///   the learner's state or consume randomness.
pub trait Learner: Send {
    /// Name used in files (`algo` column), e.g. `"crkr"`.
    fn name(&self) -> String;
    /// Lets a learner choose the next episode's state (finite differences re-use one batch of
    /// states for all perturbations). Returns `false` (the default) to let the runner draw it.
    fn propose_state(&mut self, _out: &mut [f64]) -> bool {
        false
    }
    /// Draws meta-parameters γ ~ π(·|s) for `state` into `meta_out` (Algorithm 1, "calculate
    /// the meta-parameters").
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError>;
    /// Reports the outcome of running `meta` in `state` (Algorithm 1, "update S, Γ, C").
    fn observe(&mut self, state: &[f64], meta: &[f64], outcome: &Outcome)
        -> Result<(), LearnError>;
    /// The mean policy γ̄(s) into `meta_out`.
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError>;
    /// Learns from meta-parameters `meta` that already ran, seen in hindsight as a sample at
    /// another `state` (the throwing game's relabelled throw: aimed at one target, it hit
    /// another, so it is also a sample of reaching that one), after the episode's `observe`.
    /// Returns whether the learner took it ([`Learner::takes_hindsight`]; then it is stored as
    /// [`Learner::observe`] stores a sample, and the learner's episode clock counts it too).
    fn observe_hindsight(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<bool, LearnError> {
        if !self.takes_hindsight() {
            return Ok(false);
        }
        self.observe(state, meta, outcome).map(|()| true)
    }
    /// Whether [`Learner::observe_hindsight`] takes a sample: `false` (the default) for a
    /// learner that learns only from its own draws (RWR, FD and C-REPS weigh a sample by the
    /// exploration that drew it); CrKR's cost-weighted regression has no notion of who drew a
    /// sample.
    fn takes_hindsight(&self) -> bool {
        false
    }
    /// Active learning: the number of candidate states per episode from which the runner takes
    /// the one of largest [`Learner::predict_with_variance`] variance (`--active M`), or `None`
    /// (the default): the runner draws the state.
    fn active_candidates(&self) -> Option<u32> {
        None
    }
    /// The mean policy γ̄(s) into `meta_out` and, for a learner that has one, its predictive
    /// variance σ²(s) (CrKR's, paper eq. 5 and its text, on the board a Predict request): what
    /// active learning (`--active`) ranks candidate states by and the throwing game's strategy
    /// weighs. The default is [`Learner::predict`] and `None` (no variance).
    fn predict_with_variance(
        &mut self,
        state: &[f64],
        meta_out: &mut [f64],
    ) -> Result<Option<f64>, LearnError> {
        self.predict(state, meta_out)?;
        Ok(None)
    }
    /// The learner's whole state (what it holds and its generator's position) for a study's
    /// checkpoint, or `None` (the default) when the learner
    /// cannot be snapshotted: a study then checkpoints its run only when the run is done, and a
    /// resumed study restarts an unfinished run from its first episode (same numbers, more
    /// time). Must not change the learner or consume randomness.
    fn snapshot(&self) -> Option<Vec<u8>> {
        None
    }
    /// Puts a [`Learner::snapshot`] back into a learner built as the snapshotted one was (same
    /// spec, task and seed); afterwards it gives the numbers the snapshotted learner would have
    /// given. The default refuses ([`LearnError::Checkpoint`]); it is only called with bytes
    /// the same learner type's `snapshot` produced.
    fn restore(&mut self, _snapshot: &[u8]) -> Result<(), LearnError> {
        Err(LearnError::Checkpoint(format!(
            "{} cannot restore a snapshot",
            self.name()
        )))
    }
}
