//! The `nalgebra` feature's views give the slice API's bits and errors (run with
//! `cargo test -p metaprim-core --features nalgebra --test linalg`).
#![cfg(feature = "nalgebra")]

use metaprim_core::crkr::{storage_len, Config, Crkr, CrkrError, Dims};
use metaprim_core::dmp::{Dmp, DmpConfig, Formulation};
use metaprim_core::Rng;
use nalgebra::{SMatrix, Vector2, Vector3};

const DIMS: Dims = Dims {
    capacity: 6,
    state_dim: 2,
    meta_dim: 3,
};

fn learner() -> Crkr<f32, [f32; storage_len(DIMS)]> {
    let cfg = Config::new(&[0.4, 0.7], 0.5)
        .and_then(|c| c.with_prior(&[1.0, -1.0, 0.5]))
        .unwrap();
    Crkr::new([0.0; storage_len(DIMS)], DIMS, cfg).unwrap()
}

#[test]
fn vectors_match_slices_bit_for_bit() {
    let (mut a, mut b) = (learner(), learner());
    let (mut ra, mut rb) = (Rng::new(9), Rng::new(9));
    for k in 0..20 {
        let s = Vector2::new(0.1 * k as f32, (k % 3) as f32);
        let g: Vector3<f32> = a.sample_vector(&s, &mut ra).unwrap();
        let mut h = [0.0f32; 3];
        b.sample(s.as_slice(), &mut rb, &mut h).unwrap();
        assert_eq!(g.as_slice(), &h);
        let cost = 0.1 + g[0] * g[0];
        a.observe_vector(Some((&s, &g, cost))).unwrap();
        b.observe(Some((s.as_slice(), &h, cost))).unwrap();
    }
    assert_eq!(a.raw_storage(), b.raw_storage());
    let q = Vector2::new(0.3, 0.9);
    let (m, v) = a.predict_vector::<2, 3>(&q).unwrap();
    let mut m2 = [0.0f32; 3];
    assert_eq!(v, b.predict(q.as_slice(), &mut m2).unwrap());
    assert_eq!(m.as_slice(), &m2);
    let last = a.len() - 1;
    assert_eq!(
        a.state_vector::<2>(last).unwrap().as_slice(),
        b.state(last).unwrap()
    );
    assert_eq!(
        a.meta_vector::<3>(last).unwrap().as_slice(),
        b.meta(last).unwrap()
    );
}

#[test]
fn wrong_sizes_are_errors_or_none() {
    let mut a = learner();
    let s3 = Vector3::new(0.0f32, 0.0, 0.0);
    assert_eq!(
        a.predict_vector::<3, 3>(&s3).unwrap_err(),
        CrkrError::DimensionMismatch
    );
    assert_eq!(
        a.predict_vector::<2, 2>(&Vector2::zeros()).unwrap_err(),
        CrkrError::DimensionMismatch
    );
    a.observe_vector(Some((&Vector2::zeros(), &s3, 1.0)))
        .unwrap();
    assert_eq!(a.state_vector::<3>(0), None);
    assert_eq!(a.state_vector::<2>(1), None);
    assert!(a.state_vector::<2>(0).is_some());
}

#[test]
fn dmp_weights_as_a_matrix() {
    let w = SMatrix::<f64, 2, 4>::from_fn(|r, c| (r * 4 + c) as f64 - 3.0);
    let d = Dmp::from_weight_matrix(DmpConfig::new(Formulation::FixedGoal), w).unwrap();
    assert_eq!(d.weight_matrix(), w);
    // Column n is basis n's weights for every DoF.
    assert_eq!(d.weights()[1], [w[(0, 1)], w[(1, 1)]]);
}
