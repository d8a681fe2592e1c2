//! Property tests: long random sequences of push / remove / insert-with-eviction against a direct
//! dense solve of the same samples (nalgebra's habit: every incremental update checked against a
//! full recompute), at f64 (tight) and f32 (loose), plus the eviction rule checked against an
//! independent sort. And an `#[ignore]`d 10⁵-op f32 drift study (`cargo test -p metaprim-core
//! --release --test crkr_props -- --ignored --nocapture`).

use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, Eviction, Insertion, VarianceMode};
use metaprim_core::{Real, Rng};
use proptest::prelude::*;

const DS: usize = 2;
const DG: usize = 2;
const H: [f64; DS] = [0.3, 0.5];
const LAMBDA: f64 = 0.5;
const PRIOR: [f64; DG] = [0.25, -1.0];

#[derive(Clone, Debug)]
struct Sample {
    s: [f64; DS],
    g: [f64; DG],
    c: f64,
}

#[derive(Clone, Debug)]
enum Op {
    Push(Sample),
    Remove(f64),
    Insert(Sample),
}

fn sample_strategy() -> impl Strategy<Value = Sample> {
    (
        prop::array::uniform2(-1.0f64..1.0),
        prop::array::uniform2(-3.0f64..3.0),
        0.05f64..2.0,
    )
        .prop_map(|(s, g, c)| Sample { s, g, c })
}

fn op_strategy() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => sample_strategy().prop_map(Op::Push),
        2 => (0.0f64..1.0).prop_map(Op::Remove),
        3 => sample_strategy().prop_map(Op::Insert),
    ]
}

/// Dense reference: mean and text/box variances at `q` from a plain Cholesky of K + λC.
fn dense(samples: &[Sample], q: &[f64; DS]) -> ([f64; DG], f64, f64) {
    let n = samples.len();
    let k = |a: &[f64; DS], b: &[f64; DS]| {
        let d: f64 = (0..DS).map(|t| ((a[t] - b[t]) / H[t]).powi(2)).sum();
        (-0.5 * d).exp()
    };
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = k(&samples[i].s, &samples[j].s);
        }
        a[i * n + i] += LAMBDA * samples[i].c;
    }
    // In-place dense Cholesky (lower).
    for j in 0..n {
        let mut d = a[j * n + j];
        for t in 0..j {
            d -= a[j * n + t] * a[j * n + t];
        }
        assert!(d > 0.0);
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for t in 0..j {
                v -= a[i * n + t] * a[j * n + t];
            }
            a[i * n + j] = v / d;
        }
    }
    let solve = |rhs: &mut [f64]| {
        for i in 0..n {
            let mut v = rhs[i];
            for t in 0..i {
                v -= a[i * n + t] * rhs[t];
            }
            rhs[i] = v / a[i * n + i];
        }
        for i in (0..n).rev() {
            let mut v = rhs[i];
            for t in i + 1..n {
                v -= a[t * n + i] * rhs[t];
            }
            rhs[i] = v / a[i * n + i];
        }
    };
    let kq: Vec<f64> = samples.iter().map(|s| k(&s.s, q)).collect();
    let mut w = kq.clone();
    solve(&mut w);
    let mut mean = PRIOR;
    for (i, s) in samples.iter().enumerate() {
        for g in 0..DG {
            mean[g] += w[i] * (s.g[g] - PRIOR[g]);
        }
    }
    let quad: f64 = kq.iter().zip(&w).map(|(a, b)| a * b).sum();
    let boxv = (1.0 - quad).max(0.0);
    (mean, boxv + LAMBDA, boxv)
}

fn config<T: Real>(eviction: Eviction<T>, mode: VarianceMode) -> Config<T> {
    let h: Vec<T> = H.iter().map(|&v| T::from_f64(v)).collect();
    let prior = PRIOR.map(T::from_f64);
    Config::new(&h, T::from_f64(LAMBDA))
        .and_then(|c| c.with_prior(&prior))
        .unwrap()
        .with_eviction(eviction)
        .with_variance(mode)
}

