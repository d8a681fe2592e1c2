//! Resumable studies: a checkpoint of every run of one or more studies, written atomically at
//! a stated interval, when a run is done, and when SIGINT or SIGTERM stops the study.
//!
//! What a checkpoint holds, per run ([`RunSlot`]):
//! - `Pending`: nothing yet (a resumed study starts the run from its first episode);
//! - `Partial`: the run between two learning episodes: episodes done, its curve so far (the
//!   evaluations and every episode's cost), the position of its state generator, the learner's
//!   [`Learner::snapshot`](metaprim_learners::Learner::snapshot) (samples, factor, forgetting clock,
//!   its own generator) and the task's [`Task::save_state`](crate::Task::save_state) (noise generators, drift, step
//!   counter);
//! - `Done`: the run's whole record.
//!
//! A run whose learner or task cannot be snapshotted (they return `None`: RWR, FD, GPR, a
//! board behind `--via`, a task without `save_state`) is only checkpointed when it is done; a
//! resumed study restarts it. Every learning episode is a pure function of this state, so a
//! resumed study writes byte-identical files to an uninterrupted one, whatever the moment of
//! the interruption (the test `host/tests/resume_cli.rs` kills runs at random points).
//!
//! The file ([`FILE`]): a 24-byte header, then a postcard body. The header is the magic
//! [`MAGIC`], the format number ([`FORMAT`], u32 LE), the body's length (u64 LE) and the body's
//! CRC-32 (ISO-HDLC, u32 LE). The body is a key naming the command, its options, its seed and
//! the program version (a resume with anything different is refused), then the slots. A
//! resume reads only a regular file (never a FIFO or device: checked before opening, and
//! opened non-blocking and without following a symlink), of at most [`MAX_BYTES`] (checked
//! before reading), whose length is exactly the header's plus the body's, whose CRC matches,
//! and whose body decodes with no byte left over: anything else is refused as damaged (exit
//! 2), so a resume writes the uninterrupted run's results or none. Beside it a partial `summary.json` says `"complete": false` and
//! what each run has done; the study's own `summary.json` replaces it at the end, with
//! `"complete": true`, and the checkpoint is then removed.

use super::RunRecord;
use crate::files as report;
use metaprim_core::Rng;
use metaprim_learners::LearnError;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The checkpoint's file name in its directory.
pub const FILE: &str = "checkpoint.bin";

/// Format number of the checkpoint files this code writes and reads (3: a run's episode costs
/// bounded to its first and last [`crate::KEPT_COSTS`]; 2 kept every cost; 2 and 3 have the
/// header with length and CRC-32, format 1 had neither).
pub const FORMAT: u32 = 3;

/// The first 8 bytes of a checkpoint file.
pub const MAGIC: [u8; 8] = *b"MPRIMCK\0";

/// Bytes of the header: magic, format, body length, body CRC-32.
pub const HEADER_BYTES: usize = 24;

/// Largest checkpoint file a resume reads (2 GiB: runs of the largest CrKR buffer, 4096
/// samples, hold about 70 MB each).
pub const MAX_BYTES: u64 = 2 << 30;

/// Exit code of a study stopped by a signal after its checkpoint was written: 128 + the
/// signal's number, as a shell reports it (130 for SIGINT, 143 for SIGTERM).
pub fn exit_code(signal: i32) -> i32 {
    128 + signal
}

static INTERRUPTED: AtomicUsize = AtomicUsize::new(0);

/// Notes that the command was stopped by `signal` with its checkpoint written, for the exit
/// code ([`interrupted`]).
pub fn mark_interrupted(signal: i32) {
    INTERRUPTED.store(signal.max(0) as usize, Ordering::Relaxed);
}

/// The signal that stopped the command after its checkpoint was written, if one did: the
/// binary then exits with [`exit_code`].
pub fn interrupted() -> Option<i32> {
    match INTERRUPTED.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    }
}

