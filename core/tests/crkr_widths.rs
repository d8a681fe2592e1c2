//! The samples schedule's leave-one-out (`crkr::widths`) against a full dense recompute
//! (nalgebra's inverse of K + λC), at f64 and f32, and the schedule's timing and checks.

use metaprim_core::crkr::widths::{
    candidate, candidate_count, choose, loo_error, scratch_len, Position, Samples, Schedule, Step,
    Weights, FACTORS, MAX_SAMPLES,
};
use metaprim_core::crkr::{storage_len, Config, Crkr, CrkrError, Dims, Eviction, MAX_STATE_DIM};
use metaprim_core::{Real, Rng};
use nalgebra::DMatrix;
use proptest::prelude::*;

/// The dense reference: the closed-form LOO of the CrKR mean with A⁻¹ from nalgebra, on the
/// samples in `order`.
fn dense_loo(
    states: &[Vec<f64>],
    metas: &[Vec<f64>],
    costs: &[f64],
    order: &[usize],
    h: &[f64],
    lambda: f64,
    weights: Weights,
) -> Option<f64> {
    let n = order.len();
    let k = |a: &[f64], b: &[f64]| {
        let s: f64 = a
            .iter()
            .zip(b)
            .zip(h)
            .map(|((x, y), w)| ((x - y) / w).powi(2))
            .sum();
        (-0.5 * s).exp()
    };
    let a = DMatrix::from_fn(n, n, |i, j| {
        let (p, q) = (order[i], order[j]);
        k(&states[p], &states[q]) + if i == j { lambda * costs[p] } else { 0.0 }
    });
    let inv = a.try_inverse()?;
    let mut err = 0.0;
    for d in 0..metas[0].len() {
        let mean = order.iter().map(|&p| metas[p][d]).sum::<f64>() / n as f64;
        for i in 0..n {
            let ai: f64 = (0..n)
                .map(|j| inv[(i, j)] * (metas[order[j]][d] - mean))
                .sum();
            let r = ai / inv[(i, i)];
            let w = match weights {
                Weights::InverseCost => 1.0 / costs[order[i]],
                Weights::Uniform => 1.0,
            };
            err += w * r * r;
        }
    }
    err.is_finite().then_some(err)
}

struct Data {
    states: Vec<Vec<f64>>,
    metas: Vec<Vec<f64>>,
    costs: Vec<f64>,
}

fn data(n: usize, ds: usize, dg: usize, seed: u64) -> Data {
    let mut rng = Rng::new(seed);
    let states: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..ds).map(|_| rng.uniform(-1.0f64, 1.0)).collect())
        .collect();
    let metas = states
        .iter()
        .map(|s| {
            (0..dg)
                .map(|d| (2.0 * s[0]).sin() * (d as f64 + 1.0) + 0.1 * rng.gaussian::<f64>())
                .collect()
        })
        .collect();
    let costs = (0..n).map(|_| rng.uniform(0.1f64, 2.0)).collect();
    Data {
        states,
        metas,
        costs,
    }
}

fn flat<T: Real>(v: &[Vec<f64>]) -> Vec<T> {
    v.iter().flatten().map(|&x| T::from_f64(x)).collect()
}

