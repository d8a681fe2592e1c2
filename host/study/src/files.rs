//! Result files.
//!
//! Every study writes `DIR/curve.csv` (the task's [`Evaluation`] rows under its header) and
//! `DIR/summary.json` (the protocol's [`Protocol::summary`]); their fields are documented with each task
//! ([`crate::cannon::summary_json`], [`crate::darts`]). Both are written to a temporary
//! file in the same directory, synced and renamed, so a reader never sees half a file.
//!
//! Nothing time-dependent goes into the files: the same seed gives byte-identical files.

use crate::{curve_csv, Evaluation, Protocol, StudyRecord};
use std::io::Write as _;
use std::path::Path;

/// Writes `text` to `path` atomically: a temporary file beside it, synced, then renamed over it.
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    write_atomic_bytes(path, text.as_bytes())
}

/// A fresh temporary file beside `path`, `.NAME.PID-N.tmp` (`N` counts this process's
/// temporaries; `suffix` goes after `.tmp`), created exclusively (`O_EXCL`) and never through
/// a symlink (`O_NOFOLLOW`): a file or link planted under that name is an error, never written
/// through.
pub fn create_tmp(
    path: &Path,
    suffix: &str,
) -> std::io::Result<(std::path::PathBuf, std::fs::File)> {
    static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}-{n}.tmp{suffix}", std::process::id()));
    let tmp = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.join(&tmp_name),
        None => Path::new(&tmp_name).to_path_buf(),
    };
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC);
    }
    let f = o.open(&tmp)?;
    Ok((tmp, f))
}

/// [`write_atomic`] for bytes (a study's checkpoint).
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let (tmp, mut f) = create_tmp(path, "")?;
    let r = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Checks that `path` (given as `flag`) ends in one of `allowed` (lower case, without the dot;
/// the comparison ignores case): a PNG is never written to `x.txt` or over a `curve.csv`.
pub fn check_extension(flag: &str, path: &Path, allowed: &[&str]) -> Result<(), String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext {
        Some(e) if allowed.contains(&e.as_str()) => Ok(()),
        _ => Err(format!(
            "{flag} {}: the file name must end in .{} (what is written there)",
            path.display(),
            allowed.join(" or .")
        )),
    }
}

/// Draws a picture through `draw` into a temporary file beside `out` (`.NAME.PID-N.tmp.png`,
/// created exclusively first: the plotting backend picks the format by the extension), then
/// renames it over `out`, so a reader never sees half a picture and a failed drawing leaves
/// `out` as it was. `out` must end in `.png` ([`check_extension`]).
pub fn write_png_atomic<T>(
    out: &Path,
    draw: impl FnOnce(&Path) -> Result<T, String>,
) -> Result<T, String> {
    check_extension("--out", out, &["png"])?;
    let at = |e: std::io::Error| format!("{}: {e}", out.display());
    let (tmp, f) = create_tmp(out, ".png").map_err(at)?;
    drop(f);
    let r = draw(&tmp).and_then(|v| std::fs::rename(&tmp, out).map(|()| v).map_err(at));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Writes `value` as pretty JSON with a final newline to `path` ([`write_atomic`]).
pub fn write_json(path: &Path, value: &serde_json::Value) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    write_atomic(path, &(text + "\n"))
}

/// The files of a study's results: a directory holding one of them holds results.
pub const RESULT_FILES: [&str; 2] = ["curve.csv", "summary.json"];

/// The advisory lock file in a results directory ([`lock_dir`]).
pub const LOCK_FILE: &str = ".metaprim.lock";

/// The staging directory of a λ sweep inside its `--out` ([`StagedDir`]).
pub const STAGING_DIR: &str = ".staging";