/// One run's state in a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound(serialize = "E: Serialize", deserialize = "E: DeserializeOwned"))]
pub enum RunSlot<E> {
    /// Not started, or not resumable mid-run: starts from its first episode.
    Pending,
    /// Between two learning episodes.
    Partial(PartialRun<E>),
    /// Finished.
    Done(RunRecord<E>),
}

/// A run between learning episodes `episode - 1` and `episode`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound(serialize = "E: Serialize", deserialize = "E: DeserializeOwned"))]
pub struct PartialRun<E> {
    /// Learning episodes done.
    pub episode: u64,
    /// The evaluations so far.
    pub evals: Vec<(u64, E)>,
    /// The episodes' costs so far, as a run keeps them ([`crate::EpisodeCosts`]: bounded).
    pub episode_costs: crate::EpisodeCosts,
    /// The run's state generator.
    pub state_rng: Rng,
    /// The learner's snapshot.
    pub learner: Vec<u8>,
    /// The task's saved state.
    pub task: Vec<u8>,
}

/// A checkpoint file's bytes: the header ([`HEADER_BYTES`]) over `body`.
pub fn framed(body: &[u8]) -> Vec<u8> {
    let crc = metaprim_core::protocol::frame::CRC32.checksum(body);
    let mut out = Vec::with_capacity(HEADER_BYTES + body.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc.to_le_bytes());
    out.extend_from_slice(body);
    out
}

/// Why a checkpoint file could not be read ([`read_checked`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum ReadError {
    /// There is no file.
    Missing,
    /// It could not be opened or read.
    Io(std::io::Error),
    /// It is not a whole, undamaged checkpoint of this format: why.
    Damaged(String),
}

/// Reads the checkpoint file at `path` and returns its body, checked (see the module docs):
/// a regular file, at most [`MAX_BYTES`], our magic and format, exactly the stated length, and
/// the body's CRC-32.
pub fn read_checked(path: &Path) -> Result<Vec<u8>, ReadError> {
    use std::io::Read as _;
    let meta = std::fs::symlink_metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => ReadError::Missing,
        _ => ReadError::Io(e),
    })?;
    let regular = |m: &std::fs::Metadata| {
        if m.is_file() {
            Ok(())
        } else {
            Err(ReadError::Damaged(
                "not a regular file (a link, FIFO, device or directory)".into(),
            ))
        }
    };
    regular(&meta)?;
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC);
    }
    let f = o.open(path).map_err(ReadError::Io)?;
    let meta = f.metadata().map_err(ReadError::Io)?;
    regular(&meta)?;
    let len = meta.len();
    if len > MAX_BYTES {
        return Err(ReadError::Damaged(format!(
            "{len} bytes, more than the {MAX_BYTES} a checkpoint may have"
        )));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    f.take(MAX_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(ReadError::Io)?;
    let damaged = |why: String| Err(ReadError::Damaged(why));
    if bytes.len() < HEADER_BYTES || bytes[..8] != MAGIC {
        return damaged("not a metaprim checkpoint: no header".into());
    }
    let word =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let format = word(8);
    if format != FORMAT {
        return damaged(format!(
            "checkpoint format {format}; this program reads {FORMAT}"
        ));
    }
    let mut n = [0u8; 8];
    n.copy_from_slice(&bytes[12..20]);
    let body_len = u64::from_le_bytes(n);
    let have = (bytes.len() - HEADER_BYTES) as u64;
    if body_len != have {
        return damaged(format!(
            "its header says {body_len} bytes follow it, and {have} do{}",
            if have > body_len {
                ": bytes were added"
            } else {
                ": it was cut short"
            }
        ));
    }
    let crc = word(20);
    let body = bytes.split_off(HEADER_BYTES);
    if metaprim_core::protocol::frame::CRC32.checksum(&body) != crc {
        return damaged("its CRC-32 does not match its bytes".into());
    }
    Ok(body)
}

#[derive(Serialize, Deserialize)]
struct Head {
    format: u32,
    key: String,
}

#[derive(Serialize, Deserialize)]
#[serde(bound(serialize = "E: Serialize", deserialize = "E: DeserializeOwned"))]
struct Body<E> {
    studies: Vec<Vec<RunSlot<E>>>,
}

/// The flag a signal sets (its number; 0: none), shared by every study of the process.
fn stop_flag() -> &'static Arc<AtomicUsize> {
    static FLAG: std::sync::OnceLock<Arc<AtomicUsize>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicUsize::new(0)))
}

