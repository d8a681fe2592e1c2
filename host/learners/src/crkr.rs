//! Cost-regularized Kernel Regression (paper sec. 2.3, Algorithm 1) as a [`Learner`]: an adapter
//! over the core's [`Crkr`] at f64 (host default) or f32 (the board's scalar).
//!
//! - Preparation (Algorithm 1): the buffer starts with the task's demonstrations, in order, each
//!   one observation (for the cannon and darts the one initial example (s⁰, γ⁰, C⁰), e.g.
//!   the cannon's `initial_example`; for table tennis the paper's "five successful
//!   strokes observed from another player", sec. 3.3).
//! - Prior mean ([`Prior`]): by default the regression is on Γ − γ⁰ with γ⁰ added back, γ⁰ the
//!   *first* demonstration's meta-parameters, so far from the data the policy falls back to the
//!   initial example's meta-parameters (the paper's "initial
//!   costs are identical for all approaches"); [`Prior::Zero`] is the literal formula
//!   k(s)ᵀ(K + λC)⁻¹Γ, which falls back to γ = 0 far from the data.
//! - Acceptance ([`Acceptance`]): by default a shot is offered to the buffer only if it landed in
//!   the task's range (paper sec. 3.1: "each trial is added as a new training point if it landed
//!   in the desired distance range"); [`Acceptance::All`] offers every shot.
//! - When the buffer is full, the core's eviction policy decides. Default here: state-space cells
//!   half a bandwidth wide (`Cell { width: 0.5 }`; at the bandwidths cross-validation picks for
//!   the cannon, (0.5 m, 1.2 m/s), that is 8 x 2 cells over the state box): a new sample replaces
//!   the worst of its own cell if it is better, else it is rejected. A cell never loses its last
//!   sample, so coverage of the state space cannot drift away; with `LocalWorst { k: 16 }` at
//!   capacity 100 we saw a run reach +4 % excess and then jump back to +86 % when a far,
//!   cheap-by-nature sample replaced the only one of a region.
//! - Defaults tuned on the cannon by short sweeps (2 or 10 runs, seeds 1-3; the numbers are in
//!   BENCHMARKS.md "Toy cannon (issue 3)"): capacity 100 (a small buffer turns over fast; 300 and
//!   1000 end closer to the optimum but need more shots), cells of 0.5 bandwidths (at
//!   exploration scale 4, cells of 1.0 ended at +1.9 % after 20 000 shots, 0.5 at +0.7 %), exploration scale 3 on both
//!   meta-parameters (the text variance keeps σ ≥ √λ ≈ 0.7 m/s per unit of scale; progress
//!   comes from shots better than the buffer's, and a wider search finds them sooner: at
//!   capacity 300 and fixed bandwidths, scale 0.1 / 1 / 2 gave +465 % / +105 % / +64 % at 5000
//!   shots; 4 and 5 converged later than 3), λ = 0.5 (the paper's). Bandwidths:
//!   cross-validated before the run (see [`cross_validate_bandwidths`]); the fixed fallback of
//!   [`CrkrOptions::default`] is 0.3, 0.3.
//! - Sampling uses the core's σ²(s) (text or box variance) and the learner's own generator.

use super::gp::kernel;
use super::options::{at_least_one, json, positive, positive_list, within, OptionError};
use super::{Algo, ConfigError, LearnError, Learner};
use metaprim_core::crkr::widths::{self, Position, Schedule};
use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, Eviction, VarianceMode};
use metaprim_core::crkr::{MAX_META_DIM, MAX_STATE_DIM};
use metaprim_core::protocol::convert;
use metaprim_core::{Real, Rng};
use metaprim_episode::Outcome;
use metaprim_robots::Limits;
use nalgebra::DMatrix;
use serde_json::Value;

/// The prior mean of the regression.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Prior {
    /// Regress Γ − γ⁰ and add γ⁰ back (default).
    #[default]
    Initial,
    /// The literal zero-mean formula of the paper.
    Zero,
}

/// Which shots are offered to the buffer.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Acceptance {
    /// Only shots whose outcome landed in range (default, the paper's rule).
    #[default]
    InRange,
    /// Every shot.
    All,
}

/// Default first choice of `--bandwidths-from samples`, episodes (then at twice, four times, ...).
pub const DEFAULT_PILOT: u64 = 200;

/// Options of the CrKR learner.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CrkrOptions {
    /// Kernel bandwidth per state dimension.
    pub bandwidths: Vec<f64>,
    /// λ (paper default 0.5).
    pub lambda: f64,
    /// Buffer capacity.
    pub capacity: usize,
    /// Eviction policy when full.
    pub eviction: Eviction<f64>,
    /// Variance formula.
    pub variance: VarianceMode,
    /// Prior mean.
    pub prior: Prior,
    /// Acceptance rule.
    pub acceptance: Acceptance,
    /// Per meta-parameter multiplier of the exploration σ.
    pub exploration_scale: Vec<f64>,
    /// Forgetting for a non-stationary task: before each observation, samples stored more than
    /// this many observations ago are removed (oldest first; the most recent one is always
    /// kept), a sliding window in time on top of the eviction policy. `None` (default): a sample
    /// stays until the eviction policy drops it. The paper's CrKR has no such window; it is an
    /// addition for the Kuka's drift (see BENCHMARKS.md "Darts"). It is the core's
    /// [`Config::max_age`] (the same code runs on a board), at most `u32::MAX`.
    pub max_age: Option<u64>,
    /// Choose the bandwidths from the learner's own data (`--bandwidths-from samples`): after
    /// this many episodes run at `bandwidths`, and again at twice, four times, ... that count,
    /// cost-weighted leave-one-out on the samples the buffer holds (see
    /// [`CrkrLearner::with_pilot`]). Those episodes are episodes of the run: they count in its
    /// budget and its curve. `None`: `bandwidths` stay.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bandwidth_pilot: Option<u64>,
    /// Active learning (`--active M`, paper sec. 2.4 and 3.4: "we could choose the next target
    /// ... by picking states with large variances"): each episode's state is the one of `M`
    /// candidates, drawn from the task's state distribution, with the largest predictive
    /// variance σ²(s) (see the study crate's episode). `None`: the drawn state, as in the paper.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub active: Option<u32>,
}

