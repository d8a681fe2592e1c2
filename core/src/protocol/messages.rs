//! Every message of the metaprim link. Requests go host -> board, replies board -> host.
//!
//! Append new variants at the end of an enum only: postcard encodes a variant by its index, and
//! the byte-pinning tests fail on any reordering. Any layout change needs a new
//! [`VERSION`](super::VERSION).

use crate::rng::Rng;
use serde::{Deserialize, Serialize};

use super::{CHUNK_BYTES, MAX_BASES, MAX_DIM, MAX_DOFS, MAX_TOKEN, TRAJ_POINTS};

/// A state or meta-parameter vector on the wire (its length is its dimension).
pub type Vector = heapless::Vec<f32, MAX_DIM>;

/// A chunk of snapshot bytes.
pub type Chunk = heapless::Vec<u8, CHUNK_BYTES>;

/// A session token (see [`RequestBody::Hello`]), at most [`MAX_TOKEN`] bytes.
pub type Token = heapless::Vec<u8, MAX_TOKEN>;

/// A request from the host. `seq` numbers requests from 1 upward (wrapping past `u32::MAX` to 1);
/// the board answers a repeated `seq` with the cached reply and refuses an older one
/// ([`WireError::Stale`]); [`RequestBody::Hello`] restarts the numbering.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// Sequence number (never [`SEQ_NONE`](super::SEQ_NONE)).
    pub seq: u32,
    /// What to do.
    pub body: RequestBody,
}

