//! # metaprim-firmware (library part)
//!
//! The board side of metaprim, independent of any target so that the host links it for an
//! in-process loopback: the request handler of the wire protocol ([`handler`]). The safety gate
//! every meta-parameter passes on its way to the actuators is the handler's clamp to the
//! robot's limits (`metaprim_robots::Limits::clamp`).
#![no_std]
#![deny(missing_docs)]

pub mod handler;

pub use handler::{Handler, HandlerError};
