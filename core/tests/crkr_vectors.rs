//! Reproduces every case of `tests/data/crkr_vectors.json` (paper sec. 2.3) through the
//! incremental path (appends, and appends + removals of decoy samples), in both variance modes,
//! and the add/remove `sequence` after every op, within the file's stated tolerance:
//! mean |diff| ≤ 1e-9 (1 + |expected|), variance |diff| ≤ 1e-9.

use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, VarianceMode};
use serde_json::Value;

const VECTORS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/crkr_vectors.json"
));

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}
fn vecf(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}
fn mat(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(vecf).collect()
}

type Learner = Crkr<f64, Vec<f64>>;

fn learner(cap: usize, h: &[f64], lam: f64, mode: VarianceMode) -> Learner {
    let cfg = Config::new(h, lam).unwrap().with_variance(mode);
    let dims = Dims {
        capacity: cap,
        state_dim: 2,
        meta_dim: 2,
    };
    Crkr::new(vec![0.0; storage_len(dims)], dims, cfg).unwrap()
}

/// Checks all queries against expected means and variances; returns the worst errors seen.
fn check(
    c: &mut Learner,
    queries: &[Vec<f64>],
    mean: &[Vec<f64>],
    var: &[f64],
    what: &str,
) -> (f64, f64) {
    let (mut wm, mut wv) = (0.0f64, 0.0f64);
    let mut m = [0.0; 2];
    for (q, s) in queries.iter().enumerate() {
        let v = c.predict(s, &mut m).unwrap();
        let dv = (v - var[q]).abs();
        assert!(dv <= 1e-9, "{what}: query {q}: variance {v} vs {}", var[q]);
        wv = wv.max(dv);
        for g in 0..2 {
            let e = mean[q][g];
            let dm = (m[g] - e).abs();
            assert!(
                dm <= 1e-9 * (1.0 + e.abs()),
                "{what}: query {q}: mean[{g}] {} vs {e}",
                m[g]
            );
            wm = wm.max(dm / (1.0 + e.abs()));
        }
    }
    (wm, wv)
}

#[test]
fn cases_match_by_appending_and_by_removing_decoys() {
    let doc: Value = serde_json::from_str(VECTORS).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for (ci, case) in cases.iter().enumerate() {
        let n = case["n"].as_u64().unwrap() as usize;
        let lam = f(&case["lam"]);
        let h = vecf(&case["bandwidths"]);
        let s = mat(&case["S"]);
        let g = mat(&case["Gamma"]);
        let costs = vecf(&case["costs"]);
        let queries = mat(&case["queries"]);
        let mean = mat(&case["mean"]);
        assert_eq!(s.len(), n);
        for (mode, key) in [
            (VarianceMode::Text, "variance_text"),
            (VarianceMode::Box, "variance_box"),
        ] {
            let var = vecf(&case[key]);
            // Plain appends.
            let mut c = learner(n, &h, lam, mode);
            for i in 0..n {
                c.push(&s[i], &g[i], costs[i]).unwrap();
            }
            check(
                &mut c,
                &queries,
                &mean,
                &var,
                &format!("case {ci} {key} append"),
            );
            // Decoys at the front, in the middle and at the end, removed afterwards: exercises
            // the rank-one-update removal at three positions.
            let mut c = learner(n + 3, &h, lam, mode);
            c.push(&[s[0][0] + 0.01, s[0][1]], &[9.0, -9.0], 0.3)
                .unwrap();
            for i in 0..n {
                c.push(&s[i], &g[i], costs[i]).unwrap();
                if i == n / 2 {
                    c.push(&[s[i][0], s[i][1] + 0.02], &[-3.0, 4.0], 2.0)
                        .unwrap();
                }
            }
            c.push(&queries[0], &[1.0, 1.0], 0.7).unwrap();
            c.remove(n + 2).unwrap();
            c.remove(n / 2 + 2).unwrap();
            c.remove(0).unwrap();
            assert_eq!(c.len(), n);
            for i in 0..n {
                assert_eq!(c.state(i), Some(&s[i][..]));
            }
            check(
                &mut c,
                &queries,
                &mean,
                &var,
                &format!("case {ci} {key} decoys"),
            );
        }
    }
}

#[test]
fn sequence_matches_after_every_op() {
    let doc: Value = serde_json::from_str(VECTORS).unwrap();
    let seq = &doc["sequence"];
    let lam = f(&seq["lam"]);
    let h = vecf(&seq["bandwidths"]);
    let queries = mat(&seq["queries"]);
    let ops = seq["ops"].as_array().unwrap();
    let after = seq["after_each_op"].as_array().unwrap();
    assert_eq!(ops.len(), after.len());
    let cap = ops.len();
    let mut text = learner(cap, &h, lam, VarianceMode::Text);
    let mut bx = learner(cap, &h, lam, VarianceMode::Box);
    let mut removes = 0;
    for (k, (op, exp)) in ops.iter().zip(after).enumerate() {
        for c in [&mut text, &mut bx] {
            match op["op"].as_str().unwrap() {
                "add" => c
                    .push(&vecf(&op["s"]), &vecf(&op["gamma"]), f(&op["cost"]))
                    .unwrap(),
                "remove" => c.remove(op["index"].as_u64().unwrap() as usize).unwrap(),
                other => panic!("unknown op {other}"),
            }
        }
        if op["op"] == "remove" {
            removes += 1;
        }
        let n = exp["n"].as_u64().unwrap() as usize;
        assert_eq!(text.len(), n, "op {k}");
        let mean = mat(&exp["mean"]);
        check(
            &mut text,
            &queries,
            &mean,
            &vecf(&exp["variance_text"]),
            &format!("op {k} text"),
        );
        check(
            &mut bx,
            &queries,
            &mean,
            &vecf(&exp["variance_box"]),
            &format!("op {k} box"),
        );
    }
    assert!(removes > 0, "the sequence must exercise removal");
}
