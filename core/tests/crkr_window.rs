//! The forgetting window of [`Crkr::observe`] against a straightforward recompute: a shadow list
//! of samples with `u64` birth stamps, aged with the rule written out plainly (clock += 1 per
//! observation; while more than one sample is held and the oldest is older than the window,
//! drop it; then insert). The eviction policy's decision comes from the learner's reported
//! `Insertion` (its own tests check it); what is checked here is which samples the window
//! keeps, their stamps, the clock, and that the learner's factor still matches its samples.

use metaprim_core::crkr::{
    storage_len, Config, Crkr, CrkrError, Dims, Eviction, Insertion, Observed,
};
use proptest::prelude::*;

const DS: usize = 2;
const DG: usize = 1;

#[derive(Clone, Debug)]
struct Obs {
    s: [f64; DS],
    g: f64,
    c: f64,
    offered: bool,
}

fn obs_strategy() -> impl Strategy<Value = Obs> {
    (
        prop::array::uniform2(-1.0f64..1.0),
        -2.0f64..2.0,
        0.05f64..2.0,
        prop::bool::weighted(0.7),
    )
        .prop_map(|(s, g, c, offered)| Obs { s, g, c, offered })
}

fn learner(cap: usize, eviction: Eviction<f64>, max_age: Option<u32>) -> Crkr<f64, Vec<f64>> {
    let cfg = Config::new(&[0.4, 0.6], 0.5)
        .unwrap()
        .with_eviction(eviction)
        .with_max_age(max_age);
    let dims = Dims {
        capacity: cap,
        state_dim: DS,
        meta_dim: DG,
    };
    Crkr::new(vec![0.0; storage_len(dims)], dims, cfg).unwrap()
}