/// Every file name a command of this program writes into a results directory: the study's
/// files, each task's extra tables, the checkpoint and the lock. Anything else there was put
/// there by someone else, and is never replaced or removed.
pub const OWN_FILES: [&str; 9] = [
    "curve.csv",
    "summary.json",
    "impact.csv",
    "games.csv",
    "probs.csv",
    "fig12.csv",
    "fig14.csv",
    crate::checkpoint::FILE,
    LOCK_FILE,
];

/// Whether `name` is one of [`OWN_FILES`] or a temporary file of one ([`create_tmp`]).
fn own_file_name(name: &str) -> bool {
    OWN_FILES.contains(&name) || OWN_FILES.iter().any(|f| is_tmp_of(name, f))
}

/// Whether `name` is a temporary file [`create_tmp`] makes for a file named `file`
/// (`.FILE.PID-N.tmp...`).
pub fn is_tmp_of(name: &str, file: &str) -> bool {
    name.strip_prefix('.')
        .and_then(|n| n.strip_prefix(file))
        .is_some_and(|rest| rest.starts_with('.') && rest.contains(".tmp"))
}

/// Whether `name` is a directory this program writes into a results directory: a λ sweep's
/// `lambda-X` and its staging directory.
fn own_dir_name(name: &str) -> bool {
    name == STAGING_DIR
        || name
            .strip_prefix("lambda-")
            .is_some_and(|l| l.parse::<f64>().is_ok())
}

/// The entries of `dir` this program did not write: any name but [`OWN_FILES`] (and their
/// temporaries), any symlink, any directory but a sweep's (whose own entries are checked the
/// same way). At most `limit` are listed.
fn foreign_entries(
    dir: &Path,
    depth: u32,
    limit: usize,
) -> std::io::Result<Vec<std::path::PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name();
        let t = e.file_type()?;
        let ours = match name.to_str() {
            Some(n) if t.is_file() => own_file_name(n),
            // `DIR/lambda-X/`, `DIR/.staging/` and `DIR/.staging/lambda-X/`.
            Some(n) if t.is_dir() && depth < 2 && own_dir_name(n) => {
                let inner = foreign_entries(&e.path(), depth + 1, limit)?;
                let clean = inner.is_empty();
                out.extend(inner);
                clean
            }
            _ => false,
        };
        if !ours {
            out.push(e.path());
        }
        if out.len() >= limit {
            out.truncate(limit);
            break;
        }
    }
    Ok(out)
}

/// Whether `dir/summary.json` is a results manifest this program wrote: a regular file (not a
/// symlink) of at most 64 MiB holding a JSON object with a boolean `"complete"` (true for
/// finished results, false beside a checkpoint).
fn holds_manifest(dir: &Path) -> bool {
    let p = dir.join("summary.json");
    let Ok(m) = std::fs::symlink_metadata(&p) else {
        return false;
    };
    if !m.is_file() || m.len() > 64 << 20 {
        return false;
    }
    std::fs::read(&p)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .is_some_and(|v| v.get("complete").is_some_and(|c| c.is_boolean()))
}

/// Checks that `dir`, an existing directory, is one this program may write results into: every
/// entry is ours ([`OWN_FILES`]), and if it holds results or a checkpoint, its `summary.json`
/// is our manifest. Refused even with `--force`: `--force` replaces our results, never
/// someone else's files.
pub fn check_ours(dir: &Path, flag: &str) -> Result<(), String> {
    let at = |e: std::io::Error| format!("{flag} {}: {e}", dir.display());
    let foreign = foreign_entries(dir, 0, 5).map_err(at)?;
    if !foreign.is_empty() {
        let names: Vec<String> = foreign.iter().map(|p| p.display().to_string()).collect();
        return Err(format!(
            "{flag} {}: holds files this program did not write ({}); they are never replaced or removed, even with --force: choose another {flag}, or move them away",
            dir.display(),
            names.join(", ")
        ));
    }
    // A sweep's λ directories are data; its staging directory and temporaries are not (an
    // interrupted sweep or write leaves them, and the next writer removes them).
    let holds_data = OWN_FILES
        .iter()
        .filter(|f| **f != LOCK_FILE)
        .any(|f| dir.join(f).exists())
        || std::fs::read_dir(dir)
            .map_err(at)?
            .filter_map(Result::ok)
            .any(|e| e.file_type().is_ok_and(|t| t.is_dir()) && e.file_name() != STAGING_DIR);
    if holds_data && !holds_manifest(dir) {
        return Err(format!(
            "{flag} {}: holds result files but no summary.json written by this program (an interrupted write, or not our results): refused even with --force; remove the directory yourself if it is yours",
            dir.display()
        ));
    }
    Ok(())
}