impl Default for CrkrOptions {
    fn default() -> Self {
        Self {
            bandwidths: vec![0.3, 0.3],
            lambda: 0.5,
            capacity: 100,
            eviction: Eviction::Cell { width: 0.5 },
            variance: VarianceMode::Text,
            prior: Prior::Initial,
            acceptance: Acceptance::InRange,
            exploration_scale: vec![3.0, 3.0],
            max_age: None,
            bandwidth_pilot: None,
            active: None,
        }
    }
}

/// The initial example (s⁰, γ⁰, C⁰) of Algorithm 1's preparation step: a task's first
/// demonstration.
pub use metaprim_episode::Sample as InitialExample;

/// The CrKR learner at scalar `T` (f64 on the host, f32 as on the board).
pub struct CrkrLearner<T: Real> {
    crkr: Crkr<T, Vec<T>>,
    rng: Rng,
    acceptance: Acceptance,
    s: Vec<T>,
    g: Vec<T>,
    label: String,
    active: Option<u32>,
    /// The samples schedule (the core's, as on a board) and its scratch.
    schedule: Option<(Schedule<T>, Vec<T>)>,
    chosen: Option<Vec<f64>>,
    limits: Option<Limits<T, MAX_META_DIM>>,
}

/// Largest first phase of the samples schedule (episodes before the first choice), the core's
/// [`widths::MAX_FIRST`].
pub const MAX_PILOT: u64 = widths::MAX_FIRST as u64;

/// The state ranges (high − low per dimension, at `T`) the samples schedule's candidates are
/// made of, for the state box `bounds`: the in-process learner and the board's configuration
/// ([`super::remote::RemoteCrkr`]) both take them from here.
pub fn schedule_ranges<T: Real>(bounds: &[(f64, f64)]) -> Vec<T> {
    bounds.iter().map(|(lo, hi)| T::from_f64(hi - lo)).collect()
}

fn to_t<T: Real>(src: &[f64], dst: &mut Vec<T>) {
    dst.clear();
    dst.extend(src.iter().map(|&v| T::from_f64(v)));
}

/// The first of a task's demonstrations (the initial example, whose meta-parameters are the
/// prior mean), after checking that there is one and that all have its dimensions. Used by the
/// in-process learner and by the board's ([`super::remote::RemoteCrkr`]).
pub fn first_demonstration(demos: &[InitialExample]) -> Result<&InitialExample, LearnError> {
    let init = demos
        .first()
        .ok_or(LearnError::Config(ConfigError::NoDemonstration {
            task: "the task",
        }))?;
    if demos
        .iter()
        .any(|d| d.state.len() != init.state.len() || d.meta.len() != init.meta.len())
    {
        return Err(ConfigError::InconsistentDemonstrations.into());
    }
    Ok(init)
}

impl<T: Real> CrkrLearner<T> {
    /// A CrKR learner holding the demonstrations `demos` (the first is the initial example and
    /// gives the prior mean γ⁰), with its own generator seeded by `seed`. Each demonstration is
    /// one observation, in order (clocks 1, 2, ...), as on a board, where each is a `Report`:
    /// both learners then hold the same words. A demonstration the buffer's eviction policy rejects
    /// (possible only when there are more than `capacity`) counts as observed. Errors: no
    /// demonstration, demonstrations of unequal dimensions, options that do not match them.
    pub fn new(
        opts: &CrkrOptions,
        demos: &[InitialExample],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let init = first_demonstration(demos)?;
        let ds = init.state.len();
        let dg = init.meta.len();
        if opts.bandwidths.len() != ds || opts.exploration_scale.len() != dg {
            let (option, expected, got) = if opts.bandwidths.len() != ds {
                ("bandwidths", ds, opts.bandwidths.len())
            } else {
                ("exploration scale", dg, opts.exploration_scale.len())
            };
            return Err(ConfigError::WrongLength {
                option,
                expected,
                got,
            }
            .into());
        }
        let max_age =
            opts.max_age
                .map(u32::try_from)
                .transpose()
                .map_err(|_| ConfigError::OutOfRange {
                    learner: "crkr",
                    option: "max_age at most 4294967295",
                })?;
        let at_t = |v: &[f64]| v.iter().map(|&x| T::from_f64(x)).collect::<Vec<T>>();
        let mut cfg = Config::new(&at_t(&opts.bandwidths), T::from_f64(opts.lambda))?
            .with_exploration_scale(&at_t(&opts.exploration_scale))?
            .with_variance(opts.variance)
            .with_eviction(convert::eviction_to(opts.eviction))
            .with_max_age(max_age);
        if opts.prior == Prior::Initial {
            cfg = cfg.with_prior(&at_t(&init.meta))?;
        }
        let dims = Dims {
            capacity: opts.capacity,
            state_dim: ds,
            meta_dim: dg,
        };
        let storage = vec![T::from_f64(0.0); storage_len(dims)];
        let mut crkr = Crkr::new(storage, dims, cfg).map_err(|(e, _)| e)?;
        let (mut s, mut g) = (Vec::new(), Vec::new());
        for d in demos {
            to_t(&d.state, &mut s);
            to_t(&d.meta, &mut g);
            crkr.observe(Some((&s, &g, T::from_f64(d.cost))))?;
        }
        let label = if core::mem::size_of::<T>() == 4 {
            "crkr-f32"
        } else {
            "crkr"
        };
        Ok(Self {
            crkr,
            rng: Rng::new(seed),
            acceptance: opts.acceptance,
            s,
            g,
            label: label.into(),
            active: opts.active,
            schedule: None,
            chosen: None,
            limits: None,
        })
    }

