//! The study side of robot table tennis (paper sec. 3.3, Fig. 15): [`TtTask`], the [`Task`]
//! the study runner drives, its evaluation, result files and the learners' defaults.
//!
//! **Episodes.** [`Task::draw_state`] draws a serve from the gun ([`super::serve`]), keeps it,
//! and returns its noisy observed state ([`super::task::observe`]); [`Task::run`] at exactly
//! (bit for bit) that state plays the kept, *true* serve: the learner sees only the noisy
//! state, the ball flies as served. At any other state (a caller's arbitrary state) `run`
//! plays a serve *reconstructed from the state without noise*: the state is taken as the true
//! ball above the net, flown backwards (RK4, 1 ms steps) to the gun's plane
//! [`super::serve::GUN_Y_M`] and served from there ([`reconstruct_serve`]); a state that gives
//! no playable serve is refused ([`TaskError::NoOutcome`]).
//!
//! **Feedback.** The cost is the paper's c = ‖b(t_hit) − p(t_hit)‖ (at least [`MIN_COST_M`], as
//! CrKR needs c > 0); `accepted` is the hit, so CrKR with `Acceptance::InRange` updates only on
//! hits, as in the paper: misses are counted (they are episodes), not stored.
//!
//! **Evaluation.** At episode 0 (the demonstrations only) and every [`EVAL_EVERY`] episodes,
//! the mean policy plays [`TEST_SERVES`] serves drawn once per study, with their observed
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
//!
//! **Steps.** [`Task::steps`] counts the simulation's steps of every episode and evaluation
//! ([`TtOutcome::steps`]: the stroke's ≤ 1 ms steps from the launch to the end of the contact
//! window).

use super::movement::{HitMeta, META_DIM};
use super::serve::{Serve, GUN_Y_M};
use super::task::{OBS_SIGMA_POS_M, OBS_SIGMA_VEL_M_S};
use super::{TableTennis, TtConfig, TtError, TtOutcome, STATE_DIM};
use crate::learn::crkr::{Acceptance, CrkrOptions};
use crate::learn::{derive_seed, stream, Algo, LearnError, Learner, LearnerSpec, Scalar};
use crate::report::{median, median_shots};
use crate::sim::{Evaluation, Outcome, Sample, Task, TaskError};
use crate::study::{every_points, StudyRecord};
use metaprim_core::crkr::Eviction;
use metaprim_core::Rng;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Episodes between two evaluations (the 50).
pub const EVAL_EVERY: u64 = 50;
/// Serves of the evaluation set (the 25).
pub const TEST_SERVES: usize = 25;
/// Smallest cost an episode or a demonstration reports, m (CrKR needs c > 0).
///
/// **It is the cost of all five demonstrations.** Their replays through the DMPs put the
/// paddle's centre on the ball's path at t_hit to better than 1 µm (the hitting DMP's goal
/// trajectory *is* the demonstrated quintic, and the inverse kinematics is exact to 1e-5 m at
/// the pose and better along the path), so each replay's cost is below this floor and
/// `summary.json` lists 1e-6 for every demonstration. In CrKR's cost regularization (λC on the
/// diagonal, paper eq. 6) the five strokes are then nearly exact data: a later hit with a cost
/// of 1-5 cm weighs about 10⁴ times less at the same state, and the policy's variance at a
/// demonstration's state is about k(s,s) + λ − kᵀ(K + λC)⁻¹k ≈ λ, the text formula's floor.
/// That matches the paper's "five successful strokes", which it treats as good examples; a
/// floor at a hit's typical cost (a few cm) would let the first hits pull the policy away
/// from the demonstrations faster. Learning episodes never reach the floor (their costs are
/// mm to dm).
pub const MIN_COST_M: f64 = 1e-6;

