//! What every task command does around the study runner: the learners in process or on a board
//! behind a link, the thread pool, the progress bar, the result files and the closing lines.

use super::args::{with_threads, BoardArgs, CheckpointArgs, StudyArgs};
use metaprim_learners::remote::{self as remote, Boards};
use metaprim_learners::LearnError;
use metaprim_link::Via;
use metaprim_study::checkpoint::{self as checkpoint, Checkpointer};
use metaprim_study::files as report;
use metaprim_study::Protocol;
use metaprim_study::{self as study, LearnerFactory, StudyRecord, StudySpec, TaskFactory};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The learners of a study: in process, or on boards behind a link.
pub struct Learners<'a> {
    boards: Option<Arc<Boards>>,
    make: Box<LearnerFactory<'a>>,
}

impl<'a> Learners<'a> {
    /// The learners of `spec` on tasks from `make_task`: on boards when `board.via` is given.
    pub fn new<T: Protocol>(
        spec: &StudySpec,
        board: &BoardArgs,
        make_task: &'a TaskFactory<'a, T>,
    ) -> Result<Self, String> {
        let boards = match &board.via {
            Some(via) => Some(Boards::new(
                via.clone(),
                board.link_faults,
                spec.learner.crkr.capacity,
                spec.seed,
                // A reply takes ~1 ms over TCP or QEMU's UART; a serial frame up to ~30 ms at 115200.
                Duration::from_millis(match via {
                    Via::Serial { .. } => 200,
                    _ => 50,
                }),
            )?),
            None => None,
        };
        let make: Box<LearnerFactory<'a>> = match &boards {
            Some(b) => Box::new(remote::factory(b.clone(), spec.seed)),
            None => Box::new(study::in_process(spec.seed, make_task)),
        };
        Ok(Self { boards, make })
    }

    /// Threads for the runs: one board (port, socket, QEMU) is taken by the runs in turn.
    pub fn threads(&self, threads: Option<usize>) -> Option<usize> {
        if self.boards.as_ref().is_some_and(|b| b.shared()) {
            Some(1)
        } else {
            threads
        }
    }

    /// Runs one study with a progress bar of `unit`s; returns it and its wall time in seconds.
    pub fn run<T: Protocol>(
        &self,
        spec: &StudySpec,
        make_task: &TaskFactory<'_, T>,
        unit: &str,
    ) -> Result<(StudyRecord<T::Eval>, f64), String> {
        let label = spec.label.clone().unwrap_or_else(|| spec.learner.label());
        let pb = report::progress_bar(spec.runs as u64 * spec.episodes, unit, label)?;
        let t0 = Instant::now();
        let st = study::run_study(spec, make_task, self.make.as_ref(), &|n| pb.inc(n))
            .map_err(|e| e.to_string())?;
        let secs = t0.elapsed().as_secs_f64();
        pb.finish_and_clear();
        Ok((st, secs))
    }

    /// [`Learners::run`] as study `index` of the checkpoint `ck` ([`study::run_study_checkpointed`]).
    /// Stopped by a signal, it marks the process as interrupted ([`checkpoint::mark_interrupted`])
    /// and says where the checkpoint is.
    pub fn run_checkpointed<T: Protocol>(
        &self,
        spec: &StudySpec,
        make_task: &TaskFactory<'_, T>,
        unit: &str,
        ck: &Checkpointer<T::Eval>,
        index: usize,
    ) -> Result<(StudyRecord<T::Eval>, f64), String>
    where
        T::Eval: Serialize + DeserializeOwned,
    {
        let label = spec.label.clone().unwrap_or_else(|| spec.learner.label());
        let pb = report::progress_bar(spec.runs as u64 * spec.episodes, unit, label)?;
        let t0 = Instant::now();
        let r = study::run_study_checkpointed(
            spec,
            make_task,
            self.make.as_ref(),
            &|n| pb.inc(n),
            ck,
            index,
        );
        let secs = t0.elapsed().as_secs_f64();
        pb.finish_and_clear();
        match r {
            Ok(st) => Ok((st, secs)),
            Err(LearnError::Interrupted(sig)) => {
                checkpoint::mark_interrupted(sig);
                Err(format!(
                    "stopped by signal {sig}: the checkpoint {} is up to date; finish the study with the same command and options and --resume {}",
                    ck.dir().join(checkpoint::FILE).display(),
                    ck.results().display()
                ))
            }
            Err(e) => Err(e.to_string()),
        }
    }

    /// Prints the board link's traffic (stderr), if the policy lived on boards, for runs of
    /// `episodes` learning episodes each.
    pub fn report_link(&self, episodes: u64) {
        if let Some(b) = &self.boards {
            self.report_link_done(b.totals().runs * episodes);
        }
    }

    /// [`Learners::report_link`] for runs of different lengths (the throwing game's): `done`
    /// learning episodes in all.
    pub fn report_link_done(&self, done: u64) {
        if let Some(b) = &self.boards {
            let t = b.totals();
            let n = done.max(1) as f64;
            eprintln!(
                "board link: {} runs, {done} episodes, {} requests, {} resends, {} B to the board, {} B back ({:.1} B per episode, evaluation included), {} clamped",
                t.runs,
                t.requests,
                t.resends,
                t.bytes_tx,
                t.bytes_rx,
                (t.bytes_tx + t.bytes_rx) as f64 / n,
                t.clamps
            );
        }
    }
}