    /// Clamps every sampled and predicted meta-parameter to the robot's limits `(lo, hi)` (one
    /// per meta dimension, finite, lo ≤ hi), at the learner's scalar `T`, exactly as a board
    /// clamps before it hands one out ([`metaprim_robots::Limits::clamp`] over the limits
    /// converted to `T`). So what the learner later observes, and stores, is what ran on the
    /// robot: the sample the task's own clamp would have changed is stored clamped, as on a
    /// board, and `--scalar f32` writes the files of `--via` byte for byte (the table tennis's
    /// goal velocities do reach their limits; the task clamps again, a no-op). Errors: limits
    /// of the wrong length, non-finite or inverted.
    pub fn with_limits(mut self, limits: &[(f64, f64)]) -> Result<Self, LearnError> {
        let bad = ConfigError::OutOfRange {
            learner: "crkr",
            option: "meta-parameter limits: one finite (lo <= hi) per meta-parameter",
        };
        if limits.len() != self.crkr.meta_dim() {
            return Err(bad.into());
        }
        let (mut lo, mut hi) = (
            [T::from_f64(0.0); MAX_META_DIM],
            [T::from_f64(0.0); MAX_META_DIM],
        );
        for (d, &(l, h)) in limits.iter().enumerate() {
            (lo[d], hi[d]) = (T::from_f64(l), T::from_f64(h));
        }
        self.limits = Some(Limits::new(lo, hi).map_err(|_| bad)?);
        Ok(self)
    }

    /// `self.g` clamped to the limits, if any, then copied to `out`.
    fn meta_out(&mut self, out: &mut [f64]) {
        if let Some(l) = &self.limits {
            let n = self.g.len();
            let mut v = [T::from_f64(0.0); MAX_META_DIM];
            v[..n].copy_from_slice(&self.g);
            l.clamp(&mut v);
            self.g.copy_from_slice(&v[..n]);
        }
        for (o, v) in out.iter_mut().zip(&self.g) {
            *o = v.to_f64();
        }
    }

    /// Chooses the kernel bandwidths from the learner's own samples (`--bandwidths-from
    /// samples`) over the state box `bounds`: the learner starts at its given bandwidths; after
    /// `episodes` episodes (1 to [`MAX_PILOT`]), and again after 2·`episodes`, 4·`episodes`,
    /// ..., it chooses new ones from the samples its buffer holds and refactorises the buffer
    /// with them, but only when they predict those samples better than the widths in use by
    /// the core's margin ([`widths::MARGIN`]; else the widths stay). This is the core's samples schedule ([`metaprim_core::crkr::widths`]: the
    /// cost-weighted leave-one-out of CrKR's mean, paper sec. 2.4's "approximating the
    /// unweighted meta-parameter function", in place of sec. 3.1's cross-validation on a test
    /// set a learner does not have), at the learner's scalar `T`: a board runs the same code
    /// at the same episodes. Only data a learner has; no extra shots. Errors: `episodes` out of
    /// range, `bounds` of another dimension than the states or not of positive width.
    pub fn with_pilot(mut self, episodes: u64, bounds: &[(f64, f64)]) -> Result<Self, LearnError> {
        let bad = ConfigError::OutOfRange {
            learner: "crkr",
            option: "bandwidth pilot: 1 to 1000 episodes over a state box of positive widths",
        };
        let first = u32::try_from(episodes).map_err(|_| bad.clone())?;
        if bounds.len() != self.crkr.state_dim() {
            return Err(bad.into());
        }
        let schedule = Schedule::new(first, &schedule_ranges::<T>(bounds)).map_err(|_| bad)?;
        let scratch = vec![T::from_f64(0.0); widths::scratch_len(self.crkr.capacity())];
        self.schedule = Some((schedule, scratch));
        Ok(self)
    }

    /// The bandwidths the last choice took (`None` before the first, or without a schedule, or
    /// while every choice kept the given bandwidths).
    pub fn chosen_bandwidths(&self) -> Option<&[f64]> {
        self.chosen.as_deref()
    }

    /// One episode for the samples schedule, if there is one.
    fn pilot_observe(&mut self) -> Result<(), LearnError> {
        let Some((schedule, scratch)) = &mut self.schedule else {
            return Ok(());
        };
        if let widths::Step::Chose { widths, .. } = schedule.observed(&mut self.crkr, scratch)? {
            let ds = self.crkr.state_dim();
            self.chosen = Some(widths[..ds].iter().map(|v| v.to_f64()).collect());
        }
        Ok(())
    }

    /// The core learner (samples held, evictions, ...).
    pub fn inner(&self) -> &Crkr<T, Vec<T>> {
        &self.crkr
    }

    /// Overrides the name written to files (e.g. `"crkr-lambda-0.25"`).
    pub fn with_label(mut self, label: &str) -> Self {
        self.label = label.into();
        self
    }
}