/// The spread of the learning states: per state dimension `[x, y, z, vx, vy, vz]` the standard
/// deviation of the true ball above the net over the gun's distribution, measured on 2000 serves
/// (`serve_spread_report` in this file's tests), with the observation noise added in
/// quadrature (σ 1 cm, 5 cm/s). `y` is 0 for every serve (the net's plane): its spread is the
/// noise alone.
pub const STATE_SPREAD: [f64; STATE_DIM] = [0.1319, 0.0100, 0.0972, 0.1878, 0.5416, 0.3515];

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
/// ([`super::serve::Gun::narrow`]) in every range, one spread started at 8 % hits, 35 cm, and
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
/// (RWR, FD and GPR keep the darts study's options, with RWR's σ scale set to [`EXPLORATION`];
/// `metaprim table-tennis` runs CrKR only.)
pub fn learner_defaults() -> LearnerSpec {
    let base = crate::sim::darts::study::learner_defaults(crate::sim::darts::DartRobot::Wam);
    let mut spec = LearnerSpec {
        algo: Algo::Crkr,
        scalar: Scalar::F64,
        cv: false,
        crkr: CrkrOptions {
            bandwidths: BANDWIDTHS.to_vec(),
            lambda: 0.5,
            capacity: crate::link::BOARD_CAPACITY,
            eviction: Eviction::LocalWorst { k: 8 },
            acceptance: Acceptance::InRange,
            exploration_scale: EXPLORATION.to_vec(),
            ..CrkrOptions::default()
        },
        ..base
    };
    spec.rwr.sigma_scale = EXPLORATION.to_vec();
    spec
}

/// Flies the ball backwards from `state` (its position and velocity above the net) to the
/// gun's plane and returns the serve launched from there (module docs). Errors: a state whose
/// ball does not move towards the robot or is not above the net ([`TtError::BadServe`]),
/// non-finite values ([`TtError::NotFinite`]), and whatever [`Serve::from_launch`] refuses.
pub fn reconstruct_serve(tt: &TableTennis, state: &[f64; STATE_DIM]) -> Result<Serve, TtError> {
    if !state.iter().all(|v| v.is_finite()) {
        return Err(TtError::NotFinite);
    }
    if state[4] >= 0.0 {
        return Err(TtError::BadServe);
    }
    let model = tt.config().ball;
    let mut b = *state;
    // At 1 m/s or faster towards the robot the gun's plane is at most 1.6 s back.
    for _ in 0..1600 {
        if b[1] >= GUN_Y_M {
            return Serve::from_launch(&model, &b);
        }
        b = model.rk4(&b, -1e-3);
        if !b.iter().all(|v| v.is_finite()) {
            return Err(TtError::NotFinite);
        }
    }
    Err(TtError::BadServe)
}

/// Per state dimension the standard deviation of the true ball above the net over `n` serves
/// of `tt`'s gun (seed 99), with the observation noise added in quadrature: how
/// [`STATE_SPREAD`] was measured.
pub fn measured_spread(tt: &TableTennis, n: usize) -> [f64; STATE_DIM] {
    let mut rng = Rng::new(99);
    let v: Vec<[f64; STATE_DIM]> = (0..n)
        .filter_map(|_| tt.draw_serve(&mut rng).ok().map(|s| *s.at_net()))
        .collect();
    let k = v.len().max(1) as f64;
    core::array::from_fn(|i| {
        let m = v.iter().map(|s| s[i]).sum::<f64>() / k;
        let sd = (v.iter().map(|s| (s[i] - m).powi(2)).sum::<f64>() / k).sqrt();
        let noise = if i < 3 {
            OBS_SIGMA_POS_M
        } else {
            OBS_SIGMA_VEL_M_S
        };
        sd.hypot(noise)
    })
}

/// Sweeps of Fig. 14 (the paper's 100).
pub const FIG14_SWEEPS: usize = 100;
/// Velocities of one Fig. 14 sweep.
pub const FIG14_POINTS: usize = 21;

/// Fig. 14 of the learned policy (paper sec. 3.3): per ball velocity towards the robot `v`
/// (m/s, at the net), the mean over [`FIG14_SWEEPS`] sweeps of the policy's t_hit (s). Each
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
    /// The arm's points at the 1 ms sample nearest t_hit ([`super::robot::arm_points`]: base,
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
    /// serves spread across the table ([`TtTask::fig12`]).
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

/// The table-tennis task of one study run (module docs).
#[derive(Clone, Debug)]
pub struct TtTask {
    tt: TableTennis,
    demos: Vec<Sample>,
    limits: Vec<(f64, f64)>,
    bounds: Vec<(f64, f64)>,
    last: Option<([f64; STATE_DIM], Serve)>,
    test: Vec<(Serve, [f64; STATE_DIM])>,
    eval_every: u64,
    steps: u64,
    /// The run's episodes (from [`Task::begin_episode`]): the last evaluation's.
    episodes: u64,
    /// The base states of the Fig. 14 sweeps.
    sweeps: Vec<[f64; STATE_DIM]>,
}