fn dims(capacity: usize) -> Dims {
    Dims {
        capacity,
        state_dim: DS,
        meta_dim: DG,
    }
}

/// Expected LocalWorst choice, computed independently by sorting.
fn local_worst_expected(shadow: &[Sample], s: &[f64; DS], k: usize) -> usize {
    let d = |x: &Sample| {
        (0..DS)
            .map(|t| ((x.s[t] - s[t]) / H[t]).powi(2))
            .sum::<f64>()
    };
    let mut idx: Vec<usize> = (0..shadow.len()).collect();
    idx.sort_by(|&a, &b| {
        d(&shadow[a])
            .partial_cmp(&d(&shadow[b]))
            .unwrap()
            .then(a.cmp(&b))
    });
    idx.truncate(k);
    idx.sort();
    let mut w = idx[0];
    for &j in &idx {
        if shadow[j].c > shadow[w].c {
            w = j;
        }
    }
    w
}

/// Runs `ops` on a learner at precision T and a shadow list; after each op compares the samples
/// and, at three queries, mean and variances with the dense f64 reference. Returns the worst
/// relative mean error and absolute variance error seen.
fn run<T: Real>(ops: &[Op], cap: usize, eviction: Eviction<T>, tol: f64) -> (f64, f64) {
    let conv = |v: f64| T::from_f64(v).to_f64();
    let mut c: Crkr<T, Vec<T>> = Crkr::new(
        vec![T::ZERO; storage_len(dims(cap))],
        dims(cap),
        config(eviction, VarianceMode::Text),
    )
    .unwrap();
    let mut shadow: Vec<Sample> = Vec::new();
    let (mut rejections, mut evictions) = (0, 0);
    let queries = [[0.0, 0.0], [0.7, -0.4], [-0.9, 0.95]];
    let (mut wm, mut wv) = (0.0f64, 0.0f64);
    let tv = |x: &[f64]| x.iter().map(|&v| T::from_f64(v)).collect::<Vec<T>>();
    for op in ops {
        match op {
            Op::Push(x) => {
                let r = c.push(&tv(&x.s), &tv(&x.g), T::from_f64(x.c));
                if shadow.len() == cap {
                    assert_eq!(r, Err(metaprim_core::crkr::CrkrError::Full));
                } else {
                    r.unwrap();
                    shadow.push(x.clone());
                }
            }
            Op::Remove(u) => {
                if shadow.is_empty() {
                    assert!(c.remove(0).is_err());
                } else {
                    let i = ((u * shadow.len() as f64) as usize).min(shadow.len() - 1);
                    c.remove(i).unwrap();
                    shadow.remove(i);
                }
            }
            Op::Insert(x) => {
                let full = shadow.len() == cap;
                let sx = [conv(x.s[0]), conv(x.s[1])];
                let expected = match eviction {
                    Eviction::LocalWorst { k } if full => {
                        let conv_shadow: Vec<Sample> = shadow
                            .iter()
                            .map(|y| Sample {
                                s: [conv(y.s[0]), conv(y.s[1])],
                                g: y.g,
                                c: conv(y.c),
                            })
                            .collect();
                        Some(local_worst_expected(&conv_shadow, &sx, k as usize))
                    }
                    Eviction::Oldest if full => Some(0),
                    _ => None,
                };
                match c.insert(&tv(&x.s), &tv(&x.g), T::from_f64(x.c)).unwrap() {
                    Insertion::Appended => {
                        assert!(!full);
                        shadow.push(x.clone());
                    }
                    Insertion::Replaced { evicted } => {
                        assert!(full);
                        if let Some(e) = expected {
                            assert_eq!(evicted, e);
                        }
                        assert!(conv(x.c) < conv(shadow[evicted].c) || expected == Some(0));
                        shadow.remove(evicted);
                        shadow.push(x.clone());
                        evictions += 1;
                    }
                    Insertion::Rejected => {
                        assert!(full);
                        if let Some(e) = expected {
                            assert!(conv(x.c) >= conv(shadow[e].c));
                        }
                        rejections += 1;
                    }
                }
            }
        }
        assert_eq!(c.len(), shadow.len());
        for (i, x) in shadow.iter().enumerate() {
            assert_eq!(c.state(i).unwrap()[0].to_f64(), conv(x.s[0]));
            assert_eq!(c.cost(i).unwrap().to_f64(), conv(x.c));
        }
        // Reference on the values the learner actually holds (rounded to T).
        let held: Vec<Sample> = (0..c.len())
            .map(|i| Sample {
                s: [
                    c.state(i).unwrap()[0].to_f64(),
                    c.state(i).unwrap()[1].to_f64(),
                ],
                g: [
                    c.meta(i).unwrap()[0].to_f64(),
                    c.meta(i).unwrap()[1].to_f64(),
                ],
                c: c.cost(i).unwrap().to_f64(),
            })
            .collect();
        for q in &queries {
            let (em, ev, _) = dense(&held, q);
            let mut m = [T::ZERO; DG];
            let v = c.predict(&tv(q), &mut m).unwrap().to_f64();
            let dv = (v - ev).abs();
            wv = wv.max(dv);
            assert!(dv <= tol, "variance {v} vs {ev}");
            for g in 0..DG {
                let dm = (m[g].to_f64() - em[g]).abs() / (1.0 + em[g].abs());
                wm = wm.max(dm);
                assert!(dm <= tol, "mean {} vs {}", m[g], em[g]);
            }
        }
    }
    assert_eq!(c.evictions(), evictions);
    assert_eq!(c.rejections(), rejections);
    (wm, wv)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn f64_local_worst_matches_dense(ops in prop::collection::vec(op_strategy(), 1..300)) {
        run::<f64>(&ops, 24, Eviction::LocalWorst { k: 5 }, 1e-9);
    }

    #[test]
    fn f64_oldest_and_cell_match_dense(ops in prop::collection::vec(op_strategy(), 1..200)) {
        run::<f64>(&ops, 16, Eviction::Oldest, 1e-9);
        run::<f64>(&ops, 16, Eviction::Cell { width: 2.0 }, 1e-9);
        run::<f64>(&ops, 16, Eviction::WorstCost, 1e-9);
    }

    #[test]
    fn f32_matches_dense_loosely(ops in prop::collection::vec(op_strategy(), 1..300)) {
        run::<f32>(&ops, 24, Eviction::LocalWorst { k: 8 }, 2e-3);
        run::<f32>(&ops, 24, Eviction::Oldest, 2e-3);
    }
}