/// Removes the temporary files ([`create_tmp`]) of our own files that a killed write left in
/// `dir` (called with `dir`'s lock held: no writer is using them).
pub fn remove_stale_tmps(dir: &Path) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name();
        let Some(n) = name.to_str() else { continue };
        if n.starts_with('.')
            && !OWN_FILES.contains(&n)
            && own_file_name(n)
            && e.file_type()?.is_file()
        {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

/// The advisory lock on a results directory ([`lock_dir`]), held until dropped.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
}

/// Takes the advisory lock (`flock`) on `dir/.metaprim.lock` for one writer of the results in
/// `dir` (a study, its resume, a sweep), without waiting: a second writer is refused at once
/// with the holder's pid. The lock file is left in place (removing it would let a third writer
/// lock a new file while the second still holds the old one) and opened without following a
/// symlink. The lock ends with the returned guard, or the process.
pub fn lock_dir(dir: &Path, flag: &str) -> Result<DirLock, String> {
    use std::io::Read as _;
    let p = dir.join(LOCK_FILE);
    let at =
        |e: std::io::Error| format!("{flag} {}: cannot lock {}: {e}", dir.display(), p.display());
    let mut o = std::fs::OpenOptions::new();
    o.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC);
    }
    let mut f = o.open(&p).map_err(at)?;
    if !f.metadata().map_err(at)?.is_file() {
        return Err(format!(
            "{flag} {}: {} is not a regular file",
            dir.display(),
            p.display()
        ));
    }
    match fs4::FileExt::try_lock(&f) {
        Ok(()) => {}
        Err(fs4::TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = (&f).take(32).read_to_string(&mut text);
            let pid = text.trim();
            return Err(format!(
                "{flag} {}: another metaprim ({}) is writing results there; wait for it to finish, or choose another {flag}",
                dir.display(),
                if pid.is_empty() { "pid unknown".to_string() } else { format!("pid {pid}") }
            ));
        }
        Err(fs4::TryLockError::Error(e)) => return Err(at(e)),
    }
    f.set_len(0).map_err(at)?;
    f.write_all(format!("{}\n", std::process::id()).as_bytes())
        .map_err(at)?;
    Ok(DirLock { _file: f })
}

/// Prepares `dir` for a study's results and locks it ([`lock_dir`]), before anything runs (no
/// board is contacted): it must not be a file; it is created (with its parents) unless
/// `resume`, where it must exist; it must be ours ([`check_ours`]); and, unless `force` or
/// `resume`, it must not hold results or a checkpoint already. Every message names the path.
pub fn prepare_out(dir: &Path, force: bool, resume: bool) -> Result<DirLock, String> {
    let flag = if resume { "--resume" } else { "--out" };
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "{flag} {}: exists and is not a directory",
                dir.display()
            ))
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && !resume => {
            std::fs::create_dir_all(dir).map_err(|e| {
                format!("--out {}: cannot create the directory: {e}", dir.display())
            })?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "--resume {}: no such directory: nothing to resume",
                dir.display()
            ))
        }
        Err(e) => return Err(format!("{flag} {}: {e}", dir.display())),
    }
    let lock = lock_dir(dir, flag)?;
    check_ours(dir, flag)?;
    remove_stale_tmps(dir).map_err(|e| format!("{flag} {}: {e}", dir.display()))?;
    if !resume && !force {
        check_out(dir, false, false)?;
    }
    Ok(lock)
}

