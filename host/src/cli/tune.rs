//! `metaprim tune TASK --algo A --trials N --tune-seeds A..B --out DIR [-- STUDY OPTIONS]`:
//! every learner tuned by one protocol (issue 27.2).
//!
//! **The search.** Trial k's settings are drawn from the learner's search space
//! ([`metaprim_learners::space`]: its default space, or `--space FILE`), each trial from its own
//! generator seeded by `--seed` and k (so trial k is the same whatever `--trials`), or, with
//! `--grid P`, the trials are the points of a grid of P positions per option. Every trial runs
//! the task's study, with the same study options (the budget: `--shots`, `--rollouts`,
//! `--episodes`, `--robot`, ... given after `--`), once on every tuning seed t of `--tune-seeds
//! A..B`: the study `metaprim TASK --algo A --OPTION VALUE ... STUDY OPTIONS --runs 1 --seed t
//! --out DIR/trials/k/t`, parsed and run in process by the binary's own command line
//! ([`super::parse`], [`super::run`]), so a trial is exactly the study a user could run. Its
//! objective is the task protocol's area under the learning curve over its episodes
//! ([`metaprim_study::objective`]: of the cannon's test cost over the optimum, the darts' game
//! cost, table tennis' miss rate), read from the study's files; a trial's objective is the mean
//! over its tuning seeds, and the best trial is the one of least objective (the first of equal
//! ones). Every learner gets the same trials and episodes for the same options.
//!
//! **Files** in `--out DIR` (written atomically, nothing time-dependent, so the same command
//! writes the same bytes whatever `--threads`):
//! - `trials.csv`: `trial,<each searched option>,objective,seed_<t>...`, one row per trial, the
//!   options as their flags take them (a list comma-separated, in quotes);
//! - `tuned.json`: `task`, `algo`, `settings` (the best trial's learner as its study's
//!   `summary.json` records it: every option keyed by the flag without `--`, each
//!   `{"value": <as the flag takes it>, "source": ...}`; what `--settings FILE` reads),
//!   `space`, `tune_seeds` (`first`, `last`), `budget` (the study options, and `runs`: 1 per
//!   seed), `trials`, `grid`, `seed`, `objective` (the best trial's), `best_trial`,
//!   `objective_per_seed` (the best trial's), `command` and `complete`;
//! - `trials/K/T/`: trial K's study on tuning seed T (its `curve.csv`, `summary.json`, ...).
//!
//! **Resuming.** Before any trial runs, `tuned.json` is written with `"complete": false` and
//! the plan (task, learner, space, seeds, budget, trials, seed, command). A tune killed and
//! started again with the same command (or `metaprim tune --resume DIR`) continues: a trial
//! study whose `summary.json` is complete, of this plan's seed and learner options, is read,
//! not run again; an unfinished one starts over. The finished files are those of an
//! uninterrupted tune. A directory holding another plan's tune is refused unless `--force`
//! (which removes its trials); one holding anything this program did not write is refused.
//!
//! Trials run in parallel (rayon, `--threads`), each study with one run; a progress bar counts
//! the studies done.

use super::{Cli, Command};
use clap::{Args, CommandFactory};
use metaprim_learners::space::{default_space, flag_text, Setting, Space};
use metaprim_learners::{Algo, LearnerSpec};
use metaprim_study::files as report;
use metaprim_study::objective::{objective, ObjectiveError};
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};

/// Most trials of one tune.
pub const MAX_TRIALS: usize = 10_000;
/// Most tuning seeds.
pub const MAX_TUNE_SEEDS: u64 = 1000;
/// Largest space file read.
const MAX_SPACE_BYTES: u64 = 1 << 20;
/// Largest result file a trial's objective reads.
const MAX_RESULT_BYTES: u64 = 256 << 20;

/// The tasks `metaprim tune` runs: those whose study takes `--algo` and the shared learner
/// options (the throwing game joins when it is on the study runner, issue 22.5).
pub const TASKS: [&str; 3] = ["cannon", "darts", "table-tennis"];

/// Study options a tune sets itself (or that would change what a trial is): refused after `--`.
const OWN_FLAGS: [&str; 11] = [
    "--algo",
    "--seed",
    "--runs",
    "--out",
    "--force",
    "--resume",
    "--threads",
    "--checkpoint-secs",
    "--no-checkpoint",
    "--lambda-sweep",
    "--picture",
];