/// What a request asks for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum RequestBody {
    /// Handshake: the host's protocol version. Answered with [`Response::Hello`]. Resets the
    /// board's sequence window; changes nothing else.
    Hello {
        /// The host's [`VERSION`](super::VERSION).
        version: u16,
        /// The shared secret of a networked board (`metaprim link serve --token`), checked by
        /// the server at a session's first Hello (a missing or wrong one is
        /// [`WireError::Unauthorized`]). The firmware handler ignores it: a board on a serial
        /// line is authenticated by whoever can plug into it.
        token: Option<Token>,
    },
    /// (Re)creates the learner with this configuration; it starts empty. Answered with
    /// [`Response::Ok`].
    Configure(LearnerConfig),
    /// Loads the robot's limits for the meta-parameters (one interval per meta dimension).
    /// Every meta-parameter the board hands out or runs is clamped to them.
    LoadLimits {
        /// Lower bounds, `meta_dim` long.
        lo: Vector,
        /// Upper bounds, `meta_dim` long.
        hi: Vector,
    },
    /// Loads the shape of one DoF of the DMP (paper eq. 1-2: the forcing-term weights θ).
    LoadDmp(DmpShape),
    /// Reseeds the board's own random source (used by [`RequestBody::Sample`] without an `rng`).
    Seed {
        /// The seed (`Rng::new(seed)`).
        seed: u64,
    },
    /// Draws meta-parameters γ ~ N(γ̄(s), σ²(s)) for a state (paper eq. 5-6, Algorithm 1).
    /// Answered with [`Response::Sampled`].
    Sample {
        /// The state s, `state_dim` long.
        state: Vector,
        /// The random source to draw from; the reply returns it advanced. `None`: the board's own
        /// source. (A host whose learner shares one stream with its simulation passes it here, so
        /// the board makes exactly the draws an in-process learner would.)
        rng: Option<Rng>,
    },
    /// Reports an episode's outcome offered to the buffer: one observation of the core's
    /// `Crkr::observe` (the forgetting window ages the samples, then the learner inserts
    /// (s, γ, c), Algorithm 1's update), then one step of the samples schedule if configured
    /// ([`LearnerConfig::widths`]; at a choice this request takes the LOO's time). Answered with [`Response::Reported`], or
    /// [`WireError::Refused`] when the buffer's eviction policy rejects the sample (the
    /// observation still counted).
    Report {
        /// State of the episode.
        state: Vector,
        /// Meta-parameters that were run.
        meta: Vector,
        /// Its cost, finite and > 0.
        cost: f32,
    },
    /// The mean policy and its variance at a state, without sampling. Answered with
    /// [`Response::Prediction`].
    Predict {
        /// The state s.
        state: Vector,
    },
    /// Starts a DMP rollout with the given meta-parameters (clamped to the limits first; their
    /// length is the learner's meta dimension). Layout, for a board DMP with `D` DoF (paper
    /// Appendix A): `[T]` (duration only, goals as loaded), `[g_1..g_D, T]` (fixed goal, eq. 2),
    /// or `[g_1..g_D, ġ_1..ġ_D, T]` (goal-velocity variant); start positions as loaded, start at
    /// rest. Answered with [`Response::DmpStarted`]; the trajectory (one point per `dt_s`,
    /// the start included) is then pulled with [`RequestBody::StepDmp`].
    RunDmp {
        /// Meta-parameters of the movement.
        meta: Vector,
        /// Integration step in seconds (explicit Euler), > 0.
        dt_s: f32,
    },
    /// Pulls the next [`TRAJ_POINTS`] points of the running DMP, from step
    /// `step` (which must be the next one not yet streamed). Answered with
    /// [`Response::Trajectory`].
    StepDmp {
        /// First step index wanted.
        step: u32,
    },
    /// Counters. Answered with [`Response::Stats`].
    Stats,
    /// Freezes a snapshot of the learner. Answered with [`Response::SnapshotInfo`]; the bytes
    /// are then read with [`RequestBody::SnapshotChunk`].
    SnapshotBegin,
    /// Reads `CHUNK_BYTES` of the frozen snapshot from `offset`. Answered with [`Response::Chunk`].
    SnapshotChunk {
        /// Byte offset into the snapshot.
        offset: u32,
    },
    /// Starts a restore of `total_bytes`; the current learner is discarded.
    RestoreBegin {
        /// Length of the snapshot to come.
        total_bytes: u32,
    },
    /// Writes snapshot bytes at `offset` (chunks in order).
    RestoreChunk {
        /// Byte offset (must equal the bytes received so far).
        offset: u32,
        /// The bytes.
        bytes: Chunk,
    },
    /// Checks the snapshot's CRC-32 and rebuilds the learner from it. Answered with
    /// [`Response::Restored`].
    RestoreCommit {
        /// CRC-32 of the whole snapshot (as in [`Response::SnapshotInfo`]).
        crc: u32,
    },
    /// Forgets the learner, the limits and the DMP; back to the state after boot (counters too).
    Reset,
    /// An observation the host's acceptance rule did not offer to the buffer (e.g. a shot out
    /// of range): it advances the learner's observation clock and applies the forgetting
    /// window ([`LearnerConfig::max_age`]) without a sample, as the in-process learner does.
    /// Answered with [`Response::Ticked`]. It is also a step of the samples schedule
    /// ([`LearnerConfig::widths`]). A host with neither a window nor a schedule may skip it (it
    /// would change nothing the host can see).
    Tick,
}

/// A reply from the board, for the request with the same `seq` (or [`SEQ_NONE`](super::SEQ_NONE)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reply {
    /// The request's sequence number.
    pub seq: u32,
    /// The answer, or why there is none.
    pub result: Result<Response, WireError>,
}

