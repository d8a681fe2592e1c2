//! The canonical system (paper eq. 1): the phase `z' = -τ α_z z`, `τ = 1/T`, shared by every DoF.
//!
//! The phase is kept as the *progress* `s = ∫ τ dt` (equal to `t/T` while `T` is constant) and
//! `z = exp(-α_z s)` is its exact solution, so the phase has no integration error whichever
//! integrator steps the transformation system, and a mid-run change of `T` simply changes the
//! rate at which `s` grows: the phase continues from where it is.

use crate::Real;

/// The canonical system's constant `α_z`; maps progress `s` to phase `z` (eq. 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phase<T> {
    /// `α_z` of eq. 1 (`z(T) = exp(-α_z)`).
    pub alpha_z: T,
}

impl<T: Real> Phase<T> {
    /// A phase with decay `α_z` (assumed finite and positive; [`super::DmpConfig::validate`]
    /// checks it).
    pub const fn new(alpha_z: T) -> Self {
        Self { alpha_z }
    }

    /// The phase `z = exp(-α_z s)` at progress `s` (`s = t/T` at constant `T`).
    #[inline]
    pub fn z(&self, progress: T) -> T {
        (-self.alpha_z * progress).exp()
    }

    /// The progress at which the phase equals `z` (inverse of [`Phase::z`]); `z` in (0, 1].
    #[inline]
    pub fn progress(&self, z: T) -> T {
        -z.ln() / self.alpha_z
    }
}
