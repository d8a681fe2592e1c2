//! `metaprim throw-game`: the ball-throwing game of paper sec. 3.4 (Fig. 17-20) on the study
//! runner: a strategy level (policy iteration on the score MDP over the learner's uncertainty)
//! choosing every throw of a behaviour level (CrKR on the throw's two meta-parameters), R
//! independent runs of G games each.
//!
//! The options are every study's (`--runs`, `--seed`, `--threads`, `--force`), every study's
//! learner options over the game's tuned defaults ([`learner_defaults_for`]: `--lambda`,
//! `--capacity`, `--bandwidths`, `--exploration-scale`, `--scalar`, ...), the board link
//! (`--via`), checkpoints (`--checkpoint-secs`, `--resume DIR`, `--no-checkpoint`) and the
//! game's own (`--robot`, `--games`, `--miss-window`, `--miss-model`, `--no-relabel`,
//! `--measured-hits`). Learners and options that do not fit the game are refused, naming why
//! ([`spec_from_args`]).
//!
//! The progress bar counts throws against each run's budget of G × 100 (the safety cap of a
//! game, [`PlayerConfig::max_throws`]); a run's bar jumps to its budget when its last game ends.
//!
//! Files in `--out DIR` (formats: [`metaprim_study::throw_game`]): `curve.csv`, `games.csv`,
//! `probs.csv`, `summary.json`. With `--via`, each run's CrKR policy lives on a board (sample,
//! observe and the strategy's mean and variance per behaviour, a Predict request); the files
//! are those of `--scalar f32` in process, byte for byte.

use super::args::{
    key_with_settings, resolve_learner, study_key, BoardArgs, CheckpointArgs, LearnerArgs,
    SettingsArgs, StudyArgs,
};
use super::study::{run_and_write_with, Checkpointing};
use clap::{Args, ValueEnum};
use metaprim_learners::LearnError;
use metaprim_study::throw_game::game::{MissModel, PlayerConfig};
use metaprim_study::throw_game::{
    games_csv, learner_defaults_for, probs_csv, robot_for, Robot, ThrowGame,
};
use metaprim_study::StudySpec;
use serde_json::Value;
use std::path::PathBuf;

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

impl From<ThrowRobot> for Robot {
    fn from(r: ThrowRobot) -> Self {
        match r {
            ThrowRobot::Sim => Robot::Sim,
            ThrowRobot::Biorob => Robot::Biorob,
        }
    }
}

/// `--miss-model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MissArg {
    /// Every behaviour's recent throws, weighed by the current policy (importance sampling).
    Importance,
    /// Laplace's rule over a behaviour's own recent throws.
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
    /// The learner and its options (defaults: the game's behaviour level, see
    /// `metaprim_study::throw_game::learner_defaults_for`; --exploration-scale takes one value,
    /// the same on both meta-parameters).
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// A settings file for the learner (`--settings`, `--allow-seed-overlap`).
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// The board link.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long, default_value = "throw-game-out")]
    pub out: PathBuf,
    /// Checkpoints (`--checkpoint-secs`, `--resume`).
    #[command(flatten)]
    pub checkpoint: CheckpointArgs,
}

/// The options a checkpoint of this command must match ([`study_key`]).
fn key(a: &ThrowGameArgs) -> String {
    study_key("throw-game", a, |k| {
        (&mut k.out, &mut k.study, &mut k.checkpoint)
    })
}

/// The player's configuration from the game's options.
pub fn player_config(a: &ThrowGameArgs) -> Result<PlayerConfig, String> {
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

/// The learner options the game cannot use, with why: the strategy level needs each
/// behaviour's predictive variance (CrKR's, paper eq. 5's text), chooses every throw's state
/// itself, and the number of throws of a run is not known before it is played.
fn refuse_misfits(l: &LearnerArgs) -> Result<(), String> {
    // Which learners fit is the task registry's (`registry.rs`, `fits`).
    metaprim_study::registry::check("throw-game", l.algo)?;
    if l.crkr.active.is_some() {
        return Err(
            "--active does not apply to throw-game: its strategy level chooses the target of every throw"
                .into(),
        );
    }
    if l.crkr.buffer.is_some() {
        return Err(
            "--buffer does not apply to throw-game: the paper's buffer is sized by a run's episodes, and a game's throws are not known before they are played (use --capacity)"
                .into(),
        );
    }
    Ok(())
}

/// Validates the options; returns the study spec (its episode budget: G games of at most
/// [`PlayerConfig::max_throws`] throws) and the player's configuration.
pub fn spec_from_args(a: &ThrowGameArgs) -> Result<(StudySpec, PlayerConfig), String> {
    a.study.check()?;
    if !(1..=MAX_GAMES).contains(&a.games) {
        return Err(format!(
            "--games must be between 1 and {MAX_GAMES}, got {}",
            a.games
        ));
    }
    let cfg = player_config(a)?;
    refuse_misfits(&a.learner)?;
    // The transition integral assumes isotropic draws N(mean, σ² scale² I): one scale for both.
    let mut learner_args = a.learner.clone();
    if let Some(e) = &learner_args.shared.exploration_scale {
        match e.as_slice() {
            [x] => learner_args.shared.exploration_scale = Some(vec![*x, *x]),
            [x, y] if x == y => {}
            _ => {
                return Err(format!(
                    "--exploration-scale takes one value for throw-game (the strategy level's transition integral assumes the same scale on both meta-parameters), got {}",
                    e.len()
                ))
            }
        }
    }
    let mut r = resolve_learner(
        &learner_args,
        &a.settings,
        a.study.seed,
        learner_defaults_for(a.robot.into()),
        1,
        2,
    )?;
    r.settle_bandwidths(false)?;
    a.board.check(&mut r.spec, r.merged.crkr.scalar.is_some())?;
    if a.board.via.is_some() {
        r.set_by_flag("scalar");
    }
    let spec = StudySpec {
        runs: a.study.runs,
        episodes: (a.games * cfg.max_throws) as u64,
        seed: a.study.seed,
        settings: r.settings(),
        learner: r.spec,
        label: None,
    };
    Ok((spec, cfg))
}

/// Runs `metaprim throw-game`.
pub fn run(a: &ThrowGameArgs) -> Result<(), String> {
    let (spec, cfg) = spec_from_args(a)?;
    let (seed, games, robot) = (spec.seed, a.games, Robot::from(a.robot));
    let scale = spec.learner.crkr.exploration_scale[0];
    let make_task = move |r: u64| -> Result<ThrowGame, LearnError> {
        ThrowGame::new(robot_for(robot, seed, r), cfg, games, scale)
    };
    let ck = Checkpointing::new(&a.checkpoint, key_with_settings(key(a), &spec))?;
    a.settings.check_outside(ck.out(&a.out))?;
    let dir = ck.out(&a.out).to_path_buf();
    let (_, s, secs) = run_and_write_with(
        &spec,
        &a.board,
        (&a.study, ck),
        &make_task,
        "throws",
        &a.out,
        &|st| vec![("games.csv", games_csv(st)), ("probs.csv", probs_csv(st))],
    )?;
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
    eprintln!("{} runs x {} games in {secs:.1} s wall", spec.runs, games);
    Ok(())
}
