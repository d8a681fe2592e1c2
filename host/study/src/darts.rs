//! The study side of robot dart throwing (paper sec. 3.2, Fig. 9): the evaluation game, the
//! result files, and the learners' tuned defaults.
//!
//! Evaluation: every `eval_every` rollouts (and at the last) a *game* of Around the Clock with
//! the mean policy: one throw at the centre of each field in order (1..20, then the bull). Fig.
//! 9's cost "for a whole game in each rollout" is the mean over a game's 21 throws. Game throws
//! draw their noise from their own generator and are never learned from.
//!
//! Files:
//! - `curve.csv`: header `algo,run,rollout,target,cost,hit_field`, one row per game throw: the
//!   learning rollouts done before the game, the field aimed at and the field hit as codes
//!   (1..20, 25 the bull, 0 a miss), the throw's cost `10 ||d − s|| + τ`.
//! - `summary.json`: `algo`, `task`, `robot`, `seed`, `parameters` (`runs`, `rollouts`,
//!   `eval_every`, `learner`: the chosen learner's options), `initial_example`, and `runs`: per
//!   run `cost_first_100` / `cost_last_100` (mean game cost over the games in the first / last
//!   100 rollouts), `rollout_cost_first_100` / `rollout_cost_last_100` (mean cost of the
//!   learning rollouts themselves), `rollouts_until_all_fields` (the first game hitting every
//!   field, null if none) and `rollouts_until_all_within_10cm`, `error_m_first_100` /
//!   `error_m_last_100` (mean distance of a game throw from its field's centre, m: the cost
//!   without τ), `games_all_within_10cm_last_100` (the share of the last 100 rollouts' games in
//!   which every throw landed within 10 cm: how *reliably* the robot hits, the Kuka's
//!   criterion), `games_all_within_10cm_after_first` (the same share over the games from the
//!   first all-within-10-cm game on, null if none: whether it *stays* reliable once it got there),
//!   `throws_within_10cm_last_100` (the share of single game throws in the last 100 rollouts
//!   within 10 cm: the paper's Kuka sentence read per throw, beside the all-21 measure) and
//!   `simulation_steps`; plus `mean` over runs of the costs, errors and shares, the
//!   `median` of the two rollout counts, and `simulation_steps`.
//!
//! Seeds: run r's learning-throw noise comes from `(seed, NOISE, r)`, its game noise from
//! `(seed, GAME_NOISE, r)` (see [`crate`] for the rest).

use crate::files::median_shots;
use crate::{every_points, Evaluation, Protocol, RunRecord, StudyRecord};
use metaprim_core::crkr::Eviction;
use metaprim_episode::derive_seed;
use metaprim_learners::ccmaes::CcmaesConfig;
use metaprim_learners::creps::CrepsConfig;
use metaprim_learners::crkr::{Acceptance, CrkrOptions};
use metaprim_learners::rwr::{RwrConfig, ShotSet};
use metaprim_learners::{Algo, LearnError, Learner, LearnerSpec, Scalar};
use metaprim_tasks::darts::{
    around_the_clock, field_centre, DartRobot, DartSetup, DartTask, DartsError, Field, SecondMeta,
};
use metaprim_tasks::Task;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Stream tag of the learning throws' noise (see [`derive_seed`]).
pub const NOISE: u64 = 11;
/// Stream tag of the game throws' noise.
pub const GAME_NOISE: u64 = 12;

/// Distance within which a game throw counts as "reproduced" (the paper's 10 cm for the Kuka).
pub const REPRODUCTION_ACCURACY_M: f64 = 0.10;

/// Exploration scale per meta-parameter `[g (rad), τ, ψ (rad)]`: it multiplies CrKR's σ(s) and
/// is RWR's initial σ (σ₀ = 1 times it), the same for both learners. From the tuning probes in
/// BENCHMARKS.md "Darts". Near the demonstration the impact height moves about 0.6 m per rad of
/// wrist goal and 5 m per unit of τ, the horizontal position 2 m per rad of yaw; with CrKR's
/// σ(s) between √λ ≈ 0.7 and √(1 + λ) ≈ 1.2, one σ of exploration moves the impact 1-2 cm
/// through g, 4-7 cm through ψ and 20-35 cm through τ (0.04-0.07). Smaller g and ψ scales than
/// before (0.05, 0.06) helped a little; a smaller τ scale (0.015, 0.03) was worse: the policy
/// then moves off the demonstration's τ more slowly.
pub const EXPLORATION: [f64; 3] = [0.03, 0.06, 0.03];

