//! CrKR with the policy on a board: a [`Learner`] that forwards `sample`, `observe` and `predict`
//! over a link (`metaprim-link`) to the firmware's request handler, which owns the f32 learner,
//! clamps every meta-parameter to the robot's limits and keeps the samples.
//!
//! The board computes exactly what the in-process [`CrkrLearner<f32>`](super::crkr::CrkrLearner)
//! computes, so with the same seed a run through a link writes the same files as `--scalar f32`:
//! - the configuration is the same (bandwidths, λ, variance, prior mean γ⁰, exploration scale,
//!   eviction, all as f32), and the demonstrations are the first reports, in order;
//! - the random stream is the host's: the learner keeps the [`Rng`] an in-process learner would
//!   own and passes it with every `Sample`, the board draws from it and hands it back advanced
//!   (so the board's own source plays no part, and a host that replays reports after a board
//!   reset needs nothing from the board's memory);
//! - the acceptance rule (in range or all) is applied here: a shot it takes is a `Report`; a
//!   shot it does not take is a `Tick` when the configuration has a forgetting window
//!   (`max_age`) or the samples schedule, so the board's window and schedule count every
//!   observation as the in-process ones do (without either a `Tick` would change nothing, and
//!   none is sent); a sample the buffer's policy refuses (`WireError::Refused`) counts as
//!   observed, as in-process;
//! - the samples schedule (`--bandwidths-from samples`, the default cannon's) runs on the
//!   board: the configuration carries its first choice, the state ranges of its candidates
//!   (as f32, as the in-process f32 learner makes them) and the demonstrations to skip, and the
//!   board takes the core's step after each observation ([`width_schedule`]);
//! - the board clamps samples and means to the limits the caller gives [`RemoteCrkr::new`]: the
//!   task's (a task's `meta_limits`, the robot's own where there is a robot; the
//!   learner counts clamps: [`RemoteCrkr::clamps`]); [`factory`] passes them.
//!
//! Exactly-once over a faulty link is the protocol's job: the client resends, the board answers
//! a repeated sequence number from its cache.
//!
//! Boards ([`Boards`]): with `--via loopback` every run gets its own in-process board, so runs
//! stay parallel; a serial port, a TCP socket or QEMU is one board, shared by the runs one after
//! the other (each run resets it). [`RemoteCrkr::checkpoint`] and [`RemoteCrkr::recover`] keep
//! what was learned across a board reset: a snapshot plus the reports made since.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use metaprim_core::crkr::CrkrError;
use metaprim_core::protocol::endpoints::{self, Endpoint};
use metaprim_core::protocol::{
    convert, Capabilities, LearnerConfig, Vector, WidthSchedule, WireError,
};
use metaprim_core::Rng;

use super::crkr::{Acceptance, CrkrOptions, InitialExample, Prior};
use super::{
    derive_seed, stream, Algo, ConfigError, LearnError, Learner, LearnerSpec, LinkError, TaskInfo,
};
use metaprim_episode::Outcome;
use metaprim_link::{self as link, Client, ClientError, Faulty, Transport, Via};

/// Largest `--link-faults` rate: above it a request needs so many resends that runs stall.
pub const MAX_FAULT_RATE: f64 = 0.5;

/// A client over any transport.
pub type BoardClient = Client<Box<dyn Transport>>;

/// Where the runs' boards come from (see the module docs).
pub struct Boards {
    via: Via,
    fault_rate: f64,
    seed: u64,
    capacity: usize,
    timeout: Duration,
    shared: Mutex<Option<BoardClient>>,
    totals: Mutex<Totals>,
}

/// Traffic of all runs on [`Boards`] so far (added as each run's learner is dropped).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Totals {
    /// Runs finished.
    pub runs: u64,
    /// Requests completed.
    pub requests: u64,
    /// Resends.
    pub resends: u64,
    /// Bytes host to board.
    pub bytes_tx: u64,
    /// Bytes board to host.
    pub bytes_rx: u64,
    /// Meta-parameters the board clamped.
    pub clamps: u64,
}