/// Options of `metaprim tune`.
#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// The task: cannon, darts or table-tennis.
    #[arg(required_unless_present = "resume")]
    pub task: Option<String>,
    /// The learner to tune [default: crkr].
    #[arg(long, value_enum)]
    pub algo: Option<Algo>,
    /// Trials of the random search, 1 to 10000 (with --grid: the grid's size, if given).
    #[arg(long, required_unless_present_any = ["resume", "grid"])]
    pub trials: Option<usize>,
    /// The tuning seeds, `A..B` (inclusive) or one seed `A`: every trial runs one study
    /// (`--runs 1`) on each, at most 1000 seeds.
    #[arg(long, value_name = "A..B", required_unless_present = "resume")]
    pub tune_seeds: Option<String>,
    /// Output directory (trials.csv, tuned.json, trials/).
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Seed of the search's draws [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// A search space file (JSON; `metaprim_learners::space`'s format) instead of the learner's
    /// default space.
    #[arg(long, value_name = "FILE")]
    pub space: Option<PathBuf>,
    /// A grid of POINTS positions per option (every value of a choice) instead of the random
    /// search, 1 to 100.
    #[arg(long, value_name = "POINTS")]
    pub grid: Option<usize>,
    /// Worker threads (default: all cores), at most 4 x the cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace a finished tune (or another plan's) in --out, with its trials.
    #[arg(long)]
    pub force: bool,
    /// Finish the interrupted tune in DIR with the command recorded in its tuned.json (only
    /// --threads may be given with it).
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<PathBuf>,
    /// The study's options after `--` (`-- --shots 3000`, `-- --robot kuka --rollouts 260`):
    /// the budget, the same for every trial.
    #[arg(last = true, value_name = "STUDY OPTIONS")]
    pub study: Vec<String>,
}

/// Why a tune cannot run, or failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum TuneError {
    /// An option of the tune itself is bad (the message names it).
    Option(String),
    /// The space file is unreadable or invalid.
    Space {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        error: String,
    },
    /// The study options (or a trial's) do not make a study.
    Study {
        /// The study's command line.
        argv: String,
        /// Its error.
        error: String,
    },
    /// The output directory cannot be used.
    Out(String),
    /// A trial's study failed.
    Trial {
        /// The trial.
        trial: usize,
        /// The tuning seed.
        seed: u64,
        /// The study's error.
        error: String,
    },
    /// A trial's objective could not be read.
    Objective {
        /// The trial's directory.
        dir: PathBuf,
        /// Why.
        error: ObjectiveError,
    },
}

impl fmt::Display for TuneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Option(m) | Self::Out(m) => f.write_str(m),
            Self::Space { file, error } => write!(f, "--space {}: {error}", file.display()),
            Self::Study { argv, error } => write!(f, "the study `metaprim {argv}`: {error}"),
            Self::Trial { trial, seed, error } => {
                write!(f, "trial {trial} on tuning seed {seed}: {error}")
            }
            Self::Objective { dir, error } => write!(f, "{}: {error}", dir.display()),
        }
    }
}

impl std::error::Error for TuneError {}

/// A tune's plan: everything that decides its files. Built from the options alone
/// ([`Plan::new`]), the same in the binary, in Python and on a Ray cluster.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The task's command (`cannon`).
    pub task: String,
    /// The learner.
    pub algo: Algo,
    /// The search's seed.
    pub seed: u64,
    /// The tuning seeds, first and last (inclusive).
    pub tune_seeds: (u64, u64),
    /// The searched space.
    pub space: Space,
    /// `--grid`'s points per option, if a grid.
    pub grid: Option<usize>,
    /// Each trial's settings.
    pub trials: Vec<Vec<Setting>>,
    /// The study options (the budget), as given after `--`.
    pub study: Vec<String>,
    /// The output directory.
    pub out: PathBuf,
    /// The command recorded for `--resume` (without `--out`, `--force`, `--threads`).
    pub command: Vec<String>,
}

/// Parses `--tune-seeds`: `A..B` with A ≤ B, or `A`.
pub fn parse_seeds(s: &str) -> Result<(u64, u64), TuneError> {
    let bad = || {
        TuneError::Option(format!(
            "--tune-seeds {s:?}: expected A..B (first and last seed, A <= B) or one seed A"
        ))
    };
    let (a, b): (u64, u64) = match s.split_once("..") {
        Some((a, b)) => (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        ),
        None => {
            let a = s.trim().parse().map_err(|_| bad())?;
            (a, a)
        }
    };
    if a > b {
        return Err(bad());
    }
    if b - a >= MAX_TUNE_SEEDS {
        return Err(TuneError::Option(format!(
            "--tune-seeds {s}: at most {MAX_TUNE_SEEDS} seeds, got {}",
            (b - a).saturating_add(1)
        )));
    }
    Ok((a, b))
}

