//! The forcing term (paper eq. 3) `f(z) = Σ_n ψ_n(z) θ_n z` with normalized Gaussian weighting
//! functions (eq. 4) `ψ_n = exp(-h_n (z − c_n)²) / Σ_m exp(-h_m (z − c_m)²)`.
//!
//! Placement rule (see also the [`super`] docs): centres evenly spaced in time, mapped to phase,
//! `c_n = exp(-α_z n/(NB−1))`; widths from neighbour overlap, `h_n = −ln(overlap)/(c_n − c_{n+1})²`
//! (the last basis uses `c_{NB−2} − c_{NB−1}`).
//!
//! Evaluation cost: the exponent is shifted by its minimum over the bases before `exp` (the
//! normalization cancels the shift, so the result is unchanged), and terms whose shifted exponent
//! exceeds [`Bases::cutoff`] (`−ln ε + 4`: 40 at f64, 20 at f32) are taken as zero: each is below
//! `e⁻⁴ ε` of the largest term (which is 1 after the shift), so the sum is unchanged at working
//! precision. The exponentials use a branch-free inlined kernel for f32/f64 (see `exp_neg`),
//! within 2 ulp of `exp` and identical on host and board.

use super::{DmpError, Phase};
use crate::Real;

/// The `NB` Gaussian weighting functions of eq. 4 (centres `c_n`, widths `h_n`) in phase space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bases<T, const NB: usize> {
    centres: [T; NB],
    widths: [T; NB],
    cutoff: T,
}

impl<T: Real, const NB: usize> Bases<T, NB> {
    /// Places `NB ≥ 2` bases by the rule in the module docs for phase decay `phase.alpha_z` and
    /// neighbour overlap `overlap` in (0, 1). Errors: `NB < 2` or out-of-range constants
    /// ([`DmpError::InvalidConfig`]).
    pub fn new(phase: Phase<T>, overlap: T) -> Result<Self, DmpError> {
        if NB < 2
            || !(phase.alpha_z.is_finite() && phase.alpha_z > T::ZERO)
            || !(overlap > T::ZERO && overlap < T::ONE)
        {
            return Err(DmpError::InvalidConfig);
        }
        let mut centres = [T::ZERO; NB];
        let last = T::from_usize(NB - 1);
        for (n, c) in centres.iter_mut().enumerate() {
            *c = phase.z(T::from_usize(n) / last);
        }
        let k = -overlap.ln();
        let mut widths = [T::ZERO; NB];
        for n in 0..NB {
            let d = if n + 1 < NB {
                centres[n] - centres[n + 1]
            } else {
                centres[n - 1] - centres[n]
            };
            widths[n] = k / (d * d);
            if !widths[n].is_finite() {
                return Err(DmpError::InvalidConfig);
            }
        }
        let cutoff = -T::EPSILON.ln() + T::from_f64(4.0);
        Ok(Self {
            centres,
            widths,
            cutoff,
        })
    }

    /// The centres `c_n` in phase (decreasing from 1 to `exp(-α_z)`).
    pub fn centres(&self) -> &[T; NB] {
        &self.centres
    }

    /// The widths `h_n`.
    pub fn widths(&self) -> &[T; NB] {
        &self.widths
    }

    /// Shifted exponents beyond this are dropped (see the module docs).
    pub fn cutoff(&self) -> T {
        self.cutoff
    }

    /// The unnormalized Gaussians `exp(-h_n (z − c_n)²)` (the weights of locally weighted
    /// regression, [`super::fit`]).
    #[inline]
    pub fn gaussians(&self, z: T) -> [T; NB] {
        let mut out = [T::ZERO; NB];
        for n in 0..NB {
            let d = z - self.centres[n];
            out[n] = (-self.widths[n] * d * d).exp();
        }
        out
    }

    /// The normalized weighting functions `ψ_n(z)` of eq. 4 (they sum to 1).
    pub fn psi(&self, z: T) -> [T; NB] {
        let mut e = [T::ZERO; NB];
        let sum = self.shifted(z, &mut e);
        let inv = T::ONE / sum;
        for v in e.iter_mut() {
            *v *= inv;
        }
        e
    }

    /// Writes `exp(-(a_n − min a))` (or 0 beyond the cutoff) into `e` and returns their sum
    /// (≥ 1), with `a_n = h_n (z − c_n)²`.
    #[inline(always)]
    fn shifted(&self, z: T, e: &mut [T; NB]) -> T {
        let mut a = [T::ZERO; NB];
        let mut amin = T::MAX;
        for n in 0..NB {
            let d = z - self.centres[n];
            a[n] = self.widths[n] * d * d;
            amin = if a[n] < amin { a[n] } else { amin };
        }
        for v in a.iter_mut() {
            let x = *v - amin;
            *v = if x > self.cutoff { self.cutoff } else { x };
        }
        exp_neg(&a, e);
        let mut sum = T::ZERO;
        for n in 0..NB {
            if a[n] >= self.cutoff {
                e[n] = T::ZERO;
            }
            sum += e[n];
        }
        sum
    }

