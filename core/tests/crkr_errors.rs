//! Every CrKR error path: bad input returns the documented error, never panics, and leaves the
//! learner unchanged (predictions bit-identical before and after).

use metaprim_core::crkr::{storage_len, Config, Crkr, CrkrError, Dims, Eviction, Insertion};
use metaprim_core::Rng;

type L = Crkr<f64, Vec<f64>>;

fn dims(capacity: usize, state_dim: usize, meta_dim: usize) -> Dims {
    Dims {
        capacity,
        state_dim,
        meta_dim,
    }
}

fn learner(cap: usize) -> L {
    let cfg = Config::new(&[0.5, 0.5], 0.5).unwrap();
    let d = dims(cap, 2, 1);
    let mut c = Crkr::new(vec![0.0; storage_len(d)], d, cfg).unwrap();
    c.push(&[0.0, 0.0], &[1.0], 0.5).unwrap();
    c.push(&[1.0, 0.0], &[2.0], 0.5).unwrap();
    c
}

fn snapshot(c: &mut L) -> (Vec<f64>, u64, f64) {
    let mut m = [0.0];
    let v = c.predict(&[0.3, 0.2], &mut m).unwrap();
    (c.raw_storage()[..6].to_vec(), v.to_bits(), m[0])
}

#[test]
fn bad_samples_are_refused_and_change_nothing() {
    let mut c = learner(4);
    let before = snapshot(&mut c);
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let cases: [(&[f64], &[f64], f64, CrkrError); 9] = [
        (&[0.1, 0.1], &[1.0], 0.0, CrkrError::NonPositiveCost),
        (&[0.1, 0.1], &[1.0], -1.0, CrkrError::NonPositiveCost),
        (&[0.1, 0.1], &[1.0], nan, CrkrError::NotFinite),
        (&[0.1, 0.1], &[1.0], inf, CrkrError::NotFinite),
        (&[nan, 0.1], &[1.0], 1.0, CrkrError::NotFinite),
        (&[inf, 0.1], &[1.0], 1.0, CrkrError::NotFinite),
        (&[0.1, 0.1], &[nan], 1.0, CrkrError::NotFinite),
        (&[0.1], &[1.0], 1.0, CrkrError::DimensionMismatch),
        (&[0.1, 0.1], &[1.0, 2.0], 1.0, CrkrError::DimensionMismatch),
    ];
    for (s, g, cost, e) in cases {
        assert_eq!(c.push(s, g, cost), Err(e), "push {s:?} {g:?} {cost}");
        assert_eq!(c.insert(s, g, cost), Err(e), "insert {s:?} {g:?} {cost}");
    }
    assert_eq!(c.len(), 2);
    assert_eq!(snapshot(&mut c), before);
}

#[test]
fn bad_queries_and_indices() {
    let mut c = learner(4);
    let mut m = [0.0];
    let mut m2 = [0.0; 2];
    assert_eq!(c.predict(&[0.1], &mut m), Err(CrkrError::DimensionMismatch));
    assert_eq!(
        c.predict(&[0.1, 0.2], &mut m2),
        Err(CrkrError::DimensionMismatch)
    );
    assert_eq!(
        c.predict(&[f64::NAN, 0.2], &mut m),
        Err(CrkrError::NotFinite)
    );
    let mut rng = Rng::new(1);
    assert_eq!(
        c.sample(&[0.1, f64::NEG_INFINITY], &mut rng, &mut m),
        Err(CrkrError::NotFinite)
    );
    assert_eq!(c.remove(2), Err(CrkrError::IndexOutOfRange));
    assert_eq!((c.state(2), c.meta(2), c.cost(2)), (None, None, None));
    assert_eq!(
        (c.state(1), c.meta(1), c.cost(1)),
        (Some(&[1.0, 0.0][..]), Some(&[2.0][..]), Some(0.5))
    );
    assert_eq!(
        c.eviction_choice(&[0.0], 1.0),
        Err(CrkrError::DimensionMismatch)
    );
}