/// The learner spec a study command line gives (the task's tuned defaults with its options):
/// what the learner's default space is built around, and what a finished trial's
/// `summary.json` must record.
pub fn learner_spec(argv: &[String]) -> Result<LearnerSpec, TuneError> {
    let err = |error: String| TuneError::Study {
        argv: argv.join(" "),
        error,
    };
    let full = std::iter::once("metaprim".to_string()).chain(argv.iter().cloned());
    let cli = <Cli as clap::Parser>::try_parse_from(full)
        .map_err(|e| err(e.to_string().trim_end().to_string()))?;
    let spec = match &cli.command {
        Command::Cannon(a) => super::cannon::spec_from_args(a),
        Command::Darts(a) => super::darts::spec_from_args(a),
        Command::TableTennis(a) => super::table_tennis::spec_from_args(a),
        _ => {
            return Err(err(format!(
                "tune runs the studies of {}",
                TASKS.join(", ")
            )))
        }
    };
    spec.map(|s| s.learner).map_err(err)
}

/// Whether the subcommand `task` takes the long option `id` (clap's id, `no_checkpoint`).
fn takes(task: &str, id: &str) -> bool {
    Cli::command()
        .find_subcommand(task)
        .is_some_and(|c| c.get_arguments().any(|a| a.get_id() == id))
}

/// The value of a setting as flag arguments (`--lambda 0.5`).
fn setting_args(settings: &[Setting]) -> Vec<String> {
    settings
        .iter()
        .flat_map(|(n, v)| [format!("--{n}"), flag_text(v)])
        .collect()
}

impl Plan {
    /// The plan of `args` (reading `--resume DIR`'s recorded command, and `--space FILE`):
    /// every option, the study options and every trial's study are checked before anything
    /// runs.
    pub fn new(args: &TuneArgs) -> Result<Self, TuneError> {
        if let Some(dir) = &args.resume {
            return Self::resumed(dir, args);
        }
        let task = args.task.clone().unwrap_or_default();
        if !TASKS.contains(&task.as_str()) {
            return Err(TuneError::Option(format!(
                "tune {task:?}: tune runs the studies of {} (throw-game once it is on the study runner)",
                TASKS.join(", ")
            )));
        }
        let algo = args.algo.unwrap_or(Algo::Crkr);
        let seed = args.seed.unwrap_or(1);
        let tune_seeds = parse_seeds(args.tune_seeds.as_deref().unwrap_or(""))?;
        let out = args
            .out
            .clone()
            .ok_or_else(|| TuneError::Option("--out DIR is needed".into()))?;
        for a in &args.study {
            let flag = a.split_once('=').map_or(a.as_str(), |(f, _)| f);
            if OWN_FLAGS.contains(&flag) {
                return Err(TuneError::Option(format!(
                    "{flag} after --: the tune sets it for every trial (--algo, --seed, --runs 1, --out DIR/trials/K/T); give --algo before --, and --threads / --force to the tune"
                )));
            }
        }
        let mut base = vec![task.clone(), "--algo".into(), algo.as_str().into()];
        base.extend(args.study.iter().cloned());
        let spec = learner_spec(&base)?;
        let declared = default_space(&spec);
        let space = match &args.space {
            Some(file) => {
                // No command writes over an input it reads (issue 24): the tune writes its
                // files, and with --force replaces them, in --out.
                if let (Ok(f), Ok(d)) = (file.canonicalize(), out.canonicalize()) {
                    if f.starts_with(&d) {
                        return Err(TuneError::Space {
                            file: file.clone(),
                            error: format!(
                                "lies in the tune's --out {}, whose files the tune writes: copy it elsewhere",
                                out.display()
                            ),
                        });
                    }
                }
                let text = read_small(file, MAX_SPACE_BYTES).map_err(|error| TuneError::Space {
                    file: file.clone(),
                    error,
                })?;
                Space::from_json(&text, &declared).map_err(|e| TuneError::Space {
                    file: file.clone(),
                    error: e.to_string(),
                })?
            }
            None => declared.searched(),
        };
        if space.dims.is_empty() {
            return Err(TuneError::Option(format!(
                "--algo {} has nothing to search by default: give --space FILE",
                algo.as_str()
            )));
        }
        for d in &space.dims {
            let flag = format!("--{}", d.name);
            if args
                .study
                .iter()
                .any(|a| *a == flag || a.starts_with(&format!("{flag}=")))
            {
                return Err(TuneError::Option(format!(
                    "{flag} after --: the option is searched (drop it, or leave it out of --space)"
                )));
            }
        }
        let trials = match args.grid {
            Some(p) => {
                if !(1..=100).contains(&p) {
                    return Err(TuneError::Option(format!(
                        "--grid must be between 1 and 100 points per option, got {p}"
                    )));
                }
                let n = space.grid_len(p);
                if n > MAX_TRIALS {
                    return Err(TuneError::Option(format!(
                        "--grid {p}: {n} trials, more than {MAX_TRIALS}"
                    )));
                }
                if args.trials.is_some_and(|t| t != n) {
                    return Err(TuneError::Option(format!(
                        "--trials {} with --grid {p}: the grid has {n} trials (leave --trials out)",
                        args.trials.unwrap_or(0)
                    )));
                }
                space.grid(p)
            }
            None => {
                let n = args.trials.unwrap_or(0);
                if !(1..=MAX_TRIALS).contains(&n) {
                    return Err(TuneError::Option(format!(
                        "--trials must be between 1 and {MAX_TRIALS}, got {n}"
                    )));
                }
                (0..n as u64).map(|k| space.draw(seed, k)).collect()
            }
        };
        let mut command = vec!["tune".to_string()];
        command.extend(base[..1].iter().cloned());
        command.extend(["--algo".into(), algo.as_str().into()]);
        command.extend(["--seed".into(), seed.to_string()]);
        command.extend([
            "--tune-seeds".into(),
            format!("{}..{}", tune_seeds.0, tune_seeds.1),
        ]);
        match args.grid {
            Some(p) => command.extend(["--grid".into(), p.to_string()]),
            None => command.extend(["--trials".into(), trials.len().to_string()]),
        }
        if let Some(f) = &args.space {
            command.extend(["--space".into(), f.display().to_string()]);
        }
        if !args.study.is_empty() {
            command.push("--".into());
            command.extend(args.study.iter().cloned());
        }
        let plan = Self {
            task,
            algo,
            seed,
            tune_seeds,
            space,
            grid: args.grid,
            trials,
            study: args.study.clone(),
            out,
            command,
        };
        // Every trial's study is checked before anything runs.
        for k in 0..plan.trials.len() {
            learner_spec(&plan.study_argv(k, tune_seeds.0))?;
        }
        Ok(plan)
    }

