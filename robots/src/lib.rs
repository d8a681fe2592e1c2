//! # metaprim-robots
//!
//! Robot models used by the host simulations and by the firmware's safety clamps: joint position
//! and velocity limits, and (per robot) kinematics. `#![no_std]`, no allocation.
//!
//! Layers:
//! - [`Limits`] (this file): closed intervals and the clamp every command passes through.
//! - [`kinematics`]: URDF-convention serial chains ([`JointSpec`], [`Origin`], [`Pose`]) and
//!   forward kinematics generic over [`Real`]; DH tables convert into it exactly.
//! - [`models`]: the paper's four robots as constants ([`BARRETT_WAM`], [`KUKA_KR6_R900_SIXX`],
//!   [`CBI_ARM`], [`BIOROB`]) and the [`Robot`] trait a URDF-loaded arm implements on the host.
//!
//! The safety rule of metaprim lives here: a meta-parameter sent to a robot is clamped to its
//! limits, always ([`Limits::clamp`]).
#![no_std]
#![deny(missing_docs)]

use metaprim_core::Real;

pub mod biorob;
pub mod kinematics;
pub mod models;

pub use biorob::{BiorobThrower, BIOROB_THROWER};
pub use kinematics::{fk_chain, JointSpec, KinematicsError, Origin, Pose};
pub use models::{Robot, RobotModel, BARRETT_WAM, BIOROB, CBI_ARM, KUKA_KR6_R900_SIXX};

/// Closed interval limits for each of `N` values (joint positions, velocities, or any
/// meta-parameter vector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits<T, const N: usize> {
    /// Lower bounds.
    pub lo: [T; N],
    /// Upper bounds.
    pub hi: [T; N],
}

/// Why a limits table is unusable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LimitsError {
    /// A bound is NaN or infinite.
    NotFinite,
    /// A lower bound exceeds its upper bound.
    Inverted,
}

impl core::fmt::Display for LimitsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LimitsError::NotFinite => f.write_str("limit is NaN or infinite"),
            LimitsError::Inverted => f.write_str("lower limit exceeds upper limit"),
        }
    }
}

impl core::error::Error for LimitsError {}

impl<T: Real, const N: usize> Limits<T, N> {
    /// Checked constructor: every bound finite and `lo <= hi`.
    pub fn new(lo: [T; N], hi: [T; N]) -> Result<Self, LimitsError> {
        for i in 0..N {
            if !lo[i].is_finite() || !hi[i].is_finite() {
                return Err(LimitsError::NotFinite);
            }
            if lo[i] > hi[i] {
                return Err(LimitsError::Inverted);
            }
        }
        Ok(Self { lo, hi })
    }

    /// Clamps `v` in place to the limits. A NaN entry is replaced by the midpoint of its range
    /// (a NaN must never reach an actuator). Returns `true` if anything changed.
    pub fn clamp(&self, v: &mut [T; N]) -> bool {
        let mut changed = false;
        for i in 0..N {
            let x = v[i];
            let c = if x.is_finite() {
                x.clamp_to(self.lo[i], self.hi[i])
            } else if x > T::ZERO {
                self.hi[i]
            } else if x < T::ZERO {
                self.lo[i]
            } else {
                (self.lo[i] + self.hi[i]) * T::from_f64(0.5)
            };
            if c != x || x.is_nan() {
                changed = true;
            }
            v[i] = c;
        }
        changed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_bounds_and_nan() {
        let l = Limits::new([-1.0f64, 0.0], [1.0, 2.0]).unwrap();
        let mut v = [3.0, f64::NAN];
        assert!(l.clamp(&mut v));
        assert_eq!(v, [1.0, 1.0]);
        let mut w = [0.5, 1.5];
        assert!(!l.clamp(&mut w));
        let mut inf = [f64::NEG_INFINITY, f64::INFINITY];
        assert!(l.clamp(&mut inf));
        assert_eq!(inf, [-1.0, 2.0]);
        assert_eq!(Limits::new([1.0f64], [0.0]), Err(LimitsError::Inverted));
        assert_eq!(Limits::new([f64::NAN], [0.0]), Err(LimitsError::NotFinite));
    }
}
