//! The board's request handler: bytes in, bytes out.
//!
//! [`Handler`] owns the CrKR learner (f32, over storage the caller provides), the DMP
//! ([`DMP_DOFS`] DoF, [`DMP_BASES`] bases per DoF, integrated with explicit Euler and streamed
//! [`TRAJ_POINTS`](metaprim_core::protocol::TRAJ_POINTS) points per frame), the robot's limits for the meta-parameters and the board's
//! random source. It is target-independent: the
//! Cortex-M4F image feeds it UART bytes, the host's loopback feeds it bytes in-process.
//!
//! Guarantees:
//! - Never panics on any input and never blocks: [`Handler::receive`] only consumes the bytes it
//!   is given and answers each complete frame with exactly one reply frame (empty frames get
//!   none).
//! - Exactly-once: a request whose sequence number and CRC equal the last applied one is answered
//!   with the cached reply bytes and not applied again; an older sequence number is refused
//!   ([`WireError::Stale`]). `Hello` restarts the numbering.
//! - Safety: every meta-parameter it hands out ([`Response::Sampled`], [`Response::Prediction`])
//!   or runs is clamped to the loaded limits ([`metaprim_robots::Limits::clamp`]), and the reply
//!   says whether it clamped. Without limits those requests answer [`WireError::NotConfigured`].
//!
//! The samples schedule ([`LearnerConfig::widths`], the core's [`crkr::widths`]): after each
//! observation (`Report`, `Tick`) the handler takes one step of it, so the board re-chooses its
//! kernel widths with the code and at the episodes of the host's in-process learner. Its
//! scratch is part of the caller's storage ([`Handler::storage_len`]), sized for at most
//! [`SCHEDULE_CAPACITY`] samples; a configuration with a schedule and a larger capacity is
//! refused ([`WireError::BadConfig`]; the board says its limit in
//! [`Capabilities::schedule_capacity`]).
//!
//! Snapshot format ([`metaprim_core::protocol::snapshot`]): `u16` header length, the
//! postcard-encoded [`SnapshotHeader`] (starting with
//! [`SNAPSHOT_FORMAT`](metaprim_core::protocol::SNAPSHOT_FORMAT) and [`VERSION`]),
//! then the learner's `raw_storage` as `f32` words. Restoring it gives bit-identical
//! predictions and forgetting (the core's `Crkr::from_raw`); a snapshot of another format or
//! protocol version is refused with [`WireError::IncompatibleSnapshot`]. Limits are not part of
//! a snapshot: they stay as loaded across a restore, and a host reloads them after a `Reset`.
//!
//! Layout: this module is the session (framing, sequence numbers, the reply cache, dispatch);
//! `learner` serves the CrKR requests (configure, limits, sample, predict, report, tick),
//! `dmp` the DMP requests (load, run, step), `snapshot` snapshot and restore.

mod dmp;
mod learner;
mod snapshot;

pub use dmp::{meta_params, DMP_BASES, DMP_DOFS, DMP_MAX_STEPS};
pub use metaprim_core::protocol::SnapshotHeader;

use metaprim_core::crkr::widths::{self, Schedule};
use metaprim_core::crkr::{self, Crkr};
use metaprim_core::protocol::{
    decode_with_crc, encode, Capabilities, ErrorCounts, FrameDecoder, FrameError, LearnerConfig,
    Reply, Request, RequestBody, Response, Scalar, Stats, WireError, MAX_DIM, MAX_FRAME, SEQ_NONE,
    VERSION,
};
use metaprim_core::Rng;
use metaprim_robots::Limits;

use dmp::{DmpShapes, Rollout};
use snapshot::Restore;

/// Largest buffer capacity for which a handler runs the samples schedule: its scratch
/// ([`widths::scratch_len`], 2m² + 18m bytes at f32: 27 104 B at 112) must fit the netduinoplus2's
/// 96 KiB RAM budget beside the learner's storage at the board's capacity 128 (BENCHMARKS.md,
/// "Firmware"). The cannon's default capacity is 100.
pub const SCHEDULE_CAPACITY: usize = 112;

/// Why a handler could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum HandlerError {
    /// Capacity 0 or above `u16::MAX`, or a dimension 0 or above the core's limits.
    BadConfiguration,
    /// The storage is shorter than [`Handler::storage_len`].
    StorageTooSmall,
}

impl core::fmt::Display for HandlerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            HandlerError::BadConfiguration => "bad board configuration (capacity or dimensions)",
            HandlerError::StorageTooSmall => "storage shorter than Handler::storage_len",
        })
    }
}