/// Checks, before a study runs, that its results may go to `dir`: it must not be a file, and
/// unless `force` it must not hold results already ([`RESULT_FILES`]) or a checkpoint. With
/// `create`, the directory (and its parents) is created now, so a path that cannot be created
/// fails before the study rather than after it. Every message names the path. A study uses
/// [`prepare_out`], which also locks the directory and refuses files that are not ours.
pub fn check_out(dir: &Path, force: bool, create: bool) -> Result<(), String> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "--out {}: exists and is not a directory",
                dir.display()
            ))
        }
        Ok(_) => {
            let ck = dir.join(crate::checkpoint::FILE);
            if !force && ck.exists() {
                return Err(format!(
                    "--out {}: holds an interrupted study's checkpoint ({}); pass --resume {} with the same options to finish it, or --force to start over",
                    dir.display(),
                    ck.display(),
                    dir.display()
                ));
            }
            for f in RESULT_FILES {
                let p = dir.join(f);
                if !force && std::fs::symlink_metadata(&p).is_ok() {
                    return Err(format!(
                        "--out {}: already holds results ({}); pass --force to replace them, or choose another --out",
                        dir.display(),
                        p.display()
                    ));
                }
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("--out {}: {e}", dir.display())),
    }
    if create {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("--out {}: cannot create the directory: {e}", dir.display()))?;
    }
    Ok(())
}

/// A λ sweep's results built in `DEST/.staging` and moved into `DEST` file by file by
/// [`StagedDir::commit`] (each a rename over our own file of that name, the `summary.json` last,
/// after the old one is removed), so an interrupted build never leaves a mix of old and new
/// results, nothing but our own files is ever replaced, and nothing is left beside `DEST`.
/// Dropped without a commit, it removes the staging directory (which holds only our files).
/// The caller holds `DEST`'s lock ([`prepare_out`]).
pub struct StagedDir {
    tmp: std::path::PathBuf,
    dest: std::path::PathBuf,
    done: bool,
}

impl StagedDir {
    /// Creates `dest/.staging` (`dest` exists: [`prepare_out`]); a staging directory an
    /// interrupted sweep left is removed first, once [`check_ours`] found only our files in it.
    pub fn new(dest: &Path) -> Result<Self, String> {
        let tmp = dest.join(STAGING_DIR);
        let at = |e: std::io::Error| format!("{}: {e}", tmp.display());
        if std::fs::symlink_metadata(&tmp).is_ok() {
            remove_own_tree(&tmp).map_err(at)?;
        }
        std::fs::create_dir(&tmp).map_err(at)?;
        Ok(Self {
            tmp,
            dest: dest.to_path_buf(),
            done: false,
        })
    }

    /// The temporary directory to build in.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves the staged files into the final directory: first the old `summary.json` is
    /// removed (so an interruption leaves no manifest over a mix), then every staged file is
    /// renamed over its namesake, the new `summary.json` last.
    pub fn commit(mut self) -> Result<(), String> {
        let at = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
        let manifest = self.dest.join("summary.json");
        match std::fs::remove_file(&manifest) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(at(&manifest, e)),
            _ => {}
        }
        let mut moves = Vec::new();
        for e in std::fs::read_dir(&self.tmp).map_err(|e| at(&self.tmp, e))? {
            let e = e.map_err(|e| at(&self.tmp, e))?;
            let (from, to) = (e.path(), self.dest.join(e.file_name()));
            if e.file_type().map_err(|x| at(&from, x))?.is_dir() {
                std::fs::create_dir_all(&to).map_err(|x| at(&to, x))?;
                for f in std::fs::read_dir(&from).map_err(|x| at(&from, x))? {
                    let f = f.map_err(|x| at(&from, x))?;
                    moves.push((f.path(), to.join(f.file_name())));
                }
            } else if e.file_name() != "summary.json" {
                moves.push((from, to));
            }
        }
        moves.push((self.tmp.join("summary.json"), manifest));
        for (from, to) in moves {
            std::fs::rename(&from, &to).map_err(|e| at(&to, e))?;
        }
        remove_own_tree(&self.tmp).map_err(|e| at(&self.tmp, e))?;
        self.done = true;
        Ok(())
    }
}

