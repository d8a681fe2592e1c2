//! Issue 16: results are never replaced silently, `--out` is checked before a study runs, and
//! every user-given size is bounded before anything is allocated (exit 2, the limit named).

mod common;
use common::{assert_bad_input, cannon_to, metaprim, tmp};

/// A second run into the same `--out` refuses (exit 2, names the path and `--force`) and leaves
/// the first run's files untouched; with `--force` it replaces them. Before: replaced silently.
#[test]
fn existing_results_need_force() {
    let d = tmp("robust-force");
    let o = cannon_to(&d, &["--seed", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(d.join("curve.csv")).unwrap();
    let o = cannon_to(&d, &["--seed", "2"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--force") && err.contains(d.to_str().unwrap()),
        "{err}"
    );
    assert_eq!(std::fs::read(d.join("curve.csv")).unwrap(), before);
    let o = cannon_to(&d, &["--seed", "2", "--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(std::fs::read(d.join("curve.csv")).unwrap(), before);
}

/// `--out` that is a file, or under a file, is exit 2 at once with the path, before a study
/// that would take hours runs. Before: the whole study ran, then the write failed.
#[test]
fn bad_out_fails_before_the_study() {
    let d = tmp("robust-file");
    let f = d.join("a-file");
    std::fs::write(&f, "x").unwrap();
    for out in [f.clone(), f.join("sub")] {
        for cmd in [
            vec!["cannon", "--runs", "50", "--shots", "50000000"],
            vec![
                "cannon",
                "--runs",
                "50",
                "--shots",
                "50000000",
                "--lambda-sweep",
            ],
            vec!["darts", "--runs", "50", "--rollouts", "10000000"],
        ] {
            let t0 = std::time::Instant::now();
            let mut args = cmd.clone();
            args.extend(["--out", out.to_str().unwrap()]);
            let o = metaprim(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}");
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains(out.to_str().unwrap()), "{args:?}: {err}");
            assert!(t0.elapsed().as_secs() < 30, "{args:?} ran the study first");
        }
    }
}

/// The λ sweep is built under a temporary name and renamed as a whole: afterwards `--out` holds
/// all four λ directories and the combined files, nothing temporary is left beside it, and a
/// second sweep without `--force` is refused.
#[test]
fn lambda_sweep_is_renamed_as_a_whole() {
    let parent = tmp("robust-sweep");
    let out = parent.join("sweep");
    let o = cannon_to(&out, &["--lambda-sweep"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for l in ["0.25", "0.5", "1", "2"] {
        assert!(out.join(format!("lambda-{l}/curve.csv")).is_file());
    }
    assert!(out.join("summary.json").is_file());
    let names: Vec<_> = std::fs::read_dir(&parent)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("sweep")], "{names:?}");
    let o = cannon_to(&out, &["--lambda-sweep"]);
    assert_eq!(o.status.code(), Some(2));
    let o = cannon_to(&out, &["--lambda-sweep", "--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("lambda-2/summary.json").is_file());
}

/// Every user-given size is bounded before anything is allocated: exit 2 with the limit in the
/// message. Before: `bench crkr --capacity 18446744073709551615` panicked, `100000` aborted on
/// a 40 GB allocation, `--threads 1000000` kept spawning, `--refactor-episodes 0` and
/// `link check --count 0` were silently 1.
#[test]
fn sizes_are_bounded() {
    for (args, limit) in [
        (
            vec!["bench", "crkr", "--capacity", "18446744073709551615"],
            "4096",
        ),
        (vec!["bench", "crkr", "--capacity", "100000"], "4096"),
        (
            vec!["bench", "crkr", "--refactor-episodes", "0"],
            "between 1 and 1000000",
        ),
        (
            vec!["link", "check", "--via", "loopback", "--count", "0"],
            "--count must be in 1..=1000000",
        ),
        (
            vec!["cannon", "--threads", "1000000", "--out", "/nonexistent/x"],
            "4 x the",
        ),
        (
            vec!["darts", "--threads", "1000000", "--out", "/nonexistent/x"],
            "4 x the",
        ),
        (
            vec!["cannon", "--test-states", "18446744073709551615"],
            "10000",
        ),
        (
            vec!["qemu", "--rtt", "100000000", "--image", "/nonexistent"],
            "1000000",
        ),
        // The soak, the server's timeouts and token, the checkpoint interval (issue 16).
        (
            vec![
                "bench",
                "link",
                "--via",
                "tcp:127.0.0.1:1",
                "--seconds",
                "0",
            ],
            "1..=86400",
        ),
        (
            vec![
                "bench",
                "link",
                "--via",
                "tcp:127.0.0.1:1",
                "--seconds",
                "9",
                "--clients",
                "0",
            ],
            "1..=64",
        ),
        (
            vec!["link", "serve", "--listen", "127.0.0.1:0", "--idle-ms", "0"],
            "1..=3600000",
        ),
        (
            vec![
                "link",
                "serve",
                "--listen",
                "127.0.0.1:0",
                "--token",
                LONG_TOKEN,
            ],
            "64 bytes",
        ),
        (
            vec![
                "cannon",
                "--checkpoint-secs",
                "nan",
                "--out",
                "/nonexistent/x",
            ],
            "or between 0.05 and 86400",
        ),
        // A board the QEMU link does not know.
        (
            vec!["cannon", "--via", "qemu:bogus", "--out", "/nonexistent/x"],
            "unknown QEMU machine",
        ),
    ] {
        assert_bad_input(&[args], limit);
    }
}

/// A token longer than the protocol's 64 bytes.
const LONG_TOKEN: &str = "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx";

/// `crkr eval` refuses more samples than the cap (before: 100 000 samples aborted on
/// allocation), naming the limit.
#[test]
fn crkr_eval_sample_count_is_capped() {
    let d = tmp("robust-eval");
    let s = r#"{"state":[0.1],"meta":[0.2],"cost":1.0}"#;
    let samples = vec![s; 100_000].join(",");
    let f = d.join("big.json");
    std::fs::write(
        &f,
        format!(
            r#"{{"bandwidths":[0.3],"lambda":0.5,"variance":"text","samples":[{samples}],"queries":[[0.1]]}}"#
        ),
    )
    .unwrap();
    assert_bad_input(&[vec!["crkr", "eval", f.to_str().unwrap()]], "at most 4096");
}