/// Runs `obs` through a learner and the shadow; checks after every observation.
fn run(obs: &[Obs], cap: usize, eviction: Eviction<f64>, max_age: Option<u32>) {
    let mut c = learner(cap, eviction, max_age);
    // (state, meta, cost, born) in insertion order; the clock as a u64 that never wraps.
    let mut shadow: Vec<([f64; DS], f64, f64, u64)> = Vec::new();
    let mut clock = 0u64;
    c.push(&[0.0, 0.0], &[1.0], 1.0).unwrap();
    shadow.push(([0.0, 0.0], 1.0, 1.0, 0));
    for (k, o) in obs.iter().enumerate() {
        clock += 1;
        let mut forgotten = 0;
        if let Some(a) = max_age {
            while shadow.len() > 1 && clock - shadow[0].3 > u64::from(a) {
                shadow.remove(0);
                forgotten += 1;
            }
        }
        let got = c
            .observe(o.offered.then_some((&o.s[..], &[o.g][..], o.c)))
            .unwrap();
        assert_eq!(got.forgotten, forgotten, "observation {k}");
        match (o.offered, got.insertion) {
            (false, None) => {}
            (true, Some(Insertion::Appended)) => {
                assert!(shadow.len() < cap);
                shadow.push((o.s, o.g, o.c, clock));
            }
            (true, Some(Insertion::Replaced { evicted })) => {
                assert_eq!(shadow.len(), cap);
                shadow.remove(evicted);
                shadow.push((o.s, o.g, o.c, clock));
            }
            (true, Some(Insertion::Rejected)) => assert_eq!(shadow.len(), cap),
            other => panic!("observation {k}: {other:?}"),
        }
        assert_eq!(u64::from(c.clock()), clock);
        assert_eq!(c.len(), shadow.len(), "observation {k}");
        for (i, (s, g, cost, born)) in shadow.iter().enumerate() {
            assert_eq!(c.state(i), Some(&s[..]));
            assert_eq!(c.meta(i), Some(&[*g][..]));
            assert_eq!(c.cost(i), Some(*cost));
            let b = u64::from(c.birth(i).unwrap());
            match max_age {
                // A lone survivor older than the window is kept exactly a + 1 old (it may still
                // be there, at index 0, when a new sample has just been appended).
                Some(a) if clock - born > u64::from(a) => {
                    assert_eq!(i, 0);
                    assert_eq!(clock - b, u64::from(a) + 1)
                }
                _ => assert_eq!(b, *born),
            }
        }
    }
    // The incrementally updated factor still matches its samples.
    let q = [0.1, -0.2];
    let mut m1 = [0.0];
    let v1 = c.predict(&q, &mut m1).unwrap();
    let mut fresh = learner(cap, eviction, max_age);
    for (s, g, cost, _) in &shadow {
        fresh.push(s, &[*g], *cost).unwrap();
    }
    let mut m2 = [0.0];
    let v2 = fresh.predict(&q, &mut m2).unwrap();
    assert!((m1[0] - m2[0]).abs() < 1e-9 && (v1 - v2).abs() < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn window_matches_the_plain_rule(
        obs in prop::collection::vec(obs_strategy(), 1..250),
        age in 0u32..20,
        cap in 1usize..12,
    ) {
        run(&obs, cap, Eviction::LocalWorst { k: 3 }, Some(age));
        run(&obs, cap, Eviction::Oldest, Some(age));
        run(&obs, cap, Eviction::Cell { width: 1.0 }, Some(age));
        run(&obs, cap, Eviction::WorstCost, None);
    }
}

/// Observations not offered to the buffer age the samples too; the last one is kept.
#[test]
fn unoffered_observations_count_and_one_sample_stays() {
    let mut c = learner(8, Eviction::Oldest, Some(2));
    c.push(&[0.0, 0.0], &[1.0], 1.0).unwrap();
    c.observe(Some((&[0.5, 0.5], &[2.0], 1.0))).unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(
        c.observe(None).unwrap(),
        Observed {
            forgotten: 0,
            insertion: None
        }
    );
    // Clock 3: the initial sample (born 0) is 3 > 2 old.
    assert_eq!(c.observe(None).unwrap().forgotten, 1);
    for _ in 0..100 {
        assert_eq!(c.observe(None).unwrap().forgotten, 0);
    }
    assert_eq!(c.len(), 1);
    assert_eq!(c.state(0), Some(&[0.5, 0.5][..]));
    assert_eq!(c.clock(), 103);
    assert_eq!(c.birth(0), Some(103 - 3));
}

/// A bad offered sample changes nothing, not even the clock.
#[test]
fn a_refused_observation_changes_nothing() {
    let mut c = learner(4, Eviction::Oldest, Some(1));
    c.push(&[0.0, 0.0], &[1.0], 1.0).unwrap();
    let e = c.observe(Some((&[f64::NAN, 0.0], &[1.0], 1.0)));
    assert_eq!(e, Err(CrkrError::NotFinite));
    assert_eq!(
        c.observe(Some((&[0.0], &[1.0], 1.0))),
        Err(CrkrError::DimensionMismatch)
    );
    assert_eq!(
        c.observe(Some((&[0.0, 0.0], &[1.0], -1.0))),
        Err(CrkrError::NonPositiveCost)
    );
    assert_eq!(c.clock(), 0);
    assert_eq!(c.len(), 1);
}

/// The clock and stamps travel in `raw_storage`; `from_raw` keeps them and refuses words that
/// no observation writes.
#[test]
fn raw_storage_carries_the_window() {
    let mut c = learner(4, Eviction::Oldest, Some(5));
    c.push(&[0.0, 0.0], &[1.0], 1.0).unwrap();
    for k in 0..9 {
        let s = [0.1 * k as f64, -0.1];
        c.observe((k % 3 != 0).then_some((&s[..], &[0.5][..], 0.7)))
            .unwrap();
    }
    let raw = c.raw_storage().to_vec();
    let r = Crkr::from_raw(raw.clone(), c.dims(), c.len(), *c.config()).unwrap();
    assert_eq!(r.clock(), c.clock());
    for i in 0..c.len() {
        assert_eq!(r.birth(i), c.birth(i));
    }
    // Break one word of the clock (the last two words of the image).
    let mut bad = raw.clone();
    let n = bad.len();
    bad[n - 1] = 0.5;
    assert_eq!(
        Crkr::from_raw(bad, c.dims(), c.len(), *c.config())
            .err()
            .map(|e| e.0),
        Some(CrkrError::BadConfig)
    );
    let mut bad = raw;
    bad[n - 2] = 65536.0;
    assert_eq!(
        Crkr::from_raw(bad, c.dims(), c.len(), *c.config())
            .err()
            .map(|e| e.0),
        Some(CrkrError::BadConfig)
    );
}