/// Set by [`embedded_signal_flag`]: the process handles its signals itself.
static EMBEDDED: AtomicBool = AtomicBool::new(false);

/// SIGINT and SIGTERM set the returned flag to their number; a second one while the flag is
/// set ends the process at once (exit 1), for a checkpoint that hangs. Installed once per
/// process; later calls return the same flag. After [`embedded_signal_flag`] no handler is
/// installed.
pub fn signal_flag() -> Arc<AtomicUsize> {
    static HANDLERS: std::sync::Once = std::sync::Once::new();
    if !EMBEDDED.load(Ordering::SeqCst) {
        HANDLERS.call_once(|| {
            let seen = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                // In this order: exit if a signal came before, then note this one.
                let _ = signal_hook::flag::register_conditional_shutdown(sig, 1, seen.clone());
                let _ = signal_hook::flag::register(sig, seen.clone());
                let _ = signal_hook::flag::register_usize(sig, stop_flag().clone(), sig as usize);
            }
        });
    }
    stop_flag().clone()
}

/// The flag of [`signal_flag`] for a process that handles SIGINT and SIGTERM itself (the
/// Python package, whose interpreter turns SIGINT into `KeyboardInterrupt`): from the first
/// call on, no signal handler is installed; the process stores the signal's number in the
/// flag to stop its studies (each then writes its checkpoint, as on a signal) and stores 0
/// before the next study. Call it before any study runs.
pub fn embedded_signal_flag() -> Arc<AtomicUsize> {
    EMBEDDED.store(true, Ordering::SeqCst);
    stop_flag().clone()
}

/// The program and version a checkpoint key names (its first two words: `metaprim 0.1.0`), for
/// messages: the rest of a key is an internal dump of options, not for users.
fn key_version(key: &str) -> String {
    key.split(' ').take(2).collect::<Vec<_>>().join(" ")
}

/// The checkpoint of a command's studies (one, or the λ sweep's four), shared by their runs.
pub struct Checkpointer<E> {
    dir: PathBuf,
    results: PathBuf,
    key: String,
    studies: Mutex<Vec<Vec<RunSlot<E>>>>,
    tick: Arc<AtomicU64>,
    alive: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
    /// The command line that resumes the study from its directory alone (`metaprim cannon
    /// --resume DIR`), recorded in the partial `summary.json` ([`Checkpointer::with_command`]).
    command: Option<Vec<String>>,
}

impl<E: Serialize + DeserializeOwned + Clone> Checkpointer<E> {
    /// A fresh checkpoint in `dir` of studies with `runs[i]` runs each, under `key`, for the
    /// results directory `results` (what `--resume` takes); written at once (every run
    /// pending), then every `interval` (`None`: only when a run is done or a signal arrives).
    pub fn new(
        dir: &Path,
        results: &Path,
        key: &str,
        runs: &[usize],
        interval: Option<Duration>,
    ) -> Result<Self, String> {
        let studies = runs
            .iter()
            .map(|&n| (0..n).map(|_| RunSlot::Pending).collect())
            .collect();
        let me = Self::with(dir, results, key, studies, interval);
        me.write().map_err(|e| e.to_string())?;
        Ok(me)
    }