/// Exploration scale of the paper's Kuka, `[g (rad), Δt_release (s), ψ (rad)]`: g and ψ as in
/// [`EXPLORATION`]; near the nominal release a millisecond moves the impact 1.4-2.3 cm
/// vertically (later is higher, up to a peak of +2 cm above the bull near +15 ms, so the upper
/// board is reached through g). Probes of 4 runs x 260 rollouts, seed 1 (share of the last 100
/// rollouts' games with every throw within 10 cm): release scales 2 / 4 / 6 / 8 ms gave 0.16 /
/// 0.32 / 0.20 / 0.14; with 4 ms, g at 0.015 or ψ at 0.05 changed little (0.30, 0.18), a
/// forgetting window of 100 gave 0.43 and 250 gave 0.20 (BENCHMARKS.md, issue 13).
pub const EXPLORATION_RELEASE: [f64; 3] = [0.03, 0.004, 0.03];

/// The exploration scale of `robot`'s meta-parameters.
pub fn exploration(robot: DartRobot) -> [f64; 3] {
    match robot.second_meta() {
        SecondMeta::TimeScale => EXPLORATION,
        SecondMeta::ReleaseOffset => EXPLORATION_RELEASE,
    }
}

/// CrKR's forgetting window on the Kuka, rollouts (see [`CrkrOptions::max_age`]). Under the
/// drift, a throw that was good when it was stored keeps its low cost in the buffer while the
/// same meta-parameters now land higher, so `LocalWorst` eviction rarely replaces it and the
/// policy freezes: without a window the game cost rose again from 1.41 at 250 rollouts to 1.58
/// at 500, and the share of games with every throw within 10 cm in the last 100 rollouts was
/// 0.68. Windows of 100 / 150 / 200 / 300 rollouts gave 0.89 / 0.96 / 0.98 / 0.89 (and game
/// costs 1.38 / 1.35 / 1.36 / 1.42 over the last 100); 50 was too short (0.07). Probes of 4 runs x
/// 500 rollouts, seed 1, on what is now `kuka-speed`, in BENCHMARKS.md "Darts"; the paper's Kuka
/// uses the same window (10 runs x 500: 0.62 against 0.18 without it, BENCHMARKS.md "Issue 13").
pub const KUKA_MAX_AGE: u64 = 150;

/// The task of run `run` of a study with seed `seed` on `setup`.
pub fn study_task(
    setup: DartSetup,
    seed: u64,
    run: u64,
    eval_every: u64,
) -> Result<DartTask, DartsError> {
    DartTask::with_setup(
        setup,
        derive_seed(seed, NOISE, run),
        derive_seed(seed, GAME_NOISE, run),
        eval_every,
    )
}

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
/// - C-REPS: the defaults of [`CrepsConfig`] (ε 2, window 100, an update every 25 rollouts,
///   quadratic features of the board position) with σ₀ = 1 times the same exploration.
/// - C-CMA-ES: the defaults of [`CcmaesConfig`] (BOLeRo's population for 3 meta-parameters
///   over 2 state dimensions, 24; quadratic features) with σ₀ = 1 times the same exploration.
pub fn learner_defaults(robot: DartRobot) -> LearnerSpec {
    let exploration = exploration(robot).to_vec();
    LearnerSpec {
        algo: Algo::Crkr,
        scalar: Scalar::F64,
        cv: false,
        crkr: CrkrOptions {
            bandwidths: vec![0.15, 0.15],
            lambda: 0.5,
            capacity: 50,
            eviction: Eviction::LocalWorst { k: 8 },
            acceptance: Acceptance::All,
            exploration_scale: exploration.clone(),
            max_age: robot.is_kuka().then_some(KUKA_MAX_AGE),
            ..CrkrOptions::default()
        },
        rwr: RwrConfig {
            sigma0: 1.0,
            sigma_scale: exploration.clone(),
            sigma_decay: 0.99,
            sigma_min: 0.1,
            update_every: 20,
            beta: 100.0,
            ridge: 1.0,
            shots: ShotSet::Window(400),
            rbf_width: 1.0,
            grid_nodes: 15,
        },
        creps: CrepsConfig {
            sigma_scale: exploration.clone(),
            ..CrepsConfig::default()
        },
        ccmaes: CcmaesConfig {
            sigma_scale: exploration,
            ..CcmaesConfig::default()
        },
        ..LearnerSpec::own_defaults(Algo::Crkr)
    }
}

