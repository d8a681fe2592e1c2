//! The behaviour level of the throwing game as a [`Task`] of the common contract, so any learner
//! of the registry can learn to hit the three targets and a study runner can drive it.
//!
//! - **State**: the chosen target, as its centre s_x in m (1-D, the same state
//!   the study crate's game, `ThrowGame`, gives its learner). [`Task::draw_state`] picks one of the
//!   three centres uniformly (the strategy level is what chooses targets in the game; here every
//!   target is practised equally); [`Task::state_bounds`] is the span [2, 4] m of the centres.
//!   [`Task::run`] accepts any finite s_x: the cost is the paper's c = Σ ḃ_i² + (b_x − s_x)²
//!   against that s_x, so a state between targets is a valid (if unscored) aim.
//! - **Meta-parameters**: the initial velocities (ḃ_x, ḃ_z) in m/s, limits [`META_LIMITS`]
//!   (a meta-parameter outside them is clamped before the throw, as a board would).
//! - **Accepted**: the ball landed on the target whose segment contains s_x (the intended
//!   target). A learner that stores only accepted samples would never start (γ⁰ hits nothing), so
//!   the CrKR learners here use `--accept all`; `accepted` is reported, not required.
//! - **Demonstrations**: the one initial example (s_x of target 1, γ⁰, c(γ⁰)) of sec. 3.4.3,
//!   which lands in front of target 1.
//!
//! [`ThrowGameSim`] itself stays a `Copy` `const` value; this wrapper owns the demonstration
//! (a [`Sample`] holds vectors, which a `const` cannot).

use super::{ThrowGameSim, ThrowOutcome, META_LIMITS, TARGETS};
use crate::{Outcome, Sample, Task, TaskError};

const BOUNDS: [(f64, f64); 1] = [(TARGETS[0].centre_x_m, TARGETS[2].centre_x_m)];

/// The behaviour level of sec. 3.4.3 as a [`Task`] (module docs).
#[derive(Clone, Debug)]
pub struct ThrowGameTask {
    sim: ThrowGameSim,
    demos: [Sample; 1],
}

impl ThrowGameTask {
    /// The task over `sim`, with its initial example.
    pub fn new(sim: ThrowGameSim) -> Result<Self, TaskError> {
        let g0 = sim.initial_meta();
        let s0 = sim.state(0).map_err(|_| TaskError::Setup)?;
        let c0 = sim.run(0, &g0).map_err(|_| TaskError::Setup)?.cost;
        Ok(Self {
            sim,
            demos: [Sample {
                state: vec![s0],
                meta: g0.to_vec(),
                cost: c0,
            }],
        })
    }

    /// The simulation.
    pub fn sim(&self) -> &ThrowGameSim {
        &self.sim
    }

    /// The target whose segment contains `s_x`, if any.
    pub fn target_at(&self, s_x: f64) -> Option<usize> {
        self.sim.targets().iter().position(|t| t.contains(s_x))
    }
}

impl Task for ThrowGameTask {
    type Info = ThrowOutcome;

    fn name(&self) -> &'static str {
        "throw-game"
    }
    fn state_dim(&self) -> usize {
        1
    }
    fn meta_dim(&self) -> usize {
        2
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &BOUNDS
    }
    fn draw_state(&mut self, rng: &mut metaprim_core::Rng, out: &mut [f64]) {
        let k = ((rng.uniform(0.0, 3.0)) as usize).min(2);
        if let Some(o) = out.first_mut() {
            *o = self.sim.targets()[k].centre_x_m;
        }
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &META_LIMITS
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<ThrowOutcome>, TaskError> {
        let &[s_x] = state else {
            return Err(TaskError::DimensionMismatch);
        };
        let &[vx, vz] = meta else {
            return Err(TaskError::DimensionMismatch);
        };
        if !(s_x.is_finite() && vx.is_finite() && vz.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        let m = self.sim.clamp_meta([vx, vz]);
        // Target index only selects s_x in `sim.run`; recompute the cost against the given s_x.
        let o = self.sim.run(0, &m).map_err(|_| TaskError::NoOutcome)?;
        let cost = self.sim.cost(&m, o.landing_x, s_x);
        if !(cost.is_finite() && cost > 0.0) {
            return Err(TaskError::NoOutcome);
        }
        let intended = self.target_at(s_x);
        Ok(Outcome {
            cost,
            accepted: intended.is_some() && o.hit == intended,
            info: ThrowOutcome { cost, ..o },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use metaprim_core::Rng;

    #[test]
    fn run_matches_the_simulation_and_checks_input() {
        let mut t = ThrowGameTask::new(ThrowGameSim::new()).unwrap();
        let sim = *t.sim();
        for k in 0..3 {
            let s = sim.state(k).unwrap();
            let m = [4.4294 + 2.2147 * k as f64, 0.0];
            let o = t.run(&[s], &m).unwrap();
            let want = sim.run(k, &m).unwrap();
            assert_eq!(o.info, want);
            assert_eq!(o.cost, want.cost);
            assert!(o.accepted);
            // Aimed at the next target, the same throw is not accepted.
            let other = t.run(&[sim.state((k + 1) % 3).unwrap()], &m).unwrap();
            assert!(!other.accepted);
        }
        let d = t.demonstrations()[0].clone();
        assert_eq!(d.meta, sim.initial_meta().to_vec());
        assert!(!t.run(&d.state, &d.meta).unwrap().accepted);
        assert_eq!(t.run(&[2.0], &[1.0]), Err(TaskError::DimensionMismatch));
        assert_eq!(t.run(&[], &[1.0, 1.0]), Err(TaskError::DimensionMismatch));
        assert_eq!(t.run(&[f64::NAN], &[1.0, 1.0]), Err(TaskError::NotFinite));
        assert_eq!(
            t.run(&[2.0], &[1.0, f64::INFINITY]),
            Err(TaskError::NotFinite)
        );
        // Out of the limits: clamped, as a board would.
        let c = t.run(&[2.0], &[-3.0, 1.0]).unwrap();
        assert_eq!(c.info.landing_x, 0.0);
        let mut rng = Rng::new(3);
        let mut seen = [0usize; 3];
        for _ in 0..300 {
            let mut s = [0.0];
            t.draw_state(&mut rng, &mut s);
            seen[t.target_at(s[0]).unwrap()] += 1;
        }
        assert!(seen.iter().all(|&n| n > 70), "{seen:?}");
    }
}
