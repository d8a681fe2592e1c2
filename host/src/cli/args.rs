//! Argument groups shared by every task command: the study (`--runs`, `--seed`, `--threads`),
//! the learner (`--algo` and each learner's options) and the board link (`--via`,
//! `--link-faults`).
//!
//! The learner's flags are each learner's own (its file in `metaprim-learners` owns its group;
//! [`LearnerArgs`] is `--algo` and the groups). They have no clap defaults: each task command
//! resolves them over its own tuned defaults and a settings file ([`resolve_learner`]), and an
//! option given for a learner it does not apply to is an error that names it (exit 2), never
//! silently ignored.

use clap::Args;
use metaprim_learners::remote::MAX_FAULT_RATE;
use metaprim_learners::{Algo, Scalar};
use metaprim_link::Via;

/// Largest `--runs`: a study keeps every run's curve in memory.
pub const MAX_RUNS: usize = 10_000;

/// The study: runs, seed, threads.
#[derive(Args, Debug, Clone)]
pub struct StudyArgs {
    /// Independent learning runs (in parallel).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Seed of everything random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores), at most 4 x the cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace the results (curve.csv, summary.json) already in --out; without it such an
    /// --out is refused before anything runs.
    #[arg(long)]
    pub force: bool,
}

/// Largest `--checkpoint-secs` (a day).
pub const MAX_CHECKPOINT_SECS: f64 = 86_400.0;

/// Smallest `--checkpoint-secs` but 0 (50 ms: the kill-and-resume test's interval): a
/// checkpoint rewrites every run's state, and one every nanosecond made 20 000 shots take 17 s
/// instead of 0.4 s.
pub const MIN_CHECKPOINT_SECS: f64 = 0.05;

/// Checkpoints of a long study ([`metaprim_study::checkpoint`]): `--checkpoint-secs`, `--resume`.
#[derive(Args, Debug, Clone)]
pub struct CheckpointArgs {
    /// Seconds between two checkpoints of every run's state (learner, generators, curve so
    /// far) in --out, 0 or 0.05 to 86400; one is also written when a run is done and on SIGINT or
    /// SIGTERM (then the command exits with 128 + the signal: 130, 143). 0: only then. The
    /// checkpoint is removed when the study is complete.
    #[arg(long, default_value_t = 60.0, value_name = "SECS")]
    pub checkpoint_secs: f64,
    /// Finish the interrupted study whose checkpoint is in DIR (its --out), with the same
    /// command and options as the interrupted run (anything else is refused); the results go
    /// to DIR and are byte-identical to an uninterrupted run's.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<std::path::PathBuf>,
    /// Write no checkpoint at all (a signal then ends the study at once, and it cannot be
    /// resumed).
    #[arg(long, conflicts_with_all = ["resume", "checkpoint_secs"])]
    pub no_checkpoint: bool,
}

impl CheckpointArgs {
    /// Checks `--checkpoint-secs` and returns the interval (`None` for 0).
    pub fn interval(&self) -> Result<Option<std::time::Duration>, String> {
        let s = self.checkpoint_secs;
        if !(s == 0.0 || (MIN_CHECKPOINT_SECS..=MAX_CHECKPOINT_SECS).contains(&s)) {
            return Err(format!(
                "--checkpoint-secs must be 0 (only when a run is done and on a signal) or between {MIN_CHECKPOINT_SECS} and {MAX_CHECKPOINT_SECS}, got {s}"
            ));
        }
        Ok((s > 0.0).then(|| std::time::Duration::from_secs_f64(s)))
    }
}

/// The options a checkpoint must match on resume, as one string: the program version, the
/// command and its arguments (`args`, Debug-printed) without those that cannot change a
/// number (`--out`, `--threads`, `--force`, the checkpoint options: the caller blanks them).
pub fn checkpoint_key(command: &str, args: &impl std::fmt::Debug) -> String {
    format!("metaprim {} {command} {args:?}", env!("CARGO_PKG_VERSION"))
}

/// [`checkpoint_key`] of a study command's arguments `args`, with its `--out`, study options
/// ([`StudyArgs::for_key`]) and checkpoint options, reached through `fields`, blanked.
pub fn study_key<A: Clone + std::fmt::Debug>(
    command: &str,
    args: &A,
    fields: impl FnOnce(&mut A) -> (&mut std::path::PathBuf, &mut StudyArgs, &mut CheckpointArgs),
) -> String {
    let mut k = args.clone();
    let (out, study, checkpoint) = fields(&mut k);
    *out = std::path::PathBuf::new();
    *study = study.for_key();
    *checkpoint = CheckpointArgs {
        checkpoint_secs: 0.0,
        resume: None,
        no_checkpoint: false,
    };
    checkpoint_key(command, &k)
}

