//! Resumable studies (issue 16, part 2): a study killed at random points (SIGINT, which writes
//! a checkpoint and exits 130, and SIGKILL, which leaves the last periodic one) and resumed
//! with `--resume`, as often as it takes, writes byte-identical files to an uninterrupted run.
//! The kill times are drawn from a seeded generator; whatever they are (before the first
//! episode, mid-run, after a run is done, after the study finished), the comparison must hold,
//! so the test cannot be flaky. A resume with other options, or of a directory without a
//! checkpoint, is refused with exit 2.

mod common;

use common::{assert_bad_input, metaprim, tmp};
use metaprim_core::Rng;
use std::path::Path;
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn metaprim")
}

/// Waits until `path` exists or the child has exited; returns its status if it exited.
fn wait_for(child: &mut Child, path: &Path) -> Option<ExitStatus> {
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        if path.exists() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs `args`, and once the checkpoint `ck` exists, after `delay`, sends `sigint` (true) or
/// SIGKILL; returns the exit status (it may have finished first).
fn run_and_kill(args: &[&str], ck: &Path, delay: Duration, sigint: bool) -> ExitStatus {
    let mut child = spawn(args);
    if let Some(s) = wait_for(&mut child, ck) {
        return s;
    }
    let t0 = Instant::now();
    while t0.elapsed() < delay {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    if sigint {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    } else {
        let _ = child.kill();
    }
    child.wait().unwrap()
}

/// Runs the study `base` into `out` and resumes it until it is complete, killing each attempt
/// after a random delay in `0..max_ms` (the first `kills` attempts; SIGINT and SIGKILL in
/// turn). `ck` is where the checkpoint lives. Returns how many kills actually stopped a run.
fn interrupted_study(
    base: &[&str],
    out: &Path,
    ck: &Path,
    rng: &mut Rng,
    kills: usize,
    max_ms: f64,
) -> usize {
    let out_s = out.to_str().unwrap();
    let mut args: Vec<&str> = base.to_vec();
    args.extend(["--out", out_s, "--checkpoint-secs", "0.05"]);
    // Every attempt before the one that succeeds was stopped by a kill.
    for attempt in 0.. {
        let sigint = attempt % 2 == 0;
        let status = if attempt < kills {
            let delay = Duration::from_secs_f64(rng.uniform(0.0, max_ms) / 1000.0);
            run_and_kill(&args, ck, delay, sigint)
        } else {
            spawn(&args).wait().unwrap()
        };
        if status.success() {
            assert!(!ck.exists(), "the checkpoint is left after success");
            return attempt;
        }
        if attempt < kills && sigint {
            assert_eq!(status.code(), Some(130), "SIGINT: exit 130");
            let s: serde_json::Value =
                serde_json::from_slice(&std::fs::read(ck.with_file_name("summary.json")).unwrap())
                    .unwrap();
            assert_eq!(s["complete"], false, "the partial summary: {s}");
        }
        assert!(ck.exists(), "attempt {attempt}: no checkpoint after a kill");
        args = base.to_vec();
        args.extend(["--resume", out_s, "--checkpoint-secs", "0.05"]);
    }
    unreachable!()
}

fn assert_same(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} of {} and {} differ",
            a.display(),
            b.display()
        );
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn cannon_base() -> Vec<&'static str> {
    vec![
        "cannon",
        "--runs",
        "3",
        // Long enough (about 2 s in the test profile) that kills drawn over the study's wall
        // time land before it ends, even on a fast machine.
        "--shots",
        "6000",
        "--seed",
        "11",
        "--bandwidths",
        "0.5,1.2",
        "--threads",
        "2",
    ]
}

/// `base` with the value `from` replaced by `to`.
fn replaced<'a>(base: &[&'a str], from: &str, to: &'a str) -> Vec<&'a str> {
    base.iter()
        .map(|a| if *a == from { to } else { a })
        .collect()
}

