//! The table-tennis protocol (paper sec. 3.3, Fig. 15): the evaluation of the mean policy on
//! the test serves of [`TtTask`] (`metaprim-tasks`), result files and the learners' defaults.
//!
//! **Evaluation.** At episode 0 (the demonstrations only) and every [`EVAL_EVERY`] episodes,
//! the mean policy plays [`TEST_SERVES`](metaprim_tasks::table_tennis::study_task::TEST_SERVES) serves drawn once per study, with their observed
//! (noisy) states, from the `(seed, TEST, 0)` stream that no run learns from.
//!
//! Files:
//! - `curve.csv`: `algo,run,episode,hit_rate,return_rate,mean_cost_m`, one row per evaluation.
//! - `summary.json`: `algo`, `task`, `seed`, `parameters` (`runs`, `episodes`, `eval_every`,
//!   `test_serves`, `learner`: [`LearnerSpec::to_json`]), `demonstrations` (state, meta, cost),
//!   `runs` (per run `run`, `first_hit_rate`, `final_hit_rate`, `first_mean_cost_m`,
//!   `final_mean_cost_m`, `first_return_rate`, `final_return_rate`, `episodes_to_90pct_hits`:
//!   the first evaluation with a hit rate ≥ 0.9, null if none), `median` (of each of these over
//!   the runs; the episode count null when the median run never got there).
//! - From each run's last evaluation (the learned policy), written by `metaprim table-tennis`:
//!   `fig14.csv` ([`fig14_csv`]: Fig. 14, t_hit against the ball's velocity towards the robot,
//!   the mean of 100 sweeps) and `fig12.csv` ([`fig12_csv`]: the arm at t_hit and the ball's
//!   path for four test serves across the table, for the Fig. 12-like picture).

use crate::files::{median, median_shots};
use crate::{every_points, Evaluation, Protocol, StudyRecord};
use metaprim_core::crkr::Eviction;
use metaprim_learners::crkr::{Acceptance, CrkrOptions};
use metaprim_learners::{Algo, LearnError, Learner, LearnerSpec, Scalar};
use metaprim_tasks::table_tennis::movement::META_DIM;
use metaprim_tasks::table_tennis::study_task::{tt_err, STATE_SPREAD};
use metaprim_tasks::table_tennis::task::{OBS_SIGMA_POS_M, OBS_SIGMA_VEL_M_S};
use metaprim_tasks::table_tennis::{TableTennis, TtConfig, TtError, STATE_DIM};
use metaprim_tasks::{Task, TaskError};
use serde_json::{json, Value};
use std::fmt::Write as _;

pub use metaprim_tasks::table_tennis::study_task::TtTask;

/// Episodes between two evaluations (the 50).
pub const EVAL_EVERY: u64 = 50;
/// CrKR's kernel bandwidths per state dimension, "according to typical values for the input"
/// (paper sec. 3.3): 3.5 times the [`STATE_SPREAD`] of each, so the five demonstrations and
/// the later hits are kernel neighbours across the serve distribution while serves several σ
/// apart are still told apart. Except `y`: every serve is at the net's plane (y = 0), so its
/// 1 cm spread is pure observation noise and carries no information; a width of 1 m makes the
/// kernel ignore it.
///
/// Probes on the default gun (2 runs, seed 5, evaluations every 100 episodes; the `tuning`
/// test of this file, BENCHMARKS.md issue 11): the five demonstrations alone hit 4 % of the
/// test serves at 3 and 3.5 spreads; with [`EXPLORATION`] the runs reached 84 % / 92 % hits
/// after 3 000 episodes at 3 spreads and 88 % / 96 % after 4 000 at 3.5 spreads; at 2 spreads
/// (and a t_hit exploration of 0.04 s) 68 % / 76 % after 3 000. A narrower kernel starts worse
/// (it falls back to the first demonstration's stroke, the prior mean, a little away from each
/// demonstration) and learns far more slowly: on a gun twice the narrow one
/// ([`metaprim_tasks::table_tennis::serve::Gun::narrow`]) in every range, one spread started at 8 % hits, 35 cm, and
/// reached only 20 % / 24 % in 3 000 episodes, against 16 % → 88 % / 96 % at three spreads.
/// On the narrow gun two spreads were best (the earlier default).
pub const BANDWIDTHS: [f64; STATE_DIM] = [
    3.5 * STATE_SPREAD[0],
    1.0,
    3.5 * STATE_SPREAD[2],
    3.5 * STATE_SPREAD[3],
    3.5 * STATE_SPREAD[4],
    3.5 * STATE_SPREAD[5],
];