    /// The checkpoint in `dir`, to finish the studies it was made for. Refused (a message for
    /// exit 2): no checkpoint there, a file this code cannot read, or one made by another
    /// command, other options, another seed or another version (`key`), or for another shape.
    pub fn resume(
        dir: &Path,
        results: &Path,
        key: &str,
        runs: &[usize],
        interval: Option<Duration>,
    ) -> Result<Self, String> {
        let p = dir.join(FILE);
        let bytes = read_checked(&p).map_err(|e| match e {
            ReadError::Missing => format!(
                "--resume {}: no checkpoint there ({} is missing): nothing to resume",
                results.display(),
                p.display()
            ),
            ReadError::Io(e) => format!("--resume {}: {e}", p.display()),
            ReadError::Damaged(why) => format!(
                "--resume {}: the checkpoint is damaged ({why}); nothing was resumed. Start the study again with --force",
                p.display()
            ),
        })?;
        let bad = |why: &str| format!("--resume {}: {why}", p.display());
        let (head, rest) = postcard::take_from_bytes::<Head>(&bytes)
            .map_err(|_| bad("the checkpoint is damaged (its key does not decode)"))?;
        if head.format != FORMAT {
            return Err(bad(&format!(
                "checkpoint format {} (this program reads {FORMAT})",
                head.format
            )));
        }
        if head.key != key {
            return Err(bad(&format!(
                "the checkpoint was made by {}, with other options than this command's: run `metaprim COMMAND --resume DIR` alone to finish it with its own options (its summary.json records them)",
                key_version(&head.key)
            )));
        }
        let (body, left): (Body<E>, _) = postcard::take_from_bytes(rest)
            .map_err(|e| bad(&format!("the checkpoint is damaged (cannot read it: {e})")))?;
        if !left.is_empty() {
            return Err(bad(&format!(
                "the checkpoint is damaged ({} bytes after its end)",
                left.len()
            )));
        }
        if body.studies.len() != runs.len()
            || body.studies.iter().zip(runs).any(|(s, &n)| s.len() != n)
        {
            return Err(bad("its studies and runs do not match this command's"));
        }
        Ok(Self::with(dir, results, key, body.studies, interval))
    }

    fn with(
        dir: &Path,
        results: &Path,
        key: &str,
        studies: Vec<Vec<RunSlot<E>>>,
        interval: Option<Duration>,
    ) -> Self {
        let tick = Arc::new(AtomicU64::new(0));
        let alive = Arc::new(AtomicBool::new(true));
        if let Some(iv) = interval {
            let (t, a) = (tick.clone(), alive.clone());
            // Detached: it only bumps a counter, and ends with the checkpointer.
            std::thread::spawn(move || {
                while a.load(Ordering::Relaxed) {
                    std::thread::sleep(iv);
                    t.fetch_add(1, Ordering::Relaxed);
                }
            });
        }
        Self {
            dir: dir.to_path_buf(),
            results: results.to_path_buf(),
            key: key.to_string(),
            studies: Mutex::new(studies),
            tick,
            alive,
            signal: signal_flag(),
            command: None,
        }
    }

    /// Records `argv` (the study's command and options without `--out`, `--resume`, `--force`,
    /// `--threads` and `--checkpoint-secs`) in the partial `summary.json` as `"command"`, so that
    /// `--resume DIR` alone can finish the study; the checkpoint's key still decides whether a
    /// resume matches.
    pub fn with_command(mut self, argv: Vec<String>) -> Self {
        self.command = Some(argv);
        self
    }

    /// The directory of the checkpoint and its partial `summary.json`.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The results directory (what `--resume` takes).
    pub fn results(&self) -> &Path {
        &self.results
    }

    /// The slot of run `run` of study `study`.
    pub fn slot(&self, study: usize, run: usize) -> RunSlot<E> {
        let g = self.studies.lock().unwrap_or_else(|p| p.into_inner());
        g.get(study)
            .and_then(|s| s.get(run))
            .cloned()
            .unwrap_or(RunSlot::Pending)
    }