#[test]
fn full_buffer_push_and_reported_evictions() {
    let mut c = learner(2);
    assert_eq!(c.push(&[0.5, 0.5], &[1.0], 0.1), Err(CrkrError::Full));
    // Worse than both neighbours: rejected, counted.
    assert_eq!(c.insert(&[0.5, 0.5], &[1.0], 9.0), Ok(Insertion::Rejected));
    assert_eq!(c.rejections(), 1);
    assert_eq!(
        c.insert(&[0.5, 0.5], &[1.0], 0.1),
        Ok(Insertion::Replaced { evicted: 0 })
    );
    assert_eq!(c.evictions(), 1);
    assert_eq!(c.state(1), Some(&[0.5, 0.5][..]));
}

#[test]
fn bad_configs_and_storage() {
    assert_eq!(
        Config::<f64>::new(&[], 0.5).unwrap_err(),
        CrkrError::BadConfig
    );
    assert_eq!(
        Config::<f64>::new(&[1.0; 17], 0.5).unwrap_err(),
        CrkrError::BadConfig
    );
    assert_eq!(Config::new(&[0.0], 0.5).unwrap_err(), CrkrError::BadConfig);
    assert_eq!(Config::new(&[-1.0], 0.5).unwrap_err(), CrkrError::BadConfig);
    assert_eq!(
        Config::new(&[f64::NAN], 0.5).unwrap_err(),
        CrkrError::BadConfig
    );
    assert_eq!(Config::new(&[1.0], 0.0).unwrap_err(), CrkrError::BadConfig);
    assert_eq!(
        Config::new(&[1.0], f64::INFINITY).unwrap_err(),
        CrkrError::BadConfig
    );
    let ok = Config::new(&[1.0], 0.5).unwrap();
    let len = storage_len(dims(4, 1, 1));
    // The error, and the storage handed back whole.
    let mk = |cap, ds, dg, cfg, n| {
        Crkr::new(vec![0.0; n], dims(cap, ds, dg), cfg).err().map(
            |(e, s): (CrkrError, Vec<f64>)| {
                assert_eq!(s.len(), n);
                e
            },
        )
    };
    assert_eq!(mk(0, 1, 1, ok, len), Some(CrkrError::BadConfig));
    assert_eq!(mk(4, 0, 1, ok, len), Some(CrkrError::BadConfig));
    assert_eq!(mk(4, 1, 0, ok, len), Some(CrkrError::BadConfig));
    assert_eq!(mk(4, 17, 1, ok, len * 10), Some(CrkrError::BadConfig));
    assert_eq!(mk(4, 1, 17, ok, len * 10), Some(CrkrError::BadConfig));
    assert_eq!(mk(4, 1, 1, ok, len - 1), Some(CrkrError::StorageTooSmall));
    assert_eq!(
        mk(usize::MAX, 1, 1, ok, 8),
        Some(CrkrError::StorageTooSmall)
    );
    let mut bad = ok;
    bad.eviction = Eviction::LocalWorst { k: 0 };
    assert_eq!(mk(4, 1, 1, bad, len), Some(CrkrError::BadConfig));
    bad.eviction = Eviction::Cell { width: 0.0 };
    assert_eq!(mk(4, 1, 1, bad, len), Some(CrkrError::BadConfig));
    let mut bad = ok;
    bad.exploration_scale[0] = -1.0;
    assert_eq!(mk(4, 1, 1, bad, len), Some(CrkrError::BadConfig));
    let mut bad = ok;
    bad.prior_mean = Some([f64::NAN; 16]);
    assert_eq!(mk(4, 1, 1, bad, len), Some(CrkrError::BadConfig));
    // A config for other dimensions than the learner's.
    assert_eq!(mk(4, 2, 1, ok, len * 2), Some(CrkrError::DimensionMismatch));
    let two = ok.with_prior(&[1.0, 2.0]).unwrap();
    assert_eq!(mk(4, 1, 1, two, len), Some(CrkrError::DimensionMismatch));
    assert!(mk(4, 1, 2, two, len * 2).is_none());
    // The builders check what they are given.
    assert_eq!(ok.with_prior(&[]).unwrap_err(), CrkrError::BadConfig);
    assert_eq!(ok.with_prior(&[0.0; 17]).unwrap_err(), CrkrError::BadConfig);
    assert_eq!(
        ok.with_prior(&[f64::NAN]).unwrap_err(),
        CrkrError::NotFinite
    );
    assert_eq!(
        ok.with_exploration_scale(&[-1.0]).unwrap_err(),
        CrkrError::BadConfig
    );
    assert_eq!(
        two.with_exploration_scale(&[1.0]).unwrap_err(),
        CrkrError::DimensionMismatch
    );
    // set_config with a bad config leaves the learner alone.
    let mut c = learner(4);
    let before = snapshot(&mut c);
    let mut cfg = *c.config();
    cfg.lambda = -1.0;
    assert_eq!(c.set_config(cfg), Err(CrkrError::BadConfig));
    assert_eq!(snapshot(&mut c), before);
}