/// The widest interval of f32 values inside `(lo, hi)`: the robot's limits as a board (f32)
/// holds them, so that a board's clamp and the task's give the same numbers and a run through
/// a link writes the files of `--scalar f32` (the WAM's limits are not f32 numbers; the
/// difference is below 1e-7 rad).
fn f32_inside((lo, hi): (f64, f64)) -> (f64, f64) {
    // `f32::next_up` is newer than the workspace's rust-version (1.85); finite values only.
    fn next_up(f: f32) -> f32 {
        if f == 0.0 {
            f32::from_bits(1)
        } else if f > 0.0 {
            f32::from_bits(f.to_bits() + 1)
        } else {
            f32::from_bits(f.to_bits() - 1)
        }
    }
    let up = |x: f64| {
        let f = x as f32;
        if f64::from(f) < x {
            f64::from(next_up(f))
        } else {
            f64::from(f)
        }
    };
    let down = |x: f64| {
        let f = x as f32;
        if f64::from(f) > x {
            f64::from(-next_up(-f))
        } else {
            f64::from(f)
        }
    };
    (up(lo), down(hi))
}

fn tt_err(e: TtError) -> TaskError {
    match e {
        TtError::NotFinite => TaskError::NotFinite,
        TtError::WrongLength { .. } => TaskError::DimensionMismatch,
        _ => TaskError::NoOutcome,
    }
}

impl TtTask {
    /// The task of a study with seed `seed` on `tt` (built once, cloned per run): its test
    /// serves and their observed states come from `(seed, TEST, 0)`; evaluations every
    /// `eval_every` episodes (≥ 1). Errors: a serve the gun cannot make ([`TtError::BadServe`]).
    pub fn new(tt: TableTennis, seed: u64, eval_every: u64) -> Result<Self, TtError> {
        let mut rng = Rng::new(derive_seed(seed, stream::TEST, 0));
        let mut test = Vec::with_capacity(TEST_SERVES);
        for _ in 0..TEST_SERVES {
            let s = tt.draw_serve(&mut rng)?;
            let st = tt.state_of(&s, &mut rng);
            test.push((s, st));
        }
        let mut rng = Rng::new(derive_seed(seed, stream::TEST, 1));
        let sweeps = (0..FIG14_SWEEPS)
            .map(|_| tt.draw_serve(&mut rng).map(|s| *s.at_net()))
            .collect::<Result<Vec<_>, _>>()?;
        let demos = tt
            .demonstrations()
            .iter()
            .map(|(s, m, c)| Sample {
                state: s.to_vec(),
                meta: m.to_vec(),
                cost: c.max(MIN_COST_M),
            })
            .collect();
        // The learning states' range: ±3 spreads around the demonstrations' mean.
        let n = tt.demonstrations().len() as f64;
        let bounds = (0..STATE_DIM)
            .map(|i| {
                let m = tt.demonstrations().iter().map(|d| d.0[i]).sum::<f64>() / n;
                (m - 3.0 * STATE_SPREAD[i], m + 3.0 * STATE_SPREAD[i])
            })
            .collect();
        Ok(Self {
            limits: tt.meta_limits().iter().map(|&l| f32_inside(l)).collect(),
            tt,
            demos,
            bounds,
            last: None,
            test,
            eval_every: eval_every.max(1),
            steps: 0,
            episodes: u64::MAX,
            sweeps,
        })
    }

    /// The simulation.
    pub fn table_tennis(&self) -> &TableTennis {
        &self.tt
    }

    /// The evaluation serves and their observed states.
    pub fn test_serves(&self) -> &[(Serve, [f64; STATE_DIM])] {
        &self.test
    }

    /// Runs `meta` on `serve` as an episode's outcome, clamped first to [`Task::meta_limits`].
    fn outcome(&self, serve: &Serve, meta: &[f64]) -> Result<Outcome<TtOutcome>, TaskError> {
        if meta.len() != META_DIM {
            return Err(TaskError::DimensionMismatch);
        }
        let mut m = [0.0; META_DIM];
        let mut clamped = false;
        for ((o, &v), &(lo, hi)) in m.iter_mut().zip(meta).zip(&self.limits) {
            if !v.is_finite() {
                return Err(TaskError::NotFinite);
            }
            *o = v.clamp(lo, hi);
            clamped |= *o != v;
        }
        let mut o = self.tt.run(serve, &m).map_err(tt_err)?;
        o.clamped |= clamped;
        if !o.cost_m.is_finite() {
            return Err(TaskError::NoOutcome);
        }
        Ok(Outcome {
            cost: o.cost_m.max(MIN_COST_M),
            accepted: o.hit,
            info: o,
        })
    }
}

