//! The samples schedule's leave-one-out (`crkr::widths`) against a full dense recompute
//! (nalgebra's inverse of K + λC), at f64 and f32, and the schedule's timing and checks.

use metaprim_core::crkr::widths::{
    candidate, candidate_count, cells_fit, choose, loo_error, scratch_len, Position, Samples,
    Schedule, Step, Weights, FACTORS, MARGIN, MAX_SAMPLES,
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
    assert_eq!(candidate_count(3), 216);
    assert_eq!(candidate_count(4), 6);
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
    assert_eq!(candidate(&ranges, 36, &mut h), Err(CrkrError::BadConfig));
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
    let mut declined = Vec::new();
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
            Step::Declined { .. } => declined.push(obs - 3),
            Step::Chose { widths, error, .. } => {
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
    let mut due = [chose.clone(), declined].concat();
    due.sort_unstable();
    assert_eq!(due, [15, 30, 60, 120]);
    assert_eq!(
        chose.first(),
        Some(&15),
        "the first choice replaces the hand-set 0.3, 0.3"
    );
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

/// A learner of `n` samples of [`data`] (capacity `n`) at widths `h`, and its schedule due at
/// its next observation: the first choice after one episode, `margin` as given.
fn due<T: Real>(
    n: usize,
    seed: u64,
    h: [f64; 2],
    margin: Option<f64>,
) -> (Crkr<T, Vec<T>>, Schedule<T>, Data, [T; 2]) {
    let d = data(n + 1, 2, 2, seed);
    let dims = Dims {
        capacity: n + 1,
        state_dim: 2,
        meta_dim: 2,
    };
    let cfg = Config::new(&h.map(T::from_f64), T::from_f64(0.5)).unwrap();
    let mut crkr = Crkr::new(vec![T::ZERO; storage_len(dims)], dims, cfg)
        .map_err(|(e, _)| e)
        .unwrap();
    for i in 0..n {
        let (s, g) = (d.states[i].clone(), d.metas[i].clone());
        let (s, g) = (s.map_t::<T>(), g.map_t::<T>());
        crkr.observe(Some((&s, &g, T::from_f64(d.costs[i]))))
            .unwrap();
    }
    let ranges = [T::from_f64(2.0), T::from_f64(1.0)];
    let sch = Schedule::new(1, &ranges)
        .unwrap()
        .skipping(u32::try_from(n).unwrap())
        .with_margin(margin.map(T::from_f64))
        .unwrap();
    let mut sch = sch;
    let mut scratch = vec![T::ZERO; scratch_len(n + 1)];
    for _ in 0..n {
        assert_eq!(sch.observed(&mut crkr, &mut scratch), Ok(Step::Skipped));
    }
    (crkr, sch, d, ranges)
}

trait MapT {
    fn map_t<T: Real>(self) -> Vec<T>;
}
impl MapT for Vec<f64> {
    fn map_t<T: Real>(self) -> Vec<T> {
        self.into_iter().map(T::from_f64).collect()
    }
}

/// The last sample of `d` (`d.costs.len() - 1`) observed, then the schedule's step.
fn last_step<T: Real>(crkr: &mut Crkr<T, Vec<T>>, sch: &mut Schedule<T>, d: &Data) -> Step<T> {
    let i = d.costs.len() - 1;
    let (s, g) = (
        d.states[i].clone().map_t::<T>(),
        d.metas[i].clone().map_t::<T>(),
    );
    crkr.observe(Some((&s, &g, T::from_f64(d.costs[i]))))
        .unwrap();
    let mut scratch = vec![T::ZERO; scratch_len(crkr.capacity())];
    sch.observed(crkr, &mut scratch).unwrap()
}

/// The LOO error of the learner's widths in use on the samples it holds.
fn in_use_error<T: Real>(crkr: &Crkr<T, Vec<T>>) -> Option<T> {
    let n = crkr.len();
    let (mut st, mut me, mut co) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        st.extend_from_slice(crkr.state(i).unwrap());
        me.extend_from_slice(crkr.meta(i).unwrap());
        co.push(crkr.cost(i).unwrap());
    }
    let s = Samples::new(&st, &me, &co, 2, 2).unwrap();
    let mut scratch = vec![T::ZERO; scratch_len(n)];
    let h = &crkr.config().bandwidths[..2];
    loo_error(
        &s,
        h,
        crkr.config().lambda,
        Weights::InverseCost,
        &mut scratch,
    )
    .unwrap()
}

/// The widths in use are the best candidate: a choice then finds nothing better by the margin,
/// is declined, and leaves the learner's words as they were (no refactorization); without a
/// margin (`None`, the schedule before it) the same choice is taken. Widths far worse than the
/// best candidate are replaced, and the step reports what the replaced ones scored.
fn margin_decides<T: Real>() {
    let (n, seed) = (40, 3);
    // The best candidate on the 41 samples the choice will see.
    let d = data(n + 1, 2, 2, seed);
    let (st, me) = (flat::<T>(&d.states), flat::<T>(&d.metas));
    let co: Vec<T> = d.costs.iter().map(|&c| T::from_f64(c)).collect();
    let s = Samples::new(&st, &me, &co, 2, 2).unwrap();
    let ranges = [T::from_f64(2.0), T::from_f64(1.0)];
    let mut scratch = vec![T::ZERO; scratch_len(n + 1)];
    let best = choose(
        &s,
        &ranges,
        T::from_f64(0.5),
        Weights::InverseCost,
        &mut scratch,
    )
    .unwrap()
    .unwrap();
    let hb = [best.widths[0].to_f64(), best.widths[1].to_f64()];

    let (mut crkr, mut sch, d, _) = due::<T>(n, seed, hb, Some(MARGIN));
    let i = d.costs.len() - 1;
    let (sv, gv) = (
        d.states[i].clone().map_t::<T>(),
        d.metas[i].clone().map_t::<T>(),
    );
    let mut twin = due::<T>(n, seed, hb, Some(MARGIN)).0;
    twin.observe(Some((&sv, &gv, T::from_f64(d.costs[i]))))
        .unwrap();
    match last_step(&mut crkr, &mut sch, &d) {
        Step::Declined {
            widths,
            error,
            current,
        } => {
            assert_eq!(widths[..2], best.widths[..2]);
            assert_eq!(error, best.error);
            assert_eq!(current, best.error, "the widths in use are the candidate");
        }
        other => panic!("expected a declined choice, got {other:?}"),
    }
    assert_eq!(crkr.raw_storage(), twin.raw_storage(), "not refactorized");
    assert_eq!(sch.chosen(), None);

    let (mut crkr, mut sch, d, _) = due::<T>(n, seed, hb, None);
    assert!(matches!(
        last_step(&mut crkr, &mut sch, &d),
        Step::Chose { .. }
    ));

    // Widths 50 times the state range: a near-constant mean, far worse than the best.
    let (mut crkr, mut sch, d, _) = due::<T>(n, seed, [100.0, 50.0], Some(MARGIN));
    let step = last_step(&mut crkr, &mut sch, &d);
    let Step::Chose {
        widths,
        error,
        replaced: Some(replaced),
    } = step
    else {
        panic!("expected a choice, got {step:?}");
    };
    assert_eq!(widths[..2], best.widths[..2]);
    assert!(
        error < T::from_f64(1.0 - MARGIN) * replaced,
        "{error:?} vs {replaced:?}"
    );
    assert_eq!(crkr.config().bandwidths[..2], best.widths[..2]);
    assert_eq!(sch.chosen(), Some(&best.widths[..2]));
}

#[test]
fn a_re_choice_is_taken_only_by_the_margin_at_f64_and_f32() {
    margin_decides::<f64>();
    margin_decides::<f32>();
}

#[test]
fn the_margin_is_checked() {
    let s = Schedule::new(5, &[1.0f64]).unwrap();
    assert_eq!(s.margin(), Some(MARGIN));
    for bad in [-0.1, 1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(s.with_margin(Some(bad)), Err(CrkrError::BadConfig));
    }
    assert_eq!(s.with_margin(Some(0.0)).unwrap().margin(), Some(0.0));
    assert_eq!(s.with_margin(None).unwrap().margin(), None);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Over a long run of choices on a buffer that keeps changing (local-worst eviction of a
    /// full buffer, costs falling as in a learning run), every step keeps its promise at f64
    /// and f32: a taken choice scored below (1 − margin) times the widths it replaced on the
    /// same samples, and a declined one scored no better than that and left the widths; so the
    /// widths in use never score worse, on the samples of a choice, than the ones before it.
    #[test]
    fn a_choice_never_scores_worse_than_the_widths_it_replaces(
        seed in 0u64..1000,
        margin in 0.0f64..0.5,
        h0 in 0.02f64..3.0,
    ) {
        prop_assert!(never_worse::<f64>(seed, margin, h0).is_ok());
        prop_assert!(never_worse::<f32>(seed, margin, h0).is_ok());
    }
}

fn never_worse<T: Real>(seed: u64, margin: f64, h0: f64) -> Result<(), String> {
    let dims = Dims {
        capacity: 30,
        state_dim: 2,
        meta_dim: 2,
    };
    let cfg = Config::new(&[T::from_f64(h0); 2], T::from_f64(0.5))
        .unwrap()
        .with_eviction(Eviction::LocalWorst { k: 4 });
    let mut crkr = Crkr::new(vec![T::ZERO; storage_len(dims)], dims, cfg)
        .map_err(|(e, _)| e)
        .unwrap();
    let ranges = [T::from_f64(2.0), T::from_f64(1.0)];
    // Choices at 10, 20, 40, 80, 160, 320 episodes.
    let mut sch = Schedule::new(10, &ranges)
        .unwrap()
        .with_margin(Some(T::from_f64(margin)))
        .unwrap();
    let mut scratch = vec![T::ZERO; scratch_len(30)];
    let mut rng = Rng::new(seed);
    let m = T::from_f64(1.0 - margin);
    let mut steps = 0;
    for ep in 0..400u32 {
        let s = [rng.uniform(-1.0f64, 1.0), rng.uniform(0.0f64, 1.0)];
        let noise = 1.0 / (1.0 + f64::from(ep) / 40.0);
        let g = [
            (2.0 * s[0]).sin() + noise * rng.gaussian::<f64>(),
            s[1] * s[0] + noise * rng.gaussian::<f64>(),
        ];
        let cost = 0.05 + noise * rng.uniform(0.5f64, 1.5);
        let (sv, gv) = (s.map(T::from_f64), g.map(T::from_f64));
        crkr.observe(Some((&sv, &gv, T::from_f64(cost)))).unwrap();
        let before = crkr.config().bandwidths;
        let words: Vec<T> = crkr.raw_storage().to_vec();
        // The score of the widths in use on the samples the choice will see.
        let old = in_use_error(&crkr);
        match sch.observed(&mut crkr, &mut scratch).unwrap() {
            Step::Chose {
                error, replaced, ..
            } => {
                steps += 1;
                if replaced != old {
                    return Err(format!("replaced {replaced:?} != {old:?}"));
                }
                if let Some(r) = replaced {
                    if error >= m * r {
                        return Err(format!("taken at {error:?} against {r:?}"));
                    }
                }
                if in_use_error(&crkr).is_none_or(|e| e != error) {
                    return Err("the widths in use are not the chosen ones".into());
                }
            }
            Step::Declined { error, current, .. } => {
                steps += 1;
                if Some(current) != old || error < m * current {
                    return Err(format!("declined at {error:?} against {current:?}"));
                }
                if crkr.config().bandwidths != before || crkr.raw_storage() != &words[..] {
                    return Err("a declined choice changed the learner".into());
                }
            }
            Step::Kept => return Err("30 samples are enough".into()),
            _ => {}
        }
    }
    if steps != 6 {
        return Err(format!("{steps} choices, not 6"));
    }
    Ok(())
}

/// The cell count of [`cells_fit`]: Π_d (⌈r_d / (width·h_d)⌉ + 1) against the capacity.
#[test]
fn cells_fit_counts_the_cells_a_box_can_touch() {
    // The cannon's box (2 m, 1 m/s), cells of 0.5 widths, capacity 100.
    let r = [2.0f64, 1.0];
    // (0.3, 0.3): cells 0.15 wide, ⌈13.3⌉ + 1 = 15 by ⌈6.7⌉ + 1 = 8, 120 cells.
    assert!(!cells_fit(&r, &[0.3, 0.3], 0.5, 100));
    assert!(cells_fit(&r, &[0.3, 0.3], 0.5, 120));
    // (0.15, 0.4): 28 by 6 = 168 cells; (0.5, 0.4): 9 by 6 = 54.
    assert!(!cells_fit(&r, &[0.15, 0.4], 0.5, 100));
    assert!(cells_fit(&r, &[0.5, 0.4], 0.5, 54));
    assert!(!cells_fit(&r, &[0.5, 0.4], 0.5, 53));
    assert!(cells_fit(&[2.0f32, 1.0], &[0.5, 0.4], 0.5, 54));
    assert!(!cells_fit(&r, &[0.5, 0.0], 0.5, 1000));
    assert!(!cells_fit(&r, &[0.5, 0.4], f64::NAN, 1000));
}

/// With cell eviction the schedule chooses only among candidates whose cells fit the capacity,
/// and with another eviction among all: the cell-free learner's choice, where it does not fit,
/// is not the cell learner's, which is the best of the fitting ones.
fn cells_decide<T: Real>() {
    let d = data(60, 2, 2, 11);
    let ranges = [T::from_f64(2.0), T::from_f64(1.0)];
    let pick = |ev: Eviction<T>, capacity: usize| {
        let dims = Dims {
            capacity,
            state_dim: 2,
            meta_dim: 2,
        };
        let cfg = Config::new(&[T::from_f64(100.0), T::from_f64(50.0)], T::from_f64(0.5))
            .unwrap()
            .with_eviction(ev);
        let mut crkr = Crkr::new(vec![T::ZERO; storage_len(dims)], dims, cfg)
            .map_err(|(e, _)| e)
            .unwrap();
        let mut sch = Schedule::new(60, &ranges).unwrap();
        let mut scratch = vec![T::ZERO; scratch_len(capacity)];
        let mut last = Step::Counted;
        for i in 0..60 {
            let (s, g) = (
                d.states[i].clone().map_t::<T>(),
                d.metas[i].clone().map_t::<T>(),
            );
            crkr.observe(Some((&s, &g, T::from_f64(d.costs[i]))))
                .unwrap();
            last = sch.observed(&mut crkr, &mut scratch).unwrap();
        }
        match last {
            Step::Chose { widths, .. } => [widths[0], widths[1]],
            other => panic!("expected a choice, got {other:?}"),
        }
    };
    let free = pick(Eviction::LocalWorst { k: 4 }, 128);
    let cw = T::from_f64(0.25);
    let cells = pick(Eviction::Cell { width: cw }, 128);
    assert!(cells_fit(&ranges, &cells, cw, 128), "{cells:?}");
    // On these 60 samples the unconstrained best has too many cells for 128 samples.
    assert!(!cells_fit(&ranges, &free, cw, 128), "{free:?}");
    // The cell learner's choice is the best of the candidates that fit.
    let (st, me) = (flat::<T>(&d.states), flat::<T>(&d.metas));
    let co: Vec<T> = d.costs.iter().map(|&c| T::from_f64(c)).collect();
    let s = Samples::new(&st, &me, &co, 2, 2).unwrap();
    let mut scratch = vec![T::ZERO; scratch_len(60)];
    let mut h = [T::ZERO; MAX_STATE_DIM];
    let mut best: Option<(T, [T; 2])> = None;
    for k in 0..candidate_count(2) {
        candidate(&ranges, k, &mut h).unwrap();
        if !cells_fit(&ranges, &h[..2], cw, 128) {
            continue;
        }
        let e = loo_error(
            &s,
            &h[..2],
            T::from_f64(0.5),
            Weights::InverseCost,
            &mut scratch,
        )
        .unwrap()
        .unwrap();
        if best.is_none_or(|(b, _)| e < b) {
            best = Some((e, [h[0], h[1]]));
        }
    }
    assert_eq!(best.unwrap().1, cells);
}

#[test]
fn cell_eviction_admits_only_candidates_whose_cells_fit_at_f64_and_f32() {
    cells_decide::<f64>();
    cells_decide::<f32>();
}