impl<T: Real + Send> Learner for CrkrLearner<T> {
    fn name(&self) -> String {
        self.label.clone()
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        to_t(state, &mut self.s);
        self.g.resize(meta_out.len(), T::from_f64(0.0));
        self.crkr.sample(&self.s, &mut self.rng, &mut self.g)?;
        self.meta_out(meta_out);
        Ok(())
    }
    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        // Every observation advances the core's forgetting window; only the shots the
        // acceptance rule takes are offered to the buffer.
        if self.acceptance == Acceptance::InRange && !outcome.accepted {
            self.crkr.observe(None)?;
            return self.pilot_observe();
        }
        to_t(state, &mut self.s);
        to_t(meta, &mut self.g);
        let cost = T::from_f64(outcome.cost);
        self.crkr.observe(Some((&self.s, &self.g, cost)))?;
        self.pilot_observe()
    }
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.predict_with_variance(state, meta_out).map(|_| ())
    }
    fn takes_hindsight(&self) -> bool {
        true
    }
    fn active_candidates(&self) -> Option<u32> {
        self.active
    }
    fn predict_with_variance(
        &mut self,
        state: &[f64],
        meta_out: &mut [f64],
    ) -> Result<Option<f64>, LearnError> {
        to_t(state, &mut self.s);
        self.g.resize(meta_out.len(), T::from_f64(0.0));
        let var = self.crkr.predict(&self.s, &mut self.g)?;
        self.meta_out(meta_out);
        Ok(Some(var.to_f64()))
    }
    /// The core's snapshot words ([`Crkr::raw_storage`]: samples, factor, the forgetting
    /// window's stamps and clock), the number of samples and the generator, postcard-encoded.
    /// The words are kept at full precision (an f32 word widens to f64 exactly), unlike the
    /// board's f32 snapshot format. The core's eviction and rejection counters are not kept
    /// (nothing in a study's files reads them).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let snap = CrkrSnapshot {
            len: u32::try_from(self.crkr.len()).ok()?,
            words: self.crkr.raw_storage().iter().map(|w| w.to_f64()).collect(),
            rng: self.rng.clone(),
            pilot: self.schedule.as_ref().map(|(p, _)| {
                let at = p.position();
                (at.seen, at.next)
            }),
            chosen: self.chosen.clone(),
        };
        postcard::to_stdvec(&snap).ok()
    }
    /// Rebuilds the core learner from a [`Learner::snapshot`] with this learner's own
    /// configuration, capacity and dimensions ([`Crkr::from_raw`] validates the words).
    fn restore(&mut self, snapshot: &[u8]) -> Result<(), LearnError> {
        let bad = |m: &str| LearnError::Checkpoint(format!("CrKR snapshot: {m}"));
        let snap: CrkrSnapshot = postcard::from_bytes(snapshot).map_err(|e| bad(&e.to_string()))?;
        let dims = self.crkr.dims();
        let mut storage = vec![T::from_f64(0.0); storage_len(dims)];
        if snap.words.len() != self.crkr.raw_storage().len() {
            return Err(bad("its size does not match the learner's"));
        }
        for (d, w) in storage.iter_mut().zip(&snap.words) {
            *d = T::from_f64(*w);
        }
        let len = usize::try_from(snap.len).map_err(|_| bad("too many samples"))?;
        if snap.pilot.is_some() != self.schedule.is_some() {
            return Err(bad("its bandwidth schedule does not match the learner's"));
        }
        let mut cfg = *self.crkr.config();
        let mut chosen = None;
        if let Some(h) = &snap.chosen {
            if h.len() != dims.state_dim || h.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(bad(
                    "its chosen bandwidths are not one positive width per state",
                ));
            }
            let mut c = [T::from_f64(1.0); MAX_STATE_DIM];
            for (d, &v) in h.iter().enumerate() {
                cfg.bandwidths[d] = T::from_f64(v);
                c[d] = T::from_f64(v);
            }
            chosen = Some(c);
        }
        if let (Some((p, _)), Some((seen, next))) = (&mut self.schedule, snap.pilot) {
            p.resume(Position {
                skip: 0,
                seen,
                next,
                chosen,
            })
            .map_err(|_| bad("its bandwidth schedule's position is not one of the schedule"))?;
        }
        self.crkr = Crkr::from_raw(storage, dims, len, cfg).map_err(|(e, _)| e)?;
        self.chosen = snap.chosen;
        self.rng = snap.rng;
        Ok(())
    }
}

/// What [`CrkrLearner`]'s snapshot holds.
#[derive(serde::Serialize, serde::Deserialize)]
struct CrkrSnapshot {
    len: u32,
    words: Vec<f64>,
    rng: Rng,
    /// The bandwidth schedule's position `(seen, next)`, if the learner has one.
    pilot: Option<(u64, u64)>,
    /// The bandwidths the schedule chose last, if any (the words were factorised with them).
    chosen: Option<Vec<f64>>,
}

/// Chooses kernel bandwidths by leave-one-out cross-validation before a run (paper sec. 3.1:
/// "the open parameters were optimized by cross-validation on a small test set prior to the
/// experiment"; sec. 2.4: kernel hyper-parameters "can also be obtained by approximating the
/// unweighted meta-parameter function").
///
/// `states` is a separate small set of states and `targets` the meta-parameters to approximate
/// there (for the cannon, the per-state optimum), `costs` their costs. For each candidate pair
/// of bandwidths, the closed-form LOO residuals of the CrKR mean (noise λC) are summed over the
/// meta-parameters, the i-th weighted by `weights[i]` (all 1 for the oracle); the pair with the
/// smallest total weighted squared residual wins (ties: the first).
pub fn cross_validate_bandwidths(
    states: &[Vec<f64>],
    targets: &[Vec<f64>],
    costs: &[f64],
    weights: &[f64],
    lambda: f64,
    candidates: &[Vec<f64>],
) -> Result<(Vec<f64>, f64), LearnError> {
    let n = states.len();
    let dg = targets.first().map_or(0, |t| t.len());
    let mut best: Option<(Vec<f64>, f64)> = None;
    for h in candidates {
        let a = DMatrix::from_fn(n, n, |i, j| {
            kernel(&states[i], &states[j], h) + if i == j { lambda * costs[i] } else { 0.0 }
        });
        let Some(inv) = a.try_inverse() else { continue };
        let mut err = 0.0;
        for d in 0..dg {
            let mean = targets.iter().map(|t| t[d]).sum::<f64>() / n as f64;
            for i in 0..n {
                let ai: f64 = (0..n).map(|j| inv[(i, j)] * (targets[j][d] - mean)).sum();
                let r = ai / inv[(i, i)];
                err += weights[i] * r * r;
            }
        }
        if err.is_finite() && best.as_ref().is_none_or(|b| err < b.1) {
            best = Some((h.clone(), err));
        }
    }
    best.ok_or(LearnError::Numeric(
        "no bandwidth candidate gave a finite CV error",
    ))
}