/// A successful answer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Response {
    /// Handshake answer (also the unprompted announcement after boot, with `seq` 0).
    Hello(Capabilities),
    /// Done, nothing to return.
    Ok,
    /// Sampled meta-parameters.
    Sampled {
        /// γ, clamped to the limits.
        meta: Vector,
        /// σ²(s) of the sampling distribution.
        variance: f32,
        /// Whether the limits changed γ.
        clamped: bool,
        /// The request's random source, advanced (`None` if the board's own was used).
        rng: Option<Rng>,
    },
    /// The report was applied.
    Reported {
        /// How the sample entered the buffer.
        insertion: Insertion,
        /// Samples held now.
        len: u16,
        /// Samples the forgetting window removed before the insertion.
        forgotten: u16,
    },
    /// Mean policy at a state.
    Prediction {
        /// γ̄(s), clamped to the limits.
        mean: Vector,
        /// σ²(s).
        variance: f32,
        /// Whether the limits changed the mean.
        clamped: bool,
    },
    /// A DMP rollout is ready to stream.
    DmpStarted {
        /// Number of trajectory points it will stream.
        steps: u32,
        /// Whether the limits changed the meta-parameters.
        clamped: bool,
    },
    /// Trajectory points from `step`.
    Trajectory {
        /// Index of the first point.
        step: u32,
        /// The points.
        points: heapless::Vec<TrajPoint, TRAJ_POINTS>,
        /// Whether this frame holds the last point.
        done: bool,
    },
    /// Counters.
    Stats(Stats),
    /// A snapshot is frozen.
    SnapshotInfo {
        /// Its length in bytes.
        total_bytes: u32,
        /// Its CRC-32.
        crc: u32,
    },
    /// Snapshot bytes from `offset`.
    Chunk {
        /// Byte offset.
        offset: u32,
        /// The bytes (shorter at the end).
        bytes: Chunk,
    },
    /// The learner was rebuilt from a snapshot.
    Restored {
        /// Samples it holds.
        len: u16,
    },
    /// A [`RequestBody::Tick`] was applied.
    Ticked {
        /// Samples the forgetting window removed.
        forgotten: u16,
        /// Samples held now.
        len: u16,
    },
}

/// Everything that can go wrong, as the board reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum WireError {
    /// The frame was not valid COBS or not a valid message.
    Undecodable,
    /// The frame's CRC-32 did not match its contents.
    CrcMismatch,
    /// The frame was longer than [`MAX_FRAME`](super::MAX_FRAME).
    FrameTooLong,
    /// The host speaks another protocol version; `board` is the board's.
    UnknownVersion {
        /// The board's [`VERSION`](super::VERSION).
        board: u16,
    },
    /// A vector's length does not match the configured dimension (or exceeds the board's).
    WrongDims,
    /// A NaN or infinity where a finite number is required.
    NotFinite,
    /// A cost that is not > 0 (CrKR's weights are 1/cost, paper sec. 2.3).
    NonPositiveCost,
    /// The buffer's eviction policy refused the sample (it was not stored).
    Refused,
    /// The learner's numerics failed (kernel matrix not positive definite).
    NumericFailure,
    /// A request that needs a learner (or DMP) before one was configured (or loaded).
    NotConfigured,
    /// The board does not support this request.
    NotSupported,
    /// A configuration value out of range (bandwidth, λ, capacity, limits).
    BadConfig,
    /// A request out of order or out of range (snapshot offset, restore chunk, DMP step).
    BadRequest,
    /// A sequence number older than the last one applied (a late duplicate): not applied.
    Stale,
    /// The board could not encode its reply (a bug, never expected).
    Internal,
    /// A restored snapshot was written in another snapshot format or protocol version than
    /// the board's ([`SNAPSHOT_FORMAT`](super::SNAPSHOT_FORMAT), [`VERSION`](super::VERSION));
    /// the fields are the snapshot's. Nothing was restored.
    IncompatibleSnapshot {
        /// The snapshot's format.
        format: u16,
        /// The protocol version that wrote it.
        version: u16,
    },
    /// A networked board is serving another session (one at a time); sent with
    /// [`SEQ_NONE`](super::SEQ_NONE) right after connecting, then the connection is closed.
    /// Try again later.
    Busy,
    /// A networked board refused the session: its first request was not a Hello with the
    /// server's token (missing or wrong). The connection is closed after this reply.
    Unauthorized,
}