/// Exploration scale per meta-parameter `[g (7, rad), ġ (7, rad/s), t_hit (s)]`, "according to
/// typical values for the output" (paper sec. 3.3): it multiplies CrKR's σ(s) (between √λ ≈ 0.7
/// and √(1 + λ) ≈ 1.2). 0.1 rad on each joint goal moves the paddle 3-6 cm (the WAM's links are
/// 0.3-0.55 m long), somewhat less than the paddle's 7.5 cm radius; 0.3 rad/s on each goal
/// velocity is about 5-10 % of the WAM's velocity limits (about 2-6 rad/s) and moves the
/// paddle's path near the hitting instant by a few mm; 0.03 s on t_hit shifts the meeting point
/// by 9-12 cm along the ball's path (the ball moves at 3-4 m/s there). Wide exploration is what
/// finds hits when the policy misses by decimetres and only hits update it. Probes (see
/// [`BANDWIDTHS`]): on the gun twice the narrow one, at two spreads, 0.06 rad, 0.3 rad/s,
/// 0.02 s (the narrow gun's default) reached 84 % / 76 % hits in 2 000 episodes, never 90 %;
/// this reached 90 % after 1 900 and 900 episodes and stood at 92 % / 88 % after 3 000; half
/// of the narrow default (0.03, 0.15, 0.01) reached 24 % / 20 % in 3 000. 0.12 rad, 0.04 s on the default
/// gun at 3 spreads: 88 % / 92 % after 4 000, no better than this.
pub const EXPLORATION: [f64; META_DIM] = [
    0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.03,
];

/// The learner defaults of the table-tennis study: CrKR with λ 0.5 (the paper's), the
/// [`BANDWIDTHS`] and [`EXPLORATION`] above, capacity 128 (the board's) with `LocalWorst { k:
/// 8 }` eviction (a new hit replaces the worst of its 8 nearest stored samples if it is
/// better), and `Acceptance::InRange`: only hits are stored.
/// C-REPS keeps its own defaults (ε 2, window 100, quadratic features of the 6-D ball state)
/// with σ₀ = 1 times [`EXPLORATION`]; untuned here. (RWR, FD and GPR keep the darts study's
/// options, with RWR's σ scale set to [`EXPLORATION`]; `metaprim table-tennis` refuses them,
/// see [`crate::registry`].)
pub fn learner_defaults() -> LearnerSpec {
    let base = crate::darts::learner_defaults(metaprim_tasks::darts::DartRobot::Wam);
    let mut spec = LearnerSpec {
        algo: Algo::Crkr,
        scalar: Scalar::F64,
        cv: false,
        crkr: CrkrOptions {
            bandwidths: BANDWIDTHS.to_vec(),
            lambda: 0.5,
            capacity: metaprim_link::BOARD_CAPACITY,
            eviction: Eviction::LocalWorst { k: 8 },
            acceptance: Acceptance::InRange,
            exploration_scale: EXPLORATION.to_vec(),
            ..CrkrOptions::default()
        },
        ..base
    };
    spec.rwr.sigma_scale = EXPLORATION.to_vec();
    spec.creps.sigma_scale = EXPLORATION.to_vec();
    spec.ccmaes.sigma_scale = EXPLORATION.to_vec();
    spec
}

/// Velocities of one Fig. 14 sweep.
pub const FIG14_POINTS: usize = 21;

