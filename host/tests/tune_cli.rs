//! `metaprim tune` (issue 27.2): the same command writes the same files whatever the thread
//! count; a tune killed (SIGKILL) and started again with the same command, or with `--resume
//! DIR`, finishes with byte-identical files without re-running a finished trial; a trial is
//! exactly the study a user could run with the settings `tuned.json` names; bad spaces and
//! options are exit 2 with a message that names them.

mod common;

use common::{assert_bad_input, metaprim, tmp};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

/// A small tune of the cannon's CrKR: 4 trials on 2 tuning seeds of 400 shots.
fn tune_args(out: &Path, threads: &str) -> Vec<String> {
    [
        "tune",
        "cannon",
        "--algo",
        "crkr",
        "--trials",
        "4",
        "--tune-seeds",
        "11..12",
        "--seed",
        "3",
        "--threads",
        threads,
        "--out",
        out.to_str().unwrap(),
        "--",
        "--shots",
        "400",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn run(args: &[String]) -> std::process::Output {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    metaprim(&a)
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap()
}

/// The modification time of every finished trial study's `summary.json` under `out`.
fn finished(out: &Path) -> Vec<(std::path::PathBuf, SystemTime)> {
    let mut v = Vec::new();
    for k in 0..4 {
        for t in [11, 12] {
            let p = out.join(format!("trials/{k}/{t}/summary.json"));
            if p.exists() && json(&p)["complete"] == serde_json::json!(true) {
                v.push((
                    p.clone(),
                    std::fs::metadata(&p).unwrap().modified().unwrap(),
                ));
            }
        }
    }
    v
}

#[test]
fn tune_is_repeatable_resumable_and_a_trial_is_a_study() {
    let root = tmp("tune");
    let a = root.join("a");
    let o = run(&tune_args(&a, "2"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tuned = json(&a.join("tuned.json"));
    assert_eq!(tuned["complete"], serde_json::json!(true));
    assert_eq!(tuned["task"], "cannon");
    assert_eq!(tuned["trials"], 4);
    assert_eq!(
        tuned["tune_seeds"],
        serde_json::json!({"first": 11, "last": 12})
    );
    assert_eq!(tuned["budget"]["shots"], 400);
    // The best trial's settings as its summary.json records them: every CrKR option, the
    // searched ones from flags.
    let settings = tuned["settings"].as_object().unwrap();
    for k in ["exploration-scale", "lambda"] {
        assert_eq!(settings[k]["source"], "flag", "{k}: {}", settings[k]);
    }
    for k in ["capacity", "eviction", "bandwidths"] {
        assert!(settings.contains_key(k), "{k} missing from {settings:?}");
    }
    let csv = String::from_utf8(read(&a.join("trials.csv"))).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(csv.starts_with("trial,lambda,exploration-scale,objective,seed_11,seed_12\n"));
    // The objective is the least trial's mean.
    let objs: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let best = tuned["best_trial"].as_u64().unwrap() as usize;
    assert_eq!(tuned["objective"].as_f64().unwrap(), objs[best]);
    assert!(objs.iter().all(|o| *o >= objs[best] && *o > 1.0));

    // One thread: the same bytes.
    let b = root.join("b");
    let o = run(&tune_args(&b, "1"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["trials.csv", "tuned.json"] {
        assert_eq!(read(&a.join(f)), read(&b.join(f)), "{f}");
    }

    // A trial is the study a user runs with `--settings tuned.json` (on a tuning seed, so only
    // with --allow-seed-overlap: without it the study is refused).
    let tuned_s = a.join("tuned.json").display().to_string();
    let mut user: Vec<String> = [
        "cannon",
        "--algo",
        "crkr",
        "--shots",
        "400",
        "--runs",
        "1",
        "--seed",
        "12",
        "--settings",
    ]
    .iter()
    .map(|x| x.to_string())
    .collect();
    user.push(tuned_s);
    let refused = root.join("refused");
    let mut r = user.clone();
    r.extend(["--out".into(), refused.display().to_string()]);
    let o = run(&r);
    assert_eq!(
        o.status.code(),
        Some(2),
        "a tuning seed without --allow-seed-overlap"
    );
    user.push("--allow-seed-overlap".into());
    let u = root.join("user");
    user.extend(["--out".into(), u.display().to_string()]);
    let o = run(&user);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&u.join("curve.csv")),
        read(&a.join(format!("trials/{best}/12/curve.csv")))
    );

    // Done once: refused without --force.
    let o = run(&tune_args(&a, "2"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));

    // Killed (SIGKILL) after its first trial studies, then the same command, then --resume.
    let c = root.join("c");
    let args = tune_args(&c, "1");
    let mut kills = 0;
    for attempt in 0..2 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_metaprim"))
            .args(if attempt == 0 {
                args.clone()
            } else {
                vec![
                    "tune".into(),
                    "--resume".into(),
                    c.display().to_string(),
                    "--threads".into(),
                    "1".into(),
                ]
            })
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait for one more finished study than before, then kill.
        let before = finished(&c).len();
        let t0 = Instant::now();
        while finished(&c).len() <= before && t0.elapsed() < Duration::from_secs(120) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
    }
    let done = finished(&c);
    assert!(
        kills > 0 && !done.is_empty() && done.len() < 8,
        "{kills} kills, {} done",
        done.len()
    );
    assert_eq!(
        json(&c.join("tuned.json"))["complete"],
        serde_json::json!(false)
    );
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["trials.csv", "tuned.json"] {
        assert_eq!(read(&a.join(f)), read(&c.join(f)), "{f}");
    }
    // The studies finished before the kills were read, not run again.
    for (p, m) in done {
        assert_eq!(
            std::fs::metadata(&p).unwrap().modified().unwrap(),
            m,
            "{}",
            p.display()
        );
    }
}

#[test]
fn space_files_grids_and_bad_input() {
    let root = tmp("tune-bad");
    let out = root.join("out");
    let o_s = out.to_str().unwrap().to_string();
    let space = |name: &str, text: &str| {
        let p = root.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    // A grid over a space file: 3 values of C-REPS' ε, with affine features fixed after `--`.
    let grid = space(
        "grid.json",
        r#"{"algo": "creps", "options": {"creps-epsilon": {"low": 0.25, "high": 4, "scale": "log"}}}"#,
    );
    // `tune cannon --algo creps --grid 3 --space FILE --tune-seeds 5 --out OUT MORE...`.
    let grid_tune = |file: &str, more: &[&str]| {
        let mut v = vec![
            "tune",
            "cannon",
            "--algo",
            "creps",
            "--grid",
            "3",
            "--space",
            file,
            "--tune-seeds",
            "5",
            "--out",
            &o_s,
        ];
        v.extend_from_slice(more);
        metaprim(&v)
    };
    let o = grid_tune(
        &grid,
        &["--", "--shots", "200", "--creps-features", "affine"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = String::from_utf8(read(&out.join("trials.csv"))).unwrap();
    let eps: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(eps, ["0.25", "1", "4"]);
    let tuned = json(&out.join("tuned.json"));
    assert_eq!(tuned["budget"]["creps-features"], "affine");
    assert_eq!(tuned["grid"], 3);
    // The trial studies are C-REPS with affine features.
    let s = json(&out.join("trials/0/5/summary.json"));
    assert_eq!(s["parameters"]["learner"]["creps"]["features"], "affine");
    // No tune writes over the space file it reads: one inside its --out is refused, even with
    // --force.
    let inside = out.join("space.json");
    std::fs::copy(&grid, &inside).unwrap();
    let o = grid_tune(
        inside.to_str().unwrap(),
        &["--force", "--", "--shots", "200"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("lies in the tune's --out"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_file(&inside).unwrap();

    let unknown = space(
        "u.json",
        r#"{"options": {"lamda": {"low": 0.1, "high": 1}}}"#,
    );
    let range = space(
        "r.json",
        r#"{"options": {"lambda": {"low": 2, "high": 1}}}"#,
    );
    let scale = space(
        "s.json",
        r#"{"options": {"capacity": {"low": 10, "high": 90, "scale": "log"}}}"#,
    );
    let bad_json = space("j.json", "{");
    let fresh = root.join("fresh").display().to_string();
    let base = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "tune",
            "cannon",
            "--trials",
            "2",
            "--tune-seeds",
            "1..2",
            "--out",
            &fresh,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (base(&["--space", &unknown]), "\"lamda\""),
        (base(&["--space", &range]), "above high"),
        (base(&["--space", &scale]), "does not apply"),
        (base(&["--space", &bad_json]), "not JSON"),
        (base(&["--space", "/nonexistent/space.json"]), "--space"),
        (base(&["--", "--seed", "4"]), "--seed after --"),
        (base(&["--", "--lambda", "1"]), "searched"),
        (base(&["--", "--shots", "0"]), "--shots"),
        (base(&["--", "--rwr-beta", "3"]), "does not apply"),
        (
            base(&["--algo", "creps", "--grid", "2"]),
            "--trials 2 with --grid 2",
        ),
        (
            vec![
                "tune".into(),
                "cannon".into(),
                "--trials".into(),
                "0".into(),
                "--tune-seeds".into(),
                "1".into(),
                "--out".into(),
                fresh.clone(),
            ],
            "--trials",
        ),
        (
            vec![
                "tune".into(),
                "cannon".into(),
                "--trials".into(),
                "1".into(),
                "--tune-seeds".into(),
                "5..1".into(),
                "--out".into(),
                fresh.clone(),
            ],
            "--tune-seeds",
        ),
        (
            vec![
                "tune".into(),
                "chess".into(),
                "--trials".into(),
                "1".into(),
                "--tune-seeds".into(),
                "1".into(),
                "--out".into(),
                fresh.clone(),
            ],
            "cannon, darts, table-tennis",
        ),
        (
            vec![
                "tune".into(),
                "--resume".into(),
                o_s.clone(),
                "--trials".into(),
                "3".into(),
            ],
            "--resume",
        ),
    ];
    for (args, msg) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_bad_input(&[a], msg);
    }
    assert!(
        !Path::new(&fresh).exists(),
        "a refused tune created its --out"
    );

    // A directory holding someone else's file is refused, even with --force.
    let theirs = root.join("theirs");
    std::fs::create_dir_all(&theirs).unwrap();
    std::fs::write(theirs.join("thesis.tex"), "x").unwrap();
    let t = theirs.display().to_string();
    assert_bad_input(
        &[vec![
            "tune",
            "cannon",
            "--trials",
            "1",
            "--tune-seeds",
            "1",
            "--out",
            &t,
            "--force",
            "--",
            "--shots",
            "50",
        ]],
        "did not write",
    );
    assert!(theirs.join("thesis.tex").exists());
}
