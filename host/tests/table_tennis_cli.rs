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
    let mut args = vec![
        "table-tennis",
        "--runs",
        "1",
        "--episodes",
        "12",
        "--out",
        d,
    ];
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
}

/// The board runs the f32 learner of `--scalar f32`: the same hits and returns, and costs
/// equal to 1e-9 relative. Not byte for byte (unlike the cannon and darts): the board clamps a
/// sample to the WAM's limits before it is reported and stored, the in-process learner stores
/// the unclamped sample (the task clamps it only to run it), and table-tennis samples do reach
/// the goal-velocity limits (the demonstrations use up to 90 % of them).
#[test]
fn a_loopback_board_learns_as_scalar_f32() {
    let (a, b) = (tmp("tt-via"), tmp("tt-f32"));
    run_to(&a, &["--seed", "2", "--via", "loopback"]);
    run_to(&b, &["--seed", "2", "--scalar", "f32"]);
    let read = |d: &Path| std::fs::read_to_string(d.join("curve.csv")).unwrap();
    let (x, y) = (read(&a), read(&b));
    assert_eq!(x.lines().count(), y.lines().count());
    for (l, m) in x.lines().zip(y.lines()).skip(1) {
        let (l, m): (Vec<&str>, Vec<&str>) = (l.split(',').collect(), m.split(',').collect());
        assert_eq!(l[..5], m[..5], "{l:?} vs {m:?}");
        let (c, d): (f64, f64) = (l[5].parse().unwrap(), m[5].parse().unwrap());
        assert!((c - d).abs() <= 1e-9 * c.abs(), "{l:?} vs {m:?}");
    }
}