    /// `--resume DIR`: the plan of the command recorded in DIR's `tuned.json`.
    fn resumed(dir: &Path, args: &TuneArgs) -> Result<Self, TuneError> {
        let given = args.task.is_some()
            || args.algo.is_some()
            || args.trials.is_some()
            || args.tune_seeds.is_some()
            || args.seed.is_some()
            || args.space.is_some()
            || args.grid.is_some()
            || args.force
            || !args.study.is_empty();
        if given {
            return Err(TuneError::Option(
                "--resume DIR takes the command recorded in DIR/tuned.json: give no other option but --threads".into(),
            ));
        }
        let p = dir.join(TUNED);
        let text = read_small(&p, MAX_SPACE_BYTES)
            .map_err(|e| TuneError::Out(format!("--resume {}: {e}", dir.display())))?;
        let command: Vec<String> = serde_json::from_str::<Value>(&text)
            .ok()
            .and_then(|v| serde_json::from_value(v.get("command")?.clone()).ok())
            .ok_or_else(|| {
                TuneError::Out(format!(
                    "--resume {}: its tuned.json records no tune command",
                    dir.display()
                ))
            })?;
        let argv = std::iter::once("metaprim".to_string()).chain(command.iter().cloned());
        let cli = <Cli as clap::Parser>::try_parse_from(argv).map_err(|e| {
            TuneError::Out(format!(
                "--resume {}: the recorded command does not parse: {}",
                dir.display(),
                e.kind()
            ))
        })?;
        let Command::Tune(mut rec) = cli.command else {
            return Err(TuneError::Out(format!(
                "--resume {}: the recorded command is not a tune",
                dir.display()
            )));
        };
        rec.out = Some(dir.to_path_buf());
        rec.threads = args.threads;
        Self::new(&rec)
    }

    /// The tuning seeds, in order.
    pub fn seeds(&self) -> Vec<u64> {
        (self.tune_seeds.0..=self.tune_seeds.1).collect()
    }

    /// Every (trial, tuning seed) study of the plan, trial-major.
    pub fn studies(&self) -> Vec<(usize, u64)> {
        (0..self.trials.len())
            .flat_map(|k| self.seeds().into_iter().map(move |t| (k, t)))
            .collect()
    }

