//! The toy cannon's evaluation protocol (paper sec. 3.1, Fig. 4-6): the mean policy's mean
//! cost over the task's fixed test set at log-spaced shot counts, `impact.csv` (Fig. 4's
//! squared impact error) and the cannon's `summary.json`.

use crate::files::{median, median_shots};
use crate::{log_points, Evaluation, Protocol, StudyRecord};
use metaprim_learners::crkr::{CrkrOptions, DEFAULT_PILOT};
use metaprim_learners::{Algo, LearnError, Learner, LearnerSpec};
use metaprim_tasks::cannon::Cannon;
use metaprim_tasks::Task;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// One evaluation of the cannon's mean policy: a row `algo,run,shots,test_cost` of `curve.csv`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CannonEval {
    /// Shots taken so far.
    pub shots: u64,
    /// Mean test cost of the mean policy after that many shots.
    pub test_cost: f64,
    /// Mean squared impact error (b_x − s_x)² of the mean policy over the test set, m²: the
    /// position term of the cost alone, the quantity of the paper's "the squared error between
    /// the actual and desired impact is approximately 5 times higher for \[FD\]" (sec. 3.1).
    /// Written to `impact.csv`, not to `curve.csv` (whose columns are a contract).
    pub sq_impact_error: f64,
}

/// The `impact.csv` text of a cannon study: header `algo,run,shots,sq_impact_error`, one row
/// per evaluation of every run (the same points as `curve.csv`).
pub fn impact_csv(st: &StudyRecord<CannonEval>) -> String {
    let mut s = String::from(IMPACT_HEADER);
    s.push('\n');
    for (r, run) in st.runs.iter().enumerate() {
        for (_, e) in &run.evals {
            let _ = writeln!(s, "{},{r},{},{:e}", st.label, e.shots, e.sq_impact_error);
        }
    }
    s
}

/// The header of `impact.csv`.
pub const IMPACT_HEADER: &str = "algo,run,shots,sq_impact_error";

impl Evaluation for CannonEval {
    const CURVE_HEADER: &'static str = "algo,run,shots,test_cost";
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String) {
        let _ = writeln!(out, "{algo},{run},{},{:e}", self.shots, self.test_cost);
    }
}

/// The cannon's tuned learner defaults (the `metaprim cannon` command's docs and BENCHMARKS.md "Toy cannon"): CrKR with the core's
/// defaults and its widths from its own samples ([`DEFAULT_PILOT`] on).
pub fn learner_defaults() -> LearnerSpec {
    LearnerSpec {
        crkr: CrkrOptions {
            bandwidth_pilot: Some(DEFAULT_PILOT),
            ..CrkrOptions::default()
        },
        ..LearnerSpec::own_defaults(Algo::Crkr)
    }
}

impl Protocol for Cannon {
    type Eval = CannonEval;

    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        log_points(episodes)
    }
    fn evaluate(
        &mut self,
        policy: &mut dyn Learner,
        episode: u64,
    ) -> Result<CannonEval, LearnError> {
        // The mean cost sums exactly as `mean_policy_cost` does (same order, same division).
        let mut meta = [0.0; 2];
        let (mut cost, mut sq) = (0.0, 0.0);
        for i in 0..self.test_states().len() {
            let s = [self.test_states()[i][0], self.test_states()[i][1]];
            policy.predict(&s, &mut meta)?;
            let o = self.run(&s, &meta)?;
            cost += o.cost;
            sq += (o.info.bx_m - s[0]).powi(2);
        }
        let n = self.test_states().len().max(1) as f64;
        Ok(CannonEval {
            shots: episode,
            test_cost: cost / n,
            sq_impact_error: sq / n,
        })
    }
    fn summary(&self, st: &StudyRecord<CannonEval>) -> Value {
        summary_json(self, &self.test_optimum(), st)
    }
}

/// The first evaluated shot count from which the curve stays within `(1 + frac) · optimum`
/// (`None` if its last point is not within).
pub fn shots_to_within(curve: &[(u64, CannonEval)], optimum_mean: f64, frac: f64) -> Option<u64> {
    let lim = optimum_mean * (1.0 + frac);
    let mut first = None;
    for (_, p) in curve {
        if p.test_cost <= lim {
            first.get_or_insert(p.shots);
        } else {
            first = None;
        }
    }
    first
}