/// How [`run_and_write`] runs a study and treats `--out`: the worker threads, whether
/// results already in `--out` may be replaced, and its checkpoints.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunOpts {
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Replace results already in `--out` (`--force`).
    pub force: bool,
    /// Checkpoint the study (`None`: no checkpoint, a signal ends it at once).
    pub checkpoint: Option<Checkpointing>,
}

/// A study's checkpoints ([`metaprim_study::checkpoint`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Checkpointing {
    /// Time between periodic checkpoints (`None`: only when a run is done and on a signal).
    pub interval: Option<Duration>,
    /// `--resume DIR`: finish the study checkpointed in DIR, which replaces `--out`.
    pub resume: Option<PathBuf>,
    /// What the checkpoint must have been made by ([`super::args::checkpoint_key`]).
    pub key: String,
    /// `--no-checkpoint`: none is written ([`run_and_write`] runs without one).
    pub disabled: bool,
}

impl Checkpointing {
    /// From `--checkpoint-secs` and `--resume`, for a command whose options give `key`.
    pub fn new(a: &CheckpointArgs, key: String) -> Result<Self, String> {
        Ok(Self {
            interval: a.interval()?,
            resume: a.resume.clone(),
            key,
            disabled: a.no_checkpoint,
        })
    }

    /// The results directory: `--resume DIR`'s, else `out`.
    pub fn out<'p>(&'p self, out: &'p Path) -> &'p Path {
        self.resume.as_deref().unwrap_or(out)
    }

    /// The checkpoint in `dir` for studies of `runs` runs each: read back with `--resume`
    /// (`dir` must then be a directory), else fresh.
    pub fn open<E: Serialize + DeserializeOwned + Clone>(
        &self,
        dir: &Path,
        results: &Path,
        runs: &[usize],
    ) -> Result<Checkpointer<E>, String> {
        let ck = if self.resume.is_some() {
            Checkpointer::resume(dir, results, &self.key, runs, self.interval)
        } else {
            Checkpointer::new(dir, results, &self.key, runs, self.interval)
        }?;
        Ok(match super::resume::recorded_command() {
            Some(argv) => ck.with_command(argv),
            None => ck,
        })
    }
}

impl From<&StudyArgs> for RunOpts {
    fn from(a: &StudyArgs) -> Self {
        Self {
            threads: a.threads,
            force: a.force,
            checkpoint: None,
        }
    }
}

impl From<(&StudyArgs, Checkpointing)> for RunOpts {
    fn from((a, c): (&StudyArgs, Checkpointing)) -> Self {
        Self {
            checkpoint: Some(c),
            ..Self::from(a)
        }
    }
}

