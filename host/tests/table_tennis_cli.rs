//! The `metaprim table-tennis` command as a user runs it: bad input, determinism, the files,
//! and the policy on a loopback board.

mod common;

use common::{assert_bad_input, assert_same_files, metaprim, tmp};
use std::path::Path;

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases = [
        vec!["table-tennis", "--episodes", "0"],
        vec!["table-tennis", "--episodes", "100000000000"],
        vec!["table-tennis", "--algo", "fd"],
        vec!["table-tennis", "--algo", "rwr"],
        vec!["table-tennis", "--runs", "0"],
        vec!["table-tennis", "--bandwidths", "0.1,0.1"],
        vec!["table-tennis", "--bandwidths", "0.1,0.1,0.1,0.1,0.1,NaN"],
        vec!["table-tennis", "--exploration-scale", "0.1,0.1,0.1"],
        vec!["table-tennis", "--lambda", "-1"],
        vec!["table-tennis", "--capacity", "1"],
        vec!["table-tennis", "--scalar", "f64", "--via", "loopback"],
        vec!["table-tennis", "--link-faults", "0.1"],
        vec!["table-tennis", "--seed", "x"],
        vec!["table-tennis", "--threads", "0"],
    ];
    assert_bad_input(&cases, "");
}

fn run_to(dir: &Path, extra: &[&str]) {
    let d = dir.to_str().unwrap();
    let mut args = vec!["table-tennis", "--runs", "1", "--out", d];
    if !extra.contains(&"--episodes") {
        args.extend_from_slice(&["--episodes", "12"]);
    }
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn same_seed_same_files_and_their_format() {
    let (a, b, c) = (tmp("tt-a"), tmp("tt-b"), tmp("tt-c"));
    run_to(&a, &["--seed", "5"]);
    run_to(&b, &["--seed", "5", "--threads", "1"]);
    run_to(&c, &["--seed", "6"]);
    assert_same_files(&a, &b);
    let f14 = std::fs::read_to_string(a.join("fig14.csv")).unwrap();
    assert_eq!(f14, std::fs::read_to_string(b.join("fig14.csv")).unwrap());
    let f14: Vec<&str> = f14.lines().collect();
    assert_eq!(f14[0], "run,v_towards_robot_m_s,t_hit_s");
    assert_eq!(
        f14.len(),
        1 + 21,
        "one sweep of 21 velocities for the one run"
    );
    let x = std::fs::read(a.join("curve.csv")).unwrap();
    assert_ne!(
        x,
        std::fs::read(c.join("curve.csv")).unwrap(),
        "the seed is ignored"
    );
    let csv = String::from_utf8(x).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("algo,run,episode,hit_rate,return_rate,mean_cost_m")
    );
    // Episodes 0 and 12 (the end; evaluations every 50).
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].starts_with("crkr,0,0,") && rows[1].starts_with("crkr,0,12,"));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["task"], "table-tennis");
    assert_eq!(s["demonstrations"].as_array().unwrap().len(), 5);
    let r = &s["runs"][0];
    for k in ["first_hit_rate", "final_hit_rate"] {
        let v = r[k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} {v}");
    }
    assert!(r["first_mean_cost_m"].as_f64().unwrap() > 0.0);
    assert!(r.get("episodes_to_90pct_hits").is_some());
    assert_eq!(s["parameters"]["learner"]["crkr"]["capacity"], 128);
    // The figures of `metaprim plot`: Fig. 15 (default), 14 and 12 from the files above.
    let d = a.to_str().unwrap();
    for (fig, name) in [("15", "f15.png"), ("14", "f14.png"), ("12", "f12.png")] {
        let png = a.join(name);
        let o = metaprim(&["plot", d, "--figure", fig, "--out", png.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::metadata(&png).unwrap().len() > 0);
    }
    let png = a.join("x.png");
    let png = png.to_str().unwrap();
    assert_bad_input(&[vec!["plot", d, "--figure", "13", "--out", png]], "figure");
    std::fs::remove_file(a.join("fig14.csv")).unwrap();
    assert_bad_input(
        &[vec!["plot", d, "--figure", "14", "--out", png]],
        "fig14.csv",
    );
}

/// The board runs the f32 learner of `--scalar f32`: the files are the same, byte for byte.
/// 100 episodes (two evaluations after the demonstrations' one), so that hits are stored, and a
/// goal-velocity exploration of 2 rad/s (the default's 0.3 never reaches the limits on this
/// gun's serves) so that sampled goal velocities reach the WAM's limits (80 of the board's
/// samples are clamped): the board hands out and stores the clamped sample, and the in-process
/// learner clamps it the same way (`CrkrLearner::with_limits`). Before it did, the costs
/// differed at about 1e-11.
#[test]
fn a_loopback_board_learns_as_scalar_f32() {
    let (a, b) = (tmp("tt-via"), tmp("tt-f32"));
    let n = [
        "--episodes",
        "100",
        "--exploration-scale",
        "0.1,0.1,0.1,0.1,0.1,0.1,0.1,2,2,2,2,2,2,2,0.03",
    ];
    run_to(
        &a,
        &[&n[..], &["--seed", "2", "--via", "loopback"]].concat(),
    );
    run_to(&b, &[&n[..], &["--seed", "2", "--scalar", "f32"]].concat());
    assert_same_files(&a, &b);
    let csv = std::fs::read_to_string(a.join("curve.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    let fig14 = |d: &Path| std::fs::read(d.join("fig14.csv")).unwrap();
    assert_eq!(fig14(&a), fig14(&b), "fig14.csv differs");
}

/// Every learner that fits table tennis runs it (C-REPS beside CrKR, from the task registry);
/// the others are refused naming why.
#[test]
fn creps_runs_and_the_rbf_learners_are_refused_naming_why() {
    let d = tmp("tt-creps");
    run_to(&d, &["--algo", "creps", "--episodes", "30"]);
    let csv = std::fs::read_to_string(d.join("curve.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().starts_with("creps,0,0,"),
        "{csv}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["settings"]["creps-window"]["value"], 100);
    assert_eq!(
        s["settings"]["exploration-scale"]["value"]
            .as_array()
            .unwrap()
            .len(),
        15
    );
    assert_bad_input(
        &[vec!["table-tennis", "--algo", "rwr"]],
        "table-tennis does not run --algo rwr: their RBF policy is a grid over a 2-D state",
    );
    assert_bad_input(
        &[vec!["table-tennis", "--algo", "gpr-prior"]],
        "not a hard limit",
    );
}
