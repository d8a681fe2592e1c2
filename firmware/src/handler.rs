//! The board's request handler: bytes in, bytes out.
//!
//! [`Handler`] owns the CrKR learner (f32, over storage the caller provides), the DMP
//! ([`DMP_DOFS`] DoF, [`DMP_BASES`] bases per DoF, integrated with explicit Euler and streamed
//! [`TRAJ_POINTS`] points per frame), the robot's limits for the meta-parameters and the board's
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
//! Snapshot format ([`metaprim_core::protocol::snapshot`]): `u16` header length, the
//! postcard-encoded [`SnapshotHeader`] (starting with [`SNAPSHOT_FORMAT`] and [`VERSION`]),
//! then the learner's `raw_storage` as `f32` words. Restoring it gives bit-identical
//! predictions and forgetting (the core's `Crkr::from_raw`); a snapshot of another format or
//! protocol version is refused with [`WireError::IncompatibleSnapshot`]. Limits are not part of
//! a snapshot: they stay as loaded across a restore, and a host reloads them after a `Reset`.

use metaprim_core::crkr::{self, Crkr};
use metaprim_core::dmp::{Dmp, DmpConfig, DmpError, DmpState, Formulation, Integrator, MetaParams};
use metaprim_core::protocol::frame::CRC32;
pub use metaprim_core::protocol::SnapshotHeader;
use metaprim_core::protocol::{
    decode_with_crc, encode, snapshot_format, Capabilities, Chunk, ErrorCounts, FrameDecoder,
    FrameError, Insertion, LearnerConfig, Reply, Request, RequestBody, Response, Scalar, Stats,
    TrajPoint, Vector, WireError, CHUNK_BYTES, MAX_DIM, MAX_FRAME, SEQ_NONE, SNAPSHOT_FORMAT,
    TRAJ_POINTS, VERSION,
};
use metaprim_core::Rng;
use metaprim_robots::Limits;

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

/// Degrees of freedom of the board's DMP.
pub const DMP_DOFS: usize = metaprim_core::protocol::MAX_DOFS;
/// Basis functions per DoF of the board's DMP.
pub const DMP_BASES: usize = metaprim_core::protocol::MAX_BASES;
/// Longest DMP rollout in points.
pub const DMP_MAX_STEPS: u32 = 1_000_000;

/// The loaded DMP shape (paper eq. 2-3): weights θ per basis and DoF, start and goal per DoF.
struct DmpShapes {
    weights: [[f32; DMP_DOFS]; DMP_BASES],
    start: [f32; DMP_DOFS],
    goal: [f32; DMP_DOFS],
    loaded: u8,
}

/// A DMP rollout being streamed.
struct Rollout {
    dmp: Dmp<f32, DMP_DOFS, DMP_BASES>,
    state: DmpState<f32, DMP_DOFS>,
    dt_s: f32,
    next: u32,
    total: u32,
}

/// Largest encoded [`SnapshotHeader`].
const HEADER_MAX: usize = 320;

// No allocator to box the learner; the handler exists once per board.
#[allow(clippy::large_enum_variant)]
enum Slot<'a> {
    Empty(&'a mut [f32]),
    Ready(Crkr<f32, &'a mut [f32]>, LearnerConfig),
}

struct Restore {
    total: usize,
    received: usize,
    header_len: usize,
    header: [u8; HEADER_MAX],
}

/// The board's request handler (see the module docs). `'a` is the lifetime of the storage.
pub struct Handler<'a> {
    slot: Slot<'a>,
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

use metaprim_core::protocol::convert::{crkr_error_to_wire as map_crkr, to_core_config};

fn map_dmp(e: DmpError) -> WireError {
    match e {
        DmpError::NonFinite => WireError::NotFinite,
        DmpError::Diverged => WireError::NumericFailure,
        DmpError::NonPositiveStep | DmpError::NonPositiveDuration => WireError::BadRequest,
        DmpError::InvalidConfig | DmpError::GoalVelocityNeedsMovingGoal => WireError::BadConfig,
        _ => WireError::Internal,
    }
}

fn finite(v: &[f32]) -> Result<(), WireError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(WireError::NotFinite)
    }
}