/// `--variance` choices (the core's [`VarianceMode`]).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum VarianceArg {
    /// σ² with "+ λ" (the paper's text).
    Text,
    /// Algorithm 1's box, without "+ λ".
    Box,
}

/// `--bandwidths-from` choices: where CrKR's kernel widths come from.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum BandwidthsFrom {
    /// The learner's own data: cost-weighted leave-one-out on the samples its buffer holds,
    /// after `--bandwidth-pilot` episodes and again at twice, four times, ... that count.
    Samples,
    /// The oracle: leave-one-out before the runs against the task's per-state optimum (the
    /// cannon only; kept for comparison).
    Optimum,
}

/// `--buffer` choices.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum BufferArg {
    /// The task's bounded buffer with its eviction policy (default).
    Bounded,
    /// The paper's: every accepted sample is kept (capacity = episodes + demonstrations, at
    /// most 4096; no eviction, no forgetting window).
    Paper,
}

/// Largest CrKR buffer the CLI accepts: the packed factor grows as n²/2, so 4096 samples take
/// about 70 MB per run at f64 (the benchmarks stop at 1024).
pub const MAX_CAPACITY: usize = 4096;

/// Most candidate states `--active` takes per episode.
pub const MAX_ACTIVE: u32 = 1024;

/// CrKR's flags (also those of the GPR learners' CrKR teacher; `--capacity`, `--eviction`,
/// `--bandwidths` and `--accept` also shape RWR's `--rwr-set buffer`). No clap defaults: each
/// is applied over the task's tuned [`CrkrOptions`] ([`crate::options`]).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct CrkrArgs {
    /// CrKR scalar type (default f64; f32 is the board's, and the default with --via).
    #[arg(long, value_enum)]
    pub scalar: Option<crate::Scalar>,
    /// CrKR λ (> 0) [default: 0.5, the paper's].
    #[arg(long)]
    pub lambda: Option<f64>,
    /// CrKR buffer capacity (also RWR's buffer with --rwr-set buffer), at most 4096 [default:
    /// the task's].
    #[arg(long)]
    pub capacity: Option<usize>,
    /// CrKR eviction when full: `oldest`, `worst-cost`, `local[:K]` or `cell:WIDTH` [default: the
    /// task's].
    #[arg(long)]
    pub eviction: Option<String>,
    /// CrKR kernel bandwidths, one per state dimension [default: the task's; for the cannon,
    /// chosen from the learner's own samples, see --bandwidths-from].
    #[arg(long, value_delimiter = ',')]
    pub bandwidths: Option<Vec<f64>>,
    /// Where CrKR's kernel widths come from: samples (cost-weighted leave-one-out on the
    /// learner's own buffer, re-chosen on a doubling schedule) or optimum (the oracle: the task's
    /// per-state optimum, cannon only) [default: samples for the cannon's crkr; the task's fixed
    /// widths elsewhere].
    #[arg(long, value_enum, conflicts_with = "bandwidths")]
    pub bandwidths_from: Option<BandwidthsFrom>,
    /// Episodes before the first choice of --bandwidths-from samples, 1 to 1000; later
    /// choices at 2x, 4x, ... that count (all within the run's budget) [default: 200].
    #[arg(long)]
    pub bandwidth_pilot: Option<u64>,
    /// Active learning, CrKR only (cannon and darts): each episode's state is the one of this
    /// many candidates from the task's state distribution with the largest CrKR variance, 2 to
    /// 1024 (paper sec. 2.4 / 3.4) [default: off, the drawn state].
    #[arg(long)]
    pub active: Option<u32>,
    /// CrKR buffer: bounded (the task's capacity and eviction) or paper (keep every accepted
    /// sample) [default: bounded].
    #[arg(long, value_enum)]
    pub buffer: Option<BufferArg>,
    /// CrKR prior mean: initial (γ⁰) or zero (the literal formula) [default: initial].
    #[arg(long, value_enum)]
    pub prior: Option<Prior>,
    /// Which shots are offered to the buffer: in-range (the task's accepted range) or all
    /// [default: the task's].
    #[arg(long, value_enum)]
    pub accept: Option<Acceptance>,
    /// CrKR variance: text (with + λ) or box (Algorithm 1's box) [default: text].
    #[arg(long, value_enum)]
    pub variance: Option<VarianceArg>,
    /// CrKR forgetting window: samples stored more than this many episodes ago are dropped
    /// [default: the task's; none but for the Kuka].
    #[arg(long)]
    pub max_age: Option<u64>,
    /// Keep CrKR samples until evicted (no forgetting window), whatever the task's default.
    #[arg(long, conflicts_with = "max_age")]
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub no_max_age: bool,
}

