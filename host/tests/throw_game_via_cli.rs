//! `metaprim throw-game --via ...`: the behaviour level's CrKR policy on a board (sample,
//! observe and the strategy's mean and variance per behaviour, a Predict request) plays the
//! games of the in-process f32 learner with the same seed, byte for byte in all four files:
//! over a clean and a faulty loopback, over TCP (a `metaprim link serve` board) and under QEMU.

mod common;

use common::{assert_bad_input, assert_same_named_files, metaprim, serve, tmp};
use std::path::Path;

const FILES: [&str; 4] = ["curve.csv", "games.csv", "probs.csv", "summary.json"];

/// A short game study into `dir` (a second or less in process); returns stderr.
fn game(dir: &Path, robot: &str, runs: &str, games: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "throw-game",
        "--robot",
        robot,
        "--runs",
        runs,
        "--games",
        games,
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

fn assert_same(a: &Path, b: &Path) {
    assert_same_named_files(a, b, &FILES);
}

/// The number after `what` in the board link's stderr line.
fn count(err: &str, what: &str) -> u64 {
    let line = err.lines().find(|l| l.starts_with("board link:")).unwrap();
    let words: Vec<&str> = line.split_whitespace().collect();
    words
        .windows(2)
        .find(|w| w[1].trim_end_matches(',') == what)
        .and_then(|w| w[0].parse().ok())
        .unwrap_or_else(|| panic!("no {what:?} in {line}"))
}

#[test]
fn a_loopback_board_plays_as_scalar_f32_clean_and_faulty() {
    let (f32_dir, clean, faulty, f64_dir) = (
        tmp("tgvia-f32"),
        tmp("tgvia-loop"),
        tmp("tgvia-faulty"),
        tmp("tgvia-f64"),
    );
    game(&f32_dir, "sim", "3", "3", &["--scalar", "f32"]);
    let e = game(&clean, "sim", "3", "3", &["--via", "loopback"]);
    assert_same(&f32_dir, &clean);
    // The strategy's three Predict requests per decision, the draw and the report(s): more than
    // five requests per throw, no resends on a clean link.
    let throws = count(&e, "episodes");
    let curve = std::fs::read_to_string(clean.join("curve.csv")).unwrap();
    assert_eq!(throws as usize, curve.lines().count() - 1, "{e}");
    assert!(count(&e, "requests") > 5 * throws, "{e}");
    assert!(e.contains(" 0 resends"), "{e}");
    let e = game(
        &faulty,
        "sim",
        "3",
        "3",
        &["--via", "loopback", "--link-faults", "0.1"],
    );
    assert!(count(&e, "resends") > 0, "{e}");
    assert_same(&f32_dir, &faulty);
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(clean.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["parameters"]["learner"]["scalar"], "f32");
    // The board's f32 is not the host's default f64: the comparison can fail.
    game(&f64_dir, "sim", "3", "3", &[]);
    assert_ne!(
        std::fs::read(f64_dir.join("probs.csv")).unwrap(),
        std::fs::read(clean.join("probs.csv")).unwrap()
    );
}

#[test]
fn the_biorob_on_a_loopback_board_plays_as_scalar_f32() {
    let (f32_dir, board) = (tmp("tgvia-bio-f32"), tmp("tgvia-bio"));
    game(&f32_dir, "biorob", "1", "2", &["--scalar", "f32"]);
    game(&board, "biorob", "1", "2", &["--via", "loopback"]);
    assert_same(&f32_dir, &board);
}

/// Two runs take turns on the one TCP board (each resets it).
#[test]
fn a_tcp_board_plays_as_scalar_f32() {
    let board = serve();
    let via = format!("tcp:127.0.0.1:{}", board.port);
    let (f32_dir, tcp) = (tmp("tgvia-tcp-f32"), tmp("tgvia-tcp"));
    game(&f32_dir, "sim", "2", "2", &["--scalar", "f32"]);
    let e = game(&tcp, "sim", "2", "2", &["--via", &via]);
    assert_eq!(count(&e, "runs"), 2, "{e}");
    assert_same(&f32_dir, &tcp);
}

#[test]
fn a_qemu_board_plays_as_scalar_f32() {
    if !metaprim_link::qemu::qemu_available() {
        assert!(
            std::env::var_os("CI").is_none(),
            "qemu-system-arm is missing in CI"
        );
        eprintln!("SKIPPED: qemu-system-arm is not installed");
        return;
    }
    let (f32_dir, q) = (tmp("tgvia-qemu-f32"), tmp("tgvia-qemu"));
    game(&f32_dir, "sim", "1", "2", &["--scalar", "f32"]);
    game(
        &q,
        "sim",
        "1",
        "2",
        &["--via", "qemu", "--link-faults", "0.05"],
    );
    assert_same(&f32_dir, &q);
}

#[test]
fn bad_link_input_exits_2_with_a_message() {
    let cases = [
        vec!["throw-game", "--via", "nonsense"],
        vec!["throw-game", "--via", "tcp:host"],
        vec!["throw-game", "--link-faults", "0.1"],
        vec!["throw-game", "--via", "loopback", "--link-faults", "0.9"],
        vec!["throw-game", "--scalar", "f16"],
    ];
    assert_bad_input(&cases, "");
    for (args, names) in [
        (
            vec!["throw-game", "--via", "loopback", "--scalar", "f64"],
            "--scalar",
        ),
        (
            vec!["throw-game", "--via", "qemu", "--capacity", "1000"],
            "--capacity",
        ),
        (
            vec!["throw-game", "--via", "tcp:127.0.0.1:1", "--capacity", "64"],
            "127.0.0.1:1",
        ),
    ] {
        assert_bad_input(&[args], names);
    }
}
