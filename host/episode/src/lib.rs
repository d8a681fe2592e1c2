//! # metaprim-episode
//!
//! The shared vocabulary below both tasks (`metaprim-tasks`) and learners
//! (`metaprim-learners`): one episode's sample (s, γ, c) and outcome, a task's per-state
//! optimum, why a task refused an episode, and the seed streams that keep runs independent.
//! It depends on nothing of metaprim's host, so neither side has to import the other.
#![deny(missing_docs)]

use core::fmt;

/// Why a task refused to run an episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TaskError {
    /// A state or meta-parameter slice had the wrong length.
    DimensionMismatch,
    /// A state or meta-parameter was NaN or infinite.
    NotFinite,
    /// The simulation could not produce a finite outcome (e.g. overflow for absurd inputs).
    NoOutcome,
    /// The task could not be set up (its robot model, demonstration or primitive failed).
    Setup,
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::DimensionMismatch => "state or meta-parameters have the wrong dimension",
            Self::NotFinite => "state or meta-parameters are not finite",
            Self::NoOutcome => "the simulation produced no finite outcome",
            Self::Setup => "the task could not be set up",
        })
    }
}

impl core::error::Error for TaskError {}

/// One sample (s, γ, c): a demonstration, or the initial example of Algorithm 1's preparation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sample {
    /// The state s.
    pub state: Vec<f64>,
    /// The meta-parameters γ.
    pub meta: Vec<f64>,
    /// The cost c (> 0).
    pub cost: f64,
}

/// The result of one episode: what a learner observes (`cost`, `accepted`) and what the task
/// reports beside it (`info`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome<I = ()> {
    /// The episode's cost (strictly positive and finite).
    pub cost: f64,
    /// Whether the outcome landed in the task's accepted range (for the cannon: the impact lies in
    /// the range of desired distances, [1, 3] m; paper sec. 3.1: "each trial is added as a new
    /// training point if it landed in the desired range"). Learners may use it as that rule.
    pub accepted: bool,
    /// Task-specific information (the impact point, the field hit, ...).
    pub info: I,
}

impl<I> Outcome<I> {
    /// The learner's view of the outcome: cost and acceptance, without the task's information.
    pub fn feedback(&self) -> Outcome {
        Outcome {
            cost: self.cost,
            accepted: self.accepted,
            info: (),
        }
    }
}

/// The per-state optimum over γ of a task (where one is known).
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    /// The best meta-parameters.
    pub meta: Vec<f64>,
    /// Their cost: no learner can beat it.
    pub cost: f64,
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
