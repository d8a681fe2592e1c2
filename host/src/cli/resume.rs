//! `metaprim <study> --resume DIR` from the directory alone.
//!
//! A resumable study (`cannon`, its λ sweep, `darts`, `table-tennis`, `throw-game`) records its command line in
//! the partial `summary.json` beside its checkpoint (`"command"`: the subcommand and its options,
//! without `--out`, `--resume`, `--force`, `--threads` and `--checkpoint-secs`, which cannot change
//! a number). [`resolve`] turns `metaprim cannon --resume DIR [options]` into that recorded command
//! plus `--resume DIR` before the command line is parsed for real, so the study finishes with the
//! options it was started with. An option given with `--resume` must equal the recorded one:
//! where it differs the command is refused, naming each flag with both values. The checkpoint's
//! own key is still checked afterwards, so a hand-edited `"command"` is refused too.
//!
//! A checkpoint without a recorded command (one written through the Python package, say) needs
//! the whole command again, as before.

use super::Cli;
use clap::parser::ValueSource;
use clap::{ArgMatches, CommandFactory};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Whether the subcommand `name` is a study that checkpoints and resumes (the task registry).
fn resumable(name: &str) -> bool {
    metaprim_study::registry::task(name).is_some_and(|t| t.resumable)
}

/// Options that are not part of the recorded command (they cannot change a number, or they
/// name where the study is): given with `--resume`, they apply to the resumed run.
const NOT_RECORDED: [&str; 5] = ["out", "resume", "force", "threads", "checkpoint_secs"];

/// Largest `summary.json` read to find the recorded command (ours are a few KiB).
const MAX_SUMMARY_BYTES: u64 = 1 << 20;

/// The command line of the study [`resolve`] last parsed. Replaced at every parse (the Python
/// package runs many commands in one process), cleared for a command that is not a study.
static COMMAND: Mutex<Option<Vec<String>>> = Mutex::new(None);

/// The command line a checkpoint records for the study of the last parsed command, if any.
pub fn recorded_command() -> Option<Vec<String>> {
    COMMAND.lock().ok().and_then(|c| c.clone())
}

fn set_command(argv: Option<Vec<String>>) {
    if let Ok(mut c) = COMMAND.lock() {
        *c = argv;
    }
}

/// Why `--resume DIR` alone could not be turned into the recorded command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ResumeError {
    /// The recorded command is of another subcommand.
    OtherCommand {
        /// The directory.
        dir: PathBuf,
        /// The recorded subcommand.
        recorded: String,
        /// The one given.
        given: String,
    },
    /// The recorded command does not parse with this version's options.
    Unparsable {
        /// The directory.
        dir: PathBuf,
        /// clap's message.
        message: String,
    },
    /// Options given with `--resume` differ from the recorded ones: `(flag, recorded, given)`.
    Differ {
        /// The directory.
        dir: PathBuf,
        /// Each differing flag as a user types it, its recorded value and the given one.
        flags: Vec<(String, String, String)>,
    },
}