impl TtTask {
    /// Fig. 14 of `policy` ([`Fig14`]).
    pub fn fig14(&self, policy: &mut dyn Learner) -> Result<Fig14, LearnError> {
        let v: Vec<f64> = self
            .sweeps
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
            for base in &self.sweeps {
                let mut st = *base;
                st[4] = -v;
                policy.predict(&st, &mut meta)?;
                sum += meta[META_DIM - 1];
            }
            out.push((v, sum / self.sweeps.len().max(1) as f64));
        }
        Ok(out)
    }
}

impl TtTask {
    /// The Fig. 12 strokes of `policy`: for the test serves at the smallest, the largest and
    /// two intermediate `x` where the ball crosses the hitting plane, the mean policy's stroke
    /// from the observed state, traced ([`TableTennis::run_traced`], after the task's clamp).
    pub fn fig12(&self, policy: &mut dyn Learner) -> Result<Vec<Fig12Stroke>, LearnError> {
        let mut order: Vec<usize> = (0..self.test.len()).collect();
        order.sort_by(|&a, &b| {
            let x = |i: usize| self.test[i].0.at_hit_plane()[0];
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
            let (serve, st) = &self.test[i];
            policy.predict(st, &mut meta)?;
            let m: Vec<f64> = meta
                .iter()
                .zip(&self.limits)
                .map(|(v, &(lo, hi))| v.clamp(lo, hi))
                .collect();
            let (o, trace) = self.tt.run_traced(serve, &m).map_err(tt_err)?;
            let at_hit = trace
                .iter()
                .min_by(|a, b| {
                    (a.t_s - o.t_hit_s)
                        .abs()
                        .total_cmp(&(b.t_s - o.t_hit_s).abs())
                })
                .ok_or(LearnError::Task(TaskError::NoOutcome))?;
            let arm = super::robot::arm_points(&at_hit.q).map_err(tt_err)?;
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

impl Task for TtTask {
    type Info = TtOutcome;
    type Eval = TtEval;

    fn name(&self) -> &'static str {
        "table-tennis"
    }
    fn state_dim(&self) -> usize {
        STATE_DIM
    }
    fn meta_dim(&self) -> usize {
        META_DIM
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    /// Draws a serve, keeps it, and writes its observed state (module docs). The gun redraws
    /// unplayable launches itself ([`Serve::draw_from`]); should 100 launches in a row be
    /// unplayable (about 7 % are, so never in practice), the first demonstration's serve is
    /// kept.
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        let s = self
            .tt
            .draw_serve(rng)
            .unwrap_or(self.tt.demonstration_details().demos[0].serve);
        let st = self.tt.state_of(&s, rng);
        for (o, v) in out.iter_mut().zip(st) {
            *o = v;
        }
        self.last = Some((st, s));
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<TtOutcome>, TaskError> {
        let st: [f64; STATE_DIM] = state.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        if !st.iter().all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        HitMeta::from_slice(meta).map_err(tt_err)?;
        let serve = match &self.last {
            Some((s, serve)) if s.iter().zip(&st).all(|(a, b)| a.to_bits() == b.to_bits()) => {
                *serve
            }
            _ => reconstruct_serve(&self.tt, &st).map_err(tt_err)?,
        };
        let o = self.outcome(&serve, meta)?;
        self.steps += o.info.steps;
        Ok(o)
    }
    /// The simulation steps of every episode and evaluation so far ([`TtOutcome::steps`]).
    fn steps(&self) -> u64 {
        self.steps
    }
    fn begin_episode(&mut self, _episode: u64, episodes: u64) {
        self.episodes = episodes;
    }
    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        every_points(episodes, self.eval_every)
    }
    fn evaluate(&mut self, policy: &mut dyn Learner, episode: u64) -> Result<TtEval, LearnError> {
        let mut meta = [0.0; META_DIM];
        let (mut hits, mut returns, mut cost) = (0usize, 0usize, 0.0);
        let mut steps = 0;
        for (serve, st) in &self.test {
            policy.predict(st, &mut meta)?;
            let o = self.outcome(serve, &meta)?;
            steps += o.info.steps;
            hits += usize::from(o.info.hit);
            returns += usize::from(o.info.returned);
            cost += o.cost;
        }
        self.steps += steps;
        let n = self.test.len().max(1) as f64;
        let (fig14, fig12) = if episode == self.episodes {
            (
                Some(std::sync::Arc::new(self.fig14(policy)?)),
                Some(std::sync::Arc::new(self.fig12(policy)?)),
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
    /// Nothing to keep between episodes: the simulation draws its noise from the run's state
    /// generator, and the kept serve (`draw_state`'s) is only read by the `run` of the same
    /// episode, since the study's CrKR never proposes a state (a resumed task has none kept,
    /// and `run` would rebuild a proposed state's serve). A field that changes over a run must
    /// be added here.
    fn save_state(&self) -> Option<Vec<u8>> {
        Some(Vec::new())
    }
    fn restore_state(&mut self, state: &[u8]) -> Result<(), TaskError> {
        if !state.is_empty() {
            return Err(TaskError::Setup);
        }
        self.last = None;
        Ok(())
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
            "eval_every": task.eval_every,
            "test_serves": task.test.len(),
            "observation_sigma": [OBS_SIGMA_POS_M, OBS_SIGMA_VEL_M_S],
            "learner": sp.learner.to_json(),
        },
        "demonstrations": task.demos,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::{in_process, run_study, StudySpec};

    /// The spread behind [`STATE_SPREAD`]: per dimension the standard deviation of the true
    /// state over 2000 serves (`cargo test -p metaprim-host --lib
    /// sim::table_tennis::study::tests::serve_spread_report -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn serve_spread_report() {
        let tt = TableTennis::new(TtConfig::default()).unwrap();
        println!("{:?}", measured_spread(&tt, 2000));
    }

    #[test]
    fn kept_serve_reconstruction_and_errors() {
        let mut task = default_task(1).unwrap();
        assert_eq!(task.demonstrations().len(), 5);
        assert_eq!((task.state_dim(), task.meta_dim()), (6, 15));
        let mut rng = Rng::new(4);
        let mut st = [0.0; 6];
        task.draw_state(&mut rng, &mut st);
        let kept = task.last.unwrap().1;
        let m = task.demonstrations()[0].meta.clone();
        let a = task.run(&st, &m).unwrap();
        assert_eq!(a.info, task.tt.run(&kept, &m).unwrap());
        // The true state reconstructs (nearly) the kept serve.
        let r = reconstruct_serve(&task.tt, kept.at_net()).unwrap();
        for i in 0..6 {
            assert!(
                (r.at_net()[i] - kept.at_net()[i]).abs() < 1e-6,
                "{r:?} vs {kept:?}"
            );
        }
        let o = task.run(kept.at_net(), &m).unwrap();
        assert!((o.cost - task.tt.run(&kept, &m).unwrap().cost_m).abs() < 1e-4);
        assert_eq!(task.run(&st[..5], &m), Err(TaskError::DimensionMismatch));
        assert_eq!(task.run(&st, &m[..14]), Err(TaskError::DimensionMismatch));
        let mut bad = st;
        bad[0] = f64::NAN;
        assert_eq!(task.run(&bad, &m), Err(TaskError::NotFinite));
        let mut away = st;
        away[4] = 3.0;
        assert_eq!(task.run(&away, &m), Err(TaskError::NoOutcome));
        let mut nan_meta = m.clone();
        nan_meta[3] = f64::INFINITY;
        assert_eq!(task.run(&st, &nan_meta), Err(TaskError::NotFinite));
        // The evaluation points.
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
                .map_err(|_| LearnError::Task(crate::sim::TaskError::Setup))
        };
        let spec = StudySpec {
            runs: 2,
            episodes: 600,
            seed,
            learner: learner_defaults(),
            label: None,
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
/// --ignored --nocapture` (the gun: [`super::serve::Gun::narrow`] with every range scaled by
/// `GUN` (default 2), or per range by `GX`, `GZ`, `GVX`, `GVY` (default 1.5 `GUN`), `GVZ`;
/// joint-goal, goal-velocity and t_hit
/// exploration; bandwidths in measured state spreads; episodes) prints the gun's unplayable
/// share, each run's start and its hit rate / mean cost every 100 episodes (2 runs, seed 5).
/// The defaults are the study's.
#[cfg(test)]
mod tuning {
    use super::*;
    use crate::study::{in_process, run_study, StudySpec};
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
        let g0 = super::super::serve::Gun::narrow();
        let sc = |r: (f64, f64), k: f64| {
            let (m, h) = (0.5 * (r.0 + r.1), 0.5 * (r.1 - r.0) * k);
            (m - h, m + h)
        };
        let gun = super::super::serve::Gun {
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
                .map_err(|_| LearnError::Task(crate::sim::TaskError::Setup))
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
