//! The `metaprim throw-game` command as a user runs it: bad input, the learner options it
//! takes and those it refuses (naming why), determinism whatever the threads, and the files'
//! headers.

mod common;

use common::{assert_bad_input, metaprim, tmp};
use std::path::Path;

const FILES: [&str; 4] = ["curve.csv", "games.csv", "probs.csv", "summary.json"];

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases = [
        vec!["throw-game", "--robot", "r2d2"],
        vec!["throw-game", "--games", "0"],
        vec!["throw-game", "--games", "1001"],
        vec!["throw-game", "--runs", "0"],
        vec![
            "throw-game",
            "--threads",
            "0",
            "--runs",
            "1",
            "--games",
            "1",
        ],
        vec!["throw-game", "--miss-window", "0"],
        vec!["throw-game", "--bandwidths", "NaN"],
        vec!["throw-game", "--bandwidths", "0.5,0.5"],
        vec!["throw-game", "--lambda", "-1"],
        vec!["throw-game", "--exploration-scale", "0"],
        vec!["throw-game", "--capacity", "1"],
        vec!["throw-game", "--seed", "x"],
    ];
    assert_bad_input(&cases, "");
    for robot in ["sim", "biorob"] {
        let bad = [
            vec!["throw-game", "--robot", robot, "--games", "0"],
            vec!["throw-game", "--robot", robot, "--miss-model", "guess"],
            vec!["throw-game", "--robot", robot, "--bandwidths", "-0.1"],
            vec!["throw-game", "--robot", robot, "--capacity", "100000"],
        ];
        assert_bad_input(&bad, "");
    }
}

/// Results already in --out are refused without --force, with the path in the message.
#[test]
fn existing_results_need_force() {
    let d = tmp("tg-force");
    run_to(&d, &["--seed", "2"]);
    let o = metaprim(&[
        "throw-game",
        "--runs",
        "1",
        "--games",
        "1",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    run_to(&d, &["--seed", "2", "--force"]);
}

/// `--robot biorob` runs (one run, one game of the rapier arm) and writes the same files.
#[test]
fn biorob_runs_and_writes_the_files() {
    let d = tmp("tg-bio");
    let s = d.to_str().unwrap();
    let o = metaprim(&[
        "throw-game",
        "--robot",
        "biorob",
        "--runs",
        "1",
        "--games",
        "1",
        "--seed",
        "3",
        "--out",
        s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in FILES {
        assert!(d.join(f).exists(), "{f}");
    }
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(sum["robot"], "biorob");
}

fn run_to(dir: &Path, extra: &[&str]) {
    let d = dir.to_str().unwrap();
    let mut args = vec!["throw-game", "--runs", "3", "--games", "2", "--out", d];
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn same_seed_same_files_whatever_the_threads() {
    let (a, b, c) = (tmp("tg-a"), tmp("tg-b"), tmp("tg-c"));
    run_to(&a, &["--seed", "5"]);
    run_to(&b, &["--seed", "5", "--threads", "1"]);
    run_to(&c, &["--seed", "6"]);
    for f in FILES {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(x, std::fs::read(b.join(f)).unwrap(), "{f}");
        if f != "summary.json" {
            assert_ne!(x, std::fs::read(c.join(f)).unwrap(), "{f}: seed ignored");
        }
    }
    let head = |f: &str| {
        std::fs::read_to_string(a.join(f))
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(
        head("curve.csv"),
        "run,game,throw,score_before,behaviour,outcome,cost"
    );
    assert_eq!(head("games.csv"), "run,game,final_score,throws,busted");
    assert_eq!(head("probs.csv"), "run,throw,behaviour,outcome,p");
    let games = std::fs::read_to_string(a.join("games.csv")).unwrap();
    assert_eq!(games.lines().count(), 1 + 3 * 2);
    let curve = std::fs::read_to_string(a.join("curve.csv")).unwrap();
    let probs = std::fs::read_to_string(a.join("probs.csv")).unwrap();
    // 12 probabilities (3 behaviours x 3 targets + miss) per throw.
    assert_eq!(probs.lines().count() - 1, 12 * (curve.lines().count() - 1));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["runs"].as_array().unwrap().len(), 3);
    assert!(s["paper_vs_measured"]["throws_per_game_from_game_8"]["paper"].is_number());
}

/// The shared learner options the game takes (CrKR's: `--bandwidths`, `--lambda`,
/// `--capacity`, `--eviction`, `--variance`, `--exploration-scale` with one value, `--scalar`)
/// are recorded in `summary.json`; learners and options that do not fit are refused with exit
/// 2 and a message naming why; the old `--bandwidth` is gone (clap points at `--bandwidths`).
#[test]
fn learner_options_are_taken_or_refused_naming_why() {
    let d = tmp("tg-opts");
    run_to(
        &d,
        &[
            "--seed",
            "2",
            "--algo",
            "crkr",
            "--bandwidths",
            "0.4",
            "--lambda",
            "0.7",
            "--capacity",
            "30",
            "--eviction",
            "local:4",
            "--variance",
            "text",
            "--exploration-scale",
            "1.5",
            "--scalar",
            "f32",
        ],
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let l = &s["parameters"]["learner"];
    assert_eq!(l["algo"], "crkr");
    assert_eq!(l["scalar"], "f32");
    assert_eq!(s["algo"], "crkr-f32");
    assert_eq!(l["crkr"]["bandwidths"], serde_json::json!([0.4]));
    assert_eq!(l["crkr"]["lambda"], 0.7);
    assert_eq!(l["crkr"]["capacity"], 30);
    assert_eq!(l["crkr"]["variance"], "text");
    assert_eq!(
        l["crkr"]["exploration_scale"],
        serde_json::json!([1.5, 1.5])
    );
    // The defaults are the behaviour level's tuned ones.
    let e = tmp("tg-defaults");
    run_to(&e, &["--seed", "2"]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e.join("summary.json")).unwrap()).unwrap();
    let c = &s["parameters"]["learner"]["crkr"];
    assert_eq!(c["bandwidths"], serde_json::json!([0.5]));
    assert_eq!(
        (c["lambda"].as_f64(), c["capacity"].as_u64()),
        (Some(1.0), Some(24))
    );
    assert_eq!(c["acceptance"], "all");
    let refused = |args: &[&str], why: &str| {
        let mut v = vec!["throw-game", "--runs", "1", "--games", "1"];
        v.extend_from_slice(args);
        assert_bad_input(&[v], why);
    };
    for algo in ["rwr", "fd", "creps", "gpr-prior", "gpr-final"] {
        refused(&["--algo", algo], "predictive variance");
    }
    refused(&["--active", "4"], "chooses the target");
    refused(&["--buffer", "paper"], "not known before");
    refused(&["--bandwidths-from", "optimum"], "optimum");
    refused(&["--exploration-scale", "1,2"], "one value");
    refused(&["--rwr-beta", "3"], "does not apply to --algo crkr");
    refused(&["--bandwidth", "0.5"], "--bandwidths");
}