/// The cannon's `summary.json`:
/// `algo`, `task`, `seed`, `test_seed`, `parameters` (`runs`, `shots`, `test_states`, `learner`:
/// the chosen learner's options as [`LearnerSpec::to_json`] writes them, and
/// `cross_validated`: the bandwidths chosen and their LOO error, or null), `test_states`
/// ([[distance, wind], ...]), `optimum_per_state`, `optimum_meta_per_state`, `optimum_mean`,
/// `runs` (per run `run`, `initial_test_cost`, `final_test_cost`, `final_excess_over_optimum`,
/// `shots_to_5pct`, `shots_to_1pct`, the last two null if never reached) and `median` (of
/// `final_test_cost`, `final_excess_over_optimum`, `shots_to_5pct`, `shots_to_1pct` over runs;
/// a shot count is null when the median run never reached it).
///
/// [`LearnerSpec::to_json`]: metaprim_learners::LearnerSpec::to_json
pub fn summary_json(
    task: &Cannon,
    optimum: &[([f64; 2], f64)],
    st: &StudyRecord<CannonEval>,
) -> Value {
    let opt = optimum.iter().map(|o| o.1).sum::<f64>() / optimum.len().max(1) as f64;
    let curves: Vec<&[(u64, CannonEval)]> = st.runs.iter().map(|r| r.evals.as_slice()).collect();
    let runs: Vec<Value> = curves
        .iter()
        .enumerate()
        .map(|(r, c)| {
            json!({
                "run": r,
                "initial_test_cost": c.first().map(|p| p.1.test_cost),
                "final_test_cost": c.last().map(|p| p.1.test_cost),
                "final_excess_over_optimum": c.last().map(|p| p.1.test_cost / opt - 1.0),
                "shots_to_5pct": shots_to_within(c, opt, 0.05),
                "shots_to_1pct": shots_to_within(c, opt, 0.01),
            })
        })
        .collect();
    let finals: Vec<f64> = curves
        .iter()
        .filter_map(|c| c.last().map(|p| p.1.test_cost))
        .collect();
    let s5: Vec<Option<u64>> = curves
        .iter()
        .map(|c| shots_to_within(c, opt, 0.05))
        .collect();
    let s1: Vec<Option<u64>> = curves
        .iter()
        .map(|c| shots_to_within(c, opt, 0.01))
        .collect();
    let sp = &st.spec;
    json!({
        "algo": st.label,
        "task": "cannon",
        "seed": sp.seed,
        "test_seed": task.test_seed(),
        "parameters": {
            "runs": sp.runs,
            "shots": sp.episodes,
            "test_states": task.test_states().len(),
            "learner": sp.learner.to_json(),
            "cross_validated": st.cv.as_ref().map(|(h, e)| json!({"bandwidths": h, "loo_error": e})),
        },
        "test_states": task.test_states(),
        "optimum_per_state": optimum.iter().map(|o| o.1).collect::<Vec<_>>(),
        "optimum_meta_per_state": optimum.iter().map(|o| o.0).collect::<Vec<_>>(),
        "optimum_mean": opt,
        "runs": runs,
        "median": {
            "final_test_cost": median(&finals),
            "final_excess_over_optimum": median(&finals).map(|m| m / opt - 1.0),
            "shots_to_5pct": median_shots(&s5),
            "shots_to_1pct": median_shots(&s1),
        },
    })
}

/// The cannon's tuning objective ([`crate::objective`]): the area under the curve of the test
/// cost over the optimum, `test_cost / optimum_mean` (`summary.json`), against shots, divided
/// by the shots: the trapezoidal mean of the ratio over the run (1: at the optimum throughout),
/// averaged over the runs of `curve.csv`. Not the plain mean over the evaluation points: those
/// are log-spaced ([`log_points`], 20 per decade), and their mean would weigh the first 100
/// shots of a 3 000-shot run as much as the other 2 900 (a tune on it chose an exploration
/// that learns fastest early and ends worse). On the evenly spaced points of the other tasks
/// the two are the same.
pub fn objective(
    curve_csv: &str,
    summary: &Value,
) -> Result<f64, crate::objective::ObjectiveError> {
    use crate::objective::{csv_column, mean, summary_number};
    let opt = summary_number(summary, "optimum_mean")?;
    let runs = csv_column(curve_csv, "curve.csv", "run")?;
    let shots = csv_column(curve_csv, "curve.csv", "shots")?;
    let costs = csv_column(curve_csv, "curve.csv", "test_cost")?;
    let mut per_run = Vec::new();
    let mut i = 0;
    while i < runs.len() {
        let j = (i..runs.len())
            .find(|&j| runs[j] != runs[i])
            .unwrap_or(runs.len());
        let (x, y) = (&shots[i..j], &costs[i..j]);
        let span = x[x.len() - 1] - x[0];
        per_run.push(if span > 0.0 {
            (1..x.len())
                .map(|k| 0.5 * (y[k] + y[k - 1]) * (x[k] - x[k - 1]))
                .sum::<f64>()
                / span
                / opt
        } else {
            y[0] / opt
        });
        i = j;
    }
    mean(&per_run)
}
