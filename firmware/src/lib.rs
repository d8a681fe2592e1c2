//! # metaprim-firmware (library part)
//!
//! The board side of metaprim, independent of any target so that the host links it for an
//! in-process loopback: the request handler of the wire protocol ([`handler`]) and the board
//! loop that serves it over any `embedded-io` UART ([`serve()`], and [`serve_async`] with the
//! feature `async`).
//!
//! A board's firmware is then glue: bring up the clocks and a UART (its HAL's, or a driver that
//! implements `embedded_io::{Read, Write}`), build the handler over static storage, and call
//! `serve(uart, &mut handler)`. The two serving images of this crate do exactly that for QEMU's
//! `mps2-an386` (`src/main.rs`) and `netduinoplus2` (`src/netduino/main.rs`); [`realtime`] adds
//! a DMP stepped at the control rate beside the served learner (the third image,
//! `metaprim-firmware-rt`, `src/rt/main.rs`, in RTIC). The safety gate
//! every meta-parameter passes on its way to the actuators is the handler's clamp to the
//! robot's limits (`metaprim_robots::Limits::clamp`).
#![no_std]
#![deny(missing_docs)]

pub mod handler;
pub mod realtime;
pub mod serve;

pub use handler::{Handler, HandlerError, SCHEDULE_CAPACITY};
#[cfg(feature = "async")]
pub use serve::serve_async;
pub use serve::{serve, LinkStats};
