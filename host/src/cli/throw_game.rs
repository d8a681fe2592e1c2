//! `metaprim throw-game`: the ball-throwing game of paper sec. 3.4 (Fig. 17-20): a strategy level
//! (policy iteration on the score MDP over CrKR's uncertainty) over a behaviour level (CrKR on
//! the initial velocities), R independent runs of G games each.
//!
//! Run r's behaviour learner is seeded with `derive_seed(seed, LEARNER, r)`; the simulation is
//! deterministic, so a run depends on the seed and r only, and running the runs in parallel (any
//! `--threads`) writes the same bytes.
//!
//! Files in `--out DIR` (written atomically; nothing time-dependent):
//! - `curve.csv`, one row per throw: `run,game,throw,score_before,behaviour,outcome,cost`
//!   (`behaviour` 1..3 = the target aimed at, `outcome` 1..3 = the target hit or 0 = a miss;
//!   `throw` counts within the game, from 0);
//! - `games.csv`, one row per game: `run,game,final_score,throws,busted` (`busted` 0/1; a bust
//!   scores −10);
//! - `probs.csv`, the transition matrix each decision used: `run,throw,behaviour,outcome,p` with
//!   `throw` counted over the run's games, from 0, and `outcome` 1..3 or 0 = miss;
//! - `summary.json` (`summary`).
//!
//! With `--via`, each run's CrKR policy lives on a board (sample, observe and the strategy's
//! mean and variance per behaviour, a Predict request, all through the [`Learner`] trait:
//! [`LearnerBehaviour`]); the files are those of `--scalar f32` in process, byte for byte. The
//! board link's traffic per throw goes to stderr.
//!
//! [`Learner`]: metaprim_learners::Learner

use super::args::{with_threads, BoardArgs, StudyArgs};
use clap::{Args, ValueEnum};
use core::fmt::Write as _;
use metaprim_learners::remote::{Boards, RemoteCrkr};
use metaprim_learners::{derive_seed, stream, Scalar};
use metaprim_link::Via;
use metaprim_study::files as report;
use metaprim_study::throw_game::game;
use metaprim_study::throw_game::game::{
    CrkrBehaviourOptions, GameRecord, LearnerBehaviour, MissModel, Player, PlayerConfig,
    ThrowRecord,
};
use metaprim_tasks::throw_game::biorob::BiorobSim;
use metaprim_tasks::throw_game::thrower::Thrower;
use metaprim_tasks::throw_game::ThrowGameSim;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Largest `--games` per run.
pub const MAX_GAMES: usize = 1000;
/// Largest `--miss-window`.
pub const MAX_MISS_WINDOW: usize = 10_000;

/// The behaviour level's robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ThrowRobot {
    /// The point-mass simulation of sec. 3.4.3.
    Sim,
    /// The BioRob arm of sec. 3.4.4 (rapier2d, with its reproducibility noise).
    Biorob,
}

/// `--miss-model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MissArg {
    /// [`MissModel::Importance`].
    Importance,
    /// [`MissModel::Laplace`].
    Laplace,
}

