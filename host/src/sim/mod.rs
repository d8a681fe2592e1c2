//! Tasks: the paper's experiments as simulations, one file per task.
//!
//! A task is a type implementing [`Task`]: it draws a *state* (the situation, paper sec. 2.2) from
//! a seeded [`Rng`], is reset to a state, and runs one episode with given *meta-parameters*,
//! returning the episode's cost and whether the outcome fell in the task's accepted range. The
//! experiment runner ([`crate::learn::runner`]) knows nothing else about a task.
//!
//! - [`cannon`]: the toy cannon of paper sec. 3.1 (Stokes-drag ballistic flight, closed form).
//! - [`darts`]: robot dart throwing of paper sec. 3.2 (rapier2d arm, release, flight, board).

pub mod cannon;
pub mod darts;
pub mod throw_game;

use core::fmt;
use metaprim_core::Rng;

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
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::DimensionMismatch => "state or meta-parameters have the wrong dimension",
            Self::NotFinite => "state or meta-parameters are not finite",
            Self::NoOutcome => "the simulation produced no finite outcome",
        })
    }
}

impl core::error::Error for TaskError {}

/// The result of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The episode's cost (strictly positive and finite for the cannon), paper sec. 3.1.
    pub cost: f64,
    /// Whether the outcome landed in the task's accepted range (for the cannon: the impact lies in
    /// the range of desired distances, [1, 3] m). Learners may use it as the paper's acceptance
    /// rule ("each trial is added as a new training point if it landed in the desired range").
    pub in_range: bool,
}

/// An episodic task with a continuous state and continuous meta-parameters (paper sec. 2.2).
///
/// Implementations must be deterministic: the same state and meta-parameters give the same
/// outcome, bit for bit.
pub trait Task: Send {
    /// Short name used in files (`"cannon"`).
    fn name(&self) -> &'static str;
    /// Dimension of the state s.
    fn state_dim(&self) -> usize;
    /// Dimension of the meta-parameters γ.
    fn meta_dim(&self) -> usize;
    /// Per state dimension, the `(low, high)` range the states are drawn from uniformly.
    fn state_bounds(&self) -> &[(f64, f64)];
    /// Draws a state uniformly from [`Task::state_bounds`] into `out` (length `state_dim`).
    fn draw_state(&self, rng: &mut Rng, out: &mut [f64]) {
        for (o, &(lo, hi)) in out.iter_mut().zip(self.state_bounds()) {
            *o = rng.uniform(lo, hi);
        }
    }
    /// Sets the situation of the next episodes.
    fn reset(&mut self, state: &[f64]) -> Result<(), TaskError>;
    /// Runs one episode in the current situation with meta-parameters `meta`.
    fn run(&mut self, meta: &[f64]) -> Result<Outcome, TaskError>;
}
