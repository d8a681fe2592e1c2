//! `metaprim darts`: robot dart throwing, paper sec. 3.2 (Fig. 9), on a simulated Barrett WAM
//! (launcher), CBi (hand release) or Kuka KR 6 (release-timing noise and drift).
//!
//! Writes `DIR/curve.csv` and `DIR/summary.json` (formats: [`metaprim_study::darts`]); with
//! `--picture FILE.png` it instead draws one simulated throw of the demonstration's
//! meta-parameters (arm poses and the dart's path) and writes no study.

use super::args::{
    key_with_settings, resolve_learner, study_key, BoardArgs, CheckpointArgs, LearnerArgs,
    SettingsArgs, StudyArgs,
};
use super::study::{run_and_write, Checkpointing};
use clap::Args;
use metaprim_learners::LearnError;
use metaprim_study::darts::{learner_defaults, study_task};
use metaprim_study::files as report;
use metaprim_study::StudySpec;
use metaprim_tasks::darts::{DartRobot, DartSetup, DartTask, ThrowNoise, ThrowingJoints};
use std::path::PathBuf;

/// Largest `--rollouts` (about 8 ms of simulation each).
pub const MAX_ROLLOUTS: u64 = 10_000_000;

/// Options of `metaprim darts`.
#[derive(Args, Debug, Clone)]
pub struct DartsArgs {
    /// Robot.
    #[arg(long, value_enum, default_value = "wam")]
    pub robot: DartRobot,
    /// Runs, seed, threads.
    #[command(flatten)]
    pub study: StudyArgs,
    /// Learning rollouts per run.
    #[arg(long, default_value_t = 1000)]
    pub rollouts: u64,
    /// The learner and its options (defaults: the darts study's, see `sim::darts::study`).
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// A settings file for the learner (`--settings`, `--allow-seed-overlap`).
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// The board link.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long, default_value = "darts-out")]
    pub out: PathBuf,
    /// Rollouts between two evaluation games of Around the Clock.
    #[arg(long, default_value_t = 10)]
    pub eval_every: u64,
    /// Draw one simulated throw (the demonstration's meta-parameters) into this PNG and exit.
    #[arg(long)]
    pub picture: Option<PathBuf>,
    /// Take the arm's kinematics and limits from this URDF file instead of the built-in model
    /// (the rest of the set-up, the demonstration included, is `--robot`'s).
    #[arg(long)]
    pub robot_urdf: Option<PathBuf>,
    /// With --robot-urdf: the three throwing joints by name, base to tip [default: the names of
    /// the built-in model's throwing joints].
    #[arg(long, value_delimiter = ',', requires = "robot_urdf")]
    pub throwing_joints: Option<Vec<String>>,
    /// Checkpoints (`--checkpoint-secs`, `--resume`).
    #[command(flatten)]
    pub checkpoint: CheckpointArgs,
}

/// The options a checkpoint of this command must match ([`study_key`]).
fn key(a: &DartsArgs) -> String {
    study_key("darts", a, |k| {
        (&mut k.out, &mut k.study, &mut k.checkpoint)
    })
}

/// The set-up: the built-in robot's, or its arm replaced by a URDF's.
pub fn setup_from_args(a: &DartsArgs) -> Result<DartSetup, String> {
    let Some(path) = &a.robot_urdf else {
        return DartSetup::new(a.robot).map_err(|e| e.to_string());
    };
    let joints = match a.throwing_joints.as_deref() {
        None => ThrowingJoints::SameNamesAsBuiltIn,
        Some([x, y, z]) => ThrowingJoints::Named([x.as_str(), y.as_str(), z.as_str()]),
        Some(_) => return Err("--throwing-joints takes three comma-separated joint names".into()),
    };
    DartSetup::from_urdf_file(path, None, a.robot, joints)
        .map_err(|e| format!("--robot-urdf {}: {e}", path.display()))
}

/// Validates the options and builds the study spec.
pub fn spec_from_args(a: &DartsArgs) -> Result<StudySpec, String> {
    a.study.check()?;
    if !(1..=MAX_ROLLOUTS).contains(&a.rollouts) {
        return Err(format!(
            "--rollouts must be between 1 and {MAX_ROLLOUTS}, got {}",
            a.rollouts
        ));
    }
    if a.eval_every == 0 {
        return Err("--eval-every must be at least 1".into());
    }
    let mut r = resolve_learner(
        &a.learner,
        &a.settings,
        a.study.seed,
        learner_defaults(a.robot),
        2,
        3,
    )?;
    r.settle_bandwidths(false)?;
    // The dart task holds one demonstration, the initial example.
    let paper_buffer = r.apply_buffer(a.rollouts, 1)?;
    a.board.check(&mut r.spec, r.merged.crkr.scalar.is_some())?;
    if a.board.via.is_some() {
        r.set_by_flag("scalar");
    }
    let learner = r.spec.clone();
    metaprim_study::registry::check("darts", learner.algo)?;
    Ok(StudySpec {
        runs: a.study.runs,
        episodes: a.rollouts,
        seed: a.study.seed,
        label: paper_buffer.then(|| format!("{}-paper-buffer", learner.label())),
        settings: r.settings(),
        learner,
    })
}

fn picture(setup: DartSetup, out: &std::path::Path) -> Result<(), String> {
    let robot = setup.robot;
    let mut task = DartTask::with_setup(setup, 0, 0, 1).map_err(|e| e.to_string())?;
    let g0 = task.demo_meta();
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
    report::write_png_atomic(out, |tmp| {
        crate::report::plot_darts::draw_throw(&o, s.board_distance_m, s.board_height_m, tmp, &title)
    })?;
    println!("wrote {}", out.display());
    Ok(())
}

/// Runs `metaprim darts`.
pub fn run(a: &DartsArgs) -> Result<(), String> {
    let spec = spec_from_args(a)?;
    let setup = setup_from_args(a)?;
    if let Some(p) = &a.picture {
        return picture(setup, p);
    }
    let (seed, every) = (spec.seed, a.eval_every);
    let make_task = move |r: u64| -> Result<DartTask, LearnError> {
        study_task(setup.clone(), seed, r, every)
            .map_err(|_| LearnError::Task(metaprim_tasks::TaskError::Setup))
    };
    let ck = Checkpointing::new(&a.checkpoint, key_with_settings(key(a), &spec))?;
    a.settings.check_outside(ck.out(&a.out))?;
    let (st, s, secs) = run_and_write(
        &spec,
        &a.board,
        (&a.study, ck),
        &make_task,
        "rollouts",
        &a.out,
    )?;
    println!(
        "{} {}: mean game cost first 100 {:.3}, last 100 {:.3}; median rollouts until every field hit {}, until all within 10 cm {}",
        s["robot"].as_str().unwrap_or("?"),
        st.label,
        s["mean"]["cost_first_100"].as_f64().unwrap_or(f64::NAN),
        s["mean"]["cost_last_100"].as_f64().unwrap_or(f64::NAN),
        s["median"]["rollouts_until_all_fields"],
        s["median"]["rollouts_until_all_within_10cm"],
    );
    let steps = s["simulation_steps"].as_u64().unwrap_or(0);
    eprintln!(
        "{} runs x {} rollouts in {:.1} s wall; {} simulation steps ({:.0} steps/s wall)",
        spec.runs,
        spec.episodes,
        secs,
        steps,
        steps as f64 / secs
    );
    Ok(())
}