impl core::error::Error for HandlerError {}

// No allocator to box the learner; the handler exists once per board.
#[allow(clippy::large_enum_variant)]
enum Slot<'a> {
    Empty(&'a mut [f32]),
    Ready(Crkr<f32, &'a mut [f32]>, LearnerConfig),
}

/// The board's request handler (see the module docs). `'a` is the lifetime of the storage.
pub struct Handler<'a> {
    slot: Slot<'a>,
    /// The samples schedule's scratch (after the learner's part of the storage).
    scratch: &'a mut [f32],
    /// The configured learner's samples schedule, if any.
    schedule: Option<Schedule<f32>>,
    capacity: usize,
    max_state_dim: usize,
    max_meta_dim: usize,
    rng: Rng,
    limits: Option<(usize, Limits<f32, MAX_DIM>)>,
    decoder: FrameDecoder,
    last: Option<(u32, u32)>,
    cache: [u8; MAX_FRAME],
    cache_len: usize,
    snapshot: Option<(u32, u32)>,
    restore: Option<Restore>,
    shapes: DmpShapes,
    rollout: Option<Rollout>,
    reports: u32,
    samples: u32,
    errors: ErrorCounts,
}

pub(super) fn finite(v: &[f32]) -> Result<(), WireError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(WireError::NotFinite)
    }
}

pub(super) fn padded(v: &[f32], fill: f32) -> [f32; MAX_DIM] {
    let mut out = [fill; MAX_DIM];
    out.iter_mut().zip(v).for_each(|(o, &x)| *o = x);
    out
}

impl<'a> Handler<'a> {
    /// Words of f32 storage the handler needs for a board configuration: the learner's buffer,
    /// factor and scratch ([`crkr::storage_len`] at the largest dimensions), then the samples
    /// schedule's scratch ([`widths::scratch_len`] at [`Handler::schedule_capacity`]).
    pub const fn storage_len(capacity: usize, max_state_dim: usize, max_meta_dim: usize) -> usize {
        Self::learner_len(capacity, max_state_dim, max_meta_dim)
            .saturating_add(widths::scratch_len(Self::schedule_capacity(capacity)))
    }

    /// The learner's part of [`Handler::storage_len`].
    const fn learner_len(capacity: usize, max_state_dim: usize, max_meta_dim: usize) -> usize {
        crkr::storage_len(crkr::Dims {
            capacity,
            state_dim: max_state_dim,
            meta_dim: max_meta_dim,
        })
    }

    /// Largest capacity for which a board of `capacity` samples runs the samples schedule:
    /// the smaller of `capacity` and [`SCHEDULE_CAPACITY`].
    pub const fn schedule_capacity(capacity: usize) -> usize {
        if capacity < SCHEDULE_CAPACITY {
            capacity
        } else {
            SCHEDULE_CAPACITY
        }
    }

    /// Built in place over caller-provided storage (a `static mut` array on the board), so no
    /// large stack temporary exists. `seed` seeds the board's own random source.
    pub fn new(
        storage: &'a mut [f32],
        capacity: usize,
        max_state_dim: usize,
        max_meta_dim: usize,
        seed: u64,
    ) -> Result<Self, HandlerError> {
        if capacity == 0
            || capacity > u16::MAX as usize
            || max_state_dim == 0
            || max_state_dim > crkr::MAX_STATE_DIM.min(MAX_DIM)
            || max_meta_dim == 0
            || max_meta_dim > crkr::MAX_META_DIM.min(MAX_DIM)
        {
            return Err(HandlerError::BadConfiguration);
        }
        if storage.len() < Self::storage_len(capacity, max_state_dim, max_meta_dim) {
            return Err(HandlerError::StorageTooSmall);
        }
        let (storage, scratch) =
            storage.split_at_mut(Self::learner_len(capacity, max_state_dim, max_meta_dim));
        Ok(Self {
            slot: Slot::Empty(storage),
            scratch,
            schedule: None,
            capacity,
            max_state_dim,
            max_meta_dim,
            rng: Rng::new(seed),
            limits: None,
            decoder: FrameDecoder::new(),
            last: None,
            cache: [0; MAX_FRAME],
            cache_len: 0,
            snapshot: None,
            restore: None,
            shapes: DmpShapes::new(),
            rollout: None,
            reports: 0,
            samples: 0,
            errors: ErrorCounts::default(),
        })
    }

