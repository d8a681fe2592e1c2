//! # metaprim-tasks
//!
//! The paper's experiments as environments, one file or folder per task, each behind the one
//! [`Task`] contract (in the manner of gymnasium's `Env` and BOLeRo's `ContextualEnvironment`).
//! This crate depends on no learner, runner, link or command line: the study crate
//! (`metaprim-study`) drives a task and holds its evaluation protocol.
//!
//! A task carries the environment side only:
//! - the state distribution for learning ([`Task::draw_state`] over [`Task::state_bounds`]);
//! - the demonstrations or initial example ([`Task::demonstrations`]: Algorithm 1's preparation);
//! - the meta-parameter limits ([`Task::meta_limits`]), the robot's own where there is a robot:
//!   a board clamps every meta-parameter to them before anything runs it;
//! - one episode, `run(state, meta) -> Outcome`: the cost, whether the sample is accepted, and
//!   task-specific information ([`Task::Info`], e.g. the impact or the field hit);
//! - an optional per-state optimum ([`Task::optimum`]: the cannon's physical optimum);
//! - what changes over a run, for checkpoints ([`Task::save_state`], [`Task::restore_state`]).
//!
//! - [`cannon`]: the toy cannon of paper sec. 3.1 (Stokes-drag ballistic flight, closed form).
//! - [`darts`]: robot dart throwing of paper sec. 3.2 (rapier2d arm, release, flight, board).
//! - [`table_tennis`]: robot table tennis of paper sec. 3.3 (ball flight with bounce events, the
//!   7-DoF WAM with a paddle, three DMPs, 15 meta-parameters over a 6-D ball state).
//! - [`throw_game`]: the ball-throwing game of paper sec. 3.4 (ballistic point mass, three ground
//!   targets); its behaviour level is the [`Task`] [`throw_game::task::ThrowGameTask`].
//! - [`robot_urdf`]: a planar arm read from a URDF file (`--robot-urdf`).

#![deny(missing_docs)]

pub mod cannon;
pub mod darts;
pub mod table_tennis;
pub mod throw_game;

pub mod robot_urdf;

use metaprim_core::Rng;
pub use metaprim_episode::{Optimum, Outcome, Sample, TaskError};

/// An episodic task with a continuous state and continuous meta-parameters (paper sec. 2.2).
///
/// Implementations must be deterministic: the same construction (its seeds included) and the
/// same calls give the same outcomes, bit for bit. A task of a study run owns the generators of
/// its own noise (seeded when it is built), never the learner's.
pub trait Task: Send {
    /// Task-specific information of an episode.
    type Info: Clone + Send;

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
    /// Everything of the task that changes over a run (its noise generators, counters, the
    /// drift, a kept serve), between two learning episodes, for a study's checkpoint
    /// (a study's checkpoint); `Some(vec![])` for a task with no such state. `None`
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

/// `n` states drawn by `task` from a generator seeded with `seed`.
pub fn draw_states<T: Task + ?Sized>(task: &mut T, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let mut s = vec![0.0; task.state_dim()];
            task.draw_state(&mut rng, &mut s);
            s
        })
        .collect()
}