/// Fig. 14 of the learned policy (paper sec. 3.3): per ball velocity towards the robot `v`
/// (m/s, at the net), the mean over [`FIG14_SWEEPS`](metaprim_tasks::table_tennis::study_task::FIG14_SWEEPS) sweeps of the policy's t_hit (s). Each
/// sweep starts from the true state above the net of a serve drawn from the gun (the `(seed,
/// TEST, 1)` stream) and replaces only `vy` by `−v`, keeping the other position and velocity
/// values fixed, as the paper's caption says; `v` runs over [`FIG14_POINTS`] values from the
/// smallest to the largest velocity of those 100 serves.
pub type Fig14 = Vec<(f64, f64)>;

/// Strokes of the Fig. 12 picture.
pub const FIG12_STROKES: usize = 4;

/// One learned forehand of the Fig. 12 picture: the arm at t_hit and the ball's path.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fig12Stroke {
    /// The arm's points at the 1 ms sample nearest t_hit ([`metaprim_tasks::table_tennis::robot::arm_points`]: base,
    /// J1..J7, flange, paddle centre), m.
    pub arm: Vec<[f64; 3]>,
    /// The paddle's unit normal there.
    pub paddle_normal: [f64; 3],
    /// The ball in play every 10 ms from the launch to 0.15 s after t_hit, m.
    pub ball: Vec<[f64; 3]>,
    /// Whether the stroke hit.
    pub hit: bool,
}

/// One evaluation of the mean policy on the test serves.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TtEval {
    /// Learning episodes done before it.
    pub episode: u64,
    /// Share of the test serves hit.
    pub hit_rate: f64,
    /// Share of the test serves returned onto the opponent's half.
    pub return_rate: f64,
    /// Mean cost over the test serves, m.
    pub mean_cost_m: f64,
    /// At the last evaluation of a run only: Fig. 14 of the policy ([`Fig14`]).
    pub fig14: Option<std::sync::Arc<Fig14>>,
    /// At the last evaluation of a run only: the policy's strokes for [`FIG12_STROKES`] test
    /// serves spread across the table ([`fig12`]).
    pub fig12: Option<std::sync::Arc<Vec<Fig12Stroke>>>,
}

impl Evaluation for TtEval {
    const CURVE_HEADER: &'static str = "algo,run,episode,hit_rate,return_rate,mean_cost_m";
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String) {
        let _ = writeln!(
            out,
            "{algo},{run},{},{},{},{:e}",
            self.episode, self.hit_rate, self.return_rate, self.mean_cost_m
        );
    }
}

/// Fig. 14 of `policy` on `task` ([`Fig14`]).
pub fn fig14(task: &TtTask, policy: &mut dyn Learner) -> Result<Fig14, LearnError> {
    let v: Vec<f64> = task
        .sweeps()
        .iter()
        .map(TableTennis::velocity_towards_robot)
        .collect();
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let mut meta = [0.0; META_DIM];
    let mut out = Vec::with_capacity(FIG14_POINTS);
    for k in 0..FIG14_POINTS {
        let v = lo + (hi - lo) * k as f64 / (FIG14_POINTS - 1) as f64;
        let mut sum = 0.0;
        for base in task.sweeps() {
            let mut st = *base;
            st[4] = -v;
            policy.predict(&st, &mut meta)?;
            sum += meta[META_DIM - 1];
        }
        out.push((v, sum / task.sweeps().len().max(1) as f64));
    }
    Ok(out)
}