    /// What this board offers.
    pub fn capabilities(&self) -> Capabilities {
        Capabilities {
            version: VERSION,
            scalar: Scalar::F32,
            capacity: self.capacity as u16,
            max_state_dim: self.max_state_dim as u8,
            max_meta_dim: self.max_meta_dim as u8,
            dmp_dofs: DMP_DOFS as u8,
            dmp_bases: DMP_BASES as u8,
            max_frame: MAX_FRAME as u16,
            schedule_capacity: Self::schedule_capacity(self.capacity) as u16,
        }
    }

    /// Frame sent unprompted after boot (the host waits for it before talking): a
    /// [`Response::Hello`] with sequence number [`SEQ_NONE`].
    pub fn announce(&mut self, tx: &mut impl FnMut(&[u8])) {
        let reply = Reply {
            seq: SEQ_NONE,
            result: Ok(Response::Hello(self.capabilities())),
        };
        let mut buf = [0u8; MAX_FRAME];
        if let Some(frame) = encode(&reply, &mut buf).ok().and_then(|n| buf.get(..n)) {
            tx(frame);
        }
    }

    /// Forgets a partial frame collected so far: for a transport whose byte stream restarts
    /// (a new TCP connection to `metaprim link serve`), so one client's cut-off frame cannot
    /// corrupt the next client's first one. Nothing else changes (the learner, the limits and
    /// the sequence window stay; the next `Hello` restarts the numbering).
    pub fn reset_link(&mut self) {
        self.decoder.clear();
    }

    /// Consumes any bytes from the link; for each complete frame, writes one encoded reply
    /// frame (COBS, 0x00-terminated) through `tx`.
    pub fn receive(&mut self, bytes: &[u8], tx: &mut impl FnMut(&[u8])) {
        for &b in bytes {
            let decoded = match self.decoder.push(b) {
                None => continue,
                Some(Err(FrameError::Empty)) => continue,
                Some(Err(e)) => Err(e),
                Some(Ok(body)) => decode_with_crc::<Request>(body),
            };
            match decoded {
                Ok((req, crc)) => self.on_request(req, crc, tx),
                Err(e) => {
                    let we = match e {
                        FrameError::TooLong => {
                            self.errors.too_long = self.errors.too_long.wrapping_add(1);
                            WireError::FrameTooLong
                        }
                        FrameError::Crc => {
                            self.errors.crc = self.errors.crc.wrapping_add(1);
                            WireError::CrcMismatch
                        }
                        _ => {
                            self.errors.undecodable = self.errors.undecodable.wrapping_add(1);
                            WireError::Undecodable
                        }
                    };
                    self.send(SEQ_NONE, Err(we), tx);
                }
            }
        }
    }

    /// The link under the handler reported an error (a UART's overrun, framing, parity or noise
    /// error; a failed write): counts it in [`Stats`]' `errors.link` and drops the frame being
    /// collected, whose bytes may be damaged. The board loop ([`crate::serve()`]) calls this and
    /// skips to the next frame delimiter itself.
    pub fn link_error(&mut self) {
        self.errors.link = self.errors.link.wrapping_add(1);
        self.decoder.clear();
    }

    /// Encodes and sends a reply that is not cached.
    fn send(&mut self, seq: u32, result: Result<Response, WireError>, tx: &mut impl FnMut(&[u8])) {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(&Reply { seq, result }, &mut buf)
            .or_else(|_| {
                encode(
                    &Reply {
                        seq,
                        result: Err(WireError::Internal),
                    },
                    &mut buf,
                )
            })
            .unwrap_or(0);
        tx(buf.get(..n).unwrap_or_default());
    }

    fn on_request(&mut self, req: Request, crc: u32, tx: &mut impl FnMut(&[u8])) {
        let is_hello = matches!(req.body, RequestBody::Hello { .. });
        if !is_hello {
            if let Some((last_seq, last_crc)) = self.last {
                if req.seq == last_seq && crc == last_crc {
                    self.errors.duplicates = self.errors.duplicates.wrapping_add(1);
                    tx(self.cache.get(..self.cache_len).unwrap_or_default());
                    return;
                }
                if (req.seq.wrapping_sub(last_seq) as i32) <= 0 {
                    self.errors.stale = self.errors.stale.wrapping_add(1);
                    self.send(req.seq, Err(WireError::Stale), tx);
                    return;
                }
            }
        }
        if req.seq == SEQ_NONE {
            self.errors.rejected = self.errors.rejected.wrapping_add(1);
            self.send(req.seq, Err(WireError::BadRequest), tx);
            return;
        }
        let result = self.apply(req.body);
        if result.is_err() {
            self.errors.rejected = self.errors.rejected.wrapping_add(1);
        }
        let reply = Reply {
            seq: req.seq,
            result,
        };
        let n = encode(&reply, &mut self.cache)
            .or_else(|_| {
                encode(
                    &Reply {
                        seq: req.seq,
                        result: Err(WireError::Internal),
                    },
                    &mut self.cache,
                )
            })
            .unwrap_or(0);
        self.cache_len = n;
        self.last = Some((req.seq, crc));
        tx(self.cache.get(..n).unwrap_or_default());
    }