/// Parses `--eviction`: `oldest`, `worst-cost`, `local[:K]` (K ≥ 1, default 8) or `cell:WIDTH`
/// (WIDTH > 0).
pub fn parse_eviction(s: &str) -> Result<Eviction<f64>, OptionError> {
    let bad = || OptionError::Unparsable {
        flag: "--eviction",
        value: s.to_string(),
        expected: "oldest, worst-cost, local[:K] or cell:WIDTH",
    };
    Ok(match s.split_once(':') {
        None if s == "oldest" => Eviction::Oldest,
        None if s == "worst-cost" => Eviction::WorstCost,
        None if s == "local" => Eviction::LocalWorst { k: 8 },
        Some(("local", k)) => {
            let k: u16 = k.parse().map_err(|_| bad())?;
            if k == 0 {
                return Err(bad());
            }
            Eviction::LocalWorst { k }
        }
        Some(("cell", w)) => {
            let w: f64 = w.parse().map_err(|_| bad())?;
            if !(w > 0.0 && w.is_finite()) {
                return Err(bad());
            }
            Eviction::Cell { width: w }
        }
        _ => return Err(bad()),
    })
}

/// An eviction policy as `--eviction` takes it (the inverse of [`parse_eviction`]).
pub fn eviction_flag(e: &Eviction<f64>) -> String {
    match e {
        Eviction::Oldest => "oldest".into(),
        Eviction::WorstCost => "worst-cost".into(),
        Eviction::LocalWorst { k } => format!("local:{k}"),
        Eviction::Cell { width } => format!("cell:{width}"),
    }
}