    /// Where trial `k`'s study on seed `t` writes: `OUT/trials/K/T`.
    pub fn study_dir(&self, k: usize, t: u64) -> PathBuf {
        self.out
            .join(TRIALS_DIR)
            .join(k.to_string())
            .join(t.to_string())
    }

    /// The command line of trial `k`'s study on tuning seed `t` (without the program name):
    /// the task, the learner, the trial's settings, the study options, `--runs 1 --seed t
    /// --out OUT/trials/k/t` and, where the study checkpoints, `--no-checkpoint` (a trial is
    /// re-run whole; the tune resumes by trials).
    pub fn study_argv(&self, k: usize, t: u64) -> Vec<String> {
        let mut a = vec![
            self.task.clone(),
            "--algo".into(),
            self.algo.as_str().into(),
        ];
        a.extend(setting_args(&self.trials[k]));
        a.extend(self.study.iter().cloned());
        a.extend(["--runs".into(), "1".into(), "--seed".into(), t.to_string()]);
        a.extend(["--out".into(), self.study_dir(k, t).display().to_string()]);
        if takes(&self.task, "no_checkpoint") {
            a.push("--no-checkpoint".into());
        }
        a
    }

    /// The plan's record in `tuned.json` (what a resumed tune must match).
    fn record(&self) -> Value {
        json!({
            "task": self.task,
            "algo": self.algo.as_str(),
            "space": self.space.to_json(),
            "tune_seeds": {"first": self.tune_seeds.0, "last": self.tune_seeds.1},
            "budget": self.budget(),
            "trials": self.trials.len(),
            "grid": self.grid,
            "seed": self.seed,
            "command": self.command,
        })
    }

    /// The study options as JSON (`--shots 3000` → `"shots": 3000`, a bare flag → true), and
    /// `runs`: the runs per tuning seed (1).
    pub fn budget(&self) -> Value {
        let mut o = Map::new();
        let mut it = self.study.iter().peekable();
        while let Some(a) = it.next() {
            let Some(flag) = a.strip_prefix("--") else {
                continue;
            };
            let (name, value) = match flag.split_once('=') {
                Some((n, v)) => (n.to_string(), Some(v.to_string())),
                None if it.peek().is_some_and(|n| !n.starts_with("--")) => {
                    (flag.to_string(), it.next().cloned())
                }
                None => (flag.to_string(), None),
            };
            let v = match value {
                None => Value::Bool(true),
                Some(v) => match v.parse::<u64>() {
                    Ok(n) => json!(n),
                    Err(_) => v
                        .parse::<f64>()
                        .map_or(Value::String(v.clone()), |x| json!(x)),
                },
            };
            o.insert(name, v);
        }
        o.insert("runs".into(), json!(1));
        Value::Object(o)
    }
}

/// `tuned.json`.
pub const TUNED: &str = "tuned.json";
/// `trials.csv`.
pub const TRIALS_CSV: &str = "trials.csv";
/// The directory of the trials' studies.
pub const TRIALS_DIR: &str = "trials";
/// The files a tune writes into its `--out` (besides `trials/`).
const TUNE_FILES: [&str; 3] = [TUNED, TRIALS_CSV, report::LOCK_FILE];

fn read_small(p: &Path, max: u64) -> Result<String, String> {
    let m = std::fs::metadata(p).map_err(|e| e.to_string())?;
    if !m.is_file() || m.len() > max {
        return Err(format!("not a regular file of at most {max} bytes"));
    }
    std::fs::read_to_string(p).map_err(|e| e.to_string())
}

/// Whether `name` is a plain decimal number (a trial or a seed directory).
fn numeric(name: &str) -> bool {
    !name.is_empty() && name.bytes().all(|b| b.is_ascii_digit())
}

