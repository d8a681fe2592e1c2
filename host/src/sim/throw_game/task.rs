//! The behaviour level of the throwing game as a [`Task`] of the common contract, so any learner
//! of the registry can learn to hit the three targets and a study runner can drive it.
//!
//! - **State**: the chosen target, as its centre s_x in m (1-D, the same state
//!   [`LearnerBehaviour::crkr`](super::game::LearnerBehaviour::crkr) uses). [`Task::draw_state`] picks one of the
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
//! - **Evaluation** ([`ThrowEval`]): the mean policy thrown once at each target, every
//!   [`EVAL_EVERY`] throws: its landing, cost and whether it hit the intended target.
//!
//! [`ThrowGameSim`] itself stays a `Copy` `const` value; this wrapper owns the demonstration
//! (a [`Sample`] holds vectors, which a `const` cannot).

use super::{ThrowGameSim, ThrowOutcome, META_LIMITS, TARGETS};
use crate::learn::crkr::{Acceptance, CrkrOptions};
use crate::learn::{Algo, GprOptions, LearnError, Learner, LearnerSpec, Scalar};
use crate::sim::{Evaluation, Outcome, Sample, Task, TaskError};
use crate::study::{every_points, StudyRecord};
use core::fmt::Write as _;
use serde_json::{json, Value};

/// Learning throws between two evaluations of the mean policy.
pub const EVAL_EVERY: u64 = 5;

/// The registry learner matching the game's behaviour level ([`CrkrBehaviourOptions`]'s
/// defaults): CrKR at f64, bandwidth 0.5 m, λ 0.5, capacity 24 with local eviction, the box
/// variance, exploration scale 2 on both velocities, every throw offered (module docs).
///
/// [`CrkrBehaviourOptions`]: super::game::CrkrBehaviourOptions
pub fn learner_defaults() -> LearnerSpec {
    let d = super::game::CrkrBehaviourOptions::default();
    LearnerSpec {
        algo: Algo::Crkr,
        scalar: Scalar::F64,
        cv: false,
        crkr: CrkrOptions {
            bandwidths: vec![d.bandwidth_m],
            lambda: d.lambda,
            capacity: d.capacity,
            eviction: d.eviction,
            variance: d.variance,
            acceptance: Acceptance::All,
            exploration_scale: vec![d.exploration_scale; 2],
            ..CrkrOptions::default()
        },
        rwr: Default::default(),
        fd: Default::default(),
        gpr: GprOptions::default(),
        creps: Default::default(),
    }
}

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

/// One evaluation: the mean policy thrown once at each target; rows
/// `algo,run,throws,target,landing_x,cost,hit` of `curve.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrowEval {
    /// Learning throws so far.
    pub throws: u64,
    /// Per target: (landing b_x in m, cost, intended target hit).
    pub per_target: [(f64, f64, bool); 3],
}

impl Evaluation for ThrowEval {
    const CURVE_HEADER: &'static str = "algo,run,throws,target,landing_x,cost,hit";
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String) {
        for (k, (x, c, h)) in self.per_target.iter().enumerate() {
            let _ = writeln!(
                out,
                "{algo},{run},{},{},{x:.6},{c:e},{}",
                self.throws,
                k + 1,
                u8::from(*h)
            );
        }
    }
}

impl Task for ThrowGameTask {
    type Info = ThrowOutcome;
    type Eval = ThrowEval;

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
    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        every_points(episodes, EVAL_EVERY)
    }
    fn evaluate(
        &mut self,
        policy: &mut dyn Learner,
        episode: u64,
    ) -> Result<ThrowEval, LearnError> {
        let mut per_target = [(0.0, 0.0, false); 3];
        let mut meta = [0.0; 2];
        for (k, slot) in per_target.iter_mut().enumerate() {
            let s = [self.sim.targets()[k].centre_x_m];
            policy.predict(&s, &mut meta)?;
            let o = self.run(&s, &meta)?;
            *slot = (o.info.landing_x, o.cost, o.accepted);
        }
        Ok(ThrowEval {
            throws: episode,
            per_target,
        })
    }
    /// `task`, `algo`, `seed`, `parameters` (`runs`, `throws`, `learner`), `runs` (per run: the
    /// final evaluation's costs and hits per target, and the first evaluated throw count from
    /// which every target stays hit, or null) and `mean` (final cost per target, fraction of
    /// runs whose final mean policy hits every target).
    fn summary(&self, st: &StudyRecord<ThrowEval>) -> Value {
        let mut runs = Vec::new();
        let mut cost_sum = [0.0; 3];
        let mut all_hit = 0usize;
        for (r, run) in st.runs.iter().enumerate() {
            let last = run.evals.last().map(|(_, e)| *e);
            let mut since = None;
            for (j, e) in &run.evals {
                if e.per_target.iter().all(|t| t.2) {
                    since.get_or_insert(*j);
                } else {
                    since = None;
                }
            }
            if let Some(e) = last {
                for k in 0..3 {
                    cost_sum[k] += e.per_target[k].1;
                }
                if e.per_target.iter().all(|t| t.2) {
                    all_hit += 1;
                }
            }
            runs.push(json!({
                "run": r,
                "final_cost_per_target": last.map(|e| e.per_target.map(|t| t.1).to_vec()),
                "final_hit_per_target": last.map(|e| e.per_target.map(|t| t.2).to_vec()),
                "throws_until_all_targets_hit": since,
            }));
        }
        let n = st.runs.len().max(1) as f64;
        json!({
            "task": self.name(),
            "algo": st.label,
            "seed": st.spec.seed,
            "parameters": {
                "runs": st.spec.runs,
                "throws": st.spec.episodes,
                "eval_every": EVAL_EVERY,
                "learner": st.spec.learner.to_json(),
            },
            "runs": runs,
            "mean": {
                "final_cost_per_target": cost_sum.map(|c| c / n).to_vec(),
                "fraction_of_runs_hitting_all_targets": all_hit as f64 / n,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::make_learner;
    use crate::study::{run_one, task_info};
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

    /// CrKR of the registry (accepting every throw) learns to hit the targets on the task.
    #[test]
    fn registry_crkr_learns_the_behaviour_level() {
        let mut task = ThrowGameTask::new(ThrowGameSim::new()).unwrap();
        let info = task_info(&task);
        let spec = learner_defaults();
        let mut learner = make_learner(&spec, &info, 7, 8, &mut |_, _| Ok(())).unwrap();
        let mut rng = Rng::new(9);
        let rec = run_one(&mut task, learner.as_mut(), &mut rng, 300, &|_| {}).unwrap();
        let cost = |e: &ThrowEval| e.per_target.iter().map(|t| t.1).sum::<f64>();
        let first = cost(&rec.evals[0].1);
        let last = cost(&rec.evals.last().unwrap().1);
        println!("mean-policy cost over the targets: {first:.3} -> {last:.3}");
        assert!(last < 0.2 * first, "{first} -> {last}");
    }
}
