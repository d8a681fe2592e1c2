//! The dart study of paper sec. 3.2 (Fig. 9): R independent learning runs of CrKR or RWR on the
//! dart task of one robot, each interleaving learning throws with games of Around the Clock.
//!
//! One run, for rollouts j = 0..N:
//! - every `eval_every` rollouts (and at j = N) a *game* with the mean policy: one throw at the
//!   centre of each field in Around the Clock order (1..20, then the bull); each game throw is one
//!   row of `curve.csv` (`rollout` = learning rollouts so far). Fig. 9's cost "for a whole game in
//!   each rollout" is the mean over a game's 21 throws.
//! - then (j < N) one *learning rollout*: a target drawn uniformly on the board, meta-parameters
//!   sampled by the learner, the throw, the learner observes its cost. Every rollout counts.
//!
//! The Kuka variant's disturbances act on every throw (learning and game alike): a Gaussian
//! release-timing error, and an upward drift growing linearly from 0 to [`KUKA_DRIFT_M`] over the
//! N rollouts (the game at rollout j sees the drift of rollout j).
//!
//! Seeds: run r draws targets from `derive_seed(seed, STATES, r)`, its learner uses
//! `derive_seed(seed, LEARNER, r)`, learning-throw noise `derive_seed(seed, NOISE, r)` and game
//! noise `derive_seed(seed, GAME_NOISE, r)`. Runs are independent, so running them in parallel
//! cannot change a number.

use super::crkr::{Acceptance, CrkrLearner, CrkrOptions, InitialExample};
use super::rwr::{Rwr, RwrConfig, ShotSet};
use super::{derive_seed, stream, LearnError, Learner};
use crate::sim::darts::{
    around_the_clock, field_centre, DartRobot, DartTask, DartsError, Field, KUKA_DRIFT_M,
};
use crate::sim::Task;
use metaprim_core::crkr::Eviction;
use metaprim_core::Rng;
use rayon::prelude::*;

/// Stream tag of the learning throws' noise (see [`derive_seed`]).
pub const NOISE: u64 = 11;
/// Stream tag of the game throws' noise.
pub const GAME_NOISE: u64 = 12;

/// Distance within which a game throw counts as "reproduced" (the paper's 10 cm for the Kuka).
pub const REPRODUCTION_ACCURACY_M: f64 = 0.10;

/// Which learner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DartAlgo {
    /// Cost-regularized Kernel Regression.
    Crkr,
    /// Reward-weighted regression on 225 RBFs per meta-parameter.
    Rwr,
}

impl DartAlgo {
    /// Name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Crkr => "crkr",
            Self::Rwr => "rwr",
        }
    }
}

/// Exploration scale per meta-parameter `[g (rad), τ, ψ (rad)]`: it multiplies CrKR's σ(s) and
/// is RWR's initial σ (σ₀ = 1 times it), the same for both learners. From the tuning probes in
/// BENCHMARKS.md "Darts". Near the demonstration the impact height moves about 0.6 m per rad of
/// wrist goal and 5 m per unit of τ, the horizontal position 2 m per rad of yaw; with CrKR's
/// σ(s) between √λ ≈ 0.7 and √(1 + λ) ≈ 1.2, one σ of exploration moves the impact 1-2 cm
/// through g, 4-7 cm through ψ and 20-35 cm through τ (0.04-0.07). Smaller g and ψ scales than
/// before (0.05, 0.06) helped a little; a smaller τ scale (0.015, 0.03) was worse: the policy
/// then moves off the demonstration's τ more slowly.
pub const EXPLORATION: [f64; 3] = [0.03, 0.06, 0.03];

/// CrKR's forgetting window on the Kuka, rollouts (see [`CrkrOptions::max_age`]). Under the
/// drift, a throw that was good when it was stored keeps its low cost in the buffer while the
/// same meta-parameters now land higher, so `LocalWorst` eviction rarely replaces it and the
/// policy freezes: without a window the game cost rose again from 1.41 at 250 rollouts to 1.58
/// at 500, and the share of games with every throw within 10 cm in the last 100 rollouts was
/// 0.68. Windows of 100 / 150 / 200 / 300 rollouts gave 0.89 / 0.96 / 0.98 / 0.89 (and game
/// costs 1.38 / 1.35 / 1.36 / 1.42 over the last 100); 50 was too short (0.07). Probes of 4 runs x
/// 500 rollouts, seed 1, in BENCHMARKS.md "Darts".
pub const KUKA_MAX_AGE: u64 = 150;