fn core_loo<T: Real>(d: &Data, h: &[f64], lambda: f64, weights: Weights) -> Option<f64> {
    let (st, me) = (flat::<T>(&d.states), flat::<T>(&d.metas));
    let co: Vec<T> = d.costs.iter().map(|&c| T::from_f64(c)).collect();
    let s = Samples::new(&st, &me, &co, d.states[0].len(), d.metas[0].len()).unwrap();
    let mut scratch = vec![T::ZERO; scratch_len(d.costs.len())];
    let h: Vec<T> = h.iter().map(|&x| T::from_f64(x)).collect();
    loo_error(&s, &h, T::from_f64(lambda), weights, &mut scratch)
        .unwrap()
        .map(|e| e.to_f64())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The Cholesky LOO equals the dense inverse's at f64 (1e-8 relative) and at f32 (2e-2:
    /// widths at most half the state range keep A well conditioned), for both weightings.
    #[test]
    fn loo_equals_the_dense_recompute(
        n in 2usize..60,
        ds in 1usize..4,
        dg in 1usize..4,
        seed in 0u64..1000,
        hf in 0.05f64..0.5,
        lambda in 0.1f64..2.0,
        uniform in any::<bool>(),
    ) {
        let d = data(n, ds, dg, seed);
        let h = vec![2.0 * hf; ds];
        let w = if uniform { Weights::Uniform } else { Weights::InverseCost };
        let order: Vec<usize> = (0..n).collect();
        let want = dense_loo(&d.states, &d.metas, &d.costs, &order, &h, lambda, w).unwrap();
        let got = core_loo::<f64>(&d, &h, lambda, w).unwrap();
        prop_assert!((got - want).abs() <= 1e-8 * want.abs().max(1e-12), "f64 {got} vs {want}");
        let got = core_loo::<f32>(&d, &h, lambda, w).unwrap();
        prop_assert!((got - want).abs() <= 2e-2 * want.abs().max(1e-6), "f32 {got} vs {want}");
    }

    /// `choose` takes the candidate of least dense error (up to rounding: its dense error is
    /// within 1e-9 of the least).
    #[test]
    fn choose_takes_the_dense_argmin(
        n in 10usize..40,
        ds in 1usize..3,
        seed in 0u64..1000,
    ) {
        let d = data(n, ds, 2, seed);
        let ranges = vec![2.0; ds];
        let order: Vec<usize> = (0..n).collect();
        let (st, me) = (flat::<f64>(&d.states), flat::<f64>(&d.metas));
        let s = Samples::new(&st, &me, &d.costs, ds, 2).unwrap();
        let mut scratch = vec![0.0; scratch_len(n)];
        let c = choose(&s, &ranges, 0.5, Weights::InverseCost, &mut scratch).unwrap().unwrap();
        let mut h = [0.0; MAX_STATE_DIM];
        let mut least = f64::INFINITY;
        for k in 0..candidate_count(ds) {
            candidate(&ranges, k, &mut h).unwrap();
            if let Some(e) = dense_loo(&d.states, &d.metas, &d.costs, &order, &h[..ds], 0.5, Weights::InverseCost) {
                least = least.min(e);
            }
        }
        candidate(&ranges, c.candidate, &mut h).unwrap();
        prop_assert_eq!(&h[..ds], &c.widths[..ds]);
        let e = dense_loo(&d.states, &d.metas, &d.costs, &order, &h[..ds], 0.5, Weights::InverseCost).unwrap();
        prop_assert!(e <= least * (1.0 + 1e-9), "{e} vs {least}");
    }
}

/// Above [`MAX_SAMPLES`] the cheapest ones take part, in order of cost (ties by index), as a
/// stable sort by cost orders them.
#[test]
fn a_large_buffer_uses_its_cheapest_samples_in_order_of_cost() {
    let mut d = data(MAX_SAMPLES + 17, 2, 1, 7);
    // Ties, to check their order.
    d.costs[3] = d.costs[5];
    d.costs[MAX_SAMPLES + 2] = d.costs[5];
    let mut order: Vec<usize> = (0..d.costs.len()).collect();
    order.sort_by(|&a, &b| d.costs[a].total_cmp(&d.costs[b]));
    order.truncate(MAX_SAMPLES);
    let h = [0.3, 0.3];
    let want = dense_loo(
        &d.states,
        &d.metas,
        &d.costs,
        &order,
        &h,
        0.5,
        Weights::InverseCost,
    )
    .unwrap();
    let got = core_loo::<f64>(&d, &h, 0.5, Weights::InverseCost).unwrap();
    assert!((got - want).abs() <= 1e-8 * want, "{got} vs {want}");
    assert_eq!(scratch_len(10_000), scratch_len(MAX_SAMPLES));
}

/// The candidates are the grid of the factors times the ranges, the first dimension the
/// slowest; beyond 3 dimensions one factor for all.
#[test]
fn candidates_are_the_factor_grid() {
    let ranges = [2.0, 1.0];
    let mut h = [0.0; 2];
    let mut k = 0;
    for f0 in FACTORS {
        for f1 in FACTORS {
            candidate(&ranges, k, &mut h).unwrap();
            assert_eq!(h, [f0 * 2.0, f1 * 1.0]);
            k += 1;
        }
    }
    assert_eq!(candidate_count(2), k);
    assert_eq!(candidate_count(3), 512);
    assert_eq!(candidate_count(4), 8);
    let mut h4 = [0.0; 4];
    candidate(&[1.0, 2.0, 3.0, 4.0], 2, &mut h4).unwrap();
    assert_eq!(
        h4,
        [
            FACTORS[2],
            FACTORS[2] * 2.0,
            FACTORS[2] * 3.0,
            FACTORS[2] * 4.0
        ]
    );
    assert_eq!(candidate(&ranges, 64, &mut h), Err(CrkrError::BadConfig));
    assert_eq!(candidate(&[0.0, 1.0], 0, &mut h), Err(CrkrError::BadConfig));
    assert_eq!(
        candidate(&ranges, 0, &mut [0.0; 1]),
        Err(CrkrError::DimensionMismatch)
    );
}

fn learner<T: Real>(capacity: usize) -> Crkr<T, Vec<T>> {
    let dims = Dims {
        capacity,
        state_dim: 2,
        meta_dim: 2,
    };
    let cfg = Config::new(&[T::from_f64(0.3); 2], T::from_f64(0.5))
        .unwrap()
        .with_eviction(Eviction::LocalWorst { k: 4 });
    Crkr::new(vec![T::ZERO; storage_len(dims)], dims, cfg)
        .map_err(|(e, _)| e)
        .unwrap()
}

