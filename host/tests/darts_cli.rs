//! The `metaprim darts` command as a user runs it: bad input, determinism, files, the plot and
//! the picture, and a reduced learning run.

mod common;

use common::{assert_bad_input, metaprim, tmp};
use std::path::Path;

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases = [
        vec!["darts", "--robot", "r2d2"],
        vec!["darts", "--algo", "fd"],
        vec!["darts", "--runs", "0"],
        vec!["darts", "--rollouts", "0"],
        vec!["darts", "--eval-every", "0"],
        vec!["darts", "--lambda", "-1"],
        vec!["darts", "--bandwidths", "NaN,0.1"],
        vec!["darts", "--bandwidths", "0.1"],
        vec!["darts", "--exploration", "0.1,0.1"],
        vec!["darts", "--scalar", "f64", "--via", "loopback"],
        vec!["darts", "--capacity", "1"],
        vec!["darts", "--capacity", "100000"],
        vec!["darts", "--eviction", "cell:-1"],
        vec!["darts", "--algo", "rwr", "--rwr-beta", "-1"],
        vec!["darts", "--max-age", "0"],
        vec!["darts", "--max-age", "5", "--no-max-age"],
        vec!["darts", "--seed", "x"],
        vec!["darts", "--threads", "0", "--rollouts", "1", "--runs", "1"],
    ];
    assert_bad_input(&cases, "");
}

fn run_to(dir: &Path, extra: &[&str]) {
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "darts",
        "--robot",
        "kuka",
        "--runs",
        "2",
        "--rollouts",
        "12",
        "--eval-every",
        "6",
        "--out",
        d,
    ];
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn same_seed_same_files_whatever_the_threads() {
    let (a, b, c) = (tmp("darts-a"), tmp("darts-b"), tmp("darts-c"));
    run_to(&a, &["--seed", "5"]);
    run_to(&b, &["--seed", "5", "--threads", "1"]);
    run_to(&c, &["--seed", "6"]);
    for f in ["curve.csv", "summary.json"] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(
            x,
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs across threads"
        );
        assert_ne!(x, std::fs::read(c.join(f)).unwrap(), "{f} ignores the seed");
    }
    let csv = std::fs::read_to_string(a.join("curve.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("algo,run,rollout,target,cost,hit_field"));
    // 2 runs x 3 games (rollouts 0, 6, 12) x 21 fields.
    assert_eq!(lines.count(), 2 * 3 * 21);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["runs"].as_array().unwrap().len(), 2);
    for r in s["runs"].as_array().unwrap() {
        assert!(r["cost_first_100"].as_f64().unwrap() > 0.0);
        assert!(r["cost_last_100"].as_f64().unwrap() > 0.0);
        assert!(r.get("rollouts_until_all_fields").is_some());
        // cost = 10 error + τ, so the window's mean cost minus 10 x its mean error is its mean τ.
        for w in ["first_100", "last_100"] {
            let e = r[format!("error_m_{w}")].as_f64().unwrap();
            let tau = r[format!("cost_{w}")].as_f64().unwrap() - 10.0 * e;
            assert!(
                e >= 0.0 && (0.5..=2.0).contains(&tau),
                "{w}: error {e}, τ {tau}"
            );
        }
        let share = r["games_all_within_10cm_last_100"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share));
    }
    // Fig. 9 from two directories.
    let png = a.join("fig9.png");
    let o = metaprim(&[
        "plot",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 5_000);
}

#[test]
fn picture_of_a_throw() {
    let d = tmp("darts-pic");
    let png = d.join("throw.png");
    let o = metaprim(&[
        "darts",
        "--robot",
        "cbi",
        "--picture",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

/// `--robot-urdf`: the WAM exported to URDF and read back throws exactly as the built-in WAM,
/// so a study on it writes the same files; a missing file, a joint that does not exist and a
/// wrong number of `--throwing-joints` are exit 2 with a message.
#[test]
fn a_urdf_arm_runs_the_study() {
    let dir = tmp("darts-urdf");
    let urdf = dir.join("wam.urdf");
    metaprim_tasks::robot_urdf::write_urdf_file(&metaprim_robots::BARRETT_WAM, &urdf).unwrap();
    let (a, b) = (dir.join("builtin"), dir.join("urdf"));
    let base = [
        "--robot",
        "wam",
        "--runs",
        "1",
        "--rollouts",
        "8",
        "--eval-every",
        "4",
    ];
    for (out, extra) in [
        (&a, vec![]),
        (&b, vec!["--robot-urdf", urdf.to_str().unwrap()]),
    ] {
        let mut args = vec!["darts", "--out", out.to_str().unwrap()];
        args.extend_from_slice(&base);
        args.extend_from_slice(&extra);
        let o = metaprim(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["curve.csv", "summary.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let u = urdf.to_str().unwrap();
    assert_bad_input(
        &[
            vec!["darts", "--robot-urdf", "/nonexistent.urdf"],
            vec!["darts", "--robot-urdf", u, "--throwing-joints", "a,b"],
            vec!["darts", "--robot-urdf", u, "--throwing-joints", "x,y,z"],
            vec!["darts", "--throwing-joints", "a,b,c"],
        ],
        "",
    );
}

/// `--robot kuka` is the paper's Kuka (A5's goal, the release timing, A1: its initial example
/// has no release offset and its exploration is in seconds), `--robot kuka-speed` our earlier
/// variant (A5, τ, A1); both write the reliability after the first all-within-10-cm game.
#[test]
fn the_paper_kuka_learns_the_release_timing_and_kuka_speed_the_speed() {
    let dir = tmp("darts-kukas");
    let mut second = Vec::new();
    for robot in ["kuka", "kuka-speed"] {
        let out = dir.join(robot);
        let o = metaprim(&[
            "darts",
            "--robot",
            robot,
            "--runs",
            "1",
            "--rollouts",
            "6",
            "--eval-every",
            "3",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(s["robot"], robot);
        assert_eq!(s["initial_example"]["cost"].as_f64(), Some(1.0));
        assert!(s["runs"][0]
            .get("games_all_within_10cm_after_first")
            .is_some());
        second.push((
            s["initial_example"]["meta"][1].as_f64().unwrap(),
            s["parameters"]["learner"]["crkr"]["exploration_scale"][1]
                .as_f64()
                .unwrap(),
        ));
    }
    assert_eq!(
        second[0].0, 0.0,
        "kuka: release offset of the demonstration"
    );
    assert!(second[0].1 < 0.01, "kuka: exploration in seconds");
    assert_eq!(second[1].0, 1.0, "kuka-speed: τ of the demonstration");
    assert!(second[1].1 > 0.01);
}