/// One throw of a game.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// One game of Around the Clock: 21 throws, fields in order.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DartGame(pub Vec<GameThrow>);

impl DartGame {
    /// (rollout, mean cost, fields hit, every throw within the reproduction accuracy).
    pub fn summary(&self) -> (u64, f64, usize, bool) {
        let g = &self.0;
        let cost = g.iter().map(|t| t.cost).sum::<f64>() / g.len().max(1) as f64;
        let hits = g.iter().filter(|t| t.hit == t.target).count();
        let within = g.iter().all(|t| t.error_m <= REPRODUCTION_ACCURACY_M);
        (g.first().map_or(0, |t| t.rollout), cost, hits, within)
    }
}

impl Evaluation for DartGame {
    const CURVE_HEADER: &'static str = "algo,run,rollout,target,cost,hit_field";
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String) {
        for t in &self.0 {
            let _ = writeln!(
                out,
                "{algo},{run},{},{},{:e},{}",
                t.rollout,
                t.target.code(),
                t.cost,
                t.hit.code()
            );
        }
    }
}

/// Plays one game with `policy`'s mean after `rollout` learning rollouts.
pub fn play_game(
    task: &mut DartTask,
    policy: &mut dyn Learner,
    rollout: u64,
) -> Result<DartGame, LearnError> {
    let mut meta = [0.0; 3];
    let mut game = Vec::with_capacity(21);
    for field in around_the_clock() {
        let c = field_centre(field);
        policy.predict(&c, &mut meta)?;
        let t = task.throw_at(&c, &meta, true)?;
        game.push(GameThrow {
            rollout,
            target: field,
            cost: t.cost,
            hit: t.field,
            error_m: (t.impact[0] - c[0]).hypot(t.impact[1] - c[1]),
        });
    }
    Ok(DartGame(game))
}

/// The first game's rollout at which every field was hit (`None` if no game did).
pub fn rollouts_until_all_fields(run: &RunRecord<DartGame>) -> Option<u64> {
    run.evals
        .iter()
        .map(|(_, g)| g.summary())
        .find(|g| g.2 == 21)
        .map(|g| g.0)
}

/// The first game's rollout at which every throw landed within [`REPRODUCTION_ACCURACY_M`] of
/// its field's centre.
pub fn rollouts_until_all_within(run: &RunRecord<DartGame>) -> Option<u64> {
    run.evals
        .iter()
        .map(|(_, g)| g.summary())
        .find(|g| g.3)
        .map(|g| g.0)
}