impl Boards {
    /// Boards for `via`, with `fault_rate` of frames damaged in both directions (seeded from
    /// `seed`). `capacity` sizes loopback boards. Opens the shared link now (for QEMU: boots it)
    /// and shakes hands, so a board that does not answer is an error here, within seconds.
    pub fn new(
        via: Via,
        fault_rate: f64,
        capacity: usize,
        seed: u64,
        timeout: Duration,
    ) -> Result<Arc<Self>, String> {
        if !(0.0..=MAX_FAULT_RATE).contains(&fault_rate) {
            return Err(format!(
                "--link-faults must be in [0, {MAX_FAULT_RATE}], got {fault_rate}"
            ));
        }
        let b = Self {
            via,
            fault_rate,
            seed,
            capacity,
            timeout,
            shared: Mutex::new(None),
            totals: Mutex::new(Totals::default()),
        };
        if b.via != Via::Loopback {
            let mut c = b.open(0)?;
            // The handshake now, within its bound (`ClientConfig::handshake`): a dead or
            // foreign board fails the command before any run starts or checkpoint is written.
            c.hello().map_err(|e| format!("handshake failed: {e}"))?;
            *b.shared.lock().map_err(|_| "board link poisoned")? = Some(c);
        }
        Ok(Arc::new(b))
    }

    /// Traffic of the runs so far.
    pub fn totals(&self) -> Totals {
        self.totals.lock().map(|t| *t).unwrap_or_default()
    }

    /// Whether runs must take turns on one board.
    pub fn shared(&self) -> bool {
        self.via != Via::Loopback
    }

    fn open(&self, run: u64) -> Result<BoardClient, String> {
        let t = link::open(&self.via, self.capacity, 0)?;
        let t: Box<dyn Transport> = if self.fault_rate > 0.0 {
            Box::new(Faulty::new(
                t,
                self.fault_rate,
                derive_seed(self.seed, stream::LINK, run),
            ))
        } else {
            t
        };
        Ok(Client::new(t, link::client_config(&self.via, self.timeout)))
    }

    /// The board of run `run`: a fresh loopback, or the shared link (returned on drop).
    fn lease(self: &Arc<Self>, run: u64) -> Result<Lease, LearnError> {
        if !self.shared() {
            return Ok(Lease {
                client: Some(
                    self.open(run)
                        .map_err(|e| LearnError::Link(LinkError::Open(e)))?,
                ),
                home: None,
                boards: self.clone(),
                start: link::LinkStats::default(),
                clamps: 0,
            });
        }
        let client = self
            .shared
            .lock()
            .map_err(|_| LearnError::Link(LinkError::Busy))?
            .take()
            .ok_or(LearnError::Link(LinkError::Busy))?;
        Ok(Lease {
            start: client.stats(),
            client: Some(client),
            home: Some(self.clone()),
            boards: self.clone(),
            clamps: 0,
        })
    }
}

/// A run's use of a board.
struct Lease {
    client: Option<BoardClient>,
    /// Where a shared client goes back to.
    home: Option<Arc<Boards>>,
    /// Where the traffic is added up.
    boards: Arc<Boards>,
    /// The client's counters when the lease began.
    start: link::LinkStats,
    clamps: u64,
}

impl Drop for Lease {
    fn drop(&mut self) {
        if let (Some(c), Ok(mut t)) = (&self.client, self.boards.totals.lock()) {
            let s = c.stats();
            t.runs += 1;
            t.requests += s.requests - self.start.requests;
            t.resends += s.resends - self.start.resends;
            t.bytes_tx += s.bytes_tx - self.start.bytes_tx;
            t.bytes_rx += s.bytes_rx - self.start.bytes_rx;
            t.clamps += self.clamps;
        }
        if let (Some(home), Some(c)) = (&self.home, self.client.take()) {
            if let Ok(mut slot) = home.shared.lock() {
                *slot = Some(c);
            }
        }
    }
}