    /// The forcing term of eq. 3 for every DoF, `f_d(z) = z Σ_n ψ_n(z) θ_{n,d}`, with the
    /// weights stored basis-major (`theta[n][d]`).
    #[inline]
    pub fn forcing<const DOF: usize>(&self, z: T, theta: &[[T; DOF]; NB]) -> [T; DOF] {
        let mut e = [T::ZERO; NB];
        let sum = self.shifted(z, &mut e);
        let mut acc = [T::ZERO; DOF];
        for n in 0..NB {
            let w = e[n];
            for d in 0..DOF {
                acc[d] += w * theta[n][d];
            }
        }
        let scale = z / sum;
        for v in acc.iter_mut() {
            *v *= scale;
        }
        acc
    }
}

/// `out[n] = exp(-x[n])` for `x[n]` in `[0, cutoff]` (`cutoff` ≤ 40 at f64, ≤ 20 at f32).
///
/// For `f32` and `f64` this is an inlined, branch-free kernel (Cody-Waite reduction by ln 2, a
/// Taylor polynomial of degree 13 (f64) or 7 (f32) on `|r| ≤ ln2/2`, and the power of two built
/// from the bits of the rounded multiple): within 2 ulp of `exp`, and bit-identical on every
/// target because it uses only IEEE `+ − ×` in a fixed order. Other scalars use [`Real::exp`].
#[inline(always)]
fn exp_neg<T: Real, const NB: usize>(x: &[T; NB], out: &mut [T; NB]) {
    use core::any::Any;
    let xa = x as &dyn Any;
    let oa = out as &mut dyn Any;
    if let (Some(x), Some(o)) = (
        xa.downcast_ref::<[f64; NB]>(),
        oa.downcast_mut::<[f64; NB]>(),
    ) {
        for n in 0..NB {
            o[n] = exp_neg_f64(x[n]);
        }
        return;
    }
    let oa = out as &mut dyn Any;
    if let (Some(x), Some(o)) = (
        xa.downcast_ref::<[f32; NB]>(),
        oa.downcast_mut::<[f32; NB]>(),
    ) {
        for n in 0..NB {
            o[n] = exp_neg_f32(x[n]);
        }
        return;
    }
    for n in 0..NB {
        out[n] = (-x[n]).exp();
    }
}

/// `exp(-x)`, `x` in `[0, 700]`.
#[inline(always)]
fn exp_neg_f64(x: f64) -> f64 {
    const LOG2E: f64 = core::f64::consts::LOG2_E;
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 6.93147180369123816490e-01
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.90821492927058770002e-10
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵², rounds to an integer
    let y = -x;
    let t = y * LOG2E + SHIFT;
    let k = t - SHIFT;
    let r = (y - k * LN2_HI) - k * LN2_LO;
    // Taylor coefficients 1/n!, n = 13 down to 0.
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // The low 12 bits of t's mantissa hold k (two's complement): 2^k from its bits.
    let scale = f64::from_bits((t.to_bits() << 52).wrapping_add(1023u64 << 52));
    p * scale
}

/// `exp(-x)`, `x` in `[0, 80]`.
#[inline(always)]
fn exp_neg_f32(x: f32) -> f32 {
    const LOG2E: f32 = core::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const SHIFT: f32 = 12_582_912.0; // 1.5 · 2²³
    let y = -x;
    let t = y * LOG2E + SHIFT;
    let k = t - SHIFT;
    let r = (y - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let scale = f32::from_bits((t.to_bits() << 23).wrapping_add(127u32 << 23));
    p * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_libm() {
        let mut worst64 = 0.0f64;
        let mut worst32 = 0.0f64;
        for i in 0..=400_000 {
            let x = i as f64 * 1e-4; // [0, 40]
            let e = libm::exp(-x);
            worst64 = worst64.max(((exp_neg_f64(x) - e) / e).abs());
            if x <= 20.0 {
                let xf = x as f32;
                let ef = libm::exp(-(xf as f64));
                worst32 = worst32.max(((exp_neg_f32(xf) as f64 - ef) / ef).abs());
            }
        }
        assert!(worst64 < 4.0 * f64::EPSILON, "{worst64:e}");
        assert!(worst32 < 4.0 * f32::EPSILON as f64, "{worst32:e}");
    }
}
