//! `metaprim cannon` over a long run with the default kernel widths (the samples schedule,
//! `--bandwidths-from samples`): once a run's test cost is within 5 % of the optimum it stays
//! there (issue 27, item 6). This is the reduced version of the 10-run 1 000 000-shot study in
//! BENCHMARKS.md ("Widths that never undo learning"): seed 4, 4 runs x 200 000 shots, the seed
//! on which the schedule before the margin and the cell admission undid both of its first two
//! runs after the choice at 102 400 shots (+35 % and +273 % over the optimum at the end).

mod common;

use common::{metaprim, tmp};

/// Per run, the curve as (shots, test cost / optimum − 1), in the order of `curve.csv`.
fn excess_per_run(dir: &std::path::Path) -> Vec<Vec<(u64, f64)>> {
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let optimum = s["optimum_mean"].as_f64().unwrap();
    let csv = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    let mut runs: Vec<Vec<(u64, f64)>> = Vec::new();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (run, shots, cost): (usize, u64, f64) = (
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
        );
        if runs.len() <= run {
            runs.resize(run + 1, Vec::new());
        }
        runs[run].push((shots, cost / optimum - 1.0));
    }
    runs
}

#[test]
fn no_run_leaves_the_5_percent_band_once_there() {
    let dir = tmp("cannon-long");
    let o = metaprim(&[
        "cannon",
        "--runs",
        "4",
        "--shots",
        "200000",
        "--seed",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let runs = excess_per_run(&dir);
    assert_eq!(runs.len(), 4);
    for (r, curve) in runs.iter().enumerate() {
        let first = curve
            .iter()
            .position(|&(_, e)| e <= 0.05)
            .unwrap_or_else(|| panic!("run {r} never within 5 %: {curve:?}"));
        let (at, _) = curve[first];
        for &(shots, e) in &curve[first..] {
            assert!(
                e <= 0.05,
                "run {r}: within 5 % at {at} shots, then {:.2} % at {shots}",
                100.0 * e
            );
        }
        assert_eq!(curve.last().unwrap().0, 200_000);
    }
}