/// Everything that defines a dart study.
#[derive(Clone, Debug, PartialEq)]
pub struct DartSpec {
    /// The robot.
    pub robot: DartRobot,
    /// The learner.
    pub algo: DartAlgo,
    /// Independent runs.
    pub runs: usize,
    /// Learning rollouts per run.
    pub rollouts: u64,
    /// User seed.
    pub seed: u64,
    /// Rollouts between two games.
    pub eval_every: u64,
    /// CrKR options.
    pub crkr: CrkrOptions,
    /// RWR options.
    pub rwr: RwrConfig,
}

impl DartSpec {
    /// Defaults, chosen by the probes in BENCHMARKS.md "Darts" (WAM, 2 runs x 500 or 1000
    /// rollouts, seeds 1 and 7; the numbers below are game costs at 500 rollouts):
    /// - CrKR: λ 0.5 (the paper's), bandwidth 0.15 m on the board, **capacity 50** with
    ///   `LocalWorst { k: 8 }` eviction, exploration [`EXPLORATION`]. The capacity matters most:
    ///   at 1000 (nothing is evicted within a study) the game cost was 1.61 at 500 rollouts, at
    ///   100 it was 1.14, at 50 1.12 — the mean policy is a cost-weighted average of the buffer,
    ///   and a small buffer forgets the demonstration's early, poorly aimed throws sooner.
    ///   `Oldest` eviction is worse (1.53): it also forgets the good throws. The Kuka adds a
    ///   forgetting window of [`KUKA_MAX_AGE`] rollouts against its drift.
    /// - RWR: 225 RBFs (15 x 15 grid), β 100 on costs normalised over the regression set (a
    ///   throw to the floor costs ~30, so at β 10 every throw on the board weighed about the
    ///   same and RWR barely moved: 1.97 after 1000 rollouts; at β 100 it reaches 1.22), ridge 1
    ///   toward the current weights, the same exploration as CrKR.
    pub fn new(robot: DartRobot, algo: DartAlgo, runs: usize, rollouts: u64, seed: u64) -> Self {
        Self {
            robot,
            algo,
            runs,
            rollouts,
            seed,
            eval_every: 10,
            crkr: CrkrOptions {
                bandwidths: vec![0.15, 0.15],
                lambda: 0.5,
                capacity: 50,
                eviction: Eviction::LocalWorst { k: 8 },
                acceptance: Acceptance::All,
                exploration_scale: EXPLORATION.to_vec(),
                max_age: (robot == DartRobot::Kuka).then_some(KUKA_MAX_AGE),
                ..CrkrOptions::default()
            },
            rwr: RwrConfig {
                sigma0: 1.0,
                sigma_scale: EXPLORATION.to_vec(),
                sigma_decay: 0.99,
                sigma_min: 0.1,
                update_every: 20,
                beta: 100.0,
                ridge: 1.0,
                shots: ShotSet::Window(400),
                rbf_width: 1.0,
                grid_nodes: 15,
            },
        }
    }
}

/// One throw of a game.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GameThrow {
    /// Learning rollouts done before this game.
    pub rollout: u64,
    /// The field aimed at.
    pub target: Field,
    /// The throw's cost.
    pub cost: f64,
    /// The field hit.
    pub hit: Field,
    /// Distance from the field's centre, m.
    pub error_m: f64,
}

/// One run's record.
#[derive(Clone, Debug, PartialEq)]
pub struct DartRun {
    /// Cost of every learning rollout, in order.
    pub rollout_costs: Vec<f64>,
    /// Game throws, 21 per game, games in order.
    pub games: Vec<GameThrow>,
    /// Simulation steps taken (learning and games).
    pub steps: u64,
}

