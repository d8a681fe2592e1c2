//! The f32 learner on the reference vectors of `tests/data/crkr_vectors.json` (paper sec. 2.3):
//! the worst mean and variance error against the f64 reference, in both variance modes. With
//! the default libm, and with the `fast-math` feature (micromath's exp in the kernel), both
//! measured by the same test (BENCHMARKS.md, issue 14):
//! `cargo test -p metaprim-core --test crkr_f32_vectors -- --nocapture` and the same with
//! `--features fast-math`.

use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, VarianceMode};
use serde_json::Value;

const VECTORS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/data/crkr_vectors.json"
));

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}
fn mat(v: &Value) -> Vec<Vec<f32>> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|r| vecf(r).iter().map(|&x| x as f32).collect())
        .collect()
}

#[test]
fn f32_learner_is_close_to_the_f64_reference() {
    let doc: Value = serde_json::from_str(VECTORS).unwrap();
    let (mut worst_mean, mut worst_var) = (0.0f64, 0.0f64);
    for case in doc["cases"].as_array().unwrap() {
        let h: Vec<f32> = vecf(&case["bandwidths"])
            .iter()
            .map(|&x| x as f32)
            .collect();
        let (s, g) = (mat(&case["S"]), mat(&case["Gamma"]));
        let costs = vecf(&case["costs"]);
        let queries = mat(&case["queries"]);
        let mean: Vec<Vec<f64>> = case["mean"].as_array().unwrap().iter().map(vecf).collect();
        for (mode, key) in [
            (VarianceMode::Text, "variance_text"),
            (VarianceMode::Box, "variance_box"),
        ] {
            let var = vecf(&case[key]);
            let cfg = Config::new(&h, case["lam"].as_f64().unwrap() as f32)
                .unwrap()
                .with_variance(mode);
            let dims = Dims {
                capacity: s.len(),
                state_dim: 2,
                meta_dim: 2,
            };
            let mut c = Crkr::new(vec![0.0f32; storage_len(dims)], dims, cfg).unwrap();
            for i in 0..s.len() {
                c.push(&s[i], &g[i], costs[i] as f32).unwrap();
            }
            let mut m = [0.0f32; 2];
            for (q, sq) in queries.iter().enumerate() {
                let v = c.predict(sq, &mut m).unwrap();
                worst_var = worst_var.max((f64::from(v) - var[q]).abs());
                for t in 0..2 {
                    let e = mean[q][t];
                    worst_mean = worst_mean.max((f64::from(m[t]) - e).abs() / (1.0 + e.abs()));
                }
            }
        }
    }
    println!(
        "f32 vs f64 reference (fast-math: {}): worst mean |diff|/(1+|ref|) = {worst_mean:.3e}, \
         worst variance |diff| = {worst_var:.3e}",
        cfg!(feature = "fast-math")
    );
    // f32 with libm: 4.0e-5 and 5.8e-7 measured (some cases are ill-conditioned: n = 300,
    // λ = 0.05). micromath's exp is far coarser (0.18 and 2.3e-3 measured, BENCHMARKS.md issue
    // 14); it must at least keep the learner finite and near the reference.
    if cfg!(feature = "fast-math") {
        assert!(worst_mean < 0.5 && worst_var < 0.05);
    } else {
        assert!(worst_mean < 1e-3 && worst_var < 1e-5);
    }
}