/// A vector on the wire (f32, as `Real::from_f64` converts for the in-process f32 learner).
/// Public for the Python package's `Board`, which drives a board's learner request by request.
pub fn vector(v: &[f64]) -> Result<Vector, LearnError> {
    let f: Vec<f32> = v.iter().map(|&x| x as f32).collect();
    Vector::from_slice(&f).map_err(|_| LearnError::Crkr(CrkrError::DimensionMismatch))
}

/// The learner error of a failed request: the board's refusals of bad input as the core's CrKR
/// errors (what the in-process learner returns for the same input), anything else a link error.
pub fn to_learn_error(e: ClientError) -> LearnError {
    match e {
        ClientError::Board(w) => match w {
            WireError::NumericFailure => LearnError::Crkr(CrkrError::NotPositiveDefinite),
            WireError::WrongDims => LearnError::Crkr(CrkrError::DimensionMismatch),
            WireError::NotFinite => LearnError::Crkr(CrkrError::NotFinite),
            WireError::NonPositiveCost => LearnError::Crkr(CrkrError::NonPositiveCost),
            other => LearnError::Link(LinkError::Client(ClientError::Board(other))),
        },
        other => LearnError::Link(LinkError::Client(other)),
    }
}

/// The wire configuration of the in-process learner's options (f32, as the board computes).
pub fn learner_config(
    opts: &CrkrOptions,
    init: &InitialExample,
) -> Result<LearnerConfig, LearnError> {
    let bad = |option: &'static str| ConfigError::OutOfRange {
        learner: "crkr",
        option,
    };
    let ds = init.state.len();
    let dg = init.meta.len();
    if opts.bandwidths.len() != ds {
        return Err(ConfigError::WrongLength {
            option: "bandwidths",
            expected: ds,
            got: opts.bandwidths.len(),
        }
        .into());
    }
    if opts.exploration_scale.len() != dg {
        return Err(ConfigError::WrongLength {
            option: "exploration scale",
            expected: dg,
            got: opts.exploration_scale.len(),
        }
        .into());
    }
    let max_age = opts
        .max_age
        .map(u32::try_from)
        .transpose()
        .map_err(|_| bad("max_age at most 4294967295"))?;
    let capacity = u16::try_from(opts.capacity).map_err(|_| bad("capacity at most 65535"))?;
    Ok(LearnerConfig {
        capacity,
        bandwidths: vector(&opts.bandwidths)?,
        lambda: opts.lambda as f32,
        variance: convert::variance_to_wire(opts.variance),
        prior_mean: match opts.prior {
            Prior::Initial => Some(vector(&init.meta)?),
            Prior::Zero => None,
        },
        exploration_scale: vector(&opts.exploration_scale)?,
        eviction: convert::eviction_to_wire(opts.eviction),
        max_age,
        widths: None,
    })
}

/// The samples schedule of the wire configuration, if `opts` has one (`bandwidth_pilot`): the
/// first choice, the candidates' state ranges over the state box `bounds` (the in-process
/// learner's, [`super::crkr::schedule_ranges`] at f32) and the `demos` demonstrations, which
/// the board sees as reports but the in-process learner does not count as episodes.
pub fn width_schedule(
    opts: &CrkrOptions,
    bounds: &[(f64, f64)],
    demos: usize,
) -> Result<Option<WidthSchedule>, LearnError> {
    let Some(first) = opts.bandwidth_pilot else {
        return Ok(None);
    };
    let bad = ConfigError::OutOfRange {
        learner: "crkr",
        option: "bandwidth pilot: 1 to 1000 episodes, at most 65535 demonstrations",
    };
    let ranges = super::crkr::schedule_ranges::<f32>(bounds);
    Ok(Some(WidthSchedule {
        first: u32::try_from(first).map_err(|_| bad.clone())?,
        skip: u16::try_from(demos).map_err(|_| bad)?,
        ranges: Vector::from_slice(&ranges)
            .map_err(|_| LearnError::Crkr(CrkrError::DimensionMismatch))?,
    }))
}