/// The share of the games from the first one with every throw within
/// [`REPRODUCTION_ACCURACY_M`] on (that one included) that have every throw within it: how
/// *reliably* the robot keeps hitting once it first did (`None` if no game did).
pub fn reliability_after_first_within(run: &RunRecord<DartGame>) -> Option<f64> {
    let within: Vec<bool> = run.evals.iter().map(|(_, g)| g.summary().3).collect();
    let first = within.iter().position(|&w| w)?;
    mean(within[first..].iter().map(|&w| if w { 1.0 } else { 0.0 }))
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Per run: game cost first 100, last 100; rollout cost first 100, last 100; game throw error
/// first 100, last 100; share of the last 100's games with every throw within 10 cm; share of
/// the last 100's single game throws within 10 cm (the paper's sentence read per throw).
fn windows(run: &RunRecord<DartGame>, n: u64) -> [Option<f64>; 8] {
    let games: Vec<_> = run.evals.iter().map(|(_, g)| g.summary()).collect();
    let lo = n.saturating_sub(100);
    let err = |keep: &dyn Fn(u64) -> bool| {
        mean(
            run.evals
                .iter()
                .flat_map(|(_, g)| &g.0)
                .filter(|t| keep(t.rollout))
                .map(|t| t.error_m),
        )
    };
    [
        mean(games.iter().filter(|g| g.0 <= 100).map(|g| g.1)),
        mean(games.iter().filter(|g| g.0 >= lo).map(|g| g.1)),
        mean(run.episode_costs.first().iter().copied()),
        mean(run.episode_costs.last()),
        err(&|r| r <= 100),
        err(&|r| r >= lo),
        mean(
            games
                .iter()
                .filter(|g| g.0 >= lo)
                .map(|g| if g.3 { 1.0 } else { 0.0 }),
        ),
        mean(
            run.evals
                .iter()
                .flat_map(|(_, g)| &g.0)
                .filter(|t| t.rollout >= lo)
                .map(|t| f64::from(u8::from(t.error_m <= REPRODUCTION_ACCURACY_M))),
        ),
    ]
}

/// The summary as JSON (fields: see the module docs).
pub fn summary_json(task: &DartTask, st: &StudyRecord<DartGame>) -> Value {
    let sp = &st.spec;
    let w: Vec<[Option<f64>; 8]> = st.runs.iter().map(|r| windows(r, sp.episodes)).collect();
    let all: Vec<Option<u64>> = st.runs.iter().map(rollouts_until_all_fields).collect();
    let within: Vec<Option<u64>> = st.runs.iter().map(rollouts_until_all_within).collect();
    let after: Vec<Option<f64>> = st.runs.iter().map(reliability_after_first_within).collect();
    let init = &task.demonstrations()[0];
    let runs: Vec<Value> = st
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            json!({
                "run": i,
                "cost_first_100": w[i][0],
                "cost_last_100": w[i][1],
                "rollout_cost_first_100": w[i][2],
                "rollout_cost_last_100": w[i][3],
                "rollouts_until_all_fields": all[i],
                "rollouts_until_all_within_10cm": within[i],
                "error_m_first_100": w[i][4],
                "error_m_last_100": w[i][5],
                "games_all_within_10cm_last_100": w[i][6],
                "games_all_within_10cm_after_first": after[i],
                "throws_within_10cm_last_100": w[i][7],
                "simulation_steps": r.steps,
            })
        })
        .collect();
    let m = |k: usize| mean(w.iter().filter_map(|x| x[k]));
    json!({
        "algo": st.label,
        "task": "darts",
        "robot": task.setup().robot.name(),
        "seed": sp.seed,
        "parameters": {
            "runs": sp.runs,
            "rollouts": sp.episodes,
            "eval_every": task.eval_every(),
            "learner": sp.learner.to_json(),
        },
        "initial_example": {
            "state": init.state,
            "meta": init.meta,
            "cost": init.cost,
        },
        "runs": runs,
        "mean": {
            "cost_first_100": m(0),
            "cost_last_100": m(1),
            "rollout_cost_first_100": m(2),
            "rollout_cost_last_100": m(3),
            "error_m_first_100": m(4),
            "error_m_last_100": m(5),
            "games_all_within_10cm_last_100": m(6),
            "games_all_within_10cm_after_first": mean(after.iter().flatten().copied()),
            "throws_within_10cm_last_100": m(7),
        },
        "median": {
            "rollouts_until_all_fields": median_shots(&all),
            "rollouts_until_all_within_10cm": median_shots(&within),
        },
        "simulation_steps": st.runs.iter().map(|r| r.steps).sum::<u64>(),
    })
}

impl Protocol for DartTask {
    type Eval = DartGame;

    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        every_points(episodes, self.eval_every())
    }
    fn evaluate(&mut self, policy: &mut dyn Learner, episode: u64) -> Result<DartGame, LearnError> {
        play_game(self, policy, episode)
    }
    fn summary(&self, st: &StudyRecord<DartGame>) -> Value {
        summary_json(self, st)
    }
}