    /// Sets a run's slot and writes the checkpoint.
    pub fn put(&self, study: usize, run: usize, slot: RunSlot<E>) -> Result<(), LearnError> {
        let mut g = self.studies.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(s) = g.get_mut(study).and_then(|s| s.get_mut(run)) {
            *s = slot;
        }
        self.write_locked(&g)
    }

    /// Writes the checkpoint and the partial `summary.json` now.
    pub fn write(&self) -> Result<(), LearnError> {
        let g = self.studies.lock().unwrap_or_else(|p| p.into_inner());
        self.write_locked(&g)
    }

    fn write_locked(&self, studies: &[Vec<RunSlot<E>>]) -> Result<(), LearnError> {
        let p = self.dir.join(FILE);
        let err = |p: &Path, e: &dyn std::fmt::Display| {
            LearnError::Checkpoint(format!("{}: {e}", p.display()))
        };
        let mut body = postcard::to_stdvec(&Head {
            format: FORMAT,
            key: self.key.clone(),
        })
        .map_err(|e| err(&p, &e))?;
        // Serialise a borrowed body: the slots are not cloned for a write.
        #[derive(Serialize)]
        #[serde(bound(serialize = "E: Serialize"))]
        struct BodyRef<'a, E> {
            studies: &'a [Vec<RunSlot<E>>],
        }
        body.extend(postcard::to_stdvec(&BodyRef { studies }).map_err(|e| err(&p, &e))?);
        report::write_atomic_bytes(&p, &framed(&body)).map_err(|e| err(&p, &e))?;
        let s = self.dir.join("summary.json");
        report::write_json(&s, &self.partial_summary(studies)).map_err(|e| err(&s, &e))
    }

    fn partial_summary(&self, studies: &[Vec<RunSlot<E>>]) -> serde_json::Value {
        let studies: Vec<_> = studies
            .iter()
            .map(|runs| {
                let runs: Vec<_> = runs
                    .iter()
                    .enumerate()
                    .map(|(r, s)| {
                        let (state, done) = match s {
                            RunSlot::Pending => ("pending", 0),
                            RunSlot::Partial(p) => ("partial", p.episode),
                            RunSlot::Done(d) => ("done", d.episode_costs.count()),
                        };
                        serde_json::json!({ "run": r, "state": state, "episodes_done": done })
                    })
                    .collect();
                serde_json::json!({ "runs": runs })
            })
            .collect();
        serde_json::json!({
            "complete": false,
            "checkpoint": FILE,
            "command": self.command,
            "resume": match &self.command {
                Some(argv) => format!(
                    "run `metaprim {} --resume {}` to finish the study (options that differ from the recorded command are refused)",
                    argv.first().map_or("", String::as_str),
                    self.results.display()
                ),
                None => format!(
                    "run the same command and options with --resume {} to finish the study",
                    self.results.display()
                ),
            },
            "studies": studies,
        })
    }

    /// Whether a periodic checkpoint is due for a run that last saw tick `seen` (updated).
    pub fn due(&self, seen: &mut u64) -> bool {
        let t = self.tick.load(Ordering::Relaxed);
        if t != *seen {
            *seen = t;
            true
        } else {
            false
        }
    }

    /// The signal that asked the study to stop, if one did.
    pub fn signal(&self) -> Option<i32> {
        match self.signal.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }

    /// The study is complete and its files written: removes the checkpoint (and a temporary
    /// file a killed write left).
    pub fn finish(self) -> Result<(), String> {
        let p = self.dir.join(FILE);
        let _ = report::remove_stale_tmps(&self.dir);
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(format!("{}: {e}", p.display()))
            }
            _ => Ok(()),
        }
    }
}

impl<E> Drop for Checkpointer<E> {
    fn drop(&mut self) {
        self.alive.store(false, Ordering::Relaxed);
    }
}
