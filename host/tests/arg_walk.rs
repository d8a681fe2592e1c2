//! Every numeric flag of every command takes hostile values without a hang or a panic (issue
//! 24, item 4): the flags come from clap's own description of the command line
//! (`Cli::command()`), not from a hand-kept list, so a flag added later is walked too. Each
//! flag gets `0`, `-1`, `2^64-1`, `NaN` and `1e308` (as `--flag=VALUE`) over a small base
//! command (one run, a few episodes, a loopback board), and must end with exit 0 (a valid
//! value, a short run) or 2 (refused with a message) within [`LIMIT`]. `link serve` is a
//! server: for it, a value that is not refused keeps it serving, which is what it is for.
//!
//! No assertion is on speed: [`LIMIT`] only turns a hang (a count run until killed) into a
//! failure.

mod common;

use clap::{Arg, Command, CommandFactory};
use metaprim_host::cli::Cli;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Far above what any case takes (a small study, or a refusal): reaching it is a hang.
const LIMIT: Duration = Duration::from_secs(60);

/// The values every numeric flag is given.
const VALUES: [&str; 5] = ["0", "-1", "18446744073709551615", "NaN", "1e308"];

/// Whether clap parses `arg`'s values as a number.
fn numeric(arg: &Arg) -> bool {
    use std::any::TypeId;
    let t = arg.get_value_parser().type_id();
    [
        TypeId::of::<u8>(),
        TypeId::of::<u16>(),
        TypeId::of::<u32>(),
        TypeId::of::<u64>(),
        TypeId::of::<usize>(),
        TypeId::of::<i32>(),
        TypeId::of::<i64>(),
        TypeId::of::<f32>(),
        TypeId::of::<f64>(),
    ]
    .iter()
    .any(|id| t == *id)
}

/// Every leaf command's path (`["bench", "crkr"]`) with its numeric flags' long names.
fn leaves(cmd: &Command, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, Vec<String>)>) {
    let subs: Vec<&Command> = cmd
        .get_subcommands()
        .filter(|c| c.get_name() != "help")
        .collect();
    if subs.is_empty() {
        let flags = cmd
            .get_arguments()
            .filter(|a| a.get_action().takes_values() && !a.is_positional())
            .filter(|a| numeric(a))
            .filter_map(|a| a.get_long().map(str::to_string))
            .collect();
        out.push((path.clone(), flags));
        return;
    }
    for s in subs {
        path.push(s.get_name().to_string());
        leaves(s, path, out);
        path.pop();
    }
}

/// The small base command line of a leaf command: required arguments and small budgets, with
/// `--out` in `dir`.
fn base(path: &[String], dir: &std::path::Path) -> Vec<String> {
    let out = dir.join("out").display().to_string();
    let p: Vec<&str> = path.iter().map(String::as_str).collect();
    let extra: Vec<String> = match p.as_slice() {
        ["cannon"] => vec!["--runs", "1", "--shots", "20", "--out", &out],
        ["darts"] => vec!["--runs", "1", "--rollouts", "5", "--out", &out],
        ["table-tennis"] => vec!["--runs", "1", "--episodes", "3", "--out", &out],
        ["throw-game"] => vec!["--runs", "1", "--games", "1", "--out", &out],
        ["bench", "crkr"] => vec!["--capacity", "16", "--episodes", "10"],
        ["bench", "dmp"] => vec!["--steps", "10"],
        ["bench", "link"] => vec!["--count", "10", "--episodes", "10"],
        ["link", "check"] => vec!["--via", "loopback", "--count", "1"],
        ["link", "serve"] => vec!["--listen", "127.0.0.1:0"],
        ["qemu"] => vec![
            "--image",
            "/nonexistent/metaprim-firmware.elf",
            "--boot-timeout-s",
            "1",
        ],
        ["demo"] => vec!["--shots", "10"],
        // One trial on one tuning seed of the cannon's default study (no study options after
        // `--`: the walked flag is appended last, so it must be the tune's own).
        ["tune"] => vec![
            "cannon",
            "--trials",
            "1",
            "--tune-seeds",
            "1",
            "--out",
            &out,
        ],
        ["plot"] => vec!["--figure", "3"],
        _ => vec![],
    }
    .into_iter()
    .map(String::from)
    .collect();
    let mut v: Vec<String> = path.to_vec();
    v.extend(extra);
    if p == ["plot"] {
        v.extend(["--out".into(), dir.join("p.png").display().to_string()]);
    }
    v
}