#[test]
fn loss_of_positive_definiteness_is_an_error_and_recoverable() {
    // A raw image whose factor disagrees with its samples is accepted by from_raw (only
    // finiteness and a positive diagonal are checked) ...
    let mut c = learner(4);
    let mut raw = c.raw_storage().to_vec();
    raw[0] = f64::NAN;
    let cfg = *c.config();
    assert_eq!(
        Crkr::from_raw(raw.clone(), dims(4, 2, 1), 2, cfg)
            .err()
            .map(|e| e.0),
        Some(CrkrError::NotFinite)
    );
    raw[0] = -1.0;
    assert_eq!(
        Crkr::from_raw(raw.clone(), dims(4, 2, 1), 2, cfg)
            .err()
            .map(|e| e.0),
        Some(CrkrError::NotPositiveDefinite)
    );
    assert_eq!(
        Crkr::from_raw(raw.clone(), dims(4, 2, 1), 5, cfg)
            .err()
            .map(|e| e.0),
        Some(CrkrError::IndexOutOfRange)
    );
    // ... and a tiny diagonal entry makes the next append's pivot negative: refused, unchanged.
    let mut raw = c.raw_storage().to_vec();
    raw[2] = 1e-3; // L[1][1] far too small: then l'l > k(s,s) + lambda c
    let mut broken = Crkr::from_raw(raw, dims(4, 2, 1), 2, cfg).unwrap();
    let before = broken.raw_storage().to_vec();
    assert_eq!(
        broken.push(&[1.0, 0.1], &[0.0], 0.5),
        Err(CrkrError::NotPositiveDefinite)
    );
    assert_eq!(broken.raw_storage()[..6], before[..6]);
    // Recovery: refactorize from the samples.
    broken.refactorize().unwrap();
    let mut m = [0.0];
    let mut m2 = [0.0];
    let v1 = broken.predict(&[0.3, 0.2], &mut m).unwrap();
    let v2 = c.predict(&[0.3, 0.2], &mut m2).unwrap();
    assert!((v1 - v2).abs() < 1e-14 && (m[0] - m2[0]).abs() < 1e-14);
    broken.push(&[1.0, 0.1], &[0.0], 0.5).unwrap();
}

#[test]
fn snapshot_restores_bit_identical_predictions() {
    let mut c = learner(4);
    c.push(&[0.4, -0.3], &[0.5], 0.2).unwrap();
    c.remove(0).unwrap();
    let mut r = Crkr::from_raw(c.raw_storage().to_vec(), c.dims(), c.len(), *c.config()).unwrap();
    let (mut a, mut b) = ([0.0], [0.0]);
    let va = c.predict(&[0.1, 0.9], &mut a).unwrap();
    let vb = r.predict(&[0.1, 0.9], &mut b).unwrap();
    assert_eq!(
        (va.to_bits(), a[0].to_bits()),
        (vb.to_bits(), b[0].to_bits())
    );
}

#[test]
fn empty_learner_falls_back_to_prior_and_samples_are_seeded() {
    let cfg = Config::new(&[0.5], 0.25)
        .and_then(|c| c.with_prior(&[3.0]))
        .and_then(|c| c.with_exploration_scale(&[2.0]))
        .unwrap();
    let d = dims(3, 1, 1);
    let mut c = Crkr::new(vec![0.0; storage_len(d)], d, cfg).unwrap();
    let mut m = [0.0];
    assert_eq!(c.predict(&[7.0], &mut m), Ok(1.25));
    assert_eq!(m[0], 3.0);
    let (mut a, mut b) = ([0.0], [0.0]);
    c.sample(&[7.0], &mut Rng::new(5), &mut a).unwrap();
    c.sample(&[7.0], &mut Rng::new(5), &mut b).unwrap();
    assert_eq!(a, b);
    let z: f64 = Rng::new(5).gaussian();
    assert!((a[0] - (3.0 + 2.0 * 1.25f64.sqrt() * z)).abs() < 1e-12);
}
