//! `--settings FILE` (issue 27.3) and the settings' provenance in `summary.json` (issue 22.3):
//! a file's values reach the study with source `file`, a flag overrides them (`flag`), a study
//! seed among the file's tuning seeds is refused unless `--allow-seed-overlap`, and an unknown
//! key is refused naming it.

mod common;

use common::{assert_bad_input, cannon_to, tmp};
use std::path::Path;

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn write(dir: &Path, name: &str, v: serde_json::Value) -> String {
    let p = dir.join(name);
    std::fs::write(&p, v.to_string()).unwrap();
    p.to_str().unwrap().to_string()
}

fn ok(out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = cannon_to(out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    summary(out)
}

#[test]
fn a_files_values_reach_the_study_and_a_flag_wins() {
    let root = tmp("settings-file");
    let f = write(
        &root,
        "tuned.json",
        serde_json::json!({
            "algo": "crkr",
            "settings": {
                "lambda": { "value": 0.25, "source": "task" },
                "exploration-scale": { "value": [2, 2.5] },
                "capacity": { "value": 40 }
            }
        }),
    );
    let s = ok(&root.join("a"), &["--settings", &f]);
    let set = &s["settings"];
    assert_eq!(set["lambda"]["value"], 0.25);
    assert_eq!(set["lambda"]["source"], "file");
    assert_eq!(
        set["exploration-scale"]["value"],
        serde_json::json!([2.0, 2.5])
    );
    assert_eq!(set["capacity"]["source"], "file");
    assert_eq!(s["parameters"]["learner"]["crkr"]["capacity"], 40);
    // Given on the command line, the fixed widths of QUICK are a flag; the others the
    // learner's own defaults.
    assert_eq!(set["bandwidths"]["value"], serde_json::json!([0.5, 1.2]));
    assert_eq!(set["bandwidths"]["source"], "flag");
    assert_eq!(set["prior"]["source"], "default");
    let s = ok(&root.join("b"), &["--settings", &f, "--lambda", "0.7"]);
    assert_eq!(s["settings"]["lambda"]["value"], 0.7);
    assert_eq!(s["settings"]["lambda"]["source"], "flag");
    assert_eq!(s["parameters"]["learner"]["crkr"]["lambda"], 0.7);
    // A study's own summary.json given back runs the same learner: the same curve.
    let a = root.join("a");
    let back = root.join("c");
    ok(
        &back,
        &["--settings", a.join("summary.json").to_str().unwrap()],
    );
    assert_eq!(
        std::fs::read(a.join("curve.csv")).unwrap(),
        std::fs::read(back.join("curve.csv")).unwrap()
    );
    // No study writes over the settings file it reads: a summary.json given back into its own
    // results directory is refused, even with --force, and stays as it was.
    let before = std::fs::read(a.join("summary.json")).unwrap();
    let o = cannon_to(
        &a,
        &[
            "--settings",
            a.join("summary.json").to_str().unwrap(),
            "--force",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("lies in the results directory"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(std::fs::read(a.join("summary.json")).unwrap(), before);
    // Medians and interquartile ranges of every per-run figure.
    assert!(s["iqr"]["final_test_cost"].is_array(), "{s}");
    assert!(s["median"]["initial_test_cost"].is_number(), "{s}");
}

#[test]
fn tuning_seeds_unknown_keys_and_other_learners_are_refused() {
    let root = tmp("settings-refused");
    let out = root.join("o");
    let o = out.to_str().unwrap();
    let tuned = write(
        &root,
        "tuned.json",
        serde_json::json!({
            "algo": "crkr",
            "settings": { "lambda": { "value": 0.25 } },
            "tune_seeds": { "first": 3, "last": 5 }
        }),
    );
    let quick = |extra: &[&str]| {
        let mut v = common::QUICK.to_vec();
        v.extend(["--out", o]);
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let cases: [(Vec<String>, &str); 5] = [
        (
            quick(&["--settings", &tuned, "--seed", "4"]),
            "--allow-seed-overlap",
        ),
        (
            quick(&[
                "--settings",
                &write(
                    &root,
                    "u.json",
                    serde_json::json!({ "settings": {
                    "lambda": { "value": 1 }, "lamda": { "value": 1 } } }),
                ),
            ]),
            "unknown settings lamda",
        ),
        (
            quick(&["--settings", &tuned, "--algo", "rwr"]),
            "--algo crkr, but this study runs --algo rwr",
        ),
        (
            quick(&[
                "--settings",
                &write(
                    &root,
                    "v.json",
                    serde_json::json!({ "settings": {
                    "creps-window": { "value": 10 } } }),
                ),
            ]),
            "creps-window (--creps-window) does not apply to --algo crkr",
        ),
        (quick(&["--allow-seed-overlap"]), "--settings"),
    ];
    for (args, message) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_bad_input(&[args], message);
    }
    assert!(!out.join("summary.json").exists());
    // Outside the tuning seeds, or with --allow-seed-overlap, the study runs.
    let s = ok(&out, &["--settings", &tuned, "--seed", "6"]);
    assert_eq!(s["settings"]["lambda"]["source"], "file");
    ok(
        &root.join("p"),
        &["--settings", &tuned, "--seed", "3", "--allow-seed-overlap"],
    );
}