/// Removes a directory this program made (a staging directory: only [`OWN_FILES`] and sweep
/// directories, checked first), one entry at a time; anything else in it is an error and is
/// left alone.
fn remove_own_tree(dir: &Path) -> std::io::Result<()> {
    let foreign = foreign_entries(dir, 0, 1)?;
    if let Some(f) = foreign.first() {
        return Err(std::io::Error::other(format!(
            "holds {}, which this program did not write: left alone",
            f.display()
        )));
    }
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        if e.file_type()?.is_dir() {
            for f in std::fs::read_dir(e.path())? {
                std::fs::remove_file(f?.path())?;
            }
            std::fs::remove_dir(e.path())?;
        } else {
            std::fs::remove_file(e.path())?;
        }
    }
    std::fs::remove_dir(dir)
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = remove_own_tree(&self.tmp);
        }
    }
}

/// Writes `curve.csv` and `summary.json` of one study into `dir` (created if missing); an error
/// names the file.
pub fn write_study<T: Protocol>(
    dir: &Path,
    task: &T,
    st: &StudyRecord<T::Eval>,
) -> Result<(), String> {
    let at = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    std::fs::create_dir_all(dir).map_err(|e| at(dir, e))?;
    let c = dir.join("curve.csv");
    write_atomic(&c, &curve_csv(&[st])).map_err(|e| at(&c, e))?;
    let s = dir.join("summary.json");
    write_json(&s, &complete(study_summary(task, st))).map_err(|e| at(&s, e))
}

/// The `summary.json` of a finished study: the protocol's summary ([`Protocol::summary`]), the
/// spread over runs of every per-run figure ([`add_spread`]) and, for a spec resolved from the
/// command line, the learner's `"settings"` with their sources ([`metaprim_learners::options`]).
pub fn study_summary<T: Protocol>(task: &T, st: &StudyRecord<T::Eval>) -> serde_json::Value {
    let mut s = task.summary(st);
    add_spread(&mut s);
    if !st.spec.settings.is_empty() {
        if let Some(o) = s.as_object_mut() {
            o.insert("settings".into(), st.spec.settings.to_json());
        }
    }
    s
}