impl StudyArgs {
    /// These options with those that cannot change a number (`--threads`, `--force`) blanked,
    /// for [`checkpoint_key`].
    pub fn for_key(&self) -> Self {
        Self {
            threads: None,
            force: false,
            ..self.clone()
        }
    }
}

/// Largest `--threads`: 4 x the cores `std::thread::available_parallelism` reports (1 if it
/// cannot tell); more threads than that only add scheduling and stack memory.
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Checks a `--threads` value: 1 ..= [`max_threads`].
pub fn check_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        Some(n) if !(1..=max_threads()).contains(&n) => Err(format!(
            "--threads must be between 1 and {} (4 x the {} cores), got {n}",
            max_threads(),
            max_threads() / 4
        )),
        _ => Ok(()),
    }
}

impl StudyArgs {
    /// Checks the bounds.
    pub fn check(&self) -> Result<(), String> {
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(format!(
                "--runs must be between 1 and {MAX_RUNS}, got {}",
                self.runs
            ));
        }
        check_threads(self.threads)
    }
}

pub use metaprim_learners::crkr::{
    BandwidthsFrom, BufferArg, VarianceArg, DEFAULT_PILOT, MAX_ACTIVE, MAX_CAPACITY,
};
pub use metaprim_learners::gpr::MAX_TEACHER_SHOTS;
use metaprim_learners::options::{SettingsFile, MAX_SETTINGS_BYTES};
pub use metaprim_learners::rwr::RwrSetArg;
pub use metaprim_learners::LearnerArgs;
use metaprim_learners::{LearnerSpec, Resolved};

/// Parses `--eviction` ([`metaprim_learners::crkr::parse_eviction`]), the message as text.
pub fn parse_eviction(s: &str) -> Result<metaprim_core::crkr::Eviction<f64>, String> {
    metaprim_learners::crkr::parse_eviction(s).map_err(|e| e.to_string())
}

/// A settings file for the learner (issue 27.3): `--settings FILE`, `--allow-seed-overlap`.
#[derive(Args, Debug, Clone)]
pub struct SettingsArgs {
    /// Learner settings from a JSON file with a top-level "settings" object of summary.json's
    /// shape ({"lambda": {"value": 0.5, "source": "task"}, ...}): a summary.json, or the
    /// tuned.json of `metaprim tune`. Its values replace the task's defaults; flags still win.
    /// Its learner ("algo", or a summary's parameters.learner.algo) must be --algo.
    #[arg(long, value_name = "FILE")]
    pub settings: Option<std::path::PathBuf>,
    /// Run even though --seed lies within the seeds FILE was tuned on (its "tune_seeds":
    /// {"first": A, "last": B}); without it such a study is refused.
    #[arg(long, requires = "settings")]
    pub allow_seed_overlap: bool,
}

impl SettingsArgs {
    /// Refuses a `--settings FILE` inside the study's results directory `out` (issue 24: no
    /// command writes over an input it reads; a study, with `--force`, replaces the files it
    /// writes there, `summary.json` among them).
    pub fn check_outside(&self, out: &std::path::Path) -> Result<(), String> {
        let Some(path) = &self.settings else {
            return Ok(());
        };
        let (Ok(file), Ok(dir)) = (path.canonicalize(), out.canonicalize()) else {
            // A results directory that does not exist yet holds no file; a settings file that
            // does not exist is reported when it is read.
            return Ok(());
        };
        if file.starts_with(&dir) {
            return Err(format!(
                "--settings {} lies in the results directory {}, whose files this study writes: copy it elsewhere, or choose another --out",
                path.display(),
                out.display()
            ));
        }
        Ok(())
    }

    /// Reads `--settings FILE` (a regular file of at most [`MAX_SETTINGS_BYTES`]), if given.
    pub fn read(&self) -> Result<Option<SettingsFile>, String> {
        let Some(path) = &self.settings else {
            return Ok(None);
        };
        use std::io::Read as _;
        let at = |e: &dyn std::fmt::Display| format!("--settings {}: {e}", path.display());
        let f = std::fs::File::open(path).map_err(|e| at(&e))?;
        let meta = f.metadata().map_err(|e| at(&e))?;
        if !meta.is_file() {
            return Err(at(&"not a regular file"));
        }
        let mut text = String::new();
        f.take(MAX_SETTINGS_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(|e| at(&e))?;
        if text.len() as u64 > MAX_SETTINGS_BYTES {
            return Err(at(&format!(
                "larger than {MAX_SETTINGS_BYTES} bytes, not a settings file"
            )));
        }
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| at(&e))?;
        Ok(Some(SettingsFile::from_json(
            &path.display().to_string(),
            &v,
        )?))
    }
}