/// 10⁵ random insert/remove/push ops at f32 (capacity 64, the board's size), comparing the
/// incremental learner every 1000 ops with a copy refactorized from its own samples (same f32
/// samples, fresh factor) and with the dense f64 solve. Prints the worst drift.
#[test]
#[ignore]
fn f32_drift_over_1e5_ops() {
    let cap = 64;
    let mut rng = Rng::new(7);
    let mut c: Crkr<f32, Vec<f32>> = Crkr::new(
        vec![0.0; storage_len(dims(cap))],
        dims(cap),
        config(Eviction::Oldest, VarianceMode::Text),
    )
    .unwrap();
    let queries = [[0.0f32, 0.0], [0.7, -0.4], [-0.9, 0.95], [0.3, 0.3]];
    let (mut w_ref, mut w_dense) = (0.0f64, 0.0f64);
    for op in 0..100_000u32 {
        let s = [rng.uniform(-1.0f32, 1.0), rng.uniform(-1.0f32, 1.0)];
        let g = [rng.uniform(-3.0f32, 3.0), rng.uniform(-3.0f32, 3.0)];
        let cost = rng.uniform(0.05f32, 2.0);
        match rng.below(4) {
            0 if !c.is_empty() => c.remove(rng.below(c.len())).unwrap(),
            1 if !c.is_full() => c.push(&s, &g, cost).unwrap(),
            _ => {
                c.insert(&s, &g, cost).unwrap();
            }
        }
        if op % 1000 == 999 {
            let mut fresh =
                Crkr::from_raw(c.raw_storage().to_vec(), c.dims(), c.len(), *c.config()).unwrap();
            fresh.refactorize().unwrap();
            let held: Vec<Sample> = (0..c.len())
                .map(|i| Sample {
                    s: [c.state(i).unwrap()[0] as f64, c.state(i).unwrap()[1] as f64],
                    g: [c.meta(i).unwrap()[0] as f64, c.meta(i).unwrap()[1] as f64],
                    c: c.cost(i).unwrap() as f64,
                })
                .collect();
            for q in &queries {
                let (mut a, mut b) = ([0.0f32; DG], [0.0f32; DG]);
                let va = c.predict(q, &mut a).unwrap() as f64;
                let vb = fresh.predict(q, &mut b).unwrap() as f64;
                let (em, ev, _) = dense(&held, &[q[0] as f64, q[1] as f64]);
                w_ref = w_ref.max((va - vb).abs());
                w_dense = w_dense.max((va - ev).abs());
                for t in 0..DG {
                    w_ref = w_ref.max((a[t] as f64 - b[t] as f64).abs());
                    w_dense = w_dense.max((a[t] as f64 - em[t]).abs());
                }
            }
        }
    }
    println!(
        "f32 drift after 1e5 ops (cap {cap}): worst |incremental - f32 refactorized| = {w_ref:.3e}, \
         worst |incremental - f64 dense| = {w_dense:.3e}"
    );
    assert!(w_ref < 1e-2 && w_dense < 1e-2);
}

