//! The throwing game's protocol (paper sec. 3.4): the behaviour level as a study
//! ([`ThrowGameTask`] under [`Protocol`]: the mean policy thrown once at each target, every
//! [`EVAL_EVERY`] throws: its landing, cost and whether it hit the intended target), and the
//! game driver over the core's strategy level ([`game`]).

pub mod game;

use crate::{every_points, Evaluation, Protocol, StudyRecord};
use metaprim_learners::crkr::{Acceptance, CrkrOptions};
use metaprim_learners::{Algo, GprOptions, LearnError, Learner, LearnerSpec, Scalar};
use metaprim_tasks::throw_game::task::ThrowGameTask;
use metaprim_tasks::Task;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Learning throws between two evaluations of the mean policy.
pub const EVAL_EVERY: u64 = 5;

/// The registry learner matching the game's behaviour level ([`CrkrBehaviourOptions`]'s
/// defaults): CrKR at f64, bandwidth 0.5 m, λ 0.5, capacity 24 with local eviction, the box
/// variance, exploration scale 2 on both velocities, every throw offered (module docs).
///
/// [`CrkrBehaviourOptions`]: game::CrkrBehaviourOptions
pub fn learner_defaults() -> LearnerSpec {
    let d = game::CrkrBehaviourOptions::default();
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

impl Protocol for ThrowGameTask {
    type Eval = ThrowEval;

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
            let s = [self.sim().targets()[k].centre_x_m];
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
    use crate::{run_one, task_info};
    use metaprim_core::Rng;
    use metaprim_learners::make_learner;
    use metaprim_tasks::throw_game::ThrowGameSim;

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
