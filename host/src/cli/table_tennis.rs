//! `metaprim table-tennis`: robot table tennis, paper sec. 3.3 (Fig. 15), on a simulated
//! Barrett WAM: CrKR learns the 15 hitting meta-parameters over the 6-D ball state from the
//! five demonstrations, updating on hits only.
//!
//! Writes `DIR/curve.csv` and `DIR/summary.json` (formats: [`metaprim_study::table_tennis`])
//! and, from each run's learned policy, `DIR/fig14.csv` ([`FIG14_FILE`]) and `DIR/fig12.csv`
//! ([`FIG12_FILE`]).
//! With `--via`, the CrKR policy lives on a board (ds 6, dg 15, at most 128 samples: the
//! firmware's largest configuration); the files are those of `--scalar f32`.

use super::args::{
    key_with_settings, resolve_learner, study_key, BoardArgs, CheckpointArgs, LearnerArgs,
    SettingsArgs, StudyArgs,
};
use super::study::{run_and_write, Checkpointing};
use clap::Args;
use metaprim_learners::LearnError;
use metaprim_study::table_tennis::{fig12_csv, fig14_csv, learner_defaults, TtTask, EVAL_EVERY};
use metaprim_study::StudySpec;
use metaprim_tasks::table_tennis::{TableTennis, TtConfig, META_DIM, STATE_DIM};
use std::path::PathBuf;

/// The file of Fig. 14 beside `curve.csv` and `summary.json` ([`fig14_csv`]: `run,
/// v_towards_robot_m_s,t_hit_s`, each run's learned t_hit against the ball's velocity towards
/// the robot, the mean of 100 sweeps).
pub const FIG14_FILE: &str = "fig14.csv";

/// The file of the Fig. 12 picture ([`fig12_csv`]: each run's learned forehands for four
/// test serves, the arm at t_hit and the ball's path).
pub const FIG12_FILE: &str = "fig12.csv";

/// Largest `--episodes` (about 3 ms of simulation each in a release build).
pub const MAX_EPISODES: u64 = 10_000_000;

/// Options of `metaprim table-tennis`.
#[derive(Args, Debug, Clone)]
pub struct TableTennisArgs {
    /// Runs, seed, threads.
    #[command(flatten)]
    pub study: StudyArgs,
    /// Learning episodes (strokes) per run.
    #[arg(long, default_value_t = 1000)]
    pub episodes: u64,
    /// The learner and its options (defaults: the table-tennis study's,
    /// `metaprim_study::table_tennis::learner_defaults`); CrKR or C-REPS (the task registry
    /// says why not the others).
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// A settings file for the learner (`--settings`, `--allow-seed-overlap`).
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// The board link.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long, default_value = "table-tennis-out")]
    pub out: PathBuf,
    /// Checkpoints (`--checkpoint-secs`, `--resume`).
    #[command(flatten)]
    pub checkpoint: CheckpointArgs,
}

/// The options a checkpoint of this command must match ([`study_key`]).
fn key(a: &TableTennisArgs) -> String {
    study_key("table-tennis", a, |k| {
        (&mut k.out, &mut k.study, &mut k.checkpoint)
    })
}

/// Validates the options and builds the study spec.
pub fn spec_from_args(a: &TableTennisArgs) -> Result<StudySpec, String> {
    a.study.check()?;
    if !(1..=MAX_EPISODES).contains(&a.episodes) {
        return Err(format!(
            "--episodes must be between 1 and {MAX_EPISODES}, got {}",
            a.episodes
        ));
    }
    let mut r = resolve_learner(
        &a.learner,
        &a.settings,
        a.study.seed,
        learner_defaults(),
        STATE_DIM,
        META_DIM,
    )?;
    if r.spec.crkr.active.is_some() {
        // A serve is drawn with its hidden true ball state kept by the task: candidates cannot
        // be drawn and put back.
        return Err("--active applies to cannon and darts, not table-tennis".into());
    }
    metaprim_study::registry::check("table-tennis", r.spec.algo)?;
    r.settle_bandwidths(false)?;
    let paper_buffer = r.apply_buffer(a.episodes, metaprim_tasks::table_tennis::demo::N_DEMOS)?;
    a.board.check(&mut r.spec, r.merged.crkr.scalar.is_some())?;
    if a.board.via.is_some() {
        r.set_by_flag("scalar");
    }
    let learner = r.spec.clone();
    Ok(StudySpec {
        runs: a.study.runs,
        episodes: a.episodes,
        seed: a.study.seed,
        label: paper_buffer.then(|| format!("{}-paper-buffer", learner.label())),
        settings: r.settings(),
        learner,
    })
}

/// Runs `metaprim table-tennis`.
pub fn run(a: &TableTennisArgs) -> Result<(), String> {
    let spec = spec_from_args(a)?;
    let tt = TableTennis::new(TtConfig::default()).map_err(|e| e.to_string())?;
    let seed = spec.seed;
    let make_task = move |_r: u64| -> Result<TtTask, LearnError> {
        TtTask::new(tt.clone(), seed, EVAL_EVERY)
            .map_err(|_| LearnError::Task(metaprim_tasks::TaskError::Setup))
    };
    let ck = Checkpointing::new(&a.checkpoint, key_with_settings(key(a), &spec))?;
    a.settings.check_outside(ck.out(&a.out))?;
    let out = ck.out(&a.out).to_path_buf();
    let (st, s, secs) = run_and_write(
        &spec,
        &a.board,
        (&a.study, ck),
        &make_task,
        "episodes",
        &a.out,
    )?;
    for (name, text) in [(FIG14_FILE, fig14_csv(&st)), (FIG12_FILE, fig12_csv(&st))] {
        let path = out.join(name);
        metaprim_study::files::write_atomic(&path, &text)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let m = &s["median"];
    println!(
        "{}: median hit rate first {:.2}, final {:.2}; median mean cost first {:.3} m, final {:.3} m; median episodes to 90 % hits {}",
        st.label,
        m["first_hit_rate"].as_f64().unwrap_or(f64::NAN),
        m["final_hit_rate"].as_f64().unwrap_or(f64::NAN),
        m["first_mean_cost_m"].as_f64().unwrap_or(f64::NAN),
        m["final_mean_cost_m"].as_f64().unwrap_or(f64::NAN),
        m["episodes_to_90pct_hits"],
    );
    eprintln!(
        "{} runs x {} episodes in {:.1} s wall",
        spec.runs, spec.episodes, secs
    );
    Ok(())
}