/// Options of `metaprim throw-game`.
#[derive(Args, Debug, Clone)]
pub struct ThrowGameArgs {
    /// The behaviour level.
    #[arg(long, value_enum, default_value = "sim")]
    pub robot: ThrowRobot,
    /// Runs, seed, threads.
    #[command(flatten)]
    pub study: StudyArgs,
    /// Games per run.
    #[arg(long, default_value_t = 10)]
    pub games: usize,
    /// Recent throws the miss rate is estimated from [default: the player's].
    #[arg(long)]
    pub miss_window: Option<usize>,
    /// The miss-rate estimator: importance (every behaviour's throws, weighed by the current
    /// policy) or laplace (a behaviour's own throws).
    #[arg(long, value_enum, default_value = "importance")]
    pub miss_model: MissArg,
    /// Do not give a throw that hit another target to that target's behaviour.
    #[arg(long)]
    pub no_relabel: bool,
    /// Measure the hit outcomes from the throws too (importance-sampled, blended with the
    /// overlap integral's), not the overlap integral alone.
    #[arg(long)]
    pub measured_hits: bool,
    /// CrKR kernel bandwidth on the target centre, in m [default: the behaviour level's].
    #[arg(long)]
    pub bandwidth: Option<f64>,
    /// CrKR buffer capacity, 2 to 4096 [default: the behaviour level's].
    #[arg(long)]
    pub capacity: Option<usize>,
    /// CrKR exploration scale (m/s per unit of σ) [default: the behaviour level's].
    #[arg(long)]
    pub exploration_scale: Option<f64>,
    /// CrKR λ [default: the behaviour level's].
    #[arg(long)]
    pub lambda: Option<f64>,
    /// CrKR scalar type (default f64; f32 is the board's, and the default with --via).
    #[arg(long, value_enum)]
    pub scalar: Option<Scalar>,
    /// The board link.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long, default_value = "throw-game-out")]
    pub out: PathBuf,
}

/// One run: its games with their throws, and the transition matrix after the last game.
struct RunResult {
    games: Vec<(GameRecord, Vec<ThrowRecord>)>,
    final_intended: [f64; 3],
}

/// The behaviour level's options: its defaults, overridden by the flags given.
pub fn behaviour_options(a: &ThrowGameArgs) -> Result<CrkrBehaviourOptions, String> {
    let mut o = match a.robot {
        ThrowRobot::Sim => CrkrBehaviourOptions::default(),
        ThrowRobot::Biorob => CrkrBehaviourOptions::biorob(),
    };
    let pos = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!("{name} must be a positive finite number, got {v}"))
        }
    };
    if let Some(h) = a.bandwidth {
        o.bandwidth_m = pos("--bandwidth", h)?;
    }
    if let Some(x) = a.exploration_scale {
        o.exploration_scale = pos("--exploration-scale", x)?;
    }
    if let Some(l) = a.lambda {
        o.lambda = pos("--lambda", l)?;
    }
    if let Some(c) = a.capacity {
        if !(2..=super::args::MAX_CAPACITY).contains(&c) {
            return Err(format!(
                "--capacity must be between 2 and {}, got {c}",
                super::args::MAX_CAPACITY
            ));
        }
        o.capacity = c;
    }
    Ok(o)
}

/// Validates the options; returns the player's configuration.
pub fn check(a: &ThrowGameArgs) -> Result<PlayerConfig, String> {
    a.study.check()?;
    if !(1..=MAX_GAMES).contains(&a.games) {
        return Err(format!(
            "--games must be between 1 and {MAX_GAMES}, got {}",
            a.games
        ));
    }
    let mut cfg = PlayerConfig::default();
    if let Some(w) = a.miss_window {
        if !(1..=MAX_MISS_WINDOW).contains(&w) {
            return Err(format!(
                "--miss-window must be between 1 and {MAX_MISS_WINDOW}, got {w}"
            ));
        }
        cfg.miss_window = w;
    }
    cfg.miss_model = match a.miss_model {
        MissArg::Importance => MissModel::Importance,
        MissArg::Laplace => MissModel::Laplace,
    };
    cfg.relabel_hits = !a.no_relabel;
    cfg.measured_hits = a.measured_hits;
    Ok(cfg)
}

/// The scalar the behaviour level computes in, after checking the board options against it
/// ([`BoardArgs::check`]: f32 with `--via`, which refuses `--scalar f64`, and a capacity the
/// board holds).
pub fn scalar(a: &ThrowGameArgs, opts: &CrkrBehaviourOptions) -> Result<Scalar, String> {
    let mut spec = metaprim_study::throw_game::learner_defaults();
    spec.crkr = opts.crkr_options();
    spec.scalar = a.scalar.unwrap_or_default();
    a.board.check(&mut spec, a.scalar.is_some())?;
    Ok(spec.scalar)
}