/// The darts' tuning objective ([`crate::objective`]): the mean game cost over the evaluation
/// games (and runs), Fig. 9's curve averaged: every game has the same 21 throws in
/// `curve.csv`, so it is the mean of the `cost` column.
pub fn objective(curve_csv: &str) -> Result<f64, crate::objective::ObjectiveError> {
    use crate::objective::{csv_column, mean};
    mean(&csv_column(curve_csv, "curve.csv", "cost")?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{in_process, run_study, StudySpec};

    /// The per-game mean costs of run 0 of a one-run study.
    fn game_costs(robot: DartRobot, spec: LearnerSpec, rollouts: u64, seed: u64) -> Vec<f64> {
        let setup = DartSetup::new(robot).unwrap();
        let make_task = move |r: u64| -> Result<DartTask, LearnError> {
            study_task(setup.clone(), seed, r, 50)
                .map_err(|_| LearnError::Task(metaprim_tasks::TaskError::Setup))
        };
        let study = StudySpec {
            runs: 1,
            episodes: rollouts,
            seed,
            learner: spec,
            label: None,
            settings: Default::default(),
        };
        let learners = in_process(seed, &make_task);
        let st = run_study(&study, &make_task, &learners, &|_| {}).unwrap();
        assert_eq!(st.runs[0].episode_costs.count(), rollouts);
        st.runs[0]
            .evals
            .iter()
            .map(|(_, g)| g.summary().1)
            .collect()
    }

    /// A reduced Fig. 9 on the WAM: 100 rollouts, games at 0, 50 and 100. CrKR's game cost falls
    /// by at least 20 % (measured with the defaults: 2.05 → 1.61 at 50 and 1.45 at 100, seed 3),
    /// and RWR's 225-RBF policy is worse than CrKR's at equal rollouts (2.05 → 2.05, 1.95).
    #[test]
    fn crkr_learns_to_throw_and_beats_rwr() {
        let spec = learner_defaults(DartRobot::Wam);
        let c = game_costs(DartRobot::Wam, spec.clone(), 100, 3);
        assert_eq!(c.len(), 3);
        let late = 0.5 * (c[1] + c[2]);
        assert!(late <= 0.8 * c[0], "CrKR game costs {c:?}");
        let rwr = LearnerSpec {
            algo: Algo::Rwr,
            ..spec
        };
        let r = game_costs(DartRobot::Wam, rwr, 100, 3);
        // Both start from the demonstration's policy (RWR's normalised RBFs up to rounding).
        assert!((r[0] - c[0]).abs() < 1e-9, "{r:?} vs {c:?}");
        assert!(0.5 * (r[1] + r[2]) > late, "RWR {r:?} vs CrKR {c:?}");
    }

    /// The per-throw share of the last 100 rollouts counts single throws (the paper's Kuka
    /// sentence), where the all-21 share counts whole games: one game at rollout 50 (outside
    /// the last 100 of 200), two at 150 and 200 with 20 and 21 throws of 21 within 10 cm.
    #[test]
    fn the_per_throw_share_counts_single_throws_of_the_last_100_rollouts() {
        let game = |rollout, misses: usize| {
            DartGame(
                around_the_clock()
                    .into_iter()
                    .enumerate()
                    .map(|(i, f)| GameThrow {
                        rollout,
                        target: f,
                        cost: 1.0,
                        hit: f,
                        error_m: if i < misses { 0.2 } else { 0.05 },
                    })
                    .collect(),
            )
        };
        let run = RunRecord {
            evals: vec![(50, game(50, 21)), (150, game(150, 1)), (200, game(200, 0))],
            episode_costs: {
                let mut c = crate::EpisodeCosts::default();
                (0..200).for_each(|_| c.push(1.0));
                c
            },
            steps: 0,
        };
        let w = windows(&run, 200);
        assert_eq!(w[6], Some(0.5), "games all within");
        assert_eq!(w[7], Some(41.0 / 42.0), "single throws within");
    }

    /// The Kuka, reduced: 150 rollouts with the release noise and the whole drift (11.3 cm
    /// upward over the 150), games every 50, and a forgetting window short enough to act within
    /// the run (60 rollouts). Both the paper's Kuka (release timing) and `kuka-speed` (τ)
    /// lower the game cost by a fifth. The CBi (hand release), 100 rollouts: its game cost
    /// falls by 15 %.
    #[test]
    fn crkr_copes_with_the_kukas_noise_and_drift_and_the_cbis_release() {
        let kuka = |robot| {
            let mut spec = learner_defaults(robot);
            spec.crkr.max_age = Some(60);
            let k = game_costs(robot, spec, 150, 2);
            0.5 * (k[2] + k[3]) / k[0]
        };
        // Measured (seed 2): 2.13, 1.92, 1.73, 1.55 (without the window 1.56 and 1.53 at the
        // end: the window does act).
        let speed = kuka(DartRobot::KukaSpeed);
        assert!(speed <= 0.8, "kuka-speed: {speed}");
        // Measured (seed 2): the mean of the last two games is 0.80 of the first's.
        let paper = kuka(DartRobot::Kuka);
        assert!(paper <= 0.85, "kuka: {paper}");
        let c = game_costs(DartRobot::Cbi, learner_defaults(DartRobot::Cbi), 100, 2);
        // Measured: 1.89, 1.83, 1.52.
        assert!(c[2] <= 0.85 * c[0], "CBi game costs {c:?}");
    }
}