impl CrkrArgs {
    /// The flags of this group, as typed, with whether each was given.
    pub fn given(&self) -> [(&'static str, bool); 14] {
        [
            ("--scalar", self.scalar.is_some()),
            ("--lambda", self.lambda.is_some()),
            ("--capacity", self.capacity.is_some()),
            ("--eviction", self.eviction.is_some()),
            ("--bandwidths", self.bandwidths.is_some()),
            ("--bandwidths-from", self.bandwidths_from.is_some()),
            ("--bandwidth-pilot", self.bandwidth_pilot.is_some()),
            ("--active", self.active.is_some()),
            ("--buffer", self.buffer.is_some()),
            ("--prior", self.prior.is_some()),
            ("--accept", self.accept.is_some()),
            ("--variance", self.variance.is_some()),
            ("--max-age", self.max_age.is_some()),
            ("--no-max-age", self.no_max_age),
        ]
    }

    /// Whether flag `flag` of this group applies to learner `algo` (`rwr_buffer`: RWR regresses
    /// on a CrKR-like buffer, `--rwr-set buffer`).
    pub fn applies(flag: &str, algo: Algo, rwr_buffer: bool) -> bool {
        match flag {
            "--capacity" | "--eviction" | "--bandwidths" | "--accept" => {
                algo.uses_crkr() || rwr_buffer
            }
            "--bandwidth-pilot" | "--active" => algo == Algo::Crkr,
            _ => algo.uses_crkr(),
        }
    }

    /// These flags over `file`'s (a settings file's, [`crate::options`]): a flag wins. The
    /// kernel widths are one setting: `--bandwidths` or `--bandwidths-from` replace the file's
    /// widths; `--bandwidth-pilot` alone changes only the pilot. So are the forgetting window
    /// (`--max-age`, `--no-max-age`); with the paper's buffer the file's capacity, eviction and
    /// window give way to it.
    pub fn over(&self, file: &Self) -> Self {
        let mut m = Self {
            scalar: self.scalar.or(file.scalar),
            lambda: self.lambda.or(file.lambda),
            capacity: self.capacity.or(file.capacity),
            eviction: self.eviction.clone().or_else(|| file.eviction.clone()),
            bandwidths: file.bandwidths.clone(),
            bandwidths_from: file.bandwidths_from,
            bandwidth_pilot: self.bandwidth_pilot.or(file.bandwidth_pilot),
            active: self.active.or(file.active),
            buffer: self.buffer.or(file.buffer),
            prior: self.prior.or(file.prior),
            accept: self.accept.or(file.accept),
            variance: self.variance.or(file.variance),
            max_age: file.max_age,
            no_max_age: file.no_max_age,
        };
        if self.bandwidths.is_some() || self.bandwidths_from.is_some() {
            m.bandwidths = self.bandwidths.clone();
            m.bandwidths_from = self.bandwidths_from;
            m.bandwidth_pilot = self.bandwidth_pilot;
        }
        if self.max_age.is_some() || self.no_max_age {
            m.max_age = self.max_age;
            m.no_max_age = self.no_max_age;
        }
        if m.buffer == Some(BufferArg::Paper) {
            m.capacity = self.capacity;
            m.eviction = self.eviction.clone();
            if self.max_age.is_none() {
                m.max_age = None;
                m.no_max_age = false;
            }
        }
        m
    }

    /// Applies the given options to `spec`'s CrKR options (and the widths' choice, `spec.cv`),
    /// checked; `state_dim` sizes `--bandwidths`. `--exploration-scale` and `--buffer paper` are
    /// applied by the caller ([`crate::LearnerArgs::resolve`], [`CrkrArgs::apply_buffer`]).
    pub fn apply(
        &self,
        spec: &mut crate::LearnerSpec,
        state_dim: usize,
    ) -> Result<(), OptionError> {
        if let Some(s) = self.scalar {
            spec.scalar = s;
        }
        let c = &mut spec.crkr;
        if let Some(l) = self.lambda {
            c.lambda = positive("--lambda", l)?;
        }
        if let Some(n) = self.capacity {
            c.capacity = within("--capacity", n, 2, MAX_CAPACITY)?;
        }
        if let Some(e) = &self.eviction {
            c.eviction = parse_eviction(e)?;
        }
        if let Some(h) = &self.bandwidths {
            c.bandwidths = positive_list("--bandwidths", h, state_dim, "one per state dimension")?;
            spec.cv = false;
            c.bandwidth_pilot = None;
        }
        match self.bandwidths_from {
            Some(BandwidthsFrom::Samples) => {
                if spec.algo != Algo::Crkr {
                    return Err(OptionError::Conflict(format!(
                        "--bandwidths-from samples: only --algo crkr chooses its widths from its own samples, not {} (use optimum or --bandwidths)",
                        spec.algo.as_str()
                    )));
                }
                spec.cv = false;
                c.bandwidth_pilot = Some(c.bandwidth_pilot.unwrap_or(DEFAULT_PILOT));
            }
            Some(BandwidthsFrom::Optimum) => {
                spec.cv = true;
                c.bandwidth_pilot = None;
            }
            None => {}
        }
        if let Some(n) = self.bandwidth_pilot {
            within("--bandwidth-pilot", n, 1, MAX_PILOT)?;
            if c.bandwidth_pilot.is_none() {
                return Err(OptionError::Conflict(
                    "--bandwidth-pilot needs --bandwidths-from samples (the widths here are not chosen from samples)"
                        .into(),
                ));
            }
            c.bandwidth_pilot = Some(n);
        }
        if let Some(m) = self.active {
            c.active = Some(within("--active", m, 2, MAX_ACTIVE)?);
        }
        if let Some(p) = self.prior {
            c.prior = p;
        }
        if let Some(a) = self.accept {
            c.acceptance = a;
        }
        if let Some(v) = self.variance {
            c.variance = match v {
                VarianceArg::Text => VarianceMode::Text,
                VarianceArg::Box => VarianceMode::Box,
            };
        }
        match self.max_age {
            Some(m) => c.max_age = Some(at_least_one("--max-age", m)?),
            None if self.no_max_age => c.max_age = None,
            None => {}
        }
        Ok(())
    }

    /// Settles where CrKR's widths come from once the task is known: `optimum` needs a task
    /// with a per-state optimum (`has_optimum`). `samples` runs in process and on a board alike
    /// (the core's schedule, [`metaprim_core::crkr::widths`]): `--via` changes nothing here.
    /// Where the task's *default* is `samples` but the learner is not CrKR (the GPR learners,
    /// whose CrKR teacher keeps fixed widths), the default falls back to the oracle, as before
    /// `--bandwidths-from` existed, so those commands keep their results.
    pub fn settle_bandwidths(
        &self,
        spec: &mut crate::LearnerSpec,
        has_optimum: bool,
    ) -> Result<(), OptionError> {
        match self.bandwidths_from {
            Some(BandwidthsFrom::Optimum) if !has_optimum => {
                return Err(OptionError::Conflict("--bandwidths-from optimum needs the task's per-state optimum, which this task does not know: use --bandwidths-from samples or --bandwidths".into()));
            }
            Some(_) => return Ok(()),
            None => {}
        }
        let c = &mut spec.crkr;
        if c.bandwidth_pilot.is_some() && spec.algo != Algo::Crkr {
            if self.bandwidth_pilot.is_some() {
                return Err(OptionError::Conflict(
                    "--bandwidth-pilot needs --algo crkr".into(),
                ));
            }
            c.bandwidth_pilot = None;
            spec.cv = has_optimum;
        }
        Ok(())
    }

    /// Applies `--buffer paper` for a study of `episodes` episodes on a task with `demos`
    /// demonstrations: capacity = every sample the run could offer (episodes + demonstrations),
    /// at most [`MAX_CAPACITY`], oldest-first eviction (never reached) and no forgetting
    /// window. It conflicts with `--capacity`, `--eviction` and `--max-age`. Returns whether the
    /// paper's buffer is used.
    pub fn apply_buffer(
        &self,
        spec: &mut crate::LearnerSpec,
        episodes: u64,
        demos: usize,
    ) -> Result<bool, OptionError> {
        if self.buffer != Some(BufferArg::Paper) {
            return Ok(false);
        }
        for (name, given) in [
            ("--capacity", self.capacity.is_some()),
            ("--eviction", self.eviction.is_some()),
            ("--max-age", self.max_age.is_some()),
        ] {
            if given {
                return Err(OptionError::Conflict(format!(
                    "--buffer paper keeps every accepted sample: drop {name}"
                )));
            }
        }
        let need = episodes.saturating_add(demos as u64);
        if need > MAX_CAPACITY as u64 {
            return Err(OptionError::Conflict(format!(
                "--buffer paper needs a capacity of episodes + demonstrations = {need}, more than {MAX_CAPACITY}: run at most {} episodes",
                MAX_CAPACITY.saturating_sub(demos)
            )));
        }
        let c = &mut spec.crkr;
        c.capacity = (need as usize).max(2);
        c.eviction = Eviction::Oldest;
        c.max_age = None;
        Ok(true)
    }

    /// The settings of this group that `spec`'s learner uses, each as its flag takes it
    /// ([`crate::options`]): for CrKR and the GPR learners' teacher all of them (`bandwidths`
    /// as one value, `active` for CrKR only), for RWR on a buffer its capacity, eviction,
    /// widths and acceptance. `paper_buffer`: the paper's buffer is used.
    pub fn describe(
        spec: &crate::LearnerSpec,
        paper_buffer: bool,
        out: &mut Vec<(&'static str, Value)>,
    ) {
        let c = &spec.crkr;
        if spec.algo.uses_crkr() {
            let widths = if spec.cv {
                Value::from("optimum")
            } else if let Some(n) = c.bandwidth_pilot {
                serde_json::json!({ "samples": { "pilot": n } })
            } else {
                json(&c.bandwidths)
            };
            out.extend([
                ("scalar", json(&spec.scalar)),
                ("lambda", json(&c.lambda)),
                ("capacity", json(&c.capacity)),
                ("eviction", Value::from(eviction_flag(&c.eviction))),
                ("bandwidths", widths),
                (
                    "buffer",
                    json(&if paper_buffer {
                        BufferArg::Paper
                    } else {
                        BufferArg::Bounded
                    }),
                ),
                ("prior", json(&c.prior)),
                ("accept", json(&c.acceptance)),
                (
                    "variance",
                    json(&match c.variance {
                        VarianceMode::Text => VarianceArg::Text,
                        VarianceMode::Box => VarianceArg::Box,
                    }),
                ),
                ("max-age", json(&c.max_age)),
            ]);
            if spec.algo == Algo::Crkr {
                out.push(("active", json(&c.active)));
            }
        } else if let crate::rwr::ShotSet::Buffer {
            capacity,
            k,
            bandwidths,
            in_range_only,
        } = &spec.rwr.shots
        {
            out.extend([
                ("capacity", json(capacity)),
                ("eviction", Value::from(format!("local:{k}"))),
                ("bandwidths", json(bandwidths)),
                (
                    "accept",
                    json(&if *in_range_only {
                        Acceptance::InRange
                    } else {
                        Acceptance::All
                    }),
                ),
            ]);
        }
    }
}

/// CrKR's tunable options for `metaprim tune` ([`crate::space`]), around the task's `opts`:
/// - `lambda`, λ of the cost regularisation (paper eq. 5-6, λC in (K + λC)⁻¹), log over
///   [0.05, 5] (the paper's sweep, Fig. 6, spans 0.25-2);
/// - `exploration-scale`, the per-meta-parameter multiplier of the exploration σ(s) (eq. 6's
///   variance drives the exploration; the multiplier is our departure), log over 1/5 to 5 times
///   the task's default, one shared multiplier for all dimensions;
/// - structural (searched only when a space file asks): `capacity` (int-log, 20 to 1000),
///   `eviction` (the task's policy, `local:8`, `worst-cost`, `oldest`) and `bandwidths` (the
///   kernel widths, log over 0.05 to 2 per state dimension, drawn per dimension; fixed widths
///   replace the task's samples schedule where it has one).
pub fn space(opts: &CrkrOptions) -> Vec<crate::space::Dim> {
    use crate::space::{around, eviction_flag, Dim, Fill, Kind, Scale};
    let (lo, hi) = around(&opts.exploration_scale, 5.0, 5.0);
    let mut evictions = vec![eviction_flag(&opts.eviction)];
    for e in ["local:8", "worst-cost", "oldest"] {
        if !evictions.iter().any(|x| x == e) {
            evictions.push(e.into());
        }
    }
    let ev: Vec<&str> = evictions.iter().map(String::as_str).collect();
    let n = opts.bandwidths.len();
    vec![
        Dim::scalar("lambda", 0.05, 5.0, Scale::Log, Kind::Positive),
        Dim::list("exploration-scale", lo, hi, Scale::Log, Fill::Shared),
        Dim::scalar(
            "capacity",
            20.0,
            1000.0,
            Scale::IntLog,
            Kind::Integer { min: 2, max: 4096 },
        )
        .structural(),
        Dim::choices("eviction", &ev).structural(),
        Dim::list(
            "bandwidths",
            vec![0.05; n],
            vec![2.0; n],
            Scale::Log,
            Fill::PerDimension,
        )
        .structural(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn observed(max_age: u64, capacity: usize, n: u64) -> (CrkrLearner<f64>, Vec<[f64; 2]>) {
        let opts = CrkrOptions {
            capacity,
            eviction: Eviction::LocalWorst { k: 4 },
            acceptance: Acceptance::All,
            max_age: Some(max_age),
            ..CrkrOptions::default()
        };
        let init = InitialExample {
            state: vec![0.0, 0.0],
            meta: vec![1.0, 1.0],
            cost: 1.0,
        };
        let mut l = CrkrLearner::<f64>::new(&opts, core::slice::from_ref(&init), 1).unwrap();
        let mut rng = Rng::new(2);
        let mut seen = Vec::new();
        for _ in 0..n {
            let s = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let o = Outcome {
                cost: rng.uniform(0.5, 2.0),
                accepted: true,
                info: (),
            };
            l.observe(&s, &[s[0], s[1]], &o).unwrap();
            seen.push(s);
        }
        (l, seen)
    }

    /// With room in the buffer, the forgetting window keeps exactly the last `max_age + 1`
    /// observations, in order (the initial example is forgotten too).
    #[test]
    fn max_age_keeps_the_most_recent_samples() {
        let (l, seen) = observed(10, 50, 100);
        let c = l.inner();
        assert_eq!(c.len(), 11);
        for (i, s) in seen[seen.len() - 11..].iter().enumerate() {
            assert_eq!(c.state(i), Some(&s[..]));
        }
    }

    /// With a full buffer (evictions and rejections), every stored sample is still one of the
    /// last `max_age + 1` observations: the ages follow the core's index shifts.
    #[test]
    fn max_age_tracks_evictions() {
        let (l, seen) = observed(8, 5, 200);
        let c = l.inner();
        assert!(c.evictions() + c.rejections() > 0);
        let recent = &seen[seen.len() - 9..];
        for i in 0..c.len() {
            assert!(
                recent.iter().any(|s| c.state(i) == Some(&s[..])),
                "sample {i} too old"
            );
        }
    }
}