/// Where the runs' behaviour learners live.
enum LearnerAt {
    /// In process, at this scalar.
    InProcess(Scalar),
    /// On boards behind a link.
    Board(Arc<Boards>),
}

/// Seed stream of the BioRob's reproducibility noise, per run (beside [`stream`]'s; a number
/// of its own so it can never coincide with theirs).
const ROBOT_NOISE: u64 = 101;

/// Run `r`'s robot: the deterministic simulation, or the BioRob with its noise seeded by
/// `derive_seed(seed, ROBOT_NOISE, r)`.
fn robot_for(robot: ThrowRobot, seed: u64, r: u64) -> Box<dyn Thrower> {
    match robot {
        ThrowRobot::Sim => Box::new(ThrowGameSim::new()),
        ThrowRobot::Biorob => Box::new(BiorobSim::new(derive_seed(seed, ROBOT_NOISE, r))),
    }
}

/// Run `r`'s behaviour learner, seeded with `derive_seed(seed, LEARNER, r)` in process or on a
/// board alike.
fn learner_for(
    at: &LearnerAt,
    sim: &dyn Thrower,
    opts: &CrkrBehaviourOptions,
    seed: u64,
    r: u64,
) -> Result<LearnerBehaviour, String> {
    let lseed = derive_seed(seed, stream::LEARNER, r);
    let e = |e: &dyn std::fmt::Display| format!("run {r}: {e}");
    match at {
        LearnerAt::InProcess(scalar) => {
            LearnerBehaviour::crkr(sim, opts, *scalar, lseed).map_err(|x| e(&x))
        }
        LearnerAt::Board(boards) => {
            let demo = [game::demonstration(sim).map_err(|x| e(&x))?];
            let l = RemoteCrkr::new(
                boards,
                r,
                &opts.crkr_options(),
                &demo,
                &sim.learner_limits(),
                &[],
                lseed,
            )
            .map_err(|x| e(&x))?;
            LearnerBehaviour::new(Box::new(l), opts.exploration_scale).map_err(|x| e(&x))
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn play_run(
    robot: ThrowRobot,
    cfg: PlayerConfig,
    opts: &CrkrBehaviourOptions,
    at: &LearnerAt,
    seed: u64,
    r: u64,
    games: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<RunResult, String> {
    let mut sim = robot_for(robot, seed, r);
    let mut learner = learner_for(at, &*sim, opts, seed, r)?;
    let mut player = Player::new(cfg).map_err(|e| e.to_string())?;
    let mut out = Vec::with_capacity(games);
    for _ in 0..games {
        out.push(
            player
                .play_game(&mut *sim, &mut learner)
                .map_err(|e| format!("run {r}: {e}"))?,
        );
        progress();
    }
    let p = player
        .transitions(&*sim, &mut learner)
        .map_err(|e| e.to_string())?;
    Ok(RunResult {
        games: out,
        final_intended: [p.intended(0), p.intended(1), p.intended(2)],
    })
}

fn outcome_code(hit: Option<usize>) -> usize {
    hit.map_or(0, |o| o + 1)
}

fn csvs(runs: &[RunResult]) -> (String, String, String) {
    let mut curve = String::from("run,game,throw,score_before,behaviour,outcome,cost\n");
    let mut games = String::from("run,game,final_score,throws,busted\n");
    let mut probs = String::from("run,throw,behaviour,outcome,p\n");
    for (r, run) in runs.iter().enumerate() {
        for (g, (game, throws)) in run.games.iter().enumerate() {
            let _ = writeln!(
                games,
                "{r},{g},{},{},{}",
                game.final_score,
                game.throws,
                u8::from(game.busted)
            );
            for t in throws {
                let b = t.behaviour.index() + 1;
                let _ = writeln!(
                    curve,
                    "{r},{g},{},{},{b},{},{:e}",
                    t.throw,
                    t.score_before,
                    outcome_code(t.outcome.hit),
                    t.outcome.cost
                );
                for bb in 0..3 {
                    for o in 0..4 {
                        let p = if o == 0 {
                            t.probs.miss(bb)
                        } else {
                            t.probs.hit(bb, o - 1)
                        };
                        let _ = writeln!(probs, "{r},{},{},{o},{p:.6}", t.total_throw, bb + 1);
                    }
                }
            }
        }
    }
    (curve, games, probs)
}

fn mean(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (s, n) = v
        .into_iter()
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// P(intended | b) the decision of run `run`'s throw number `k` (over its games) used.
fn intended_at(run: &RunResult, k: u64) -> Option<[f64; 3]> {
    run.games
        .iter()
        .flat_map(|(_, t)| t.iter())
        .find(|t| t.total_throw == k)
        .map(|t| [0, 1, 2].map(|b| t.probs.intended(b)))
}

/// `summary.json`: `task`, `robot`, `seed`, `parameters` (`runs`, `games`, `player`:
/// quadrature order, miss window, discount, throw cap; `behaviour`: the CrKR options), `runs`
/// (per run: `final_score` and `throws` per game, `busts`, `final_p_intended` per behaviour 1..3
/// after the last game), `mean` over runs (`final_score_per_game`, `throws_per_game`,
/// `final_p_intended`, `p_intended_at_throw_50` per behaviour, over the runs that reached 50
/// throws), and `paper_vs_measured`: the paper's sec. 3.4.3 claims beside the measured numbers.
fn summary(
    a: &ThrowGameArgs,
    cfg: &PlayerConfig,
    opts: &CrkrBehaviourOptions,
    scalar: Scalar,
    runs: &[RunResult],
) -> Value {
    let g = a.games;
    let per_run: Vec<Value> = runs
        .iter()
        .enumerate()
        .map(|(r, run)| {
            json!({
                "run": r,
                "final_score": run.games.iter().map(|(x, _)| x.final_score).collect::<Vec<_>>(),
                "throws": run.games.iter().map(|(x, _)| x.throws).collect::<Vec<_>>(),
                "busts": run.games.iter().filter(|(x, _)| x.busted).count(),
                "final_p_intended": run.final_intended.to_vec(),
            })
        })
        .collect();
    let score_per_game: Vec<f64> = (0..g)
        .map(|k| mean(runs.iter().map(|r| f64::from(r.games[k].0.final_score))).unwrap_or(0.0))
        .collect();
    let throws_per_game: Vec<f64> = (0..g)
        .map(|k| mean(runs.iter().map(|r| r.games[k].0.throws as f64)).unwrap_or(0.0))
        .collect();
    let final_p: Vec<f64> = (0..3)
        .map(|b| mean(runs.iter().map(|r| r.final_intended[b])).unwrap_or(0.0))
        .collect();
    let at50: Vec<[f64; 3]> = runs.iter().filter_map(|r| intended_at(r, 50)).collect();
    let p50: Vec<Option<f64>> = (0..3).map(|b| mean(at50.iter().map(|p| p[b]))).collect();
    let games_from = |first: usize, f: &dyn Fn(&GameRecord) -> f64| {
        mean(
            runs.iter()
                .flat_map(|r| r.games.iter().skip(first).map(|(x, _)| f(x))),
        )
    };
    let busts = games_from(0, &|x| f64::from(u8::from(x.busted)));
    json!({
        "task": "throw-game",
        "robot": match a.robot { ThrowRobot::Sim => "sim", ThrowRobot::Biorob => "biorob" },
        "seed": a.study.seed,
        "parameters": {
            "runs": a.study.runs,
            "games": g,
            "player": {
                "quadrature_order": cfg.quadrature_order,
                "miss_window": cfg.miss_window,
                "miss_model": format!("{:?}", cfg.miss_model),
                "relabel_hits": cfg.relabel_hits,
                "measured_hits": cfg.measured_hits,
                "discount": cfg.discount,
                "max_throws": cfg.max_throws,
            },
            "behaviour": format!("{opts:?}"),
            "scalar": match scalar { Scalar::F64 => "f64", Scalar::F32 => "f32" },
        },
        "runs": per_run,
        "mean": {
            "final_score_per_game": score_per_game,
            "throws_per_game": throws_per_game,
            "final_p_intended": final_p,
            "p_intended_at_throw_50": p50,
            "runs_reaching_throw_50": at50.len(),
        },
        "paper_vs_measured": {
            "p_intended_after_50_throws": {"paper": 1.0, "measured_mean_over_behaviours":
                mean(p50.iter().flatten().copied())},
            "fraction_of_games_scoring_10_from_game_6": {"paper": 1.0, "measured":
                games_from(5, &|x| f64::from(u8::from(x.final_score == 10)))},
            "throws_per_game_from_game_8": {"paper": 4.0, "measured":
                games_from(7, &|x| x.throws as f64)},
            "fraction_of_games_busted": {"paper": 0.0, "measured": busts},
        },
    })
}

/// Runs `metaprim throw-game`.
pub fn run(a: &ThrowGameArgs) -> Result<(), String> {
    let cfg = check(a)?;
    let opts = behaviour_options(a)?;
    let scalar = scalar(a, &opts)?;
    let _lock = report::prepare_out(&a.out, a.study.force, false)?;
    let (runs, seed, games, robot) = (a.study.runs, a.study.seed, a.games, a.robot);
    let at = match &a.board.via {
        None => LearnerAt::InProcess(scalar),
        Some(via) => LearnerAt::Board(Boards::new(
            via.clone(),
            a.board.link_faults,
            opts.capacity,
            seed,
            // As the other tasks (cli::study): a reply takes ~1 ms over TCP or QEMU's UART.
            Duration::from_millis(match via {
                Via::Serial { .. } => 200,
                _ => 50,
            }),
        )?),
    };
    // One board (port, socket, QEMU) is taken by the runs in turn.
    let threads = match &at {
        LearnerAt::Board(b) if b.shared() => Some(1),
        _ => a.study.threads,
    };
    let pb = report::progress_bar((runs * games) as u64, "games", "throw-game".into())?;
    let tick = || pb.inc(1);
    let results: Vec<RunResult> = with_threads(threads, || {
        (0..runs as u64)
            .into_par_iter()
            .map(|r| play_run(robot, cfg, &opts, &at, seed, r, games, &tick))
            .collect::<Result<Vec<_>, String>>()
    })??;
    pb.finish_and_clear();
    write_all(&a.out, a, &cfg, &opts, scalar, &results)?;
    if let LearnerAt::Board(b) = &at {
        report_link(b, &results);
    }
    Ok(())
}

/// The board link's traffic (stderr): totals, and per throw (the strategy's three Predict
/// requests per decision included).
fn report_link(boards: &Boards, runs: &[RunResult]) {
    let t = boards.totals();
    let throws: usize = runs
        .iter()
        .flat_map(|r| r.games.iter().map(|(g, _)| g.throws))
        .sum();
    let n = throws.max(1) as f64;
    eprintln!(
        "board link: {} runs, {} throws, {} requests ({:.2} per throw), {} resends, {} B to the board, {} B back ({:.1} B per throw), {} clamped",
        t.runs,
        throws,
        t.requests,
        t.requests as f64 / n,
        t.resends,
        t.bytes_tx,
        t.bytes_rx,
        (t.bytes_tx + t.bytes_rx) as f64 / n,
        t.clamps
    );
}

fn write_all(
    dir: &Path,
    a: &ThrowGameArgs,
    cfg: &PlayerConfig,
    opts: &CrkrBehaviourOptions,
    scalar: Scalar,
    runs: &[RunResult],
) -> Result<(), String> {
    let at = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    std::fs::create_dir_all(dir).map_err(|e| at(dir, e))?;
    let (curve, games, probs) = csvs(runs);
    for (name, text) in [
        ("curve.csv", curve),
        ("games.csv", games),
        ("probs.csv", probs),
    ] {
        let p = dir.join(name);
        report::write_atomic(&p, &text).map_err(|e| at(&p, e))?;
    }
    let s = summary(a, cfg, opts, scalar, runs);
    let p = dir.join("summary.json");
    report::write_json(&p, &report::complete(s.clone())).map_err(|e| at(&p, e))?;
    let m = &s["mean"];
    let fmt = |v: &Value| {
        v.as_array()
            .map(|a| {
                a.iter()
                    .map(|x| format!("{:.2}", x.as_f64().unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default()
    };
    println!(
        "mean final score per game: {}",
        fmt(&m["final_score_per_game"])
    );
    println!("mean throws per game: {}", fmt(&m["throws_per_game"]));
    println!(
        "mean P(intended) per behaviour after the last game: {}; at throw 50: {}",
        fmt(&m["final_p_intended"]),
        fmt(&m["p_intended_at_throw_50"])
    );
    println!("wrote {}", dir.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reduced study (4 runs x 6 games, about a second): the mean final score and the mean
    /// P(intended) over the three behaviours rise from the first game to the last.
    #[test]
    fn reduced_study_learns() {
        reduced(ThrowRobot::Sim, &CrkrBehaviourOptions::default(), 3, 4, 6);
    }

    /// The same on the BioRob (3 runs x 5 games, seed 2; measured with the calibrated release
    /// noise (4 %, 0.04 rad): P(intended) 0.17 -> 0.52, throws 54 -> 13.7, score 3.3 -> 10).
    #[test]
    fn reduced_biorob_study_learns() {
        reduced(ThrowRobot::Biorob, &CrkrBehaviourOptions::biorob(), 2, 3, 5);
    }

    fn reduced(robot: ThrowRobot, opts: &CrkrBehaviourOptions, seed: u64, n: u64, games: usize) {
        let runs: Vec<RunResult> = (0..n)
            .map(|r| {
                let at = LearnerAt::InProcess(Scalar::F64);
                play_run(
                    robot,
                    PlayerConfig::default(),
                    opts,
                    &at,
                    seed,
                    r,
                    games,
                    &|| {},
                )
                .unwrap()
            })
            .collect();
        let last = games - 1;
        let first_p = mean(runs.iter().flat_map(|r| {
            let t = &r.games[0].1[0];
            (0..3).map(|b| t.probs.intended(b)).collect::<Vec<_>>()
        }))
        .unwrap();
        let last_p = mean(runs.iter().flat_map(|r| r.final_intended)).unwrap();
        let score = |g: usize| mean(runs.iter().map(|r| f64::from(r.games[g].0.final_score)));
        let throws = |g: usize| mean(runs.iter().map(|r| r.games[g].0.throws as f64));
        println!(
            "{robot:?}: P(intended) {first_p:.3} -> {last_p:.3}; score {:?} -> {:?}; throws {:?} -> {:?}",
            score(0),
            score(last),
            throws(0),
            throws(last)
        );
        assert!(last_p > first_p + 0.15, "{first_p} -> {last_p}");
        assert!(score(last).unwrap() >= 9.0, "{:?}", score(last));
        // Throws per game are noisy game by game (the sim's seed 3: 19.3, 10, 9, 9, 6.8, 13):
        // compare the later half's mean with the first game.
        let later = mean((games / 2..games).map(|g| throws(g).unwrap())).unwrap();
        assert!(
            later < 0.75 * throws(0).unwrap(),
            "{later} vs {:?}",
            throws(0)
        );
    }
}