/// The Fig. 12 strokes of `policy` on `task`: for the test serves at the smallest, the largest
/// and two intermediate `x` where the ball crosses the hitting plane, the mean policy's stroke
/// from the observed state, traced ([`TableTennis::run_traced`], after the task's clamp).
pub fn fig12(task: &TtTask, policy: &mut dyn Learner) -> Result<Vec<Fig12Stroke>, LearnError> {
    let mut order: Vec<usize> = (0..task.test_serves().len()).collect();
    order.sort_by(|&a, &b| {
        let x = |i: usize| task.test_serves()[i].0.at_hit_plane()[0];
        x(a).total_cmp(&x(b))
    });
    let n = order.len();
    let mut picks: Vec<usize> = (0..FIG12_STROKES.min(n))
        .map(|k| order[k * (n - 1) / (FIG12_STROKES - 1).max(1)])
        .collect();
    picks.dedup();
    let mut meta = [0.0; META_DIM];
    let mut out = Vec::with_capacity(picks.len());
    for i in picks {
        let (serve, st) = &task.test_serves()[i];
        policy.predict(st, &mut meta)?;
        let m: Vec<f64> = meta
            .iter()
            .zip(task.meta_limits())
            .map(|(v, &(lo, hi))| v.clamp(lo, hi))
            .collect();
        let (o, trace) = task.table_tennis().run_traced(serve, &m).map_err(tt_err)?;
        let at_hit = trace
            .iter()
            .min_by(|a, b| {
                (a.t_s - o.t_hit_s)
                    .abs()
                    .total_cmp(&(b.t_s - o.t_hit_s).abs())
            })
            .ok_or(LearnError::Task(TaskError::NoOutcome))?;
        let arm = metaprim_tasks::table_tennis::robot::arm_points(&at_hit.q).map_err(tt_err)?;
        out.push(Fig12Stroke {
            arm: arm.to_vec(),
            paddle_normal: at_hit.paddle.normal,
            ball: trace
                .iter()
                .step_by(10)
                .take_while(|t| t.t_s <= o.t_hit_s + 0.15)
                .map(|t| t.ball)
                .collect(),
            hit: o.hit,
        });
    }
    Ok(out)
}

/// `fig12.csv` of a study: `run,stroke,hit,kind,k,x_m,y_m,z_m`, each run's last evaluation's
/// [`Fig12Stroke`]s: `kind` `arm` (point `k` of the arm), `normal` (the paddle's normal) or
/// `ball` (point `k` of the ball's path).
pub fn fig12_csv(st: &StudyRecord<TtEval>) -> String {
    let mut s = String::from("run,stroke,hit,kind,k,x_m,y_m,z_m\n");
    for (r, run) in st.runs.iter().enumerate() {
        let Some(f) = run.evals.last().and_then(|e| e.1.fig12.as_ref()) else {
            continue;
        };
        for (i, stroke) in f.iter().enumerate() {
            let h = u8::from(stroke.hit);
            let mut row = |kind: &str, k: usize, p: &[f64; 3]| {
                let _ = writeln!(s, "{r},{i},{h},{kind},{k},{:e},{:e},{:e}", p[0], p[1], p[2]);
            };
            for (k, p) in stroke.arm.iter().enumerate() {
                row("arm", k, p);
            }
            row("normal", 0, &stroke.paddle_normal);
            for (k, p) in stroke.ball.iter().enumerate() {
                row("ball", k, p);
            }
        }
    }
    s
}

/// `fig14.csv` of a study: `run,v_towards_robot_m_s,t_hit_s`, each run's last evaluation's
/// [`Fig14`] (`{:e}` numbers, as `curve.csv`).
pub fn fig14_csv(st: &StudyRecord<TtEval>) -> String {
    let mut s = String::from("run,v_towards_robot_m_s,t_hit_s\n");
    for (r, run) in st.runs.iter().enumerate() {
        if let Some(f) = run.evals.last().and_then(|e| e.1.fig14.as_ref()) {
            for (v, t) in f.iter() {
                let _ = writeln!(s, "{r},{v:e},{t:e}");
            }
        }
    }
    s
}