/// The entries of a tune's `--out` that this program did not write: anything but
/// [`TUNE_FILES`] (and their temporaries) and `trials/K/T/` directories, each of which must
/// itself be ours ([`report::check_ours`]).
fn check_tune_dir(dir: &Path) -> Result<(), TuneError> {
    let at = |e: std::io::Error| TuneError::Out(format!("--out {}: {e}", dir.display()));
    let foreign = |p: &Path| {
        TuneError::Out(format!(
            "--out {}: holds {}, which this program did not write: it is never replaced or removed, even with --force: choose another --out, or move it away",
            dir.display(),
            p.display()
        ))
    };
    for e in std::fs::read_dir(dir).map_err(at)? {
        let e = e.map_err(at)?;
        let (name, t) = (e.file_name(), e.file_type().map_err(at)?);
        let n = name.to_str().unwrap_or("");
        if t.is_file()
            && TUNE_FILES
                .iter()
                .any(|f| n == *f || report::is_tmp_of(n, f))
        {
            continue;
        }
        if !(t.is_dir() && n == TRIALS_DIR) {
            return Err(foreign(&e.path()));
        }
        for k in std::fs::read_dir(e.path()).map_err(at)? {
            let k = k.map_err(at)?;
            if !(k.file_type().map_err(at)?.is_dir() && numeric(&k.file_name().to_string_lossy())) {
                return Err(foreign(&k.path()));
            }
            for s in std::fs::read_dir(k.path()).map_err(at)? {
                let s = s.map_err(at)?;
                if !(s.file_type().map_err(at)?.is_dir()
                    && numeric(&s.file_name().to_string_lossy()))
                {
                    return Err(foreign(&s.path()));
                }
                report::check_ours(&s.path(), "--out").map_err(TuneError::Out)?;
            }
        }
    }
    Ok(())
}

/// Removes the files of a study directory this program wrote ([`report::OWN_FILES`] but the
/// lock), after [`check_tune_dir`] found only ours: an unfinished trial starts clean.
fn clear_study(dir: &Path) -> Result<(), TuneError> {
    for f in report::OWN_FILES {
        if f == report::LOCK_FILE {
            continue;
        }
        match std::fs::remove_file(dir.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(TuneError::Out(format!("{}: {e}", dir.join(f).display())))
            }
            _ => {}
        }
    }
    Ok(())
}

/// Removes a tune's `trials/` tree (our studies only, checked by [`check_tune_dir`] first).
fn remove_trials(out: &Path) -> Result<(), TuneError> {
    let root = out.join(TRIALS_DIR);
    let at = |e: std::io::Error| TuneError::Out(format!("{}: {e}", root.display()));
    if !root.exists() {
        return Ok(());
    }
    for k in std::fs::read_dir(&root).map_err(at)? {
        let k = k.map_err(at)?.path();
        for s in std::fs::read_dir(&k).map_err(at)? {
            let s = s.map_err(at)?.path();
            clear_study(&s)?;
            let _ = std::fs::remove_file(s.join(report::LOCK_FILE));
            report::remove_stale_tmps(&s).map_err(at)?;
            std::fs::remove_dir(&s).map_err(at)?;
        }
        std::fs::remove_dir(&k).map_err(at)?;
    }
    std::fs::remove_dir(&root).map_err(at)
}

/// Runs one trial's study (its command line `argv`, [`Plan::study_argv`]) of the task `task`
/// in process, unless its directory already holds its finished results (a complete
/// `summary.json` of the same seed and learner; the tune's `tuned.json` vouches for the rest:
/// [`Tuner::open`] removes another plan's trials), and returns its objective
/// ([`metaprim_study::objective`]). This is all a worker needs (a Ray task calls it through
/// the Python package): the study's progress bar is hidden.
pub fn run_study(task: &str, argv: &[String]) -> Result<f64, TuneError> {
    let _quiet = report::hide_progress();
    let flag = |f: &str| {
        argv.iter()
            .position(|a| a == f)
            .and_then(|i| argv.get(i + 1))
            .cloned()
    };
    let dir = PathBuf::from(flag("--out").ok_or_else(|| TuneError::Study {
        argv: argv.join(" "),
        error: "no --out".into(),
    })?);
    let seed: u64 = flag("--seed").and_then(|s| s.parse().ok()).unwrap_or(0);
    let study_err = |error: String| TuneError::Study {
        argv: argv.join(" "),
        error,
    };
    let algo = learner_spec(argv)?.algo;
    let files = |name: &str| read_small(&dir.join(name), MAX_RESULT_BYTES).ok();
    let finished = files("summary.json")
        .and_then(|s| serde_json::from_str::<Value>(&s).ok())
        .is_some_and(|s| {
            s["complete"] == json!(true)
                && s["seed"] == json!(seed)
                && s["parameters"]["learner"]["algo"] == json!(algo.as_str())
        });
    if !finished {
        if dir.exists() {
            clear_study(&dir)?;
        }
        let full: Vec<OsString> = std::iter::once(OsString::from("metaprim"))
            .chain(argv.iter().map(OsString::from))
            .collect();
        let cli = match super::parse(full) {
            Ok(Ok(c)) => c,
            Ok(Err(e)) => return Err(study_err(e.to_string())),
            Err(e) => return Err(study_err(e)),
        };
        super::run(cli).map_err(study_err)?;
    }
    objective(task, &files).map_err(|error| TuneError::Objective {
        dir: dir.clone(),
        error,
    })
}

