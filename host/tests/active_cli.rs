//! `--active M` (issue 13, paper sec. 2.4 / 3.4): each episode's state is the candidate of
//! largest CrKR variance. Through a loopback board (the variance is a Predict request) it writes
//! the same files as the in-process f32 learner; it changes the states the learner sees (the
//! test can fail); it is refused where it cannot apply.

mod common;

use common::{assert_bad_input, assert_same_files, metaprim, tmp};
use std::path::Path;

fn run(args: &[&str], dir: &Path) -> String {
    let mut a = args.to_vec();
    a.extend(["--out", dir.to_str().unwrap()]);
    let o = metaprim(&a);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{a:?}: {err}");
    err
}

/// The `N requests` count of the "board link:" line.
fn requests(stderr: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("board link:"))
        .unwrap_or_else(|| panic!("no board link line in {stderr}"));
    let w: Vec<&str> = line.split_whitespace().collect();
    let i = w.iter().position(|x| x.starts_with("requests")).unwrap();
    w[i - 1].trim_end_matches(',').parse().unwrap()
}

#[test]
fn active_cannon_on_a_loopback_board_equals_in_process_f32() {
    let base = [
        "cannon",
        "--runs",
        "2",
        "--shots",
        "300",
        "--seed",
        "4",
        "--capacity",
        "48",
        "--bandwidths",
        "0.5,1.2",
    ];
    let (f32_dir, board, passive) = (tmp("active-f32"), tmp("active-loop"), tmp("passive-loop"));
    run(
        &[&base[..], &["--scalar", "f32", "--active", "8"]].concat(),
        &f32_dir,
    );
    let e_active = run(
        &[&base[..], &["--via", "loopback", "--active", "8"]].concat(),
        &board,
    );
    assert_same_files(&f32_dir, &board);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(board.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(j["parameters"]["learner"]["crkr"]["active"], 8);
    // Without --active: other states, other files.
    let e_passive = run(&[&base[..], &["--via", "loopback"]].concat(), &passive);
    assert_ne!(
        std::fs::read(board.join("curve.csv")).unwrap(),
        std::fs::read(passive.join("curve.csv")).unwrap()
    );
    // 8 Predict requests per shot more; the report requests differ by at most one per shot
    // (a shot outside the accepted range sends none, and the two runs see other shots).
    let extra = requests(&e_active) as i64 - requests(&e_passive) as i64;
    assert!(
        (extra - 2 * 300 * 8).abs() <= 2 * 300,
        "{extra} more requests: {e_active}\n{e_passive}"
    );
}

#[test]
fn active_darts_runs_in_process() {
    let d = tmp("active-darts");
    run(
        &[
            "darts",
            "--runs",
            "1",
            "--rollouts",
            "40",
            "--seed",
            "3",
            "--active",
            "4",
        ],
        &d,
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["parameters"]["learner"]["crkr"]["active"], 4);
}

#[test]
fn active_is_refused_where_it_cannot_apply() {
    let out = tmp("active-bad");
    let o = out.to_str().unwrap();
    for (args, msg) in [
        (
            vec!["cannon", "--shots", "10", "--active", "1", "--out", o],
            "--active must be between 2 and 1024",
        ),
        (
            vec!["cannon", "--shots", "10", "--active", "2000", "--out", o],
            "--active must be between 2 and 1024",
        ),
        (
            vec![
                "cannon", "--shots", "10", "--algo", "rwr", "--active", "4", "--out", o,
            ],
            "--active does not apply to --algo rwr",
        ),
        (
            vec![
                "table-tennis",
                "--episodes",
                "10",
                "--active",
                "4",
                "--out",
                o,
            ],
            "--active applies to cannon and darts",
        ),
    ] {
        assert_bad_input(&[args], msg);
    }
}

/// The illustrations (`plot --figure 3|24`) are drawn from the library: a result directory
/// beside them is refused by name, and without one they write their PNG. A picture is drawn into
/// a temporary file and renamed: none is left behind, and a plot that fails leaves the PNG as
/// it was.
#[test]
fn illustrations_take_no_directory() {
    let d = tmp("fig3");
    let png = d.join("f.png");
    let p = png.to_str().unwrap();
    let dir = d.to_str().unwrap();
    for f in ["3", "24"] {
        assert_bad_input(
            &[vec!["plot", dir, "--figure", f, "--out", p]],
            "takes no result directory",
        );
        let o = metaprim(&["plot", "--figure", f, "--out", p]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["f.png"], "a temporary file was left behind");
        let before = std::fs::read(&png).unwrap();
        let missing = d.join("no-such-study");
        let o = metaprim(&["plot", missing.to_str().unwrap(), "--out", p]);
        assert!(!o.status.success());
        assert_eq!(
            std::fs::read(&png).unwrap(),
            before,
            "a failed plot touched the PNG"
        );
    }
}
