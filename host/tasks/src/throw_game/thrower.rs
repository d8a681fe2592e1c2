//! The behaviour level's robot as a game driver (the study crate's) sees it: [`Thrower`].

use super::{ThrowError, ThrowGameSim, ThrowOutcome};

/// The behaviour level's robot as the game's driver sees it: a state per target, limits, a
/// throw, and what a throw would have cost had it been aimed at another target. The point-mass
/// simulation ([`ThrowGameSim`]) and the BioRob arm ([`super::biorob::BiorobSim`]) implement it.
pub trait Thrower {
    /// The behaviour level's state of aiming at `target` (0..3).
    fn state(&self, target: usize) -> Result<f64, ThrowError>;
    /// The initial meta-parameters γ⁰ and their cost aimed at target 0 (the demonstration CrKR
    /// starts from; noise-free, so it does not depend on a seed).
    fn demonstration(&self) -> Result<([f64; 2], f64), ThrowError>;
    /// The limits (low, high) of the meta-parameters as the learner hands them out (in the
    /// learner's units): the learner, in process or on a board, clamps every sample and mean to
    /// them.
    fn learner_limits(&self) -> [(f64, f64); 2];
    /// `meta` clamped into the robot's limits.
    fn clamp_meta(&self, meta: [f64; 2]) -> [f64; 2];
    /// One throw aimed at `target` with (clamped) meta-parameters `meta`.
    fn throw(&mut self, target: usize, meta: [f64; 2]) -> Result<ThrowOutcome, ThrowError>;
    /// The cost `outcome` (of a throw with `meta`) would have had aimed at `target`: the same
    /// effort and landing, the distance term against `target`'s state.
    fn cost_for(
        &self,
        target: usize,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<f64, ThrowError>;
}

impl Thrower for ThrowGameSim {
    fn state(&self, target: usize) -> Result<f64, ThrowError> {
        ThrowGameSim::state(self, target)
    }
    fn demonstration(&self) -> Result<([f64; 2], f64), ThrowError> {
        let g0 = self.initial_meta();
        Ok((g0, self.run(0, &g0)?.cost))
    }
    fn learner_limits(&self) -> [(f64, f64); 2] {
        self.meta_limits()
    }
    fn clamp_meta(&self, meta: [f64; 2]) -> [f64; 2] {
        ThrowGameSim::clamp_meta(self, meta)
    }
    fn throw(&mut self, target: usize, meta: [f64; 2]) -> Result<ThrowOutcome, ThrowError> {
        self.run(target, &meta)
    }
    fn cost_for(
        &self,
        target: usize,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<f64, ThrowError> {
        Ok(self.cost(&meta, outcome.landing_x, ThrowGameSim::state(self, target)?))
    }
}
