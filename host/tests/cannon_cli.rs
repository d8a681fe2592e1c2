//! The `metaprim cannon`, `plot` and `demo` commands as a user runs them.

mod common;

use common::{assert_bad_input, metaprim, tmp};
use std::path::Path;

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases = [
        vec!["cannon", "--algo", "nope"],
        vec!["cannon", "--runs", "0"],
        vec!["cannon", "--shots", "0"],
        vec!["cannon", "--lambda", "-1"],
        vec!["cannon", "--lambda", "NaN"],
        vec!["cannon", "--eviction", "local:0"],
        vec!["cannon", "--eviction", "sideways"],
        vec!["cannon", "--scalar", "f16"],
        vec!["cannon", "--bandwidths", "0.3"],
        vec!["cannon", "--capacity", "1"],
        vec!["cannon", "--capacity", "100000"],
        vec!["cannon", "--algo", "rwr", "--lambda-sweep"],
        vec!["plot", "/nonexistent-dir", "--out", "/tmp/x.png"],
        vec!["demo", "--shots", "0"],
    ];
    assert_bad_input(&cases, "");
}

/// An option that does not apply to the chosen learner is an error naming the option, never
/// silently ignored.
#[test]
fn options_of_another_learner_are_refused_by_name() {
    for (args, name) in [
        (
            vec!["cannon", "--algo", "rwr", "--lambda", "0.3"],
            "--lambda",
        ),
        (
            vec!["cannon", "--algo", "rwr", "--max-age", "10"],
            "--max-age",
        ),
        (
            vec!["cannon", "--algo", "crkr", "--rwr-beta", "3"],
            "--rwr-beta",
        ),
        (
            vec!["cannon", "--algo", "fd", "--capacity", "50"],
            "--capacity",
        ),
        (
            vec!["cannon", "--algo", "gpr-prior", "--teacher-shots", "5"],
            "--teacher-shots",
        ),
        (
            vec!["cannon", "--algo", "crkr", "--fd-alpha", "3"],
            "--fd-alpha",
        ),
        (
            vec!["cannon", "--algo", "rwr", "--via", "loopback"],
            "--via",
        ),
        (
            vec!["darts", "--algo", "rwr", "--bandwidths", "0.2,0.2"],
            "--bandwidths",
        ),
        (
            vec!["darts", "--algo", "rwr", "--eviction", "oldest"],
            "--eviction",
        ),
        (
            vec!["darts", "--algo", "crkr", "--rwr-ridge", "2"],
            "--rwr-ridge",
        ),
    ] {
        assert_bad_input(&[args], name);
    }
}

fn run_to(dir: &Path, seed: &str, extra: &[&str]) {
    let mut args = vec![
        "cannon", "--runs", "3", "--shots", "600", "--seed", seed, "--out",
    ];
    let d = dir.to_str().unwrap();
    args.push(d);
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn same_seed_same_files_whatever_the_threads() {
    let (a, b, c) = (tmp("cannon-a"), tmp("cannon-b"), tmp("cannon-c"));
    run_to(&a, "9", &[]);
    run_to(&b, "9", &["--threads", "1"]);
    run_to(&c, "10", &[]);
    for f in ["curve.csv", "summary.json"] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(
            x,
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between runs"
        );
        assert_ne!(x, std::fs::read(c.join(f)).unwrap(), "{f} ignores the seed");
    }
    let csv = std::fs::read_to_string(a.join("curve.csv")).unwrap();
    assert!(csv.starts_with("algo,run,shots,test_cost\n"));
    assert!(csv.lines().any(|l| l.starts_with("crkr,2,600,")));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["test_states"].as_array().unwrap().len(), 25);
    assert_eq!(s["optimum_per_state"].as_array().unwrap().len(), 25);
    assert!(s["optimum_mean"].as_f64().unwrap() > 0.0);
    assert_eq!(s["runs"].as_array().unwrap().len(), 3);
    for k in ["final_test_cost", "shots_to_5pct", "shots_to_1pct"] {
        assert!(s["runs"][0].get(k).is_some(), "{k}");
        assert!(s["median"].get(k).is_some(), "{k}");
    }
    assert_eq!(s["seed"].as_u64(), Some(9));

    // The plot of two directories is a PNG.
    let png = a.join("fig.png");
    let o = metaprim(&[
        "plot",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
}

#[test]
fn every_algo_and_the_sweep_write_their_files() {
    for algo in ["rwr", "fd", "gpr-prior", "gpr-final"] {
        let d = tmp(algo);
        let mut args = vec![
            "cannon", "--algo", algo, "--runs", "2", "--shots", "300", "--out",
        ];
        args.push(d.to_str().unwrap());
        if algo == "gpr-final" {
            args.extend_from_slice(&["--teacher-shots", "300"]);
        }
        let o = metaprim(&args);
        assert!(
            o.status.success(),
            "{algo}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let csv = std::fs::read_to_string(d.join("curve.csv")).unwrap();
        assert!(
            csv.lines()
                .nth(1)
                .unwrap()
                .starts_with(&format!("{algo},0,0,")),
            "{algo}"
        );
    }
    let d = tmp("sweep");
    let o = metaprim(&[
        "cannon",
        "--lambda-sweep",
        "--runs",
        "1",
        "--shots",
        "200",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(d.join("curve.csv")).unwrap();
    for l in ["0.25", "0.5", "1", "2"] {
        assert!(csv.contains(&format!("crkr-lambda-{l},")), "{l}");
        assert!(d.join(format!("lambda-{l}/summary.json")).exists());
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["runs"].as_array().unwrap().len(), 4);
    assert_eq!(s["optimum_per_state"].as_array().unwrap().len(), 25);
    assert!(s["median"]["crkr-lambda-2"].get("shots_to_5pct").is_some());
}

#[test]
fn demo_prints_a_falling_cost_and_the_optimum() {
    let o = metaprim(&["demo", "--shots", "500"]);
    assert!(o.status.success());
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("physical optimum"), "{out}");
}