/// The cannon's CrKR study, killed six times at random points (three SIGINT, three SIGKILL),
/// resumed each time: byte-identical files, nothing else left in --out, and every kill that
/// landed mid-run was resumed from its checkpoint.
#[test]
fn cannon_killed_and_resumed_gives_the_same_files() {
    let root = tmp("resume-cannon");
    let base = cannon_base();
    let reference = root.join("ref");
    let mut args = base.clone();
    args.extend(["--out", reference.to_str().unwrap()]);
    let o = metaprim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(reference.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["complete"], true);
    // The time from the first checkpoint to the end bounds the kill delays (they start when
    // the checkpoint appears), so kills land all over the study; the process's whole wall time
    // (its start-up included) let both first kills land after the end now and then.
    let timing = root.join("timing");
    let timing_ck = timing.join("checkpoint.bin");
    let mut child = spawn(&args_with(
        &base,
        &[
            "--out",
            timing.to_str().unwrap(),
            "--checkpoint-secs",
            "0.05",
        ],
    ));
    assert!(
        wait_for(&mut child, &timing_ck).is_none(),
        "the study ended before its first checkpoint"
    );
    let t0 = Instant::now();
    assert!(child.wait().unwrap().success());
    let wall_ms = t0.elapsed().as_secs_f64() * 1000.0;
    let mut rng = Rng::new(16);
    let mut stopped = 0;
    for k in 0..2 {
        let out = root.join(format!("killed-{k}"));
        stopped += interrupted_study(
            &base,
            &out,
            &out.join("checkpoint.bin"),
            &mut rng,
            3,
            0.8 * wall_ms,
        );
        assert_same(
            &reference,
            &out,
            &["curve.csv", "impact.csv", "summary.json"],
        );
        // The results and the advisory lock of the one writer (kept: removing a lock file races).
        assert_eq!(
            names(&out),
            vec![".metaprim.lock", "curve.csv", "impact.csv", "summary.json"]
        );
    }
    assert!(stopped > 0, "no kill landed before the study finished");
}

fn args_with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
    let mut v = base.to_vec();
    v.extend_from_slice(more);
    v
}