/// A bare thread count (the older call form): results already in `--out` are never replaced.
impl From<Option<usize>> for RunOpts {
    fn from(threads: Option<usize>) -> Self {
        Self {
            threads,
            force: false,
            checkpoint: None,
        }
    }
}

/// Runs one study of `spec` and writes its files into `out`; returns it, its task's summary
/// and the wall time in seconds. The whole command for tasks with one study per invocation.
///
/// Before anything runs (no board is contacted), `out` is checked, created and locked
/// ([`report::prepare_out`]): a file, a path that cannot be created, files there that this
/// program did not write (even with `--force`), results already there without `--force`, or
/// another study writing there are an error naming the path. A board's handshake comes next,
/// before the checkpoint is written, so a dead board leaves none. Pass `&args.study` as `opts`, or
/// `(&args.study, checkpointing)` for a checkpointed study: its checkpoint and partial
/// `summary.json` live in `out` (with `--resume DIR`, in DIR, which replaces `out`) and the
/// checkpoint is removed once the results are written.
pub fn run_and_write<T: Protocol>(
    spec: &StudySpec,
    board: &BoardArgs,
    opts: impl Into<RunOpts>,
    make_task: &TaskFactory<'_, T>,
    unit: &str,
    out: &Path,
) -> Result<(StudyRecord<T::Eval>, serde_json::Value, f64), String>
where
    T::Eval: Serialize + DeserializeOwned,
{
    run_and_write_with(spec, board, opts, make_task, unit, out, &|_| Vec::new())
}

/// A task's tables beside `curve.csv` and `summary.json`: (file name, text) from the study.
pub type ExtraFiles<'a, E> = dyn Fn(&StudyRecord<E>) -> Vec<(&'static str, String)> + 'a;

/// [`run_and_write`] with the task's further tables (`extra`: the throwing game's `games.csv`
/// and `probs.csv`), written atomically before `summary.json`, which comes last (the manifest
/// says `"complete": true` only once every file is there), while the checkpoint still exists.
pub fn run_and_write_with<T: Protocol>(
    spec: &StudySpec,
    board: &BoardArgs,
    opts: impl Into<RunOpts>,
    make_task: &TaskFactory<'_, T>,
    unit: &str,
    out: &Path,
    extra: &ExtraFiles<'_, T::Eval>,
) -> Result<(StudyRecord<T::Eval>, serde_json::Value, f64), String>
where
    T::Eval: Serialize + DeserializeOwned,
{
    let RunOpts {
        threads,
        force,
        checkpoint,
    } = opts.into();
    let checkpoint = checkpoint.filter(|c| !c.disabled);
    let out = checkpoint.as_ref().map_or(out, |c| c.out(out));
    let resuming = checkpoint.as_ref().is_some_and(|c| c.resume.is_some());
    // Held until the results are written: a second writer into `out` is refused at once.
    let _lock = report::prepare_out(out, force, resuming)?;
    // The board first (its handshake): a dead board fails here, before a checkpoint exists.
    let learners = Learners::new(spec, board, make_task)?;
    let ck = match &checkpoint {
        Some(c) => Some(c.open::<T::Eval>(out, out, &[spec.runs])?),
        None => None,
    };
    let (st, secs) = with_threads(learners.threads(threads), || match &ck {
        Some(ck) => learners.run_checkpointed(spec, make_task, unit, ck, 0),
        None => learners.run(spec, make_task, unit),
    })??;
    let task = make_task(0).map_err(|e| e.to_string())?;
    for (name, text) in extra(&st) {
        let p = out.join(name);
        report::write_atomic(&p, &text).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    report::write_study(out, &task, &st)?;
    if let Some(ck) = ck {
        ck.finish()?;
    }
    learners.report_link_done(st.runs.iter().map(|r| r.episode_costs.count()).sum());
    let summary = report::study_summary(&task, &st);
    Ok((st, summary, secs))
}
