//! The Gaussian kernel of CrKR (paper sec. 2.3) with one bandwidth per state dimension:
//! k(a, b) = exp(−½ Σ_d ((a_d − b_d) / h_d)²), amplitude 1, so k(s, s) = 1.
//!
//! The same scaled squared distance Σ_d ((a_d − b_d) / h_d)² ranks neighbours for the local
//! eviction policies, so "near" means the same thing to the regression and to the buffer.

use crate::Real;

/// Scaled squared distance Σ_d ((a_d − b_d) / h_d)² over the first `h.len()` dimensions.
///
/// Assumes `a`, `b` and `h` have the same length and `h_d > 0` (checked by the config).
#[inline]
pub(crate) fn scaled_sq_dist<T: Real>(a: &[T], b: &[T], h: &[T]) -> T {
    let mut acc = T::ZERO;
    for ((&x, &y), &w) in a.iter().zip(b).zip(h) {
        let u = (x - y) / w;
        acc += u * u;
    }
    acc
}

/// Gaussian kernel k(a, b) = exp(−½ Σ_d ((a_d − b_d) / h_d)²).
///
/// Finite inputs give a value in [0, 1]; a distance that overflows to +∞ gives 0, not NaN.
#[inline]
pub(crate) fn gaussian<T: Real>(a: &[T], b: &[T], h: &[T]) -> T {
    let half = T::from_f64(0.5);
    (-(half * scaled_sq_dist(a, b, h))).kernel_exp()
}

/// The kernel vector out_j = k(states_j, state) for the n = `out.len()` samples stored row-major
/// in `states` (n × ds, ds = `state.len()`).
#[inline]
pub(crate) fn vector<T: Real>(states: &[T], state: &[T], h: &[T], out: &mut [T]) {
    let ds = state.len();
    if ds == 0 {
        return; // no state dimension: the learner refuses it; here it only avoids a panic path
    }
    for (yj, sj) in out.iter_mut().zip(states.chunks_exact(ds)) {
        *yj = gaussian(sj, state, h);
    }
}

/// k(s, s) of the Gaussian kernel: its amplitude, 1.
#[inline]
pub(crate) fn self_similarity<T: Real>() -> T {
    T::ONE
}
