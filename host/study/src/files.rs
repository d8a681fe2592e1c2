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

/// The temporary file beside `path` that [`write_atomic_bytes`] writes first: `.NAME.tmp`.
pub fn tmp_path(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp");
    Ok(match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d.join(&tmp_name),
        None => Path::new(&tmp_name).to_path_buf(),
    })
}

/// [`write_atomic`] for bytes (a study's checkpoint).
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = tmp_path(path)?;
    let r = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Draws a picture through `draw` into a temporary file beside `out` (`.NAME.tmp.png`: the
/// plotting backend picks the format by the extension), then renames it over `out`, so a reader
/// never sees half a picture and a failed drawing leaves `out` as it was.
pub fn write_png_atomic<T>(
    out: &Path,
    draw: impl FnOnce(&Path) -> Result<T, String>,
) -> Result<T, String> {
    let at = |e: std::io::Error| format!("{}: {e}", out.display());
    let tmp = tmp_path(out).map_err(at)?.with_extension("tmp.png");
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

/// Checks, before a study runs, that its results may go to `dir`: it must not be a file, and
/// unless `force` it must not hold results already ([`RESULT_FILES`]). With `create`, the
/// directory (and its parents) is created now, so a path that cannot be created fails before
/// the study rather than after it. Every message names the path.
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

/// A directory of results built under a temporary name beside its final path and renamed as a
/// whole by [`StagedDir::commit`], so an interrupted build never leaves a mix of old and new
/// files at the final path. Dropped without a commit, it removes the temporary directory.
pub struct StagedDir {
    tmp: std::path::PathBuf,
    dest: std::path::PathBuf,
    done: bool,
}

impl StagedDir {
    /// Creates the temporary directory `.NAME.partial-PID` beside `dest` (and `dest`'s parents).
    pub fn new(dest: &Path) -> Result<Self, String> {
        let name = dest
            .file_name()
            .ok_or_else(|| format!("--out {}: not a directory name", dest.display()))?;
        let parent = dest
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| {
            format!(
                "--out {}: cannot create the directory: {e}",
                parent.display()
            )
        })?;
        let mut t = std::ffi::OsString::from(".");
        t.push(name);
        t.push(format!(".partial-{}", std::process::id()));
        let tmp = parent.join(t);
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        }
        std::fs::create_dir(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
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

    /// Renames the temporary directory to the final path; results already there (allowed by
    /// `--force`, [`check_out`]) are moved aside first and removed after the rename.
    pub fn commit(mut self) -> Result<(), String> {
        let at = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
        let mut old = None;
        if self.dest.exists() {
            let mut o = self.tmp.clone().into_os_string();
            o.push(".old");
            let o = std::path::PathBuf::from(o);
            std::fs::rename(&self.dest, &o).map_err(|e| at(&self.dest, e))?;
            old = Some(o);
        }
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| at(&self.dest, e))?;
        self.done = true;
        if let Some(o) = old {
            std::fs::remove_dir_all(&o).map_err(|e| at(&o, e))?;
        }
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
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
    write_json(&s, &complete(task.summary(st))).map_err(|e| at(&s, e))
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

/// The progress bar of a long study on stderr: `total` steps of `unit` (shots, rollouts), with
/// their rate per second and an ETA; `msg` names the study.
pub fn progress_bar(total: u64, unit: &str, msg: String) -> Result<indicatif::ProgressBar, String> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} {{elapsed_precise}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{per_sec}}, eta {{eta}})"
        ))
        .map_err(|e| e.to_string())?,
    );
    pb.set_message(msg);
    Ok(pb)
}