/// An observation the board applied since the last checkpoint.
#[derive(Clone, Debug)]
enum Observation {
    /// A `Report` (state, meta-parameters, cost).
    Report(Vector, Vector, f32),
    /// A `Tick`: an observation not offered to the buffer.
    Tick,
}

/// The CrKR policy on a board (see the module docs).
pub struct RemoteCrkr {
    lease: Lease,
    caps: Capabilities,
    config: LearnerConfig,
    rng: Rng,
    acceptance: Acceptance,
    limits: Vec<(f64, f64)>,
    active: Option<u32>,
    checkpoint: Option<Vec<u8>>,
    journal: Vec<Observation>,
}

impl RemoteCrkr {
    /// Configures run `run`'s board like [`CrkrLearner::new`](super::crkr::CrkrLearner::new)
    /// with `seed`: handshake, reset, configuration, limits, and the demonstrations `demos`
    /// (one report each, in order; the first gives the prior mean γ⁰).
    /// `limits` are the robot's `(lo, hi)` per meta-parameter (finite, lo ≤ hi, one per
    /// meta dimension): the board clamps every sample and mean to them. `state_bounds` is the
    /// task's state box, for the samples schedule's candidates when `opts` has one
    /// ([`width_schedule`]; the board must run the schedule at `opts.capacity`, else
    /// [`ConfigError::BoardTooSmall`]).
    pub fn new(
        boards: &Arc<Boards>,
        run: u64,
        opts: &CrkrOptions,
        demos: &[InitialExample],
        limits: &[(f64, f64)],
        state_bounds: &[(f64, f64)],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let init = super::crkr::first_demonstration(demos)?;
        let mut config = learner_config(opts, init)?;
        config.widths = width_schedule(opts, state_bounds, demos.len())?;
        if limits.len() != init.meta.len()
            || !limits
                .iter()
                .all(|&(lo, hi)| lo.is_finite() && hi.is_finite() && lo <= hi)
        {
            return Err(ConfigError::OutOfRange {
                learner: "crkr",
                option: "meta-parameter limits: one finite (lo <= hi) per meta-parameter",
            }
            .into());
        }
        let mut lease = boards.lease(run)?;
        let c = lease
            .client
            .as_mut()
            .ok_or(LearnError::Link(LinkError::Busy))?;
        let caps = c
            .hello()
            .map_err(|e| LearnError::Link(LinkError::Handshake(e)))?;
        for (what, asked, board) in [
            ("capacity", opts.capacity, caps.capacity.into()),
            (
                "state dimension",
                init.state.len(),
                caps.max_state_dim.into(),
            ),
            (
                "meta-parameter dimension",
                init.meta.len(),
                caps.max_meta_dim.into(),
            ),
        ] {
            if asked > board {
                return Err(ConfigError::BoardTooSmall { what, asked, board }.into());
            }
        }
        if config.widths.is_some() && opts.capacity > caps.schedule_capacity.into() {
            return Err(ConfigError::BoardTooSmall {
                what: "capacity for choosing the kernel widths from the samples",
                asked: opts.capacity,
                board: caps.schedule_capacity.into(),
            }
            .into());
        }
        let mut me = Self {
            lease,
            caps,
            config,
            rng: Rng::new(seed),
            acceptance: opts.acceptance,
            limits: limits.to_vec(),
            active: opts.active,
            checkpoint: None,
            journal: Vec::new(),
        };
        me.request(endpoints::Reset)?;
        me.setup()?;
        for d in demos {
            let (s, g) = (vector(&d.state)?, vector(&d.meta)?);
            me.report(s, g, d.cost as f32)?;
        }
        Ok(me)
    }