impl DartRun {
    /// Per game: (rollout, mean cost, fields hit, all within the reproduction accuracy).
    pub fn game_summaries(&self) -> Vec<(u64, f64, usize, bool)> {
        self.games
            .chunks(21)
            .map(|g| {
                let cost = g.iter().map(|t| t.cost).sum::<f64>() / g.len() as f64;
                let hits = g.iter().filter(|t| t.hit == t.target).count();
                let within = g.iter().all(|t| t.error_m <= REPRODUCTION_ACCURACY_M);
                (g[0].rollout, cost, hits, within)
            })
            .collect()
    }

    /// The first game's rollout at which every field was hit (`None` if no game did).
    pub fn rollouts_until_all_fields(&self) -> Option<u64> {
        self.game_summaries()
            .into_iter()
            .find(|g| g.2 == 21)
            .map(|g| g.0)
    }

    /// The first game's rollout at which every throw landed within
    /// [`REPRODUCTION_ACCURACY_M`] of its field's centre.
    pub fn rollouts_until_all_within(&self) -> Option<u64> {
        self.game_summaries().into_iter().find(|g| g.3).map(|g| g.0)
    }
}

/// The result of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct DartStudy {
    /// What was run.
    pub spec: DartSpec,
    /// The initial example (s⁰, γ⁰, C⁰): the demonstration's own throw.
    pub initial: InitialExample,
    /// One record per run.
    pub runs: Vec<DartRun>,
}

fn task_err(e: DartsError) -> LearnError {
    LearnError::BadConfig(e.to_string())
}

/// The initial example: the DMP's reproduction of the demonstration (γ⁰ = (g_demo, 1, 0)) and the
/// board point it hits as s⁰, so C⁰ = τ = 1.
pub fn initial_example(robot: DartRobot) -> Result<InitialExample, LearnError> {
    let mut task = DartTask::new(robot, 0).map_err(task_err)?;
    let g0 = task.primitive().demo_meta();
    let (t, _) = task
        .throw_with(g0, Default::default(), 0)
        .map_err(task_err)?;
    let s0 = t.impact.to_vec();
    Ok(InitialExample {
        cost: crate::sim::darts::dart_cost(t.impact, t.impact, t.meta[1]),
        state: s0,
        meta: g0.to_vec(),
    })
}

/// Builds the learner of run `run`.
pub fn make_learner(
    spec: &DartSpec,
    init: &InitialExample,
    bounds: &[(f64, f64)],
    run: u64,
) -> Result<Box<dyn Learner>, LearnError> {
    let seed = derive_seed(spec.seed, stream::LEARNER, run);
    Ok(match spec.algo {
        DartAlgo::Crkr => Box::new(CrkrLearner::<f64>::new(&spec.crkr, init, seed)?),
        DartAlgo::Rwr => Box::new(Rwr::new(spec.rwr.clone(), bounds, &init.meta, seed)?),
    })
}