fn padded(v: &[f32], fill: f32) -> [f32; MAX_DIM] {
    let mut out = [fill; MAX_DIM];
    out[..v.len()].copy_from_slice(v);
    out
}

impl<'a> Handler<'a> {
    /// Words of f32 storage the handler needs for a board configuration (the learner's buffer,
    /// factor and scratch: `Crkr::storage_len`).
    pub const fn storage_len(capacity: usize, max_state_dim: usize, max_meta_dim: usize) -> usize {
        Crkr::<f32, &mut [f32]>::storage_len(capacity, max_state_dim, max_meta_dim)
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
        Ok(Self {
            slot: Slot::Empty(storage),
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
            shapes: DmpShapes {
                weights: [[0.0; DMP_DOFS]; DMP_BASES],
                start: [0.0; DMP_DOFS],
                goal: [0.0; DMP_DOFS],
                loaded: 0,
            },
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
        if let Ok(n) = encode(&reply, &mut buf) {
            tx(&buf[..n]);
        }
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
        tx(&buf[..n]);
    }

    fn on_request(&mut self, req: Request, crc: u32, tx: &mut impl FnMut(&[u8])) {
        let is_hello = matches!(req.body, RequestBody::Hello { .. });
        if !is_hello {
            if let Some((last_seq, last_crc)) = self.last {
                if req.seq == last_seq && crc == last_crc {
                    self.errors.duplicates = self.errors.duplicates.wrapping_add(1);
                    tx(&self.cache[..self.cache_len]);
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
        tx(&self.cache[..n]);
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
            RequestBody::Hello { version } => {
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

    fn check_config_dims(&self, c: &LearnerConfig) -> Result<(), WireError> {
        let (ds, dg) = (c.state_dim(), c.meta_dim());
        if ds == 0 || dg == 0 || ds > self.max_state_dim || dg > self.max_meta_dim {
            return Err(WireError::WrongDims);
        }
        if c.capacity == 0 || c.capacity as usize > self.capacity {
            return Err(WireError::BadConfig);
        }
        Ok(())
    }

    fn configure(&mut self, c: LearnerConfig) -> Result<Response, WireError> {
        self.check_config_dims(&c)?;
        let cfg = to_core_config(&c)?;
        let storage = self.take_storage();
        let (cap, ds, dg) = (c.capacity as usize, c.state_dim(), c.meta_dim());
        // Try on a reborrow first: `Crkr::new` consumes its storage even when it fails.
        if let Err(e) = Crkr::new(&mut storage[..], cap, ds, dg, cfg) {
            self.slot = Slot::Empty(storage);
            return Err(map_crkr(e));
        }
        match Crkr::new(storage, cap, ds, dg, cfg) {
            Ok(l) => {
                if self.limits.is_some_and(|(n, _)| n != dg) {
                    self.limits = None;
                }
                self.slot = Slot::Ready(l, c);
                Ok(Response::Ok)
            }
            Err(e) => Err(map_crkr(e)), // unreachable: the trial above succeeded
        }
    }

    fn meta_dim(&self) -> Option<usize> {
        match &self.slot {
            Slot::Ready(l, _) => Some(l.meta_dim()),
            Slot::Empty(_) => None,
        }
    }

    fn load_limits(&mut self, lo: &[f32], hi: &[f32]) -> Result<Response, WireError> {
        let dg = self.meta_dim().ok_or(WireError::NotConfigured)?;
        if lo.len() != dg || hi.len() != dg {
            return Err(WireError::WrongDims);
        }
        finite(lo)?;
        finite(hi)?;
        let l = Limits::new(padded(lo, 0.0), padded(hi, 0.0)).map_err(|_| WireError::BadConfig)?;
        self.limits = Some((dg, l));
        Ok(Response::Ok)
    }

    /// Clamps `v` (the first `meta_dim` entries of a padded array) to the limits.
    fn clamp(&self, v: &mut [f32; MAX_DIM], dg: usize) -> Result<bool, WireError> {
        let (n, limits) = self.limits.as_ref().ok_or(WireError::NotConfigured)?;
        if *n != dg {
            return Err(WireError::NotConfigured);
        }
        Ok(limits.clamp(v))
    }

    fn learner(&mut self) -> Result<&mut Crkr<f32, &'a mut [f32]>, WireError> {
        match &mut self.slot {
            Slot::Ready(l, _) => Ok(l),
            Slot::Empty(_) => Err(WireError::NotConfigured),
        }
    }

    fn check_state(&mut self, state: &[f32]) -> Result<usize, WireError> {
        let l = self.learner()?;
        if state.len() != l.state_dim() {
            return Err(WireError::WrongDims);
        }
        finite(state)?;
        Ok(l.meta_dim())
    }

    fn sample(&mut self, state: &[f32], rng: Option<Rng>) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if self.limits.is_none_or(|(n, _)| n != dg) {
            return Err(WireError::NotConfigured);
        }
        let mut out = [0.0f32; MAX_DIM];
        // Draw from the host's stream if it sent one, else from the board's own.
        let (mut r, host) = match rng {
            Some(r) => (r, true),
            None => (core::mem::replace(&mut self.rng, Rng::new(0)), false),
        };
        let res = self
            .learner()
            .and_then(|l| l.sample(state, &mut r, &mut out[..dg]).map_err(map_crkr));
        let rng = if host {
            Some(r)
        } else {
            self.rng = r;
            None
        };
        let variance = res?;
        let clamped = self.clamp(&mut out, dg)?;
        self.samples = self.samples.wrapping_add(1);
        let meta = Vector::from_slice(&out[..dg]).map_err(|_| WireError::Internal)?;
        Ok(Response::Sampled {
            meta,
            variance,
            clamped,
            rng,
        })
    }

    fn predict(&mut self, state: &[f32]) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if self.limits.is_none_or(|(n, _)| n != dg) {
            return Err(WireError::NotConfigured);
        }
        let mut out = [0.0f32; MAX_DIM];
        let variance = self
            .learner()?
            .predict(state, &mut out[..dg])
            .map_err(map_crkr)?;
        let clamped = self.clamp(&mut out, dg)?;
        let mean = Vector::from_slice(&out[..dg]).map_err(|_| WireError::Internal)?;
        Ok(Response::Prediction {
            mean,
            variance,
            clamped,
        })
    }

    fn report(&mut self, state: &[f32], meta: &[f32], cost: f32) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if meta.len() != dg {
            return Err(WireError::WrongDims);
        }
        finite(meta)?;
        if !cost.is_finite() {
            return Err(WireError::NotFinite);
        }
        if cost <= 0.0 {
            return Err(WireError::NonPositiveCost);
        }
        let l = self.learner()?;
        // The core's observation step, as the host's in-process learner takes it (forgetting
        // window, then the insertion).
        let obs = l.observe(Some((state, meta, cost))).map_err(map_crkr)?;
        let len = l.len() as u16;
        let forgotten = obs.forgotten as u16;
        self.reports = self.reports.wrapping_add(1);
        match obs.insertion.unwrap_or(crkr::Insertion::Rejected) {
            crkr::Insertion::Appended => Ok(Response::Reported {
                insertion: Insertion::Appended,
                len,
                forgotten,
            }),
            crkr::Insertion::Replaced { evicted } => Ok(Response::Reported {
                insertion: Insertion::Replaced {
                    evicted: evicted as u16,
                },
                len,
                forgotten,
            }),
            _ => Err(WireError::Refused),
        }
    }

    /// An observation not offered to the buffer: the core's `observe(None)`.
    fn tick(&mut self) -> Result<Response, WireError> {
        let l = self.learner()?;
        let obs = l.observe(None).map_err(map_crkr)?;
        Ok(Response::Ticked {
            forgotten: obs.forgotten as u16,
            len: l.len() as u16,
        })
    }

    fn load_dmp(
        &mut self,
        shape: &metaprim_core::protocol::DmpShape,
    ) -> Result<Response, WireError> {
        let d = shape.dof as usize;
        if d >= DMP_DOFS || shape.weights.len() != DMP_BASES {
            return Err(WireError::WrongDims);
        }
        finite(&shape.weights)?;
        finite(&[shape.start, shape.goal])?;
        for (n, w) in shape.weights.iter().enumerate() {
            self.shapes.weights[n][d] = *w;
        }
        self.shapes.start[d] = shape.start;
        self.shapes.goal[d] = shape.goal;
        self.shapes.loaded |= 1 << d;
        self.rollout = None;
        Ok(Response::Ok)
    }

    /// Starts a rollout: clamps the meta-parameters, maps them to the DMP's (see
    /// [`RequestBody::RunDmp`]) and integrates lazily as points are pulled.
    fn run_dmp(&mut self, meta: &[f32], dt_s: f32) -> Result<Response, WireError> {
        self.rollout = None;
        if self.shapes.loaded != (1u8 << DMP_DOFS) - 1 {
            return Err(WireError::NotConfigured);
        }
        let dg = self.meta_dim().ok_or(WireError::NotConfigured)?;
        if meta.len() != dg {
            return Err(WireError::WrongDims);
        }
        let (goal_at, vel_at) = match dg {
            1 => (None, None),
            n if n == DMP_DOFS + 1 => (Some(0), None),
            n if n == 2 * DMP_DOFS + 1 => (Some(0), Some(DMP_DOFS)),
            _ => return Err(WireError::WrongDims),
        };
        finite(meta)?;
        finite(&[dt_s])?;
        if dt_s <= 0.0 {
            return Err(WireError::BadRequest);
        }
        let mut m = padded(meta, 0.0);
        let clamped = self.clamp(&mut m, dg)?;
        let mut params = MetaParams::new(self.shapes.start, self.shapes.goal, m[dg - 1]);
        if let Some(g) = goal_at {
            params.goal.copy_from_slice(&m[g..g + DMP_DOFS]);
        }
        let formulation = match vel_at {
            Some(v) => {
                params.goal_velocity.copy_from_slice(&m[v..v + DMP_DOFS]);
                Formulation::MovingGoal
            }
            None => Formulation::FixedGoal,
        };
        let dmp =
            Dmp::from_weights(DmpConfig::new(formulation), self.shapes.weights).map_err(map_dmp)?;
        let state = dmp.begin(&params).map_err(map_dmp)?;
        let steps = libm::ceilf(params.duration_s / dt_s);
        // Also refuses a NaN step count (cannot happen: both operands are finite and dt > 0).
        if steps.is_nan() || steps >= DMP_MAX_STEPS as f32 {
            return Err(WireError::BadRequest);
        }
        let total = steps as u32 + 1;
        self.rollout = Some(Rollout {
            dmp,
            state,
            dt_s,
            next: 0,
            total,
        });
        Ok(Response::DmpStarted {
            steps: total,
            clamped,
        })
    }

    fn step_dmp(&mut self, step: u32) -> Result<Response, WireError> {
        let r = self.rollout.as_mut().ok_or(WireError::NotConfigured)?;
        if step != r.next || step >= r.total {
            return Err(WireError::BadRequest);
        }
        let mut points = heapless::Vec::<TrajPoint, TRAJ_POINTS>::new();
        while r.next < r.total && !points.is_full() {
            if r.next > 0 {
                if let Err(e) = r.dmp.step(&mut r.state, r.dt_s, Integrator::Euler) {
                    self.rollout = None;
                    return Err(map_dmp(e));
                }
            }
            let p = TrajPoint {
                pos: *r.state.position(),
                vel: *r.state.velocity(),
            };
            let _ = points.push(p);
            r.next += 1;
        }
        Ok(Response::Trajectory {
            step,
            points,
            done: r.next >= r.total,
        })
    }

    /// Encodes the snapshot header into `buf`; returns its length.
    fn header(&self, buf: &mut [u8; HEADER_MAX]) -> Result<(usize, usize), WireError> {
        let Slot::Ready(l, c) = &self.slot else {
            return Err(WireError::NotConfigured);
        };
        let h = SnapshotHeader {
            format: SNAPSHOT_FORMAT,
            version: VERSION,
            config: c.clone(),
            len: l.len() as u16,
            rng: self.rng.clone(),
        };
        let n = postcard::to_slice(&h, &mut buf[..])
            .map_err(|_| WireError::Internal)?
            .len();
        Ok((n, l.raw_storage().len()))
    }

    /// Byte `i` of the snapshot (header of length `hn` in `hbuf`).
    fn snapshot_byte(&self, hbuf: &[u8], hn: usize, i: usize) -> u8 {
        if i < 2 {
            return (hn as u16).to_le_bytes()[i];
        }
        let i = i - 2;
        if i < hn {
            return hbuf[i];
        }
        let i = i - hn;
        match &self.slot {
            Slot::Ready(l, _) => l
                .raw_storage()
                .get(i / 4)
                .map(|w| w.to_le_bytes()[i % 4])
                .unwrap_or(0),
            Slot::Empty(_) => 0,
        }
    }

    fn snapshot_begin(&mut self) -> Result<Response, WireError> {
        let mut hbuf = [0u8; HEADER_MAX];
        let (hn, words) = self.header(&mut hbuf)?;
        let total = 2 + hn + 4 * words;
        let mut d = CRC32.digest();
        d.update(&(hn as u16).to_le_bytes());
        d.update(&hbuf[..hn]);
        if let Slot::Ready(l, _) = &self.slot {
            for w in l.raw_storage() {
                d.update(&w.to_le_bytes());
            }
        }
        let crc = d.finalize();
        let total = u32::try_from(total).map_err(|_| WireError::Internal)?;
        self.snapshot = Some((total, crc));
        Ok(Response::SnapshotInfo {
            total_bytes: total,
            crc,
        })
    }

    fn snapshot_chunk(&mut self, offset: u32) -> Result<Response, WireError> {
        let (total, _) = self.snapshot.ok_or(WireError::BadRequest)?;
        if offset > total {
            return Err(WireError::BadRequest);
        }
        let mut hbuf = [0u8; HEADER_MAX];
        let (hn, _) = self.header(&mut hbuf)?;
        let end = (offset as usize + CHUNK_BYTES).min(total as usize);
        let mut bytes = Chunk::new();
        for i in offset as usize..end {
            let _ = bytes.push(self.snapshot_byte(&hbuf, hn, i));
        }
        Ok(Response::Chunk { offset, bytes })
    }

    fn restore_begin(&mut self, total: u32) -> Result<Response, WireError> {
        let max_words = Self::storage_len(self.capacity, self.max_state_dim, self.max_meta_dim);
        if (total as usize) < 2 || total as usize > 2 + HEADER_MAX + 4 * max_words {
            return Err(WireError::BadRequest);
        }
        self.discard_learner();
        self.restore = Some(Restore {
            total: total as usize,
            received: 0,
            header_len: 0,
            header: [0; HEADER_MAX],
        });
        Ok(Response::Ok)
    }

    fn restore_chunk(&mut self, offset: u32, bytes: &[u8]) -> Result<Response, WireError> {
        let mut r = self.restore.take().ok_or(WireError::BadRequest)?;
        if offset as usize != r.received || r.received + bytes.len() > r.total {
            return Err(WireError::BadRequest); // restore aborted: r dropped
        }
        let Slot::Empty(storage) = &mut self.slot else {
            return Err(WireError::BadRequest);
        };
        for &b in bytes {
            let i = r.received;
            if i < 2 {
                let mut hl = (r.header_len as u16).to_le_bytes();
                hl[i] = b;
                r.header_len = u16::from_le_bytes(hl) as usize;
            } else if i - 2 < r.header_len {
                if r.header_len > HEADER_MAX {
                    return Err(WireError::BadRequest);
                }
                r.header[i - 2] = b;
            } else {
                let j = i - 2 - r.header_len;
                let Some(w) = storage.get_mut(j / 4) else {
                    return Err(WireError::BadRequest);
                };
                let mut wb = w.to_le_bytes();
                wb[j % 4] = b;
                *w = f32::from_le_bytes(wb);
            }
            r.received += 1;
        }
        self.restore = Some(r);
        Ok(Response::Ok)
    }

    fn restore_commit(&mut self, crc: u32) -> Result<Response, WireError> {
        let r = self.restore.take().ok_or(WireError::BadRequest)?;
        if r.received != r.total || r.header_len > HEADER_MAX || r.total < 2 + r.header_len {
            return Err(WireError::BadRequest);
        }
        // The CRC first (over the bytes as received, whatever they say), then the format, then
        // the header: a foreign snapshot is named as such, never misread.
        let body = r.total - 2 - r.header_len;
        let mut d = CRC32.digest();
        d.update(&(r.header_len as u16).to_le_bytes());
        d.update(&r.header[..r.header_len]);
        if let Slot::Empty(storage) = &self.slot {
            for (k, w) in storage.iter().take(body.div_ceil(4)).enumerate() {
                let b = w.to_le_bytes();
                d.update(&b[..(body - 4 * k).min(4)]);
            }
        }
        if d.finalize() != crc {
            return Err(WireError::CrcMismatch);
        }
        let mut prefix = [0u8; 2 + HEADER_MAX];
        prefix[..2].copy_from_slice(&(r.header_len as u16).to_le_bytes());
        prefix[2..2 + r.header_len].copy_from_slice(&r.header[..r.header_len]);
        let (format, version) =
            snapshot_format(&prefix[..2 + r.header_len]).ok_or(WireError::Undecodable)?;
        if format != SNAPSHOT_FORMAT || version != VERSION {
            return Err(WireError::IncompatibleSnapshot { format, version });
        }
        let header: SnapshotHeader =
            postcard::from_bytes(&r.header[..r.header_len]).map_err(|_| WireError::Undecodable)?;
        self.check_config_dims(&header.config)?;
        let cfg = to_core_config(&header.config)?;
        let c = &header.config;
        let (cap, ds, dg) = (c.capacity as usize, c.state_dim(), c.meta_dim());
        let words = Crkr::<f32, &mut [f32]>::storage_len(cap, ds, dg);
        if body != 4 * words {
            return Err(WireError::BadRequest);
        }
        let storage = self.take_storage();
        let len = header.len as usize;
        // Validate on a reborrow first: `Crkr::from_raw` consumes its storage even when it fails.
        if let Err(e) = Crkr::from_raw(&mut storage[..], cap, ds, dg, len, cfg) {
            self.slot = Slot::Empty(storage);
            return Err(map_crkr(e));
        }
        match Crkr::from_raw(storage, cap, ds, dg, len, cfg) {
            Ok(l) => {
                let len = l.len() as u16;
                if self.limits.is_some_and(|(n, _)| n != dg) {
                    self.limits = None;
                }
                self.rng = header.rng;
                self.slot = Slot::Ready(l, header.config);
                Ok(Response::Restored { len })
            }
            Err(e) => Err(map_crkr(e)), // unreachable: the trial above succeeded
        }
    }
}