impl Protocol for TtTask {
    type Eval = TtEval;

    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        every_points(episodes, self.eval_every())
    }
    fn evaluate(&mut self, policy: &mut dyn Learner, episode: u64) -> Result<TtEval, LearnError> {
        let mut meta = [0.0; META_DIM];
        let (mut hits, mut returns, mut cost) = (0usize, 0usize, 0.0);
        let mut steps = 0;
        for (serve, st) in self.test_serves() {
            policy.predict(st, &mut meta)?;
            let o = self.outcome(serve, &meta)?;
            steps += o.info.steps;
            hits += usize::from(o.info.hit);
            returns += usize::from(o.info.returned);
            cost += o.cost;
        }
        self.add_steps(steps);
        let n = self.test_serves().len().max(1) as f64;
        let (fig14, fig12) = if episode == self.episodes() {
            (
                Some(std::sync::Arc::new(fig14(self, policy)?)),
                Some(std::sync::Arc::new(fig12(self, policy)?)),
            )
        } else {
            (None, None)
        };
        Ok(TtEval {
            episode,
            hit_rate: hits as f64 / n,
            return_rate: returns as f64 / n,
            mean_cost_m: cost / n,
            fig14,
            fig12,
        })
    }
    fn summary(&self, st: &StudyRecord<TtEval>) -> Value {
        summary_json(self, st)
    }
}

/// The first evaluation's episode with a hit rate of at least `rate` (`None` if none).
pub fn episodes_to_hit_rate(evals: &[(u64, TtEval)], rate: f64) -> Option<u64> {
    evals
        .iter()
        .find(|(_, e)| e.hit_rate >= rate)
        .map(|(j, _)| *j)
}

/// The summary as JSON (fields: see the module docs).
pub fn summary_json(task: &TtTask, st: &StudyRecord<TtEval>) -> Value {
    let sp = &st.spec;
    let ends: Vec<(TtEval, TtEval)> = st
        .runs
        .iter()
        .filter_map(|r| Some((r.evals.first()?.1.clone(), r.evals.last()?.1.clone())))
        .collect();
    let to90: Vec<Option<u64>> = st
        .runs
        .iter()
        .map(|r| episodes_to_hit_rate(&r.evals, 0.9))
        .collect();
    let runs: Vec<Value> = ends
        .iter()
        .zip(&to90)
        .enumerate()
        .map(|(i, ((a, b), n))| {
            json!({
                "run": i,
                "first_hit_rate": a.hit_rate,
                "final_hit_rate": b.hit_rate,
                "first_mean_cost_m": a.mean_cost_m,
                "final_mean_cost_m": b.mean_cost_m,
                "first_return_rate": a.return_rate,
                "final_return_rate": b.return_rate,
                "episodes_to_90pct_hits": n,
            })
        })
        .collect();
    let med =
        |f: &dyn Fn(&(TtEval, TtEval)) -> f64| median(&ends.iter().map(f).collect::<Vec<_>>());
    json!({
        "algo": st.label,
        "task": "table-tennis",
        "seed": sp.seed,
        "parameters": {
            "runs": sp.runs,
            "episodes": sp.episodes,
            "eval_every": task.eval_every(),
            "test_serves": task.test_serves().len(),
            "observation_sigma": [OBS_SIGMA_POS_M, OBS_SIGMA_VEL_M_S],
            "learner": sp.learner.to_json(),
        },
        "demonstrations": task.demonstrations(),
        "runs": runs,
        "median": {
            "first_hit_rate": med(&|e| e.0.hit_rate),
            "final_hit_rate": med(&|e| e.1.hit_rate),
            "first_mean_cost_m": med(&|e| e.0.mean_cost_m),
            "final_mean_cost_m": med(&|e| e.1.mean_cost_m),
            "first_return_rate": med(&|e| e.0.return_rate),
            "final_return_rate": med(&|e| e.1.return_rate),
            "episodes_to_90pct_hits": median_shots(&to90),
        },
    })
}

/// The task of a study with seed `seed` on the default simulation ([`TtConfig::default`]).
pub fn default_task(seed: u64) -> Result<TtTask, TtError> {
    TtTask::new(TableTennis::new(TtConfig::default())?, seed, EVAL_EVERY)
}

