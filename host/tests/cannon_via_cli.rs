//! `metaprim cannon --via ...`: the CrKR policy on a board behind a link writes the same files as
//! the in-process f32 learner with the same seed and the same options, the default ones
//! included (the kernel widths re-chosen from the samples at shot 200, 400, ...: the board runs
//! the core's schedule), over a clean and a faulty loopback, over TCP (a `metaprim link serve`
//! board) and under QEMU; bad `--via`/`--link-faults` input, and a capacity above the board's
//! schedule capacity, exit 2.

mod common;

use common::{assert_bad_input, assert_same_files, metaprim, serve, tmp};
use std::path::Path;

/// A short study with eviction (capacity 48 < shots) into `dir`; returns stderr.
fn cannon(dir: &Path, runs: &str, shots: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "cannon",
        "--runs",
        runs,
        "--shots",
        shots,
        "--seed",
        "11",
        "--capacity",
        "48",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = metaprim(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}: {err}");
    err
}

/// The `resends` count of the "board link:" line.
fn resends(stderr: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with("board link:"))
        .unwrap_or_else(|| panic!("no board link line in {stderr}"));
    let w: Vec<&str> = line.split_whitespace().collect();
    let i = w.iter().position(|x| x.starts_with("resends")).unwrap();
    w[i - 1].parse().unwrap()
}

#[test]
fn loopback_equals_in_process_f32_clean_and_faulty() {
    let (f32_dir, clean, faulty) = (tmp("via-f32"), tmp("via-loop"), tmp("via-faulty"));
    cannon(&f32_dir, "2", "400", &["--scalar", "f32"]);
    let e = cannon(&clean, "2", "400", &["--via", "loopback"]);
    assert_eq!(resends(&e), 0);
    assert!(e.contains(", 0 clamped"), "{e}");
    assert_same_files(&f32_dir, &clean);
    let e = cannon(
        &faulty,
        "2",
        "400",
        &["--via", "loopback", "--link-faults", "0.1"],
    );
    assert!(resends(&e) > 50, "faults forced resends: {e}");
    assert_same_files(&f32_dir, &faulty);
    // The in-process f64 learner is different (the test can fail).
    let f64_dir = tmp("via-f64");
    cannon(&f64_dir, "2", "400", &[]);
    assert_ne!(
        std::fs::read(f64_dir.join("curve.csv")).unwrap(),
        std::fs::read(clean.join("curve.csv")).unwrap()
    );
}

#[test]
fn tcp_board_equals_in_process_f32() {
    let board = serve();
    let via = format!("tcp:127.0.0.1:{}", board.port);
    let (f32_dir, tcp, faulty) = (tmp("tcp-f32"), tmp("tcp"), tmp("tcp-faulty"));
    cannon(&f32_dir, "2", "200", &["--scalar", "f32"]);
    // Two runs take the one board in turn.
    cannon(&tcp, "2", "200", &["--via", &via]);
    assert_same_files(&f32_dir, &tcp);
    let e = cannon(
        &faulty,
        "1",
        "100",
        &["--via", &via, "--link-faults", "0.05"],
    );
    assert!(resends(&e) > 0, "{e}");
    let one = tmp("tcp-f32-one");
    cannon(&one, "1", "100", &["--scalar", "f32"]);
    assert_same_files(&one, &faulty);
    // `link check` over the same board.
    let o = metaprim(&["link", "check", "--via", &via, "--count", "50"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("capacity 128 samples"), "{out}");
    assert!(out.contains("round trips/s"), "{out}");
    // `bench link` over it: JSON with the byte counts.
    let o = metaprim(&[
        "bench",
        "link",
        "--via",
        &via,
        "--count",
        "20",
        "--episodes",
        "30",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let per_episode = j["episode_bytes"]["total"].as_f64().unwrap();
    assert!((100.0..300.0).contains(&per_episode), "{j}");
    assert_eq!(j["dmp_stream"]["points"].as_u64(), Some(501));
}

#[test]
fn qemu_board_equals_in_process_f32() {
    if !metaprim_link::qemu::qemu_available() {
        assert!(
            std::env::var_os("CI").is_none(),
            "qemu-system-arm is missing in CI"
        );
        eprintln!("SKIPPED: qemu-system-arm is not installed");
        return;
    }
    let (f32_dir, q) = (tmp("qemu-f32"), tmp("qemu"));
    cannon(&f32_dir, "1", "300", &["--scalar", "f32"]);
    let e = cannon(&q, "1", "300", &["--via", "qemu", "--link-faults", "0.05"]);
    assert!(resends(&e) > 0, "{e}");
    assert_same_files(&f32_dir, &q);
}

#[test]
fn bad_link_input_exits_2_with_a_message() {
    let cases = [
        vec!["cannon", "--via", "nonsense"],
        vec!["cannon", "--via", ""],
        vec!["cannon", "--via", "tcp:host"],
        vec!["cannon", "--via", "tcp:127.0.0.1:99999"],
        vec!["cannon", "--via", "serial:"],
        vec!["cannon", "--via", "serial:/dev/x@0"],
        vec!["cannon", "--via", "loopback", "--link-faults", "2"],
        vec!["cannon", "--via", "loopback", "--link-faults", "-0.1"],
        vec!["cannon", "--via", "loopback", "--link-faults", "NaN"],
        vec!["cannon", "--via", "loopback", "--link-faults", "lots"],
        vec!["cannon", "--link-faults", "0.1"],
        vec!["cannon", "--via", "loopback", "--algo", "rwr"],
        vec!["cannon", "--via", "loopback", "--scalar", "f64"],
        vec!["cannon", "--via", "qemu", "--capacity", "1000"],
        vec!["cannon", "--via", "loopback", "--capacity", "113"],
        vec![
            "cannon",
            "--via",
            "serial:/nonexistent/tty@9600",
            "--capacity",
            "64",
        ],
        vec!["cannon", "--via", "tcp:127.0.0.1:1", "--capacity", "64"],
        vec!["link", "check", "--via", "nonsense"],
        vec!["link", "check", "--via", "tcp:127.0.0.1:1"],
        vec!["bench", "link", "--via", "nonsense"],
        vec!["bench", "link", "--count", "0"],
        vec!["bench", "link", "--episodes", "0"],
        vec!["bench", "link", "--via", "tcp:127.0.0.1:1"],
    ];
    assert_bad_input(&cases, "error");
}