impl core::fmt::Display for WireError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WireError::Undecodable => f.write_str("undecodable frame"),
            WireError::CrcMismatch => f.write_str("CRC mismatch"),
            WireError::FrameTooLong => f.write_str("frame too long"),
            WireError::UnknownVersion { board } => {
                write!(f, "unknown protocol version (board speaks {board})")
            }
            WireError::WrongDims => f.write_str("wrong dimensions"),
            WireError::NotFinite => f.write_str("NaN or infinite value"),
            WireError::NonPositiveCost => f.write_str("cost must be > 0"),
            WireError::Refused => f.write_str("sample refused by the buffer policy"),
            WireError::NumericFailure => f.write_str("numeric failure (not positive definite)"),
            WireError::NotConfigured => f.write_str("not configured"),
            WireError::NotSupported => f.write_str("not supported by this board"),
            WireError::BadConfig => f.write_str("bad configuration"),
            WireError::BadRequest => f.write_str("request out of order or out of range"),
            WireError::Stale => f.write_str("stale sequence number"),
            WireError::Internal => f.write_str("internal board error"),
            WireError::IncompatibleSnapshot { format, version } => write!(
                f,
                "snapshot of format {format} (protocol {version}); this board reads format {} of \
                 protocol {}",
                super::SNAPSHOT_FORMAT,
                super::VERSION
            ),
            WireError::Busy => {
                f.write_str("the board is busy with another session (one at a time); try later")
            }
            WireError::Unauthorized => f.write_str(
                "unauthorized: the board wants its token in the Hello (set METAPRIM_TOKEN)",
            ),
        }
    }
}

impl core::error::Error for WireError {}

/// The board's scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scalar {
    /// IEEE-754 single precision.
    F32,
    /// IEEE-754 double precision.
    F64,
}

/// What a board offers (answer to the handshake).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Capabilities {
    /// The board's protocol version.
    pub version: u16,
    /// Its scalar.
    pub scalar: Scalar,
    /// Largest sample buffer it can hold.
    pub capacity: u16,
    /// Largest state dimension.
    pub max_state_dim: u8,
    /// Largest meta-parameter dimension.
    pub max_meta_dim: u8,
    /// DMP degrees of freedom (0: no DMP support).
    pub dmp_dofs: u8,
    /// DMP basis functions per DoF.
    pub dmp_bases: u8,
    /// Its [`MAX_FRAME`](super::MAX_FRAME).
    pub max_frame: u16,
    /// Largest buffer capacity for which it runs the samples schedule
    /// ([`LearnerConfig::widths`]; its scratch is sized for this many samples); 0: none.
    pub schedule_capacity: u16,
}

/// Which predictive variance the learner uses (paper sec. 2.3; mirrors the core's CrKR enum).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variance {
    /// σ² = k(s,s) + λ − kᵀ(K+λC)⁻¹k (the paper's text).
    Text,
    /// Algorithm 1's box, without "+ λ".
    Box,
}

/// The sample buffer's eviction policy (mirrors the core's CrKR `Eviction`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Eviction {
    /// Drop the oldest sample.
    Oldest,
    /// Drop the highest-cost sample.
    WorstCost,
    /// Replace the worst of the `k` nearest samples if the new one is cheaper.
    LocalWorst {
        /// Neighbourhood size.
        k: u16,
    },
    /// State cells of `width` bandwidths per dimension.
    Cell {
        /// Cell width in bandwidth units.
        width: f32,
    },
}