/// Table tennis' tuning objective ([`crate::objective`]): the mean over the evaluations (and
/// runs) of `curve.csv` of the miss rate, 1 − `hit_rate` on the test serves.
pub fn objective(curve_csv: &str) -> Result<f64, crate::objective::ObjectiveError> {
    use crate::objective::{csv_column, mean};
    let hits = csv_column(curve_csv, "curve.csv", "hit_rate")?;
    mean(&hits.iter().map(|h| 1.0 - h).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{in_process, run_study, StudySpec};

    #[test]
    fn evaluation_points() {
        let task = default_task(1).unwrap();
        assert_eq!(task.eval_points(120), vec![0, 50, 100, 120]);
    }

    /// A reduced Fig. 15: CrKR with the defaults, 2 runs x 600 episodes (about 5 s in the test
    /// profile); the mean hit rate on the test serves rises from the five demonstrations' 4 %
    /// and their mean cost falls. Measured (mean of the 2 runs at episodes 0, 50, ..., 600):
    /// hit rates 0.04, 0.10, 0.12, 0.12, 0.28, 0.38, 0.54, 0.56, 0.64, 0.66, 0.70, 0.76, 0.74;
    /// mean costs 0.226, 0.216, 0.210, 0.185, 0.159, 0.148, 0.130, 0.119, 0.112, 0.100,
    /// 0.096, 0.087, 0.081 m (at 1 000 episodes: 0.82, 0.056 m).
    #[test]
    fn crkr_learns_to_hit() {
        let tt = TableTennis::new(TtConfig::default()).unwrap();
        let seed = 5;
        let make_task = move |_r: u64| -> Result<TtTask, LearnError> {
            TtTask::new(tt.clone(), seed, EVAL_EVERY)
                .map_err(|_| LearnError::Task(metaprim_tasks::TaskError::Setup))
        };
        let spec = StudySpec {
            runs: 2,
            episodes: 600,
            seed,
            learner: learner_defaults(),
            label: None,
            settings: Default::default(),
        };
        let learners = in_process(seed, &make_task);
        let st = run_study(&spec, &make_task, &learners, &|_| {}).unwrap();
        let curve = |k: usize| {
            st.runs.iter().map(|r| r.evals[k].1.hit_rate).sum::<f64>() / st.runs.len() as f64
        };
        let n = st.runs[0].evals.len();
        let cost = |k: usize| {
            st.runs
                .iter()
                .map(|r| r.evals[k].1.mean_cost_m)
                .sum::<f64>()
                / st.runs.len() as f64
        };
        let (first, last) = (curve(0), 0.5 * (curve(n - 1) + curve(n - 2)));
        let all: Vec<(f64, f64)> = (0..n).map(|k| (curve(k), cost(k))).collect();
        println!("hit rate, mean cost: {all:?}");
        assert!(last >= first + 0.3, "{all:?}");
        assert!(cost(n - 1) <= 0.7 * cost(0), "{all:?}");
        // Fig. 14's shape: a faster ball is met sooner (only the last evaluation has it).
        for r in &st.runs {
            assert!(r.evals[..n - 1].iter().all(|e| e.1.fig14.is_none()));
            let f = r.evals[n - 1].1.fig14.as_ref().expect("fig14 at the end");
            assert_eq!(f.len(), FIG14_POINTS);
            println!("fig14: {f:?}");
            assert!(f[0].0 < f[FIG14_POINTS - 1].0);
            assert!(f[0].1 > f[FIG14_POINTS - 1].1, "{f:?}");
        }
    }
}
/// The probes behind [`BANDWIDTHS`] and [`EXPLORATION`]: `GUN=2 GVY=3 GE=0.1 VE=0.3 TE=0.03
/// BW=3.5 EP=4000 cargo test -p metaprim-host --lib sim::table_tennis::study::tuning --
/// --ignored --nocapture` (the gun: [`metaprim_tasks::table_tennis::serve::Gun::narrow`] with every range scaled by
/// `GUN` (default 2), or per range by `GX`, `GZ`, `GVX`, `GVY` (default 1.5 `GUN`), `GVZ`;
/// joint-goal, goal-velocity and t_hit
/// exploration; bandwidths in measured state spreads; episodes) prints the gun's unplayable
/// share, each run's start and its hit rate / mean cost every 100 episodes (2 runs, seed 5).
/// The defaults are the study's.
#[cfg(test)]
mod tuning {
    use super::*;
    use crate::{in_process, run_study, StudySpec};
    use metaprim_core::Rng;
    use metaprim_tasks::table_tennis::study_task::measured_spread;
    use metaprim_tasks::table_tennis::Serve;
    #[test]
    #[ignore]
    fn tune() {
        let f = |k: &str, d: f64| {
            std::env::var(k)
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(d)
        };
        let (ge, ve, te, bw) = (f("GE", 0.1), f("VE", 0.3), f("TE", 0.03), f("BW", 3.5));
        let k = f("GUN", 2.0);
        let g0 = metaprim_tasks::table_tennis::serve::Gun::narrow();
        let sc = |r: (f64, f64), k: f64| {
            let (m, h) = (0.5 * (r.0 + r.1), 0.5 * (r.1 - r.0) * k);
            (m - h, m + h)
        };
        let gun = metaprim_tasks::table_tennis::serve::Gun {
            x_m: sc(g0.x_m, f("GX", k)),
            z_m: sc(g0.z_m, f("GZ", k)),
            vx_m_s: sc(g0.vx_m_s, f("GVX", k)),
            vy_m_s: sc(g0.vy_m_s, f("GVY", 1.5 * k)),
            vz_m_s: sc(g0.vz_m_s, f("GVZ", k)),
        };
        {
            let tt = TableTennis::new(TtConfig {
                gun,
                ..TtConfig::default()
            })
            .unwrap();
            let mut rng = Rng::new(3);
            let (mut bad, mut xs, mut zs) = (0, (9.0f64, -9.0f64), (9.0f64, -9.0f64));
            for _ in 0..1000 {
                // One raw launch each ([`Serve::draw_from`] would redraw the unplayable ones).
                let launch = gun.raw_launch(&mut rng);
                match Serve::from_launch(&tt.config().ball, &launch) {
                    Ok(s) => {
                        let h = s.at_hit_plane();
                        xs = (xs.0.min(h[0]), xs.1.max(h[0]));
                        zs = (zs.0.min(h[2]), zs.1.max(h[2]));
                    }
                    Err(_) => bad += 1,
                }
            }
            println!(
                "unplayable {bad}/1000, hit plane x {xs:?} z {zs:?}, demo skipped {}",
                tt.demonstration_details().skipped
            );
        }
        let tt = TableTennis::new(TtConfig {
            gun,
            ..TtConfig::default()
        })
        .unwrap();
        let spread = measured_spread(&tt, 1000);
        println!("gun {gun:?}\nspread {spread:?}");
        let seed = 5;
        let make_task = move |_r: u64| -> Result<TtTask, LearnError> {
            TtTask::new(tt.clone(), seed, 100)
                .map_err(|_| LearnError::Task(metaprim_tasks::TaskError::Setup))
        };
        let mut l = learner_defaults();
        for (i, e) in l.crkr.exploration_scale.iter_mut().enumerate() {
            *e = if i < 7 {
                ge
            } else if i < 14 {
                ve
            } else {
                te
            };
        }
        for (i, b) in l.crkr.bandwidths.iter_mut().enumerate() {
            if i != 1 {
                *b = bw * spread[i];
            }
        }
        let spec = StudySpec {
            runs: 2,
            episodes: f("EP", 600.0) as u64,
            seed,
            learner: l,
            label: None,
            settings: Default::default(),
        };
        let learners = in_process(seed, &make_task);
        let st = run_study(&spec, &make_task, &learners, &|_| {}).unwrap();
        for r in &st.runs {
            let e0 = &r.evals[0].1;
            println!(
                "start: miss rate {:.2}, mean cost {:.3} m",
                1.0 - e0.hit_rate,
                e0.mean_cost_m
            );
            let v: Vec<String> = r
                .evals
                .iter()
                .map(|e| format!("{:.2}/{:.3}", e.1.hit_rate, e.1.mean_cost_m))
                .collect();
            println!("GE {ge} VE {ve} TE {te} BW {bw}: {}", v.join(" "));
        }
    }
}
