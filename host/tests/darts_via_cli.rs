//! `metaprim darts --via ...`: every task runs on the board. The darts CrKR policy behind a link
//! writes the same files as the in-process f32 learner with the same seed: over a clean and a
//! faulty loopback, with the Kuka's forgetting window living on the board, and under QEMU (the
//! Cortex-M4F image) at a reduced size.

mod common;

use common::{assert_bad_input, assert_same_files, metaprim, tmp};
use std::path::Path;

/// A short darts study into `dir`; returns stderr.
fn darts(dir: &Path, robot: &str, rollouts: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "darts",
        "--robot",
        robot,
        "--runs",
        "2",
        "--rollouts",
        rollouts,
        "--eval-every",
        "10",
        "--seed",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}: {err}");
    err
}

#[test]
fn darts_on_a_loopback_board_equals_in_process_f32_clean_and_faulty() {
    let (f32_dir, clean, faulty) = (tmp("dvia-f32"), tmp("dvia-loop"), tmp("dvia-faulty"));
    darts(&f32_dir, "wam", "30", &["--scalar", "f32"]);
    let e = darts(&clean, "wam", "30", &["--via", "loopback"]);
    assert!(e.contains("board link:"), "{e}");
    assert_same_files(&f32_dir, &clean);
    darts(
        &faulty,
        "wam",
        "30",
        &["--via", "loopback", "--link-faults", "0.1"],
    );
    assert_same_files(&f32_dir, &faulty);
    let csv = std::fs::read_to_string(clean.join("curve.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().starts_with("crkr-f32,0,0,"),
        "{csv}"
    );
}

/// The Kuka's default forgetting window (150 rollouts; 12 here so it acts) runs on the board.
#[test]
fn the_kukas_forgetting_window_runs_on_the_board() {
    let (f32_dir, board) = (tmp("dvia-kuka-f32"), tmp("dvia-kuka"));
    let w = ["--max-age", "12"];
    darts(
        &f32_dir,
        "kuka",
        "40",
        &[&w[..], &["--scalar", "f32"]].concat(),
    );
    darts(
        &board,
        "kuka",
        "40",
        &[&w[..], &["--via", "loopback"]].concat(),
    );
    assert_same_files(&f32_dir, &board);
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(board.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        s["parameters"]["learner"]["crkr"]["max_age"].as_u64(),
        Some(12)
    );
}

#[test]
fn darts_on_the_qemu_board_equals_in_process_f32() {
    if !metaprim_link::qemu::qemu_available() {
        assert!(
            std::env::var_os("CI").is_none(),
            "qemu-system-arm is missing in CI"
        );
        eprintln!("SKIPPED: qemu-system-arm is not installed");
        return;
    }
    let (f32_dir, q) = (tmp("dqemu-f32"), tmp("dqemu"));
    darts(&f32_dir, "wam", "20", &["--scalar", "f32"]);
    darts(&q, "wam", "20", &["--via", "qemu"]);
    assert_same_files(&f32_dir, &q);
}

#[test]
fn bad_darts_link_input_exits_2() {
    assert_bad_input(
        &[
            vec!["darts", "--via", "loopback", "--algo", "rwr"],
            vec!["darts", "--via", "qemu", "--capacity", "1000"],
            vec!["darts", "--link-faults", "0.1"],
        ],
        "",
    );
}