/// The learner's configuration (paper sec. 2.3; mirrors the core's CrKR `Config`, see
/// [`convert`](super::convert)). The state dimension is the length of `bandwidths`, the
/// meta-parameter dimension that of `exploration_scale` (protocol 3 dropped the separate
/// `state_dim` and `meta_dim`, which repeated them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnerConfig {
    /// Sample buffer capacity (at most the board's).
    pub capacity: u16,
    /// Gaussian kernel bandwidths, one per state dimension, > 0.
    pub bandwidths: Vector,
    /// Cost regularisation λ > 0.
    pub lambda: f32,
    /// Predictive variance form.
    pub variance: Variance,
    /// Prior mean γ̄₀ (`meta_dim` long) or the literal zero-mean formula.
    pub prior_mean: Option<Vector>,
    /// Multiplier of σ per meta dimension (`meta_dim` long).
    pub exploration_scale: Vector,
    /// Eviction policy when full.
    pub eviction: Eviction,
    /// Forgetting window in observations (the core's `Config::max_age`): samples stored more
    /// than this many observations ([`RequestBody::Report`] or [`RequestBody::Tick`]) ago are
    /// removed before the next one, keeping at least one. `None`: no window.
    pub max_age: Option<u32>,
    /// The samples schedule (the core's [`crate::crkr::widths::Schedule`]): the board
    /// re-chooses `bandwidths` from its own samples during the run, exactly as the host's
    /// in-process learner does. `None`: the bandwidths stay. Needs a capacity of at most the
    /// board's [`Capabilities::schedule_capacity`] (else [`WireError::BadConfig`]).
    pub widths: Option<WidthSchedule>,
}

/// The samples schedule's settings on the wire (see [`crate::crkr::widths`]): the candidates
/// are the core's factors times `ranges`, so only the ranges travel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WidthSchedule {
    /// Episodes before the first choice (1 to [`crate::crkr::widths::MAX_FIRST`]); later
    /// choices at twice, four times, ... that count.
    pub first: u32,
    /// Observations before the episodes start (the demonstrations, which arrive as
    /// [`RequestBody::Report`]s but are not episodes of the schedule).
    pub skip: u16,
    /// State range (high − low) per state dimension, each finite and > 0, `state_dim` long.
    pub ranges: Vector,
}

impl LearnerConfig {
    /// State dimension (the number of bandwidths).
    pub fn state_dim(&self) -> usize {
        self.bandwidths.len()
    }
    /// Meta-parameter dimension (the length of the exploration scale).
    pub fn meta_dim(&self) -> usize {
        self.exploration_scale.len()
    }
}

/// How a reported sample entered the buffer (mirrors the core's CrKR `Insertion`, without the
/// rejection, which is [`WireError::Refused`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Insertion {
    /// Appended (the buffer was not full).
    Appended,
    /// Replaced sample `evicted`.
    Replaced {
        /// Index of the sample it replaced.
        evicted: u16,
    },
}

/// One DoF of a DMP: forcing-term weights θ (paper eq. 2), start and goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DmpShape {
    /// Which DoF (`< MAX_DOFS`).
    pub dof: u8,
    /// Weights θ, one per basis function.
    pub weights: heapless::Vec<f32, MAX_BASES>,
    /// Start position y₀.
    pub start: f32,
    /// Goal g (used when a run's meta-parameters give only the duration).
    pub goal: f32,
}

/// One point of a streamed DMP trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajPoint {
    /// Positions per DoF.
    pub pos: [f32; MAX_DOFS],
    /// Velocities per DoF.
    pub vel: [f32; MAX_DOFS],
}

/// Error counters by kind (what the board saw on the link and in requests).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ErrorCounts {
    /// Undecodable frames.
    pub undecodable: u32,
    /// CRC mismatches.
    pub crc: u32,
    /// Over-long frames.
    pub too_long: u32,
    /// Repeated requests answered from the cache.
    pub duplicates: u32,
    /// Stale requests refused.
    pub stale: u32,
    /// Requests answered with any other error.
    pub rejected: u32,
    /// Errors the board's byte link itself reported (a UART's overrun, framing, parity or noise
    /// error, a failed write), counted by the firmware's board loop (`metaprim_firmware::serve`),
    /// which drops the damaged frame and resynchronises on the next delimiter.
    pub link: u32,
}

/// The board's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Samples held.
    pub len: u16,
    /// Buffer capacity (0: not configured).
    pub capacity: u16,
    /// Samples the learner evicted.
    pub evictions: u64,
    /// Samples the learner refused.
    pub rejections: u64,
    /// Reports applied.
    pub reports: u32,
    /// Samples drawn.
    pub samples: u32,
    /// Link and request errors.
    pub errors: ErrorCounts,
}