/// The memo of `predict` changes no bits: a learner that predicts at each new sample's state
/// before inserting it (the board's sample-and-report episode) ends with exactly the predictions
/// of one that never predicts in between, over fills, evictions, removals and rejections.
#[test]
fn predict_before_insert_changes_no_bits() {
    let cap = 12;
    let mk = || {
        let mut cfg = config::<f32>(Eviction::LocalWorst { k: 3 }, VarianceMode::Text);
        cfg.lambda = 0.3;
        Crkr::new(vec![0.0f32; storage_len(dims(cap))], dims(cap), cfg).unwrap()
    };
    let (mut a, mut b) = (mk(), mk());
    let mut rng = metaprim_core::Rng::new(3);
    let mut m = [0.0f32; DG];
    let mut last = [0.0f32; DS];
    for step in 0..200 {
        let s = [rng.uniform(-1.0f32, 1.0), rng.uniform(-1.0f32, 1.0)];
        let g = [rng.uniform(-1.0f32, 1.0), rng.uniform(-1.0f32, 1.0)];
        let cost = rng.uniform(0.1f32, 1.0);
        if step % 17 == 5 && !a.is_empty() {
            a.remove(step % a.len()).unwrap();
            b.remove(step % b.len()).unwrap();
            // b's last predict was at `last` before the removal: a stale memo would show here.
            a.predict(&[0.9, 0.9], &mut m).unwrap();
            assert_eq!(a.insert(&last, &g, cost), b.insert(&last, &g, cost));
            continue;
        }
        a.predict(&s, &mut m).unwrap();
        if step % 3 == 0 {
            // A predict elsewhere in between: the memo must follow the last state.
            a.predict(&[0.1, 0.2], &mut m).unwrap();
            a.predict(&s, &mut m).unwrap();
        }
        assert_eq!(a.insert(&s, &g, cost), b.insert(&s, &g, cost));
        for q in [[0.0f32, 0.0], [0.5, -0.5], s] {
            let (mut ma, mut mb) = ([0.0f32; DG], [0.0f32; DG]);
            let va = a.predict(&q, &mut ma).unwrap();
            let vb = b.predict(&q, &mut mb).unwrap();
            assert_eq!(va.to_bits(), vb.to_bits(), "step {step}");
            assert_eq!(ma.map(f32::to_bits), mb.map(f32::to_bits), "step {step}");
        }
        last = s;
    }
    assert!(a.evictions() > 0 && a.rejections() > 0);
}
