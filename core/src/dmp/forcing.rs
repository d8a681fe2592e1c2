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
//! precision while only the ~10-15 bases near the phase need an `exp`.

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
            if a[n] < amin {
                amin = a[n];
            }
        }
        let mut sum = T::ZERO;
        for n in 0..NB {
            let x = a[n] - amin;
            e[n] = if x > self.cutoff { T::ZERO } else { (-x).exp() };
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
            if w == T::ZERO {
                continue;
            }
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
