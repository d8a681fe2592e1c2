//! What every task command does around the study runner: the learners in process or on a board
//! behind a link, the thread pool, the progress bar, the result files and the closing lines.

use super::args::{with_threads, BoardArgs, StudyArgs};
use crate::learn::remote::{self, Boards};
use crate::link::Via;
use crate::report;
use crate::sim::Task;
use crate::study::{self, LearnerFactory, StudyRecord, StudySpec, TaskFactory};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The learners of a study: in process, or on boards behind a link.
pub struct Learners<'a> {
    boards: Option<Arc<Boards>>,
    make: Box<LearnerFactory<'a>>,
}

impl<'a> Learners<'a> {
    /// The learners of `spec` on tasks from `make_task`: on boards when `board.via` is given.
    pub fn new<T: Task>(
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
    pub fn run<T: Task>(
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

    /// Prints the board link's traffic (stderr), if the policy lived on boards.
    pub fn report_link(&self, episodes: u64) {
        if let Some(b) = &self.boards {
            let t = b.totals();
            let n = (t.runs * episodes).max(1) as f64;
            eprintln!(
                "board link: {} runs, {} requests, {} resends, {} B to the board, {} B back ({:.1} B per episode, evaluation included), {} clamped",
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

/// How [`run_and_write`] runs a study and treats `--out`: the worker threads, and whether
/// results already in `--out` may be replaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunOpts {
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Replace results already in `--out` (`--force`).
    pub force: bool,
}

impl From<&StudyArgs> for RunOpts {
    fn from(a: &StudyArgs) -> Self {
        Self {
            threads: a.threads,
            force: a.force,
        }
    }
}

/// A bare thread count (the older call form): results already in `--out` are never replaced.
impl From<Option<usize>> for RunOpts {
    fn from(threads: Option<usize>) -> Self {
        Self {
            threads,
            force: false,
        }
    }
}

/// Runs one study of `spec` and writes its files into `out`; returns it, its task's summary
/// and the wall time in seconds. The whole command for tasks with one study per invocation.
///
/// Before anything runs (no board is contacted), `out` is checked and created
/// ([`report::check_out`]): a file, a path that cannot be created, or results already there
/// without `--force` are an error naming the path. Pass `&args.study` as `opts`.
pub fn run_and_write<T: Task>(
    spec: &StudySpec,
    board: &BoardArgs,
    opts: impl Into<RunOpts>,
    make_task: &TaskFactory<'_, T>,
    unit: &str,
    out: &Path,
) -> Result<(StudyRecord<T::Eval>, serde_json::Value, f64), String> {
    let RunOpts { threads, force } = opts.into();
    report::check_out(out, force, true)?;
    let learners = Learners::new(spec, board, make_task)?;
    let (st, secs) = with_threads(learners.threads(threads), || {
        learners.run(spec, make_task, unit)
    })??;
    let task = make_task(0).map_err(|e| e.to_string())?;
    report::write_study(out, &task, &st)?;
    learners.report_link(spec.episodes);
    let summary = task.summary(&st);
    Ok((st, summary, secs))
}
