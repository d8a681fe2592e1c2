//! The layout of a learner snapshot ([`RequestBody::SnapshotBegin`](super::RequestBody) /
//! `RestoreBegin`), shared by the board that writes and reads it and the host that keeps it.
//!
//! Bytes, little-endian: a `u16` header length, the postcard-encoded [`SnapshotHeader`], then
//! the learner's `raw_storage` as `f32` words (the core's `Crkr::raw_storage`: samples, factor,
//! the forgetting window's stamps and clock). The header's first two fields are the format
//! number and the protocol version, so [`snapshot_format`] reads them from any snapshot, also
//! one whose header layout it does not know, and a reader refuses a foreign snapshot with a
//! clear error ([`WireError::IncompatibleSnapshot`](super::WireError)) instead of misreading it.

use serde::{Deserialize, Serialize};

use super::{LearnerConfig, Vector};
use crate::rng::Rng;

/// Format number of the snapshots this code writes and reads. Formats 1 and 2 are the snapshots
/// of protocol versions 1 and 2, whose header began with the protocol version and had no
/// format field (so [`snapshot_format`] reads them as formats 1 and 2); format 3 added the field
/// and the window's words in the storage (protocol 3); format 4 added the samples schedule's
/// position ([`SnapshotHeader::widths`], protocol 4).
pub const SNAPSHOT_FORMAT: u16 = 4;

/// The first part of a snapshot: everything besides the storage words needed to rebuild the
/// learner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotHeader {
    /// [`SNAPSHOT_FORMAT`] of the writer.
    pub format: u16,
    /// Protocol [`VERSION`](super::VERSION) of the writer.
    pub version: u16,
    /// The learner's configuration.
    pub config: LearnerConfig,
    /// Samples held.
    pub len: u16,
    /// The board's own random source.
    pub rng: Rng,
    /// Where the samples schedule is, if the configuration has one
    /// ([`LearnerConfig::widths`](super::LearnerConfig)).
    pub widths: Option<WidthPosition>,
}

/// A samples schedule's position in a snapshot (the core's
/// [`crate::crkr::widths::Position`]). The storage words were factorised with `chosen` when
/// it is given, else with the configuration's bandwidths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WidthPosition {
    /// Observations still to skip.
    pub skip: u32,
    /// Episodes seen.
    pub seen: u64,
    /// Episode count of the next choice.
    pub next: u64,
    /// The widths chosen last (`state_dim` long), if any.
    pub chosen: Option<Vector>,
}

/// The (format, protocol version) a snapshot says it has. `None` if the bytes are too short or
/// do not start with varints. Works for every format so far: from format 3 on, the header's
/// first two fields; formats 1 and 2 (protocols 1 and 2) began with their protocol version,
/// which is also their format number, so both numbers are that first field.
pub fn snapshot_format(snapshot: &[u8]) -> Option<(u16, u16)> {
    let (hl, rest) = snapshot.split_first_chunk::<2>()?;
    let header = rest.get(..u16::from_le_bytes(*hl) as usize)?;
    let (format, rest) = postcard::take_from_bytes::<u16>(header).ok()?;
    if format < 3 {
        return Some((format, format));
    }
    let (version, _) = postcard::take_from_bytes::<u16>(rest).ok()?;
    Some((format, version))
}