/// The quantile `p` (0..=1) of `v` by linear interpolation between order statistics (numpy's
/// default; the median of an even count is the mean of the middle two), `None` counted as
/// "never" (infinite): the result is then `None` where it falls on one.
pub fn quantile(v: &[Option<f64>], p: f64) -> Option<f64> {
    let mut x: Vec<f64> = v.iter().map(|o| o.unwrap_or(f64::INFINITY)).collect();
    if x.is_empty() {
        return None;
    }
    x.sort_by(f64::total_cmp);
    let h = (x.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    let q = if lo == hi {
        x[lo]
    } else {
        x[lo] + (h - lo as f64) * (x[hi] - x[lo])
    };
    q.is_finite().then_some(q)
}

/// Adds the spread over runs of every per-run figure of a summary (issue 27.3): for each
/// numeric field of the objects in `"runs"` (but `"run"`; `null` is "never", as in
/// [`median_shots`]), its median into `"median"` where the protocol did not put one, and its
/// interquartile range `[q1, q3]` ([`quantile`] at 0.25 and 0.75) into `"iqr"`.
pub fn add_spread(summary: &mut serde_json::Value) {
    use serde_json::Value;
    let Some(runs) = summary.get("runs").and_then(Value::as_array) else {
        return;
    };
    let Some(first) = runs.first().and_then(Value::as_object) else {
        return;
    };
    let mut median = serde_json::Map::new();
    let mut iqr = serde_json::Map::new();
    for key in first.keys().filter(|k| *k != "run") {
        let vals: Option<Vec<Option<f64>>> = runs
            .iter()
            .map(|r| match r.get(key) {
                Some(Value::Number(n)) => n.as_f64().map(Some),
                Some(Value::Null) => Some(None),
                _ => None,
            })
            .collect();
        let Some(vals) = vals else {
            continue;
        };
        median.insert(key.clone(), quantile(&vals, 0.5).into());
        iqr.insert(
            key.clone(),
            serde_json::json!([quantile(&vals, 0.25), quantile(&vals, 0.75)]),
        );
    }
    let Some(o) = summary.as_object_mut() else {
        return;
    };
    let m = o
        .entry("median")
        .or_insert_with(|| Value::Object(Default::default()));
    if let Some(m) = m.as_object_mut() {
        for (k, v) in median {
            m.entry(k).or_insert(v);
        }
    }
    o.insert("iqr".into(), Value::Object(iqr));
}

/// A finished study's `summary.json` object with `"complete": true` (a checkpoint's partial
/// one says `false`, [`crate::checkpoint`]).
pub fn complete(mut summary: serde_json::Value) -> serde_json::Value {
    if let Some(o) = summary.as_object_mut() {
        o.insert("complete".into(), true.into());
    }
    summary
}

/// Writes the `curve.csv` of several studies of one task into `path` ([`write_atomic`]).
pub fn write_curves<E: Evaluation>(path: &Path, studies: &[&StudyRecord<E>]) -> Result<(), String> {
    write_atomic(path, &curve_csv(studies)).map_err(|e| format!("{}: {e}", path.display()))
}

/// Median of values (mean of the two middle ones for an even count; finite for finite values).
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        let (a, b) = (s[n / 2 - 1], s[n / 2]);
        let m = 0.5 * (a + b);
        // Two finite values near f64::MAX overflow the sum: halve them first (only then, so
        // ordinary medians keep their exact bits).
        if m.is_finite() || !(a.is_finite() && b.is_finite()) {
            m
        } else {
            0.5 * a + 0.5 * b
        }
    })
}

/// Median of shot counts where `None` means "never" (ranked as infinite).
pub fn median_shots(v: &[Option<u64>]) -> Option<f64> {
    let x: Vec<f64> = v
        .iter()
        .map(|o| o.map_or(f64::INFINITY, |n| n as f64))
        .collect();
    median(&x).filter(|m| m.is_finite())
}

/// While non-zero, [`progress_bar`] hands out hidden bars ([`hide_progress`]).
static HIDDEN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Hides the progress bars of the studies started while the returned guard lives (in any
/// thread): a tune runs many studies at once and draws one bar of its own.
pub fn hide_progress() -> HiddenProgress {
    HIDDEN.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    HiddenProgress(())
}

/// The guard of [`hide_progress`]; the bars show again once every guard is dropped.
#[derive(Debug)]
pub struct HiddenProgress(());

impl Drop for HiddenProgress {
    fn drop(&mut self) {
        HIDDEN.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
    }
}

/// The progress bar of a long study on stderr: `total` steps of `unit` (shots, rollouts), with
/// their rate per second and an ETA; `msg` names the study. Hidden while a
/// [`hide_progress`] guard lives.
pub fn progress_bar(total: u64, unit: &str, msg: String) -> Result<indicatif::ProgressBar, String> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    let target = if HIDDEN.load(std::sync::atomic::Ordering::SeqCst) > 0 {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let pb = ProgressBar::with_draw_target(Some(total), target);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} {{elapsed_precise}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{per_sec}}, eta {{eta}})"
        ))
        .map_err(|e| e.to_string())?,
    );
    pb.set_message(msg);
    Ok(pb)
}
