//! `metaprim darts`: robot dart throwing, paper sec. 3.2 (Fig. 9), on a simulated Barrett WAM
//! (launcher), CBi (hand release) or Kuka KR 6 (release-timing noise and drift).
//!
//! Writes `DIR/curve.csv` and `DIR/summary.json` (formats: [`crate::report::darts`]); with
//! `--picture FILE.png` it instead draws one simulated throw of the demonstration's
//! meta-parameters (arm poses and the dart's path) and writes no study.

use super::cannon::{check_capacity, with_threads};
use crate::learn::darts::{run_study, DartAlgo, DartSpec};
use crate::report;
use crate::sim::darts::{DartRobot, DartTask, ThrowNoise};
use crate::sim::Task;
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Instant;

/// `--robot` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotArg {
    /// Barrett WAM with a launcher (dart held by friction).
    Wam,
    /// JST-ICORP/SARCOS CBi, released from the hand.
    Cbi,
    /// Kuka KR 6 with a gripper, noisy release timing and slow drift.
    Kuka,
}

/// `--algo` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DartAlgoArg {
    /// Cost-regularized Kernel Regression.
    Crkr,
    /// Reward-weighted regression on 225 RBFs per meta-parameter.
    Rwr,
}

/// Options of `metaprim darts`.
#[derive(Args, Debug, Clone)]
pub struct DartsArgs {
    /// Robot.
    #[arg(long, value_enum, default_value = "wam")]
    pub robot: RobotArg,
    /// Learner.
    #[arg(long, value_enum, default_value = "crkr")]
    pub algo: DartAlgoArg,
    /// Independent learning runs (in parallel).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Learning rollouts per run.
    #[arg(long, default_value_t = 1000)]
    pub rollouts: u64,
    /// Seed of everything random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory.
    #[arg(long, default_value = "darts-out")]
    pub out: PathBuf,
    /// Rollouts between two evaluation games of Around the Clock.
    #[arg(long, default_value_t = 10)]
    pub eval_every: u64,
    /// CrKR λ (> 0).
    #[arg(long, default_value_t = 0.5)]
    pub lambda: f64,
    /// CrKR buffer capacity [default: 50].
    #[arg(long)]
    pub capacity: Option<usize>,
    /// CrKR eviction when full: oldest | worst-cost | local[:K] | cell:WIDTH [default: local:8].
    #[arg(long)]
    pub eviction: Option<String>,
    /// CrKR forgetting window: samples stored more than this many rollouts ago are dropped
    /// [default: none; for the Kuka 150, against its drift].
    #[arg(long)]
    pub max_age: Option<u64>,
    /// Keep CrKR samples until evicted, whatever the robot (no forgetting window).
    #[arg(long, conflicts_with = "max_age")]
    pub no_max_age: bool,
    /// CrKR kernel bandwidth on the board, m (both coordinates) [default: 0.15].
    #[arg(long)]
    pub bandwidth: Option<f64>,
    /// Exploration scale per meta-parameter g (rad), τ, yaw (rad): CrKR's σ(s) multiplier and
    /// RWR's initial σ [default: 0.03,0.06,0.03 for both].
    #[arg(long, value_delimiter = ',')]
    pub exploration: Option<Vec<f64>>,
    /// RWR ridge ρ toward the current weights (regularises the 225 bases that few shots cover).
    #[arg(long, default_value_t = 1.0)]
    pub rwr_ridge: f64,
    /// RWR reward temperature β (on costs normalised to [0, 1] over the regression set)
    /// [default: 100].
    #[arg(long)]
    pub rwr_beta: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Draw one simulated throw (the demonstration's meta-parameters) into this PNG and exit.
    #[arg(long)]
    pub picture: Option<PathBuf>,
}

fn robot_of(r: RobotArg) -> DartRobot {
    match r {
        RobotArg::Wam => DartRobot::Wam,
        RobotArg::Cbi => DartRobot::Cbi,
        RobotArg::Kuka => DartRobot::Kuka,
    }
}

/// Validates the options and builds the study spec.
pub fn spec_from_args(a: &DartsArgs) -> Result<DartSpec, String> {
    if a.runs == 0 {
        return Err("--runs must be at least 1".into());
    }
    if a.rollouts == 0 {
        return Err("--rollouts must be at least 1".into());
    }
    if a.eval_every == 0 {
        return Err("--eval-every must be at least 1".into());
    }
    let positive = [
        ("--lambda", Some(a.lambda)),
        ("--bandwidth", a.bandwidth),
        ("--rwr-ridge", Some(a.rwr_ridge)),
        ("--rwr-beta", a.rwr_beta),
    ];
    for (n, v) in positive {
        if let Some(v) = v {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{n} must be a positive finite number, got {v}"));
            }
        }
    }
    if let Some(e) = &a.exploration {
        if e.len() != 3 || !e.iter().all(|v| *v > 0.0 && v.is_finite()) {
            return Err(
                "--exploration takes three positive comma-separated values (g, tau, yaw)".into(),
            );
        }
    }
    if let Some(c) = a.capacity {
        check_capacity(c)?;
    }
    let algo = match a.algo {
        DartAlgoArg::Crkr => DartAlgo::Crkr,
        DartAlgoArg::Rwr => DartAlgo::Rwr,
    };
    let mut s = DartSpec::new(robot_of(a.robot), algo, a.runs, a.rollouts, a.seed);
    s.eval_every = a.eval_every;
    s.crkr.lambda = a.lambda;
    if let Some(h) = a.bandwidth {
        s.crkr.bandwidths = vec![h, h];
    }
    if let Some(c) = a.capacity {
        s.crkr.capacity = c;
    }
    if a.max_age == Some(0) {
        return Err("--max-age must be at least 1".into());
    }
    if let Some(m) = a.max_age {
        s.crkr.max_age = Some(m);
    }
    if a.no_max_age {
        s.crkr.max_age = None;
    }
    if let Some(e) = &a.eviction {
        s.crkr.eviction = super::cannon::parse_eviction(e)?;
    }
    if let Some(e) = &a.exploration {
        s.crkr.exploration_scale = e.clone();
        s.rwr.sigma_scale = e.clone();
    }
    s.rwr.ridge = a.rwr_ridge;
    if let Some(b) = a.rwr_beta {
        s.rwr.beta = b;
    }
    Ok(s)
}