impl std::fmt::Display for ResumeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OtherCommand {
                dir,
                recorded,
                given,
            } => write!(
                f,
                "--resume {}: the study there was started by `metaprim {recorded}`, not `metaprim {given}`",
                dir.display()
            ),
            Self::Unparsable { dir, message } => write!(
                f,
                "--resume {}: the command recorded in its summary.json does not parse: {message}",
                dir.display()
            ),
            Self::Differ { dir, flags } => {
                write!(
                    f,
                    "--resume {}: options differ from the interrupted study's (give them as recorded, or leave them out):",
                    dir.display()
                )?;
                for (flag, rec, given) in flags {
                    write!(f, "\n  {flag}: the study has {rec}, this command gives {given}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for ResumeError {}

/// `argv` (with the program name first) as it should be parsed: unchanged unless it is a
/// resumable study's `--resume DIR` whose directory records its command (module docs).
pub fn resolve(argv: Vec<OsString>) -> Result<Vec<OsString>, ResumeError> {
    set_command(None);
    let Ok(matches) = Cli::command().try_get_matches_from(&argv) else {
        // Let the real parse report it.
        return Ok(argv);
    };
    let Some((name, sub)) = matches.subcommand() else {
        return Ok(argv);
    };
    let Some(dir) = sub
        .try_get_one::<PathBuf>("resume")
        .ok()
        .flatten()
        .filter(|_| resumable(name))
        .cloned()
    else {
        record(name, &argv);
        return Ok(argv);
    };
    let Some(recorded) = read_command(&dir) else {
        record(name, &argv);
        return Ok(argv);
    };
    if recorded.first().map(String::as_str) != Some(name) {
        return Err(ResumeError::OtherCommand {
            dir,
            recorded: recorded.first().cloned().unwrap_or_default(),
            given: name.to_string(),
        });
    }
    let mut rec_argv: Vec<OsString> = vec!["metaprim".into()];
    rec_argv.extend(recorded.iter().map(OsString::from));
    let rec_matches = Cli::command()
        .try_get_matches_from(&rec_argv)
        .map_err(|e| ResumeError::Unparsable {
            dir: dir.clone(),
            message: e.kind().to_string(),
        })?;
    let Some((_, rec_sub)) = rec_matches.subcommand() else {
        return Err(ResumeError::Unparsable {
            dir,
            message: "no subcommand".into(),
        });
    };
    let flags = differing(name, sub, rec_sub);
    if !flags.is_empty() {
        return Err(ResumeError::Differ { dir, flags });
    }
    let mut out = rec_argv;
    out.push("--resume".into());
    out.push(dir.into_os_string());
    for id in ["threads", "checkpoint_secs"] {
        if sub.value_source(id) == Some(ValueSource::CommandLine) {
            if let Some(v) = raw(sub, id) {
                out.push(format!("--{}", id.replace('_', "-")).into());
                out.extend(v.into_iter().map(OsString::from));
            }
        }
    }
    set_command(Some(recorded));
    Ok(out)
}

/// Remembers a fresh resumable study's command for its checkpoint (without [`NOT_RECORDED`]).
fn record(name: &str, argv: &[OsString]) {
    if !resumable(name) {
        return;
    }
    set_command(Some(strip(argv)));
}

/// `argv` without the program name and without the [`NOT_RECORDED`] options (`--flag VALUE`
/// and `--flag=VALUE` alike; `--force` takes no value).
fn strip(argv: &[OsString]) -> Vec<String> {
    let takes_value = ["--out", "--resume", "--threads", "--checkpoint-secs"];
    let mut out = Vec::new();
    let mut it = argv
        .iter()
        .skip(1)
        .map(|a| a.to_string_lossy().into_owned());
    while let Some(a) = it.next() {
        if a == "--force" {
            continue;
        }
        if takes_value.contains(&a.as_str()) {
            it.next();
            continue;
        }
        if takes_value.iter().any(|f| a.starts_with(&format!("{f}="))) {
            continue;
        }
        out.push(a);
    }
    out
}

/// The `"command"` of `dir`'s partial `summary.json`, or of the λ sweep's `.NAME.checkpoint/`
/// beside it; `None` if there is none (then the whole command must be given, as before).
fn read_command(dir: &Path) -> Option<Vec<String>> {
    let mut candidates = vec![dir.join("summary.json")];
    if let Ok(ck) = super::cannon::sweep_checkpoint_dir(dir) {
        candidates.push(ck.join("summary.json"));
    }
    candidates.into_iter().find_map(|p| {
        let meta = std::fs::metadata(&p).ok()?;
        if !meta.is_file() || meta.len() > MAX_SUMMARY_BYTES {
            return None;
        }
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).ok()?).ok()?;
        if v.get("complete") != Some(&serde_json::Value::Bool(false)) {
            return None;
        }
        v.get("command")?
            .as_array()?
            .iter()
            .map(|s| s.as_str().map(String::from))
            .collect()
    })
}

/// The values of `id` as given (or defaulted), as text.
fn raw(m: &ArgMatches, id: &str) -> Option<Vec<String>> {
    m.try_get_raw(id)
        .ok()
        .flatten()
        .map(|v| v.map(|s| s.to_string_lossy().into_owned()).collect())
}

/// Whether two option values are the same: as text, or as numbers (`0.5` and `.5`).
fn same(a: &[String], b: &[String]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x == y || matches!((x.parse::<f64>(), y.parse::<f64>()), (Ok(p), Ok(q)) if p == q)
        })
}

/// The options given on this command line whose values differ from the recorded command's:
/// `(--flag, recorded, given)`.
fn differing(
    name: &str,
    given: &ArgMatches,
    recorded: &ArgMatches,
) -> Vec<(String, String, String)> {
    let cmd = Cli::command();
    let Some(sub) = cmd.find_subcommand(name) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for arg in sub.get_arguments() {
        let id = arg.get_id().as_str();
        if NOT_RECORDED.contains(&id) || given.value_source(id) != Some(ValueSource::CommandLine) {
            continue;
        }
        let g = raw(given, id).unwrap_or_default();
        let r = raw(recorded, id).unwrap_or_default();
        if !same(&g, &r) {
            let flag = arg
                .get_long()
                .map_or_else(|| id.to_string(), |l| format!("--{l}"));
            let show = |v: &[String]| {
                if v.is_empty() {
                    "(not set)".to_string()
                } else {
                    v.join(" ")
                }
            };
            out.push((flag, show(&r), show(&g)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(v: &[&str]) -> Vec<OsString> {
        v.iter().map(OsString::from).collect()
    }

    #[test]
    fn strip_drops_what_cannot_change_a_number() {
        let got = strip(&os(&[
            "metaprim",
            "cannon",
            "--runs",
            "2",
            "--out",
            "x",
            "--force",
            "--threads=3",
            "--checkpoint-secs",
            "0",
            "--lambda",
            "0.5",
        ]));
        assert_eq!(got, ["cannon", "--runs", "2", "--lambda", "0.5"]);
    }

    #[test]
    fn same_compares_numbers_by_value() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert!(same(&s(&["0.5"]), &s(&[".5"])));
        assert!(same(&s(&["crkr"]), &s(&["crkr"])));
        assert!(!same(&s(&["1"]), &s(&["2"])));
        assert!(!same(&s(&["1"]), &s(&[])));
    }
}