/// Runs one learning run (see the module docs); `progress` gets 1 per learning rollout.
pub fn run_one(
    spec: &DartSpec,
    init: &InitialExample,
    run: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<DartRun, LearnError> {
    let mut task =
        DartTask::new(spec.robot, derive_seed(spec.seed, NOISE, run)).map_err(task_err)?;
    let mut learner = make_learner(spec, init, task.state_bounds(), run)?;
    let mut states = Rng::new(derive_seed(spec.seed, stream::STATES, run));
    let mut game_rng = Rng::new(derive_seed(spec.seed, GAME_NOISE, run));
    let n = spec.rollouts;
    let every = spec.eval_every.max(1);
    let mut out = DartRun {
        rollout_costs: Vec::with_capacity(n as usize),
        games: Vec::new(),
        steps: 0,
    };
    let mut state = [0.0; 2];
    let mut meta = [0.0; 3];
    for j in 0..=n {
        if spec.robot == DartRobot::Kuka {
            task.set_drift(KUKA_DRIFT_M * j as f64 / n.max(1) as f64);
        }
        if j % every == 0 || j == n {
            for field in around_the_clock() {
                let c = field_centre(field);
                learner.predict(&c, &mut meta)?;
                task.reset(&c)?;
                let noise = task.draw_noise(&mut game_rng);
                let (t, _) = task.throw_with(meta, noise, 0).map_err(task_err)?;
                out.steps += t.steps as u64;
                out.games.push(GameThrow {
                    rollout: j,
                    target: field,
                    cost: t.cost,
                    hit: t.field,
                    error_m: (t.impact[0] - c[0]).hypot(t.impact[1] - c[1]),
                });
            }
        }
        if j == n {
            break;
        }
        task.draw_state(&mut states, &mut state);
        learner.sample(&state, &mut meta)?;
        task.reset(&state)?;
        let o = task.run(&meta)?;
        out.steps += task.last_throw().map_or(0, |t| t.steps as u64);
        learner.observe(&state, &meta, &o)?;
        out.rollout_costs.push(o.cost);
        progress(1);
    }
    Ok(out)
}

/// Runs a study: R runs in parallel (rayon).
pub fn run_study(
    spec: &DartSpec,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<DartStudy, LearnError> {
    if spec.runs == 0 || spec.rollouts == 0 {
        return Err(LearnError::BadConfig(
            "runs and rollouts must be > 0".into(),
        ));
    }
    let init = initial_example(spec.robot)?;
    let runs: Result<Vec<_>, LearnError> = (0..spec.runs as u64)
        .into_par_iter()
        .map(|r| run_one(spec, &init, r, progress))
        .collect();
    Ok(DartStudy {
        spec: spec.clone(),
        initial: init,
        runs: runs?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn game_costs(spec: &DartSpec) -> Vec<f64> {
        let init = initial_example(spec.robot).unwrap();
        let run = run_one(spec, &init, 0, &|_| {}).unwrap();
        assert_eq!(run.rollout_costs.len() as u64, spec.rollouts);
        run.game_summaries().iter().map(|g| g.1).collect()
    }

    /// A reduced Fig. 9 on the WAM: 100 rollouts, games at 0, 50 and 100. CrKR's game cost falls
    /// by at least 20 % (measured with the defaults: 2.05 → 1.61 at 50 and 1.45 at 100, seed 3),
    /// and RWR's 225-RBF policy is worse than CrKR's at equal rollouts (2.05 → 2.05, 1.95).
    #[test]
    fn crkr_learns_to_throw_and_beats_rwr() {
        let mut spec = DartSpec::new(DartRobot::Wam, DartAlgo::Crkr, 1, 100, 3);
        spec.eval_every = 50;
        let c = game_costs(&spec);
        assert_eq!(c.len(), 3);
        let late = 0.5 * (c[1] + c[2]);
        assert!(late <= 0.8 * c[0], "CrKR game costs {c:?}");
        spec.algo = DartAlgo::Rwr;
        let r = game_costs(&spec);
        // Both start from the demonstration's policy (RWR's normalised RBFs up to rounding).
        assert!((r[0] - c[0]).abs() < 1e-9, "{r:?} vs {c:?}");
        assert!(0.5 * (r[1] + r[2]) > late, "RWR {r:?} vs CrKR {c:?}");
    }

    /// The Kuka variant, reduced: 150 rollouts with the release noise and the whole drift
    /// (11.3 cm upward over the 150), games every 50, and a forgetting window short enough to
    /// act within the run (60 rollouts): CrKR still lowers the game cost by a fifth. The CBi
    /// (hand release), 100 rollouts: its game cost falls by 15 %.
    #[test]
    fn crkr_copes_with_the_kukas_noise_and_drift_and_the_cbis_release() {
        let mut spec = DartSpec::new(DartRobot::Kuka, DartAlgo::Crkr, 1, 150, 2);
        spec.eval_every = 50;
        spec.crkr.max_age = Some(60);
        let init = initial_example(spec.robot).unwrap();
        let run = run_one(&spec, &init, 0, &|_| {}).unwrap();
        let k: Vec<f64> = run.game_summaries().iter().map(|g| g.1).collect();
        // Measured (seed 2): 2.13, 1.92, 1.73, 1.55 (without the window 1.56 and 1.53 at the
        // end: the window does act).
        assert!(0.5 * (k[2] + k[3]) <= 0.8 * k[0], "Kuka game costs {k:?}");
        let mut spec = DartSpec::new(DartRobot::Cbi, DartAlgo::Crkr, 1, 100, 2);
        spec.eval_every = 50;
        let c = game_costs(&spec);
        // Measured: 1.89, 1.83, 1.52.
        assert!(c[2] <= 0.85 * c[0], "CBi game costs {c:?}");
    }
}