/// The schedule chooses at first, 2·first, 4·first episodes after the skipped observations,
/// sets the learner's widths to its choice, and a resumed copy continues the same way.
fn schedule_runs<T: Real>() {
    let mut crkr = learner::<T>(30);
    let mut scratch = vec![T::ZERO; scratch_len(30)];
    let ranges = [T::from_f64(2.0), T::from_f64(1.0)];
    let mut sch = Schedule::new(15, &ranges).unwrap().skipping(3);
    let mut rng = Rng::new(5);
    let mut chose = Vec::new();
    let mut copy = None;
    for obs in 1..=130u64 {
        let s = [
            T::from_f64(rng.uniform(-1.0f64, 1.0)),
            T::from_f64(rng.uniform(0.0f64, 1.0)),
        ];
        let g = [T::from_f64(s[0].to_f64().sin()), s[1]];
        crkr.observe(Some((&s, &g, T::from_f64(rng.uniform(0.5f64, 1.5)))))
            .unwrap();
        match sch.observed(&mut crkr, &mut scratch).unwrap() {
            Step::Skipped => assert!(obs <= 3),
            Step::Counted => {}
            Step::Kept => panic!("30 samples are enough"),
            Step::Chose { widths, error } => {
                assert!(error.is_finite());
                assert_eq!(&crkr.config().bandwidths[..2], &widths[..2]);
                assert_eq!(sch.chosen(), Some(&widths[..2]));
                chose.push(obs - 3);
            }
        }
        if obs == 50 {
            copy = Some(sch.position());
        }
    }
    assert_eq!(chose, [15, 30, 60, 120]);
    let mut again = Schedule::new(15, &ranges).unwrap();
    again.resume(copy.unwrap()).unwrap();
    assert_eq!(again.position().next, 60);
    assert_eq!(again.position().seen, 47);
}

#[test]
fn the_schedule_chooses_on_time_at_f64_and_f32() {
    schedule_runs::<f64>();
    schedule_runs::<f32>();
}

/// Too few samples keep the widths; bad scratch, dimensions, ranges and positions are errors
/// that change nothing.
#[test]
fn the_schedule_checks_its_inputs() {
    let mut crkr = learner::<f64>(20);
    let mut scratch = vec![0.0; scratch_len(20)];
    let mut sch = Schedule::new(2, &[2.0, 1.0]).unwrap();
    for i in 0..2 {
        let s = [0.1 * i as f64, 0.0];
        crkr.observe(Some((&s, &s, 1.0))).unwrap();
    }
    let before = sch;
    assert_eq!(
        sch.observed(&mut crkr, &mut scratch[..scratch_len(20) - 1]),
        Err(CrkrError::StorageTooSmall)
    );
    let mut other = Schedule::new(2, &[2.0]).unwrap();
    assert_eq!(
        other.observed(&mut crkr, &mut scratch),
        Err(CrkrError::DimensionMismatch)
    );
    assert_eq!(sch, before);
    assert_eq!(sch.observed(&mut crkr, &mut scratch), Ok(Step::Counted));
    assert_eq!(sch.observed(&mut crkr, &mut scratch), Ok(Step::Kept));
    assert_eq!(crkr.config().bandwidths[..2], [0.3, 0.3]);
    assert_eq!(Schedule::new(0, &[1.0f64]), Err(CrkrError::BadConfig));
    assert_eq!(Schedule::new(1001, &[1.0f64]), Err(CrkrError::BadConfig));
    assert_eq!(Schedule::new(5, &[f64::NAN]), Err(CrkrError::BadConfig));
    assert_eq!(Schedule::<f64>::new(5, &[]), Err(CrkrError::BadConfig));
    let bad = [
        Position {
            skip: 0,
            seen: 4,
            next: 4,
            chosen: None,
        },
        Position {
            skip: 0,
            seen: 1,
            next: 6,
            chosen: None,
        },
        Position {
            skip: 0,
            seen: 1,
            next: 4,
            chosen: Some([-1.0; MAX_STATE_DIM]),
        },
    ];
    for p in bad {
        assert_eq!(sch.resume(p), Err(CrkrError::BadConfig));
    }
    let s = Samples::new(&[0.0, 1.0], &[1.0], &[1.0], 2, 1).unwrap();
    let mut small = [0.0; 2];
    assert_eq!(
        loo_error(&s, &[1.0, 1.0], 0.5, Weights::Uniform, &mut small),
        Err(CrkrError::StorageTooSmall)
    );
    assert!(matches!(
        Samples::new(&[0.0], &[1.0], &[1.0], 2, 1),
        Err(CrkrError::DimensionMismatch)
    ));
    assert!(matches!(
        Samples::new(&[0.0, 1.0], &[1.0], &[0.0], 2, 1),
        Err(CrkrError::NonPositiveCost)
    ));
}