fn picture(robot: DartRobot, out: &std::path::Path) -> Result<(), String> {
    let mut task = DartTask::new(robot, 0).map_err(|e| e.to_string())?;
    task.reset(&[0.0, 0.0]).map_err(|e| e.to_string())?;
    let g0 = task.primitive().demo_meta();
    let (t, o) = task
        .throw_with(g0, ThrowNoise::default(), 10)
        .map_err(|e| e.to_string())?;
    let s = task.setup();
    let title = format!(
        "{}: demonstration throw, released at {:.3} s, impact {:+.3} m from the bull ({})",
        robot.label(),
        o.release_time_s.unwrap_or(f64::NAN),
        t.impact[1],
        t.field
    );
    report::plot_darts::draw_throw(&o, s.board_distance_m, s.board_height_m, out, &title)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// Runs `metaprim darts`.
pub fn run(a: &DartsArgs) -> Result<(), String> {
    let spec = spec_from_args(a)?;
    if let Some(p) = &a.picture {
        return picture(spec.robot, p);
    }
    let go = || -> Result<(), String> {
        let total = spec.runs as u64 * spec.rollouts;
        let pb = report::progress_bar(
            total,
            "rollouts",
            format!("darts {} {}", spec.robot.label(), spec.algo.as_str()),
        )?;
        let t0 = Instant::now();
        let st = run_study(&spec, &|n| pb.inc(n)).map_err(|e| e.to_string())?;
        let secs = t0.elapsed().as_secs_f64();
        pb.finish_and_clear();
        report::darts::write_study(&a.out, &st).map_err(|e| format!("{}: {e}", a.out.display()))?;
        let s = report::darts::summary_json(&st);
        println!(
            "{} {}: mean game cost first 100 {:.3}, last 100 {:.3}; median rollouts until every field hit {}, until all within 10 cm {}",
            s["robot"].as_str().unwrap_or("?"),
            spec.algo.as_str(),
            s["mean"]["cost_first_100"].as_f64().unwrap_or(f64::NAN),
            s["mean"]["cost_last_100"].as_f64().unwrap_or(f64::NAN),
            s["median"]["rollouts_until_all_fields"],
            s["median"]["rollouts_until_all_within_10cm"],
        );
        let steps = s["simulation_steps"].as_u64().unwrap_or(0);
        eprintln!(
            "{} runs x {} rollouts in {:.1} s wall; {} simulation steps ({:.0} steps/s wall)",
            spec.runs,
            spec.rollouts,
            secs,
            steps,
            steps as f64 / secs
        );
        Ok(())
    };
    with_threads(a.threads, go)?
}