/// The one route of a task command's learner ([`LearnerArgs::resolve`]): the task's tuned
/// `defaults`, then `--settings FILE` (checked against `--algo` and the study's `seed`), then
/// the flags.
pub fn resolve_learner(
    learner: &LearnerArgs,
    settings: &SettingsArgs,
    seed: u64,
    defaults: LearnerSpec,
    state_dim: usize,
    meta_dim: usize,
) -> Result<Resolved, String> {
    let file = settings.read()?;
    if let Some(f) = &file {
        f.check_study(learner.algo, seed, settings.allow_seed_overlap)?;
    }
    Ok(learner.resolve(defaults, file.as_ref(), state_dim, meta_dim)?)
}

/// A checkpoint key with the study's resolved settings appended: a resume whose settings file
/// changed meanwhile (or whose flags resolve otherwise) is refused.
pub fn key_with_settings(key: String, spec: &metaprim_study::StudySpec) -> String {
    format!("{key} settings {}", spec.settings.to_json())
}

/// The board link: where the CrKR policy lives.
#[derive(Args, Debug, Clone)]
pub struct BoardArgs {
    /// Run the CrKR policy on a board: `loopback`, `serial:PATH[@BAUD]`, `tcp:HOST:PORT` or
    /// `qemu[:MACHINE]` (MACHINE `mps2-an386`, the default, or `netduinoplus2`).
    #[arg(long)]
    pub via: Option<Via>,
    /// With --via: fraction of frames the link drops, duplicates, truncates or corrupts, in each
    /// direction, in [0, 0.5] (the results stay the same).
    #[arg(long, default_value_t = 0.0)]
    pub link_faults: f64,
}

impl BoardArgs {
    /// Checks the link options against the learner: only CrKR runs on a board, in f32.
    pub fn check(&self, learner: &mut LearnerSpec, scalar_given: bool) -> Result<(), String> {
        if !(0.0..=MAX_FAULT_RATE).contains(&self.link_faults) {
            return Err(format!(
                "--link-faults must be in [0, {MAX_FAULT_RATE}], got {}",
                self.link_faults
            ));
        }
        let Some(via) = &self.via else {
            if self.link_faults > 0.0 {
                return Err(
                    "--link-faults needs --via (it damages the board link's frames)".into(),
                );
            }
            return Ok(());
        };
        if learner.algo != Algo::Crkr {
            return Err(format!(
                "--via runs the CrKR policy on a board: use it with --algo crkr, not {}",
                learner.algo.as_str()
            ));
        }
        if scalar_given && learner.scalar == Scalar::F64 {
            return Err(
                "--via runs the policy on the board, whose scalar is f32: drop --scalar f64".into(),
            );
        }
        learner.scalar = Scalar::F32;
        if *via != Via::Loopback && learner.crkr.capacity > metaprim_link::BOARD_CAPACITY {
            return Err(format!(
                "--capacity {} exceeds the board's {} samples (pass --capacity {} or less with --via {})",
                learner.crkr.capacity,
                metaprim_link::BOARD_CAPACITY,
                metaprim_link::BOARD_CAPACITY,
                via_name(via)
            ));
        }
        let schedule_capacity =
            metaprim_firmware::Handler::schedule_capacity(metaprim_link::BOARD_CAPACITY);
        if learner.crkr.bandwidth_pilot.is_some() && learner.crkr.capacity > schedule_capacity {
            return Err(format!(
                "--capacity {}: a board chooses its kernel widths from its samples (--bandwidths-from samples) for at most {schedule_capacity} samples (its scratch for the leave-one-out must fit its RAM): pass --capacity {schedule_capacity} or less, or --bandwidths / --bandwidths-from optimum, with --via {}",
                learner.crkr.capacity,
                via_name(via)
            ));
        }
        Ok(())
    }
}

/// A `--via` value's kind, for messages.
pub fn via_name(v: &Via) -> &'static str {
    match v {
        Via::Loopback => "loopback",
        Via::Serial { .. } => "serial:..",
        Via::Tcp { .. } => "tcp:..",
        _ => "qemu",
    }
}

/// Runs `go` on a rayon pool of `threads` workers (`None`: the global pool, all cores).
pub fn with_threads<R: Send>(
    threads: Option<usize>,
    go: impl FnOnce() -> R + Send,
) -> Result<R, String> {
    check_threads(threads)?;
    match threads {
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| e.to_string())?
            .install(go)),
        None => Ok(go()),
    }
}
