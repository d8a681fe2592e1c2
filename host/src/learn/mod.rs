//! Learners and the experiment runner.
//!
//! A learner is a type implementing [`Learner`]: the *policy side* of Algorithm 1 (paper sec.
//! 2.3). It samples meta-parameters for a state, observes the outcome of the episode, and predicts
//! its mean policy for evaluation. The runner ([`runner`]) implements Algorithm 1's loop and the
//! evaluation protocol of paper sec. 3.1; it knows neither the task's nor the learner's insides.
//!
//! Each learner owns its own random generator (seeded when it is built), exactly as a board that
//! holds the policy would: this is the seam for a *remote* learner that forwards `sample`,
//! `observe` and `predict` over a link to a controller board (the protocol issue adds it as one
//! more file here implementing [`Learner`]; see [`Learner`]'s docs for what it must preserve).
//!
//! - [`crkr`]: Cost-regularized Kernel Regression, the core's `Crkr` at f64 or f32.
//! - [`remote`]: the same CrKR living on a board behind a link (loopback, serial, TCP, QEMU).
//! - [`rwr`]: reward-weighted regression on a 5x5 RBF policy (Peters and Schaal 2008a).
//! - [`fd`]: finite-difference policy gradient on the same RBF policy (Peters and Schaal 2008b).
//! - [`gpr`]: supervised Gaussian process regression on demonstrations (paper Fig. 5).
//! - [`darts`]: the dart study of paper sec. 3.2 (CrKR or RWR, games of Around the Clock).
//! - [`rbf`]: the shared parametric RBF policy; [`gp`]: dense kernel regression (nalgebra).

pub mod crkr;
pub mod darts;
pub mod experiment;
pub mod fd;
pub mod gp;
pub mod gpr;
pub mod rbf;
pub mod remote;
pub mod runner;
pub mod rwr;

use crate::sim::{Outcome, TaskError};
use core::fmt;
use metaprim_core::crkr::CrkrError;

/// Why a learner or a run failed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum LearnError {
    /// The CrKR learner refused an operation.
    Crkr(CrkrError),
    /// The task refused to run an episode.
    Task(TaskError),
    /// A linear solve failed (matrix not positive definite) or produced non-finite numbers.
    Numeric(&'static str),
    /// A learner was configured with bad options (the message says which).
    BadConfig(String),
    /// The link to the board holding the policy failed (the message says how).
    Link(String),
}

impl fmt::Display for LearnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Crkr(e) => write!(f, "CrKR: {e}"),
            Self::Task(e) => write!(f, "task: {e}"),
            Self::Numeric(m) => write!(f, "numerical failure: {m}"),
            Self::BadConfig(m) => write!(f, "bad learner configuration: {m}"),
            Self::Link(m) => write!(f, "board link: {m}"),
        }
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
///   episode's outcome (whether or not the learner uses it: every shot counts).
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
}

/// Derives an independent 64-bit seed from a user seed, a stream tag and an index (SplitMix64
/// finaliser over the combination), so each run and each purpose (states, learner, test set,
/// cross-validation) gets its own stream and parallelism cannot change which numbers a run sees.
pub fn derive_seed(seed: u64, tag: u64, index: u64) -> u64 {
    let mut z =
        seed ^ tag.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ index.wrapping_mul(0xd1b5_4a32_d192_ed03);
    for _ in 0..2 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
    }
    z
}

/// Stream tags for [`derive_seed`].
pub mod stream {
    /// States drawn during learning, per run.
    pub const STATES: u64 = 1;
    /// The learner's own generator, per run.
    pub const LEARNER: u64 = 2;
    /// The fixed test set (never used for learning).
    pub const TEST: u64 = 3;
    /// States for cross-validating kernel bandwidths before the runs.
    pub const CV: u64 = 4;
    /// The teacher run of `gpr-final`, per run.
    pub const TEACHER: u64 = 5;
    /// The fault injector of a board link (`--link-faults`), per run.
    pub const LINK: u64 = 6;
}
