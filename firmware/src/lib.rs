//! # metaprim-firmware (library part)
//!
//! The board side of metaprim, independent of any target so that the host links it for an
//! in-process loopback. This first version holds the safety gate every meta-parameter passes on
//! its way to the actuators, and the request handler of the wire protocol ([`handler`]).
#![no_std]
#![deny(missing_docs)]

pub mod handler;

pub use handler::{Handler, HandlerError};

use metaprim_core::Real;
use metaprim_robots::Limits;

/// Clamps meta-parameters to the robot's limits before anything runs them. Returns whether a
/// value was changed, so that a reply can say it clamped.
pub fn safety_clamp<T: Real, const N: usize>(limits: &Limits<T, N>, meta: &mut [T; N]) -> bool {
    limits.clamp(meta)
}
