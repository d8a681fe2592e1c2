//! Tasks: the paper's experiments as simulations, one file (or folder) per task, each behind the
//! one [`Task`] contract that the study runner ([`crate::study`]) drives.
//!
//! A task carries everything a study needs and nothing about learners:
//! - the state distribution for learning ([`Task::draw_state`] over [`Task::state_bounds`]);
//! - the demonstrations or initial example ([`Task::demonstrations`]: Algorithm 1's preparation);
//! - the meta-parameter limits ([`Task::meta_limits`]), the robot's own where there is a robot:
//!   a board clamps every meta-parameter to them before anything runs it;
//! - one episode, `run(state, meta) -> Outcome`: the cost, whether the sample is accepted, and
//!   task-specific information ([`Task::Info`], e.g. the impact or the field hit);
//! - an optional per-state optimum ([`Task::optimum`]: the cannon's physical optimum);
//! - an evaluator of the mean policy ([`Task::evaluate`] at [`Task::eval_points`]): the test-set
//!   mean cost for the cannon, a game of Around the Clock for darts; its records are the rows of
//!   `curve.csv` ([`Evaluation`]) and the task writes its own `summary.json` ([`Task::summary`]).
//!
//! Adding a task is one file (or folder) here implementing [`Task`], plus its line in the CLI's
//! command registry ([`crate::cli::Command`]).
//!
//! - [`cannon`]: the toy cannon of paper sec. 3.1 (Stokes-drag ballistic flight, closed form).
//! - [`darts`]: robot dart throwing of paper sec. 3.2 (rapier2d arm, release, flight, board;
//!   [`darts::study`]: its evaluation game, result files and tuned learner defaults).
//! - [`table_tennis`]: robot table tennis of paper sec. 3.3 (ball flight with bounce events, the
//!   7-DoF WAM with a paddle, three DMPs, 15 meta-parameters over a 6-D ball state;
//!   [`table_tennis::study`]: its [`Task`], evaluation, result files and learner defaults).
//! - [`throw_game`]: the ball-throwing game of paper sec. 3.4 (ballistic point mass, three ground
//!   targets, and the game driver over the core's strategy level); its behaviour level is the
//!   [`Task`] [`throw_game::task::ThrowGameTask`].

pub mod cannon;
pub mod darts;
pub mod table_tennis;
pub mod throw_game;

use crate::learn::{LearnError, Learner};
use crate::study::StudyRecord;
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

/// One evaluation of the mean policy: its rows in `curve.csv`.
pub trait Evaluation: Clone + Send + Sync {
    /// The header line of `curve.csv` (without the newline).
    const CURVE_HEADER: &'static str;
    /// Appends this evaluation's rows (each ending in a newline) for learner `algo`, run `run`.
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String);
}

/// An episodic task with a continuous state and continuous meta-parameters (paper sec. 2.2),
/// and the evaluation protocol of its study.
///
/// Implementations must be deterministic: the same construction (its seeds included) and the
/// same calls give the same outcomes, bit for bit. A task of a study run owns the generators of
/// its own noise (seeded when it is built), never the learner's.
pub trait Task: Send {
    /// Task-specific information of an episode.
    type Info: Clone + Send;
    /// One evaluation's record.
    type Eval: Evaluation;

    /// Short name used in files (`"cannon"`, `"darts"`).
    fn name(&self) -> &'static str;
    /// Dimension of the state s.
    fn state_dim(&self) -> usize;
    /// Dimension of the meta-parameters γ.
    fn meta_dim(&self) -> usize;
    /// Per state dimension, the `(low, high)` range of the learning states.
    fn state_bounds(&self) -> &[(f64, f64)];
    /// Draws a learning state into `out` (length `state_dim`); default: uniform on
    /// [`Task::state_bounds`]. A task may keep what it drew: table tennis keeps the true serve
    /// behind the noisy state it observes, and the next [`Task::run`] at that state plays it.
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        for (o, &(lo, hi)) in out.iter_mut().zip(self.state_bounds()) {
            *o = rng.uniform(lo, hi);
        }
    }
    /// The demonstrations; the first is the initial example (s⁰, γ⁰, C⁰) a learner starts from.
    fn demonstrations(&self) -> &[Sample];
    /// Per meta-parameter, the `(low, high)` limits (the robot's, where there is one). A board
    /// clamps to them; they must be wide enough that a learner's samples rarely reach them.
    fn meta_limits(&self) -> &[(f64, f64)];
    /// Runs one episode in `state` with meta-parameters `meta`.
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<Self::Info>, TaskError>;
    /// The optimum for `state`, if the task knows it.
    fn optimum(&self, _state: &[f64]) -> Option<Optimum> {
        None
    }
    /// Called before learning episode `episode` of `episodes` (and before the evaluation at
    /// `episode`), for tasks whose conditions change over a run (the Kuka's drift).
    fn begin_episode(&mut self, _episode: u64, _episodes: u64) {}
    /// Simulation steps taken so far (learning and evaluation), for the speed report; 0 when a
    /// task has no steps (a closed form).
    fn steps(&self) -> u64 {
        0
    }
    /// The learning episodes after which the mean policy is evaluated, for a run of `episodes`:
    /// sorted, without duplicates, starting at 0 and ending at `episodes`.
    fn eval_points(&self, episodes: u64) -> Vec<u64>;
    /// Evaluates the learner's mean policy ([`Learner::predict`]) after `episode` learning
    /// episodes.
    fn evaluate(
        &mut self,
        policy: &mut dyn Learner,
        episode: u64,
    ) -> Result<Self::Eval, LearnError>;
    /// The task's `summary.json` of a finished study (the fields its module documents).
    fn summary(&self, study: &StudyRecord<Self::Eval>) -> serde_json::Value;
    /// Everything of the task that changes over a run (its noise generators, counters, the
    /// drift, a kept serve), between two learning episodes, for a study's checkpoint
    /// ([`crate::study::checkpoint`]); `Some(vec![])` for a task with no such state. `None`
    /// (the default) means the task cannot be checkpointed mid-run: a study then checkpoints
    /// its run only when the run is done, and a resumed study restarts an unfinished run.
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Puts a [`Task::save_state`] back into a task built as the saved one was (the same
    /// factory call); only called with bytes the same task type saved. Default: refuses.
    fn restore_state(&mut self, _state: &[u8]) -> Result<(), TaskError> {
        Err(TaskError::Setup)
    }
}