    /// Configuration and limits (a board forgets its limits on reset; a restore keeps them).
    fn setup(&mut self) -> Result<(), LearnError> {
        self.request(endpoints::Configure {
            config: self.config.clone(),
        })?;
        self.load_limits()
    }

    fn load_limits(&mut self) -> Result<(), LearnError> {
        let lo: Vec<f64> = self.limits.iter().map(|l| l.0).collect();
        let hi: Vec<f64> = self.limits.iter().map(|l| l.1).collect();
        let (lo, hi) = (vector(&lo)?, vector(&hi)?);
        self.request(endpoints::LoadLimits { lo, hi })?;
        Ok(())
    }

    fn client(&mut self) -> Result<&mut BoardClient, LearnError> {
        self.lease
            .client
            .as_mut()
            .ok_or(LearnError::Link(LinkError::Busy))
    }

    fn request<E: Endpoint>(&mut self, req: E) -> Result<E::Reply, LearnError> {
        self.client()?.request(req).map_err(to_learn_error)
    }

    /// Reports one sample; a refusal by the buffer's policy is not an error.
    fn report(&mut self, state: Vector, meta: Vector, cost: f32) -> Result<(), LearnError> {
        let req = endpoints::Report {
            state: state.clone(),
            meta: meta.clone(),
            cost,
        };
        match self.client()?.request(req) {
            Ok(_) | Err(ClientError::Board(WireError::Refused)) => {
                self.journal.push(Observation::Report(state, meta, cost));
                Ok(())
            }
            Err(e) => Err(to_learn_error(e)),
        }
    }

    /// An observation not offered to the buffer (only sent with a forgetting window or a
    /// samples schedule).
    fn tick(&mut self) -> Result<(), LearnError> {
        self.request(endpoints::Tick)?;
        self.journal.push(Observation::Tick);
        Ok(())
    }

    /// The board's capabilities (from the handshake).
    pub fn capabilities(&self) -> Capabilities {
        self.caps
    }

    /// How many sampled or predicted meta-parameters the board clamped to the limits.
    pub fn clamps(&self) -> u64 {
        self.lease.clamps
    }

    /// The link's traffic counters.
    pub fn link_stats(&self) -> Option<link::LinkStats> {
        self.lease.client.as_ref().map(|c| c.stats())
    }

    /// The board's counters.
    pub fn board_stats(&mut self) -> Result<metaprim_core::protocol::Stats, LearnError> {
        self.request(endpoints::Stats)
    }

    /// The board's learner as snapshot bytes (with their CRC-32, see
    /// [`Client::snapshot`]).
    pub fn board_snapshot(&mut self) -> Result<Vec<u8>, LearnError> {
        self.client()?.snapshot().map_err(to_learn_error)
    }

    /// Takes a snapshot and keeps it (the reports journal starts again from it).
    pub fn checkpoint(&mut self) -> Result<(), LearnError> {
        let snap = self.board_snapshot()?;
        self.checkpoint = Some(snap);
        self.journal.clear();
        Ok(())
    }

    /// After a board reset: talks to the board over `transport` (a new connection, e.g. a
    /// rebooted QEMU), restores the last checkpoint (or configures afresh), reloads the limits
    /// and replays the reports made since. The board then holds what it held before the reset,
    /// bit for bit, and the run continues with the same random stream (it lives here).
    pub fn recover(&mut self, transport: Box<dyn Transport>, via: &Via) -> Result<(), LearnError> {
        let timeout = Duration::from_millis(500);
        let mut client = Client::new(transport, link::client_config(via, timeout));
        client
            .hello()
            .map_err(|e| LearnError::Link(LinkError::Handshake(e)))?;
        self.lease.client = Some(client);
        self.request(endpoints::Reset)?;
        match self.checkpoint.clone() {
            Some(snap) => {
                self.client()?.restore(&snap).map_err(to_learn_error)?;
                self.load_limits()?;
            }
            None => self.setup()?,
        }
        for o in std::mem::take(&mut self.journal) {
            match o {
                Observation::Report(s, g, c) => self.report(s, g, c)?,
                Observation::Tick => self.tick()?,
            }
        }
        Ok(())
    }