/// Darts (the in-process CrKR learner on the WAM, a rapier simulation with its own noise
/// generators) killed at random points and resumed: byte-identical files.
#[test]
fn darts_killed_and_resumed_gives_the_same_files() {
    let root = tmp("resume-darts");
    let base = vec![
        "darts",
        "--runs",
        "2",
        "--rollouts",
        "20",
        "--eval-every",
        "10",
        "--seed",
        "4",
        "--threads",
        "2",
    ];
    let reference = root.join("ref");
    let t0 = Instant::now();
    let o = metaprim(&args_with(&base, &["--out", reference.to_str().unwrap()]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let wall_ms = t0.elapsed().as_secs_f64() * 1000.0;
    let mut rng = Rng::new(17);
    let out = root.join("killed");
    interrupted_study(
        &base,
        &out,
        &out.join("checkpoint.bin"),
        &mut rng,
        4,
        wall_ms,
    );
    assert_same(&reference, &out, &["curve.csv", "summary.json"]);
}

/// The λ sweep (four studies, staged under a temporary name) killed and resumed: every file of
/// the sweep is byte-identical and the checkpoint beside --out is gone.
#[test]
fn lambda_sweep_killed_and_resumed_gives_the_same_files() {
    let root = tmp("resume-sweep");
    let base = vec![
        "cannon",
        "--lambda-sweep",
        "--runs",
        "2",
        "--shots",
        "1500",
        "--seed",
        "3",
        "--bandwidths",
        "0.5,1.2",
        "--threads",
        "2",
    ];
    let reference = root.join("ref");
    let t0 = Instant::now();
    let o = metaprim(&args_with(&base, &["--out", reference.to_str().unwrap()]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let wall_ms = t0.elapsed().as_secs_f64() * 1000.0;
    let mut rng = Rng::new(18);
    let parent = root.join("k");
    let out = parent.join("sweep");
    let ck = parent.join(".sweep.checkpoint/checkpoint.bin");
    interrupted_study(&base, &out, &ck, &mut rng, 4, wall_ms);
    let mut files = vec!["curve.csv".to_string(), "summary.json".to_string()];
    for l in ["0.25", "0.5", "1", "2"] {
        files.push(format!("lambda-{l}/curve.csv"));
        files.push(format!("lambda-{l}/summary.json"));
    }
    let files: Vec<&str> = files.iter().map(String::as_str).collect();
    assert_same(&reference, &out, &files);
    assert_eq!(names(&parent), vec!["sweep"]);
}

/// A resume is refused (exit 2, a message naming the cause) for a directory without a
/// checkpoint and for other options than the checkpoint's; a fresh run into a directory with
/// a checkpoint asks for --resume or --force. The checkpoint survives the refusals and the
/// right resume finishes the study.
#[test]
fn resume_refuses_other_options() {
    let root = tmp("resume-refuse");
    let out = root.join("o");
    let o_s = out.to_str().unwrap();
    let base = cannon_base();
    let st = run_and_kill(
        &args_with(&base, &["--out", o_s, "--checkpoint-secs", "0"]),
        &out.join("checkpoint.bin"),
        Duration::ZERO,
        true,
    );
    assert!(!st.success(), "the study finished before the signal");
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let other_seed = replaced(&base, "11", "12");
    assert_bad_input(
        &[
            args_with(&base, &["--resume", empty.to_str().unwrap()]),
            args_with(&other_seed, &["--resume", o_s]),
            args_with(&replaced(&base, "6000", "6001"), &["--resume", o_s]),
            args_with(&base, &["--checkpoint-secs", "-1", "--resume", o_s]),
        ],
        "",
    );
    // An option given with --resume that differs from the recorded command: named with both
    // values (issue 22.7).
    let o = metaprim(&args_with(&other_seed, &["--resume", o_s]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--seed: the study has 11, this command gives 12"),
        "{err}"
    );
    let o = metaprim(&args_with(&base, &["--out", o_s]));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // The threads may differ: they cannot change a number.
    let o = metaprim(&args_with(&replaced(&base, "2", "1"), &["--resume", o_s]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("checkpoint.bin").exists());
}

/// The study `base` run to the end into `root/ref`, and into `root/o` stopped by SIGINT as soon
/// as its first checkpoint exists; returns both directories.
fn reference_and_interrupted(
    base: &[&str],
    root: &Path,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let reference = root.join("ref");
    let o = metaprim(&args_with(base, &["--out", reference.to_str().unwrap()]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = root.join("o");
    let st = run_and_kill(
        &args_with(
            base,
            &["--out", out.to_str().unwrap(), "--checkpoint-secs", "0"],
        ),
        &out.join("checkpoint.bin"),
        Duration::ZERO,
        true,
    );
    assert!(!st.success(), "the study finished before the signal");
    (reference, out)
}

/// `metaprim cannon --resume DIR` alone (issue 22.7): the command recorded in the partial
/// `summary.json` finishes the study with its own options, byte-identical to an uninterrupted
/// run; a `darts --resume` of the cannon's directory is refused naming both commands.
#[test]
fn resume_from_the_directory_alone() {
    let root = tmp("resume-alone");
    let (reference, out) = reference_and_interrupted(&cannon_base(), &root);
    let o_s = out.to_str().unwrap();
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["command"][0], "cannon", "{s}");
    assert!(
        !s["command"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "--out" || a == "--threads"),
        "{s}"
    );
    let o = metaprim(&["darts", "--resume", o_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("started by `metaprim cannon"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = metaprim(&["cannon", "--resume", o_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same(
        &reference,
        &out,
        &["curve.csv", "impact.csv", "summary.json"],
    );
}

/// The throwing game's four files.
const GAME_FILES: [&str; 4] = ["curve.csv", "games.csv", "probs.csv", "summary.json"];

/// `metaprim throw-game` (issue 22.5), on the point mass and on the BioRob (whose release-noise
/// generator is part of the checkpoint), killed at random points (SIGINT and SIGKILL in turn)
/// and resumed until complete: its four files are byte-identical to an uninterrupted run's, and
/// nothing else is left in --out.
#[test]
fn throw_game_killed_and_resumed_gives_the_same_files() {
    let root = tmp("resume-throw");
    let mut rng = Rng::new(18);
    let mut stopped = 0;
    for (robot, games, seed) in [("sim", "400", "3"), ("biorob", "3", "2")] {
        let base = vec![
            "throw-game",
            "--robot",
            robot,
            "--runs",
            "3",
            "--games",
            games,
            "--seed",
            seed,
            "--threads",
            "2",
        ];
        let reference = root.join(format!("ref-{robot}"));
        let t0 = Instant::now();
        let o = metaprim(&args_with(&base, &["--out", reference.to_str().unwrap()]));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let wall_ms = t0.elapsed().as_secs_f64() * 1000.0;
        let out = root.join(format!("killed-{robot}"));
        stopped += interrupted_study(
            &base,
            &out,
            &out.join("checkpoint.bin"),
            &mut rng,
            4,
            wall_ms,
        );
        assert_same(&reference, &out, &GAME_FILES);
        let mut want = vec![".metaprim.lock"];
        want.extend(GAME_FILES);
        assert_eq!(names(&out), want);
    }
    assert!(stopped > 0, "no kill landed before the study finished");
}

/// `metaprim throw-game --resume DIR` alone: a game stopped by SIGINT mid-run (its partial
/// `summary.json` records the command) finishes with the recorded options and writes the files
/// of an uninterrupted run; an option that differs from the recorded one is refused, naming
/// the flag with both values.
#[test]
fn throw_game_resumes_from_the_directory_alone() {
    let root = tmp("resume-throw-alone");
    let base = vec![
        "throw-game",
        "--runs",
        "2",
        "--games",
        "1000",
        "--seed",
        "9",
        "--lambda",
        "0.8",
        "--threads",
        "2",
    ];
    let reference = root.join("ref");
    let o = metaprim(&args_with(&base, &["--out", reference.to_str().unwrap()]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = root.join("o");
    let o_s = out.to_str().unwrap();
    let st = run_and_kill(
        &args_with(&base, &["--out", o_s, "--checkpoint-secs", "0.05"]),
        &out.join("checkpoint.bin"),
        Duration::from_millis(150),
        true,
    );
    assert_eq!(st.code(), Some(130), "the study finished before the signal");
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["command"][0], "throw-game", "{s}");
    let o = metaprim(&["throw-game", "--resume", o_s, "--games", "7"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--games: the study has 1000, this command gives 7"),
        "{err}"
    );
    let o = metaprim(&["throw-game", "--resume", o_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same(&reference, &out, &GAME_FILES);
    assert!(!out.join("checkpoint.bin").exists());
}

/// The settings file's content is part of what a resume checks (issue 27.3): a study started
/// with `--settings FILE` resumes to the uninterrupted run's files while FILE is unchanged, and
/// is refused once FILE says otherwise.
#[test]
fn resume_checks_the_settings_files_content() {
    let root = tmp("resume-settings");
    let f = root.join("tuned.json");
    let write = |lambda: f64| {
        let v = serde_json::json!({ "settings": { "lambda": { "value": lambda } } });
        std::fs::write(&f, v.to_string()).unwrap();
    };
    write(0.25);
    let f_s = f.to_str().unwrap();
    let base = args_with(&cannon_base(), &["--settings", f_s]);
    let (reference, out) = reference_and_interrupted(&base, &root);
    let o_s = out.to_str().unwrap();
    write(0.3);
    assert_bad_input(&[vec!["cannon", "--resume", o_s]], "--resume");
    write(0.25);
    let o = metaprim(&["cannon", "--resume", o_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same(
        &reference,
        &out,
        &["curve.csv", "impact.csv", "summary.json"],
    );
}