/// `base` with `--flag=value` in place of its own `--flag X` (if any), and the learner the
/// flag belongs to (`--rwr-*` needs `--algo rwr`, ...), so the value is really tried.
fn case(base: &[String], flag: &str, value: &str) -> Vec<String> {
    let mut v = Vec::new();
    let mut i = 0;
    while i < base.len() {
        if base[i] == format!("--{flag}") {
            i += 2;
            continue;
        }
        v.push(base[i].clone());
        i += 1;
    }
    let algo = match flag {
        f if f.starts_with("rwr-") => Some("rwr"),
        f if f.starts_with("fd-") => Some("fd"),
        f if f.starts_with("creps-") => Some("creps"),
        f if f.starts_with("ccmaes-") => Some("ccmaes"),
        "gp-noise" | "teacher-shots" => Some("gpr-final"),
        _ => None,
    };
    if let Some(a) = algo.filter(|_| base.iter().any(|x| x == "--out")) {
        v.extend(["--algo".into(), a.into()]);
    }
    v.push(format!("--{flag}={value}"));
    v
}

/// Runs one case; `Err` says what went wrong.
fn run(args: &[String], dir: &std::path::Path, server: bool) -> Result<Duration, String> {
    let t0 = Instant::now();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(args)
        .current_dir(dir)
        .env_remove(metaprim_link::TOKEN_ENV)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let limit = if server {
        Duration::from_secs(3)
    } else {
        LIMIT
    };
    loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut err);
            }
            return match status.code() {
                Some(0 | 2) => Ok(t0.elapsed()),
                c => Err(format!("exit {c:?}: {}", err.trim())),
            };
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return if server {
                Ok(t0.elapsed()) // still serving: a valid value
            } else {
                Err(format!("still running after {LIMIT:?}"))
            };
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn every_numeric_flag_of_every_command_takes_hostile_values() {
    let mut all = Vec::new();
    leaves(&Cli::command(), &mut Vec::new(), &mut all);
    let root = common::tmp("arg-walk");
    let mut cases = Vec::new();
    for (path, flags) in &all {
        for flag in flags {
            for value in VALUES {
                cases.push((path.clone(), flag.clone(), value));
            }
        }
    }
    assert!(
        cases.len() > 200,
        "only {} cases: the walk found few flags",
        cases.len()
    );
    let failures = std::sync::Mutex::new(Vec::new());
    let slowest = std::sync::Mutex::new((Duration::ZERO, String::new()));
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((path, flag, value)) = cases.get(k) else {
                    break;
                };
                let dir = root.join(format!("case-{k}"));
                std::fs::create_dir_all(&dir).unwrap();
                let args = case(&base(path, &dir), flag, value);
                let server = *path == ["link", "serve"];
                match run(&args, &dir, server) {
                    Ok(t) => {
                        let mut sl = slowest.lock().unwrap();
                        if t > sl.0 && !server {
                            *sl = (t, args.join(" "));
                        }
                    }
                    Err(e) => failures
                        .lock()
                        .unwrap()
                        .push(format!("metaprim {}: {e}", args.join(" "))),
                }
                let _ = std::fs::remove_dir_all(&dir);
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    let (t, slow) = slowest.into_inner().unwrap();
    eprintln!(
        "argument walk: {} cases over {} commands; slowest {:.2} s: metaprim {slow}",
        cases.len(),
        all.len(),
        t.as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