/// A tune's output directory, checked and locked for one writer ([`Tuner::open`]), with its
/// plan.
pub struct Tuner {
    /// The plan.
    pub plan: Plan,
    _lock: report::DirLock,
}

impl Tuner {
    /// Prepares `plan.out` for the tune and locks it: created if missing; refused if it holds
    /// anything this program did not write, a finished tune (unless `force`) or another plan's
    /// tune (unless `force`, which removes that tune's trials). A fresh or replaced tune's
    /// partial `tuned.json` (`"complete": false`, the plan) is written before any trial runs;
    /// the same plan's unfinished tune is continued.
    pub fn open(plan: Plan, force: bool) -> Result<Self, TuneError> {
        let out = plan.out.clone();
        match std::fs::metadata(&out) {
            Ok(m) if !m.is_dir() => {
                return Err(TuneError::Out(format!(
                    "--out {}: exists and is not a directory",
                    out.display()
                )))
            }
            Ok(_) => {}
            Err(_) => std::fs::create_dir_all(&out).map_err(|e| {
                TuneError::Out(format!(
                    "--out {}: cannot create the directory: {e}",
                    out.display()
                ))
            })?,
        }
        let lock = report::lock_dir(&out, "--out").map_err(TuneError::Out)?;
        check_tune_dir(&out)?;
        report::remove_stale_tmps(&out)
            .map_err(|e| TuneError::Out(format!("--out {}: {e}", out.display())))?;
        let rec = plan.record();
        let tuned = out.join(TUNED);
        let old = read_small(&tuned, MAX_RESULT_BYTES)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let same = |o: &Value| {
            rec.as_object()
                .is_some_and(|r| r.iter().all(|(k, v)| o.get(k) == Some(v)))
        };
        let fresh = match &old {
            None if tuned.exists() || out.join(TRIALS_DIR).exists() || out.join(TRIALS_CSV).exists() => {
                return Err(TuneError::Out(format!(
                    "--out {}: holds a tune's files but no tuned.json written by this program: refused even with --force; remove the directory yourself if it is yours",
                    out.display()
                )))
            }
            None => true,
            Some(o) if !o["complete"].is_boolean() => {
                return Err(TuneError::Out(format!(
                    "--out {}: its tuned.json was not written by this program",
                    out.display()
                )))
            }
            Some(o) if same(o) && o["complete"] == json!(false) => false,
            Some(o) if !force => {
                return Err(TuneError::Out(if same(o) {
                    format!(
                        "--out {}: already holds this tune's results; pass --force to run it again, or choose another --out",
                        out.display()
                    )
                } else {
                    format!(
                        "--out {}: holds a tune of other options ({}); pass --force to replace it, --resume {} to finish it, or choose another --out",
                        out.display(),
                        o["command"].as_array().map_or(String::new(), |c| c.iter().map(flag_text).collect::<Vec<_>>().join(" ")),
                        out.display()
                    )
                }))
            }
            Some(_) => {
                remove_trials(&out)?;
                true
            }
        };
        if fresh {
            let _ = std::fs::remove_file(out.join(TRIALS_CSV));
            let mut partial = rec;
            partial["complete"] = json!(false);
            report::write_json(&tuned, &partial)
                .map_err(|e| TuneError::Out(format!("{}: {e}", tuned.display())))?;
        }
        Ok(Self { plan, _lock: lock })
    }

