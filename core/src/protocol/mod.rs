//! # The wire protocol between a host and a metaprim board
//!
//! One place for every type that crosses the link (habit 9 of the style guide): the host and the
//! firmware import the same enums, so they cannot drift apart.
//!
//! Layers, bottom up:
//! - [`frame`]: a frame is `COBS(postcard(message) ++ CRC-32(postcard(message)))` followed by the
//!   delimiter `0x00`. COBS removes every zero byte from the body, so the delimiter resynchronises
//!   a receiver after any loss or corruption; the CRC-32 (ISO-HDLC, the Ethernet/zlib polynomial,
//!   little-endian on the wire) rejects a corrupted frame. No frame is longer than [`MAX_FRAME`].
//! - [`messages`]: the serde messages. Every [`Request`] carries a sequence number; the board
//!   answers a repeated sequence number with the identical cached [`Reply`] and never applies a
//!   request twice. A [`RequestBody::Hello`] exchanges [`VERSION`] and the board's
//!   [`Capabilities`].
//! - [`endpoints`]: each request type paired with its reply type (a typed client's view).
//! - [`convert`]: every mapping between the core's CrKR types and the wire's.
//! - [`snapshot`]: the header of a learner snapshot and its format number.
//!
//! # A frame, both ways
//! ```
//! use metaprim_core::protocol::{decode, encode, FrameDecoder, Request, RequestBody, MAX_FRAME, VERSION};
//!
//! let hello = Request { seq: 1, body: RequestBody::Hello { version: VERSION, token: None } };
//! let mut frame = [0u8; MAX_FRAME];
//! let n = encode(&hello, &mut frame)?; // COBS body + CRC, then the 0x00 delimiter
//! assert_eq!(frame[n - 1], 0);
//! // A receiver feeds bytes one at a time; a whole frame comes out at the delimiter.
//! let mut rx = FrameDecoder::new();
//! let mut got = None;
//! for &b in &frame[..n] {
//!     if let Some(body) = rx.push(b) {
//!         got = Some(decode::<Request>(body?)?);
//!     }
//! }
//! assert_eq!(got, Some(hello));
//! # Ok::<(), metaprim_core::protocol::FrameError>(())
//! ```
//!
//! The scalar on the wire is `f32` (the board's scalar). Everything here is `no_std` and
//! allocation-free: bounded vectors are `heapless::Vec`s with the capacities given below.
//!
//! The encoding is pinned by tests (`core/tests/protocol_bytes.rs`): changing a message's layout
//! changes bytes those tests hold, and must come with a new [`VERSION`].

pub mod convert;
pub mod endpoints;
pub mod frame;
pub mod messages;
pub mod snapshot;

pub use frame::{decode, decode_with_crc, encode, FrameDecoder, FrameError};
pub use messages::*;
pub use snapshot::{snapshot_format, SnapshotHeader, WidthPosition, SNAPSHOT_FORMAT};

/// Protocol version exchanged in the hello handshake. A board refuses every other version with
/// [`WireError::UnknownVersion`].
///
/// History: 1 = first release (DMP requests answered `NotSupported`); 2 = `RunDmp` carries the
/// integration step `dt_s` and the DMP requests are served; 3 = the forgetting window:
/// `LearnerConfig` gains `max_age` and loses `state_dim`/`meta_dim` (the lengths of
/// `bandwidths`/`exploration_scale`), `Reported` gains `forgotten`, new `Tick`/`Ticked`, and
/// snapshots start with a format number ([`SNAPSHOT_FORMAT`], refused otherwise with
/// [`WireError::IncompatibleSnapshot`]). Still 3 (unreleased): `Hello` gains the session
/// `token`, `WireError` gains `Busy` and `Unauthorized` (issue 16). 4 = the samples schedule on
/// the board: `LearnerConfig` gains `widths` ([`WidthSchedule`]: the core's
/// [`crate::crkr::widths`] re-chooses the kernel widths during a run), `Capabilities` gains
/// `schedule_capacity`, and snapshots (format 4) carry the schedule's position and chosen widths.
/// 5 = the same frames, but the board's samples schedule takes a re-choice only when it predicts
/// 10 % better than the widths in use (issue 27.6): a version-4 board would choose other widths
/// than this host's in-process learner, so the handshake refuses it instead of letting the
/// files differ.
pub const VERSION: u16 = 5;

/// Largest frame on the wire in bytes, delimiter included. Receivers discard longer frames
/// (reported as [`FrameError::TooLong`]).
pub const MAX_FRAME: usize = 320;

/// Largest postcard-encoded message in bytes (before the CRC and COBS). Chosen so that
/// `MAX_MESSAGE + 4` CRC bytes + COBS overhead (1 byte per 254, plus 1) + the delimiter fit
/// [`MAX_FRAME`]; a test checks that every message at its largest fits.
pub const MAX_MESSAGE: usize = 300;

/// Largest state or meta-parameter dimension the protocol carries (matches the core's CrKR
/// limits `MAX_STATE_DIM` / `MAX_META_DIM`).
pub const MAX_DIM: usize = 16;

/// Largest number of degrees of freedom of a DMP on the wire.
pub const MAX_DOFS: usize = 7;

/// Largest number of basis functions per DoF of a DMP on the wire.
pub const MAX_BASES: usize = 25;

/// Largest session token in bytes ([`Token`], in [`RequestBody::Hello`]).
pub const MAX_TOKEN: usize = 64;

/// Bytes of a snapshot or restore chunk.
pub const CHUNK_BYTES: usize = 128;

/// Trajectory points per streamed DMP frame.
pub const TRAJ_POINTS: usize = 3;

/// Sequence number the board uses for replies it cannot attribute to a request (an undecodable
/// or corrupted frame) and for its unprompted announcement. Hosts number requests from 1.
pub const SEQ_NONE: u32 = 0;