    fn meta_out(&mut self, meta: &[f32], clamped: bool, out: &mut [f64]) -> Result<(), LearnError> {
        if meta.len() != out.len() {
            return Err(LearnError::Crkr(CrkrError::DimensionMismatch));
        }
        if clamped {
            self.lease.clamps += 1;
        }
        for (o, &v) in out.iter_mut().zip(meta) {
            *o = f64::from(v);
        }
        Ok(())
    }
}

impl Learner for RemoteCrkr {
    fn name(&self) -> String {
        "crkr-f32".into()
    }

    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        let req = endpoints::Sample {
            state: vector(state)?,
            rng: Some(self.rng.clone()),
        };
        let r = self.request(req)?;
        self.rng = r.rng.ok_or(LearnError::Link(LinkError::NoRng))?;
        self.meta_out(&r.meta, r.clamped, meta_out)
    }

    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        if self.acceptance == Acceptance::InRange && !outcome.accepted {
            return if self.config.max_age.is_some() || self.config.widths.is_some() {
                self.tick()
            } else {
                Ok(())
            };
        }
        self.report(vector(state)?, vector(meta)?, outcome.cost as f32)
    }

    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.predict_with_variance(state, meta_out).map(|_| ())
    }

    /// A hindsight sample is a Report request, as an observed one.
    fn takes_hindsight(&self) -> bool {
        true
    }

    fn active_candidates(&self) -> Option<u32> {
        self.active
    }

    /// One Predict request: the board's mean (clamped to the limits) and variance.
    fn predict_with_variance(
        &mut self,
        state: &[f64],
        meta_out: &mut [f64],
    ) -> Result<Option<f64>, LearnError> {
        let r = self.request(endpoints::Predict {
            state: vector(state)?,
        })?;
        self.meta_out(&r.mean, r.clamped, meta_out)?;
        Ok(Some(f64::from(r.variance)))
    }
}

/// A learner factory for the study crate's `run_study` with study seed `seed`: run
/// `r`'s CrKR policy on a board from `boards`, seeded exactly as the in-process learner of run
/// `r` (`(seed, LEARNER, r)`), configured from the task's dimensions and demonstrations.
pub fn factory(
    boards: Arc<Boards>,
    seed: u64,
) -> impl Fn(&LearnerSpec, &TaskInfo, u64) -> Result<Box<dyn Learner>, LearnError> + Sync {
    move |spec: &LearnerSpec, info: &TaskInfo, run: u64| {
        if spec.algo != Algo::Crkr {
            return Err(ConfigError::NotOnBoard {
                algo: spec.algo.as_str(),
            }
            .into());
        }
        let seed = derive_seed(seed, stream::LEARNER, run);
        let l = RemoteCrkr::new(
            &boards,
            run,
            &spec.crkr,
            &info.demonstrations,
            &info.meta_limits,
            &info.state_bounds,
            seed,
        )?;
        Ok(Box::new(l) as Box<dyn Learner>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The forgetting window goes to the board (protocol 3), converted to the wire's u32.
    #[test]
    fn a_forgetting_window_is_passed_to_the_board() {
        let init = InitialExample {
            state: vec![2.0, 0.0],
            meta: vec![5.0, 0.8],
            cost: 1.0,
        };
        let mut opts = CrkrOptions::default();
        assert_eq!(learner_config(&opts, &init).unwrap().max_age, None);
        opts.max_age = Some(10);
        assert_eq!(learner_config(&opts, &init).unwrap().max_age, Some(10));
        opts.max_age = Some(u64::from(u32::MAX) + 1);
        assert!(matches!(
            learner_config(&opts, &init),
            Err(LearnError::Config(_))
        ));
    }
}