    /// Writes `trials.csv` and the finished `tuned.json` from every study's objective
    /// (`objectives[i]` of [`Plan::studies`]`()[i]`), and returns `tuned.json`.
    pub fn finish(&self, objectives: &[f64]) -> Result<Value, TuneError> {
        let p = &self.plan;
        let seeds = p.seeds();
        if objectives.len() != p.trials.len() * seeds.len() {
            return Err(TuneError::Option(format!(
                "{} objectives for {} trials x {} seeds",
                objectives.len(),
                p.trials.len(),
                seeds.len()
            )));
        }
        let per_trial: Vec<&[f64]> = objectives.chunks(seeds.len()).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let means: Vec<f64> = per_trial.iter().map(|v| mean(v)).collect();
        // The least mean objective; the first of equal ones (NaN never wins).
        let best = (0..means.len())
            .reduce(|b, k| {
                if means[k] < means[b] || means[b].is_nan() {
                    k
                } else {
                    b
                }
            })
            .unwrap_or(0);
        let mut csv = String::from("trial");
        for d in &p.space.dims {
            csv.push(',');
            csv.push_str(&d.name);
        }
        csv.push_str(",objective");
        for t in &seeds {
            csv.push_str(&format!(",seed_{t}"));
        }
        csv.push('\n');
        for (k, s) in p.trials.iter().enumerate() {
            csv.push_str(&k.to_string());
            for (_, v) in s {
                let t = flag_text(v);
                csv.push(',');
                if t.contains(',') {
                    csv.push_str(&format!("\"{t}\""));
                } else {
                    csv.push_str(&t);
                }
            }
            csv.push_str(&format!(",{:e}", means[k]));
            for o in per_trial[k] {
                csv.push_str(&format!(",{o:e}"));
            }
            csv.push('\n');
        }
        let path = p.out.join(TRIALS_CSV);
        report::write_atomic(&path, &csv)
            .map_err(|e| TuneError::Out(format!("{}: {e}", path.display())))?;
        // The best trial's settings as its study's summary.json records them: every option of
        // the learner with its value and source (the searched ones and any study option given
        // after `--` are `flag`), so `--settings tuned.json` reproduces the trial's learner.
        let best_summary = p.study_dir(best, seeds[0]).join("summary.json");
        let settings = std::fs::read(&best_summary)
            .ok()
            .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
            .and_then(|v| v.get("settings").cloned())
            .filter(Value::is_object)
            .ok_or_else(|| {
                TuneError::Out(format!(
                    "{}: the best trial's summary has no \"settings\" object",
                    best_summary.display()
                ))
            })?;
        let mut per_seed = Map::new();
        for (t, o) in seeds.iter().zip(per_trial[best]) {
            per_seed.insert(t.to_string(), json!(o));
        }
        let mut v = p.record();
        v["settings"] = settings;
        v["objective"] = json!(means[best]);
        v["best_trial"] = json!(best);
        v["objective_per_seed"] = Value::Object(per_seed);
        v["objective_is"] = objective_name(&p.task).into();
        v["complete"] = json!(true);
        let path = p.out.join(TUNED);
        report::write_json(&path, &v)
            .map_err(|e| TuneError::Out(format!("{}: {e}", path.display())))?;
        Ok(v)
    }
}

/// What a task's objective measures, for `tuned.json` and the closing line.
fn objective_name(task: &str) -> &'static str {
    match task {
        "cannon" => "area under the curve of the test cost over the optimum, over the shots",
        "darts" => "mean game cost over the curve",
        "table-tennis" => "mean miss rate over the curve",
        "throw-game" => "mean points lost per game",
        _ => "",
    }
}

/// Runs `metaprim tune`.
pub fn run(a: &TuneArgs) -> Result<(), String> {
    super::args::check_threads(a.threads)?;
    let plan = Plan::new(a).map_err(|e| e.to_string())?;
    let tuner = Tuner::open(plan, a.force).map_err(|e| e.to_string())?;
    let p = &tuner.plan;
    let studies = p.studies();
    let pb = report::progress_bar(
        studies.len() as u64,
        "studies",
        format!("tune {} {}", p.task, p.algo.as_str()),
    )?;
    let t0 = std::time::Instant::now();
    let objectives = super::args::with_threads(a.threads, || {
        studies
            .par_iter()
            .map(|&(k, t)| {
                let r = run_study(&p.task, &p.study_argv(k, t));
                pb.inc(1);
                r
            })
            .collect::<Result<Vec<f64>, TuneError>>()
    })?
    .map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let v = tuner.finish(&objectives).map_err(|e| e.to_string())?;
    // The searched options of the best trial (tuned.json's "settings" holds every option).
    let settings: Vec<String> = v["settings"]
        .as_object()
        .into_iter()
        .flatten()
        .filter(|(n, _)| {
            let best = v["best_trial"].as_u64().unwrap_or(0) as usize;
            p.trials
                .get(best)
                .is_some_and(|t| t.iter().any(|(m, _)| m == *n))
        })
        .map(|(n, s)| format!("--{n} {}", flag_text(&s["value"])))
        .collect();
    println!(
        "tune {} {}: best trial {} of {}, objective {:.6} ({}): {}",
        p.task,
        p.algo.as_str(),
        v["best_trial"],
        p.trials.len(),
        v["objective"].as_f64().unwrap_or(f64::NAN),
        objective_name(&p.task),
        settings.join(" ")
    );
    eprintln!(
        "{} studies ({} trials x {} seeds) in {:.1} s wall",
        studies.len(),
        p.trials.len(),
        p.seeds().len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