    /// Applies one request (exactly once).
    fn apply(&mut self, body: RequestBody) -> Result<Response, WireError> {
        let mutates = !matches!(
            body,
            RequestBody::Hello { .. }
                | RequestBody::Predict { .. }
                | RequestBody::Stats
                | RequestBody::SnapshotBegin
                | RequestBody::SnapshotChunk { .. }
                | RequestBody::RunDmp { .. }
                | RequestBody::StepDmp { .. }
        );
        if mutates {
            self.snapshot = None;
        }
        if !matches!(
            body,
            RequestBody::RestoreChunk { .. } | RequestBody::RestoreCommit { .. }
        ) {
            self.restore = None;
        }
        match body {
            // The token is not the handler's business: a board on a serial line has no
            // network to guard, and `metaprim link serve` checks it before any byte of a
            // session reaches the handler.
            RequestBody::Hello { version, .. } => {
                if version != VERSION {
                    return Err(WireError::UnknownVersion { board: VERSION });
                }
                Ok(Response::Hello(self.capabilities()))
            }
            RequestBody::Configure(c) => self.configure(c),
            RequestBody::LoadLimits { lo, hi } => self.load_limits(&lo, &hi),
            RequestBody::LoadDmp(shape) => self.load_dmp(&shape),
            RequestBody::RunDmp { meta, dt_s } => self.run_dmp(&meta, dt_s),
            RequestBody::StepDmp { step } => self.step_dmp(step),
            RequestBody::Seed { seed } => {
                self.rng = Rng::new(seed);
                Ok(Response::Ok)
            }
            RequestBody::Sample { state, rng } => self.sample(&state, rng),
            RequestBody::Report { state, meta, cost } => self.report(&state, &meta, cost),
            RequestBody::Predict { state } => self.predict(&state),
            RequestBody::Stats => Ok(Response::Stats(self.stats())),
            RequestBody::SnapshotBegin => self.snapshot_begin(),
            RequestBody::SnapshotChunk { offset } => self.snapshot_chunk(offset),
            RequestBody::RestoreBegin { total_bytes } => self.restore_begin(total_bytes),
            RequestBody::RestoreChunk { offset, bytes } => self.restore_chunk(offset, &bytes),
            RequestBody::RestoreCommit { crc } => self.restore_commit(crc),
            RequestBody::Tick => self.tick(),
            RequestBody::Reset => {
                self.discard_learner();
                self.shapes.loaded = 0;
                self.rollout = None;
                self.limits = None;
                self.reports = 0;
                self.samples = 0;
                self.errors = ErrorCounts::default();
                Ok(Response::Ok)
            }
        }
    }

    /// The board's counters.
    pub fn stats(&self) -> Stats {
        let (len, capacity, evictions, rejections) = match &self.slot {
            Slot::Ready(l, _) => (
                l.len() as u16,
                l.capacity() as u16,
                l.evictions(),
                l.rejections(),
            ),
            Slot::Empty(_) => (0, 0, 0, 0),
        };
        Stats {
            len,
            capacity,
            evictions,
            rejections,
            reports: self.reports,
            samples: self.samples,
            errors: self.errors,
        }
    }

    /// Drops the learner, keeping its storage.
    fn discard_learner(&mut self) {
        self.schedule = None;
        let slot = core::mem::replace(&mut self.slot, Slot::Empty(&mut []));
        self.slot = match slot {
            Slot::Ready(l, _) => Slot::Empty(l.into_storage()),
            empty => empty,
        };
    }

    fn take_storage(&mut self) -> &'a mut [f32] {
        self.discard_learner();
        match core::mem::replace(&mut self.slot, Slot::Empty(&mut [])) {
            Slot::Empty(s) => s,
            Slot::Ready(..) => &mut [], // unreachable: discard_learner emptied the slot
        }
    }
}
