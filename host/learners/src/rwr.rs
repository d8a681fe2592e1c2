//! Reward-weighted regression (Peters and Schaal 2008a) on the 5x5 RBF policy of [`super::rbf`].
//!
//! Policy: γ ~ N(φ(s)ᵀW, diag(σ²)), σ = σ₀·scale per meta-parameter, shrinking by a factor
//! `sigma_decay` per update down to `sigma_min` (RWR's exploration is not state dependent).
//! Every `update_every` shots, W solves the weighted ridge regression
//! (ΦᵀRΦ + ρI) W = ΦᵀRΓ + ρ W_old over the regression set (ridge toward the current policy, so that
//! poorly covered bases keep their value instead of collapsing to zero), with rewards
//! r_i = exp(−β (c_i − c_min)/(c_max − c_min)) (the cost-to-reward transform; β = 0 gives equal
//! weights).
//!
//! Which shots form the regression set decides RWR's speed:
//! - [`ShotSet::Window`]: the classic form, the `n` most recent shots;
//! - [`ShotSet::Buffer`]: the CrKR sample buffer (same acceptance rule, capacity and eviction as
//!   the CrKR learner: only shots that landed in range are offered to it).

use super::options::{at_least_one, json, positive, OptionError};
use super::rbf::{RbfFeatures, RbfPolicy, NODES};
use super::{ConfigError, LearnError, Learner};
use metaprim_core::Rng;
use metaprim_episode::Outcome;
use nalgebra::DMatrix;
use std::collections::VecDeque;

/// Options of the RWR learner (defaults: the tuned values, see BENCHMARKS.md).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RwrConfig {
    /// Initial exploration standard deviation σ₀ in m/s.
    pub sigma0: f64,
    /// Per meta-parameter multiplier of σ.
    pub sigma_scale: Vec<f64>,
    /// σ is multiplied by this after every update.
    pub sigma_decay: f64,
    /// Floor of σ in m/s.
    pub sigma_min: f64,
    /// Shots between two updates.
    pub update_every: usize,
    /// Temperature β of the reward transform.
    pub beta: f64,
    /// Ridge ρ toward the current weights.
    pub ridge: f64,
    /// Which shots are regressed on.
    pub shots: ShotSet,
    /// Width of the RBFs in units of the grid spacing.
    pub rbf_width: f64,
    /// Grid nodes per state dimension (5: 25 bases, the cannon; 15: 225 bases, the darts).
    pub grid_nodes: usize,
}

/// The regression set of RWR.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShotSet {
    /// The `n` most recent shots (classic RWR).
    Window(usize),
    /// A bounded buffer of the best shots, kept like CrKR's: at most `capacity` shots; when full,
    /// a new shot replaces the worst of its `k` nearest neighbours (state distance in units of
    /// `bandwidths`) if it is better, else it is rejected. With `in_range_only`, only shots that
    /// landed in range are offered (the paper's acceptance rule).
    Buffer {
        /// Maximum number of shots held.
        capacity: usize,
        /// Neighbourhood size of the local eviction.
        k: usize,
        /// State distance scale per dimension.
        bandwidths: Vec<f64>,
        /// Offer only shots that landed in range.
        in_range_only: bool,
    },
}

impl Default for RwrConfig {
    fn default() -> Self {
        Self {
            sigma0: 1.0,
            sigma_scale: vec![1.0, 1.0],
            sigma_decay: 0.999,
            sigma_min: 0.3,
            update_every: 20,
            beta: 20.0,
            ridge: 1e-3,
            shots: ShotSet::Window(400),
            rbf_width: 1.0,
            grid_nodes: NODES,
        }
    }
}

#[derive(Clone, Debug)]
struct Shot {
    state: Vec<f64>,
    phi: Vec<f64>,
    meta: Vec<f64>,
    cost: f64,
}

/// The RWR learner.
#[derive(Clone, Debug)]
pub struct Rwr {
    cfg: RwrConfig,
    policy: RbfPolicy,
    sigma: f64,
    rng: Rng,
    set: VecDeque<Shot>,
    since_update: usize,
}

impl Rwr {
    /// RWR starting from the constant policy `initial` over the state box `bounds`.
    pub fn new(
        cfg: RwrConfig,
        bounds: &[(f64, f64)],
        initial: &[f64],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let ok = cfg.sigma0 > 0.0
            && cfg.sigma_min > 0.0
            && cfg.sigma_decay > 0.0
            && cfg.sigma_decay <= 1.0
            && cfg.update_every > 0
            && cfg.beta >= 0.0
            && cfg.ridge > 0.0
            && cfg.rbf_width > 0.0
            && (2..=super::rbf::MAX_NODES).contains(&cfg.grid_nodes)
            && cfg.sigma_scale.len() == initial.len()
            && bounds.len() == 2;
        let ok = ok
            && match &cfg.shots {
                ShotSet::Window(n) => *n > 0,
                ShotSet::Buffer {
                    capacity,
                    k,
                    bandwidths,
                    ..
                } => {
                    *capacity > 0
                        && *k > 0
                        && bandwidths.len() == 2
                        && bandwidths.iter().all(|h| *h > 0.0)
                }
            };
        if !ok {
            return Err(ConfigError::OutOfRange {
                learner: "rwr",
                option:
                    "sigma0, sigma_min, ridge, rbf_width > 0; sigma_decay in (0, 1]; beta >= 0; \
                         update_every, window, capacity, k >= 1; 2 state dimensions; \
                         one sigma scale per meta-parameter; 2..=MAX_NODES grid nodes",
            }
            .into());
        }
        let policy = RbfPolicy::constant(
            RbfFeatures::grid(bounds, cfg.rbf_width, cfg.grid_nodes),
            initial,
        );
        Ok(Self {
            sigma: cfg.sigma0,
            cfg,
            policy,
            rng: Rng::new(seed),
            set: VecDeque::new(),
            since_update: 0,
        })
    }

    fn offer(&mut self, shot: Shot, in_range: bool) {
        match &self.cfg.shots {
            ShotSet::Window(n) => {
                if self.set.len() == *n {
                    self.set.pop_front();
                }
                self.set.push_back(shot);
            }
            ShotSet::Buffer {
                capacity,
                k,
                bandwidths,
                in_range_only,
            } => {
                if *in_range_only && !in_range {
                    return;
                }
                if self.set.len() < *capacity {
                    self.set.push_back(shot);
                    return;
                }
                let mut d: Vec<(f64, usize)> = self
                    .set
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        let q: f64 = s
                            .state
                            .iter()
                            .zip(&shot.state)
                            .zip(bandwidths)
                            .map(|((a, b), h)| ((a - b) / h).powi(2))
                            .sum();
                        (q, i)
                    })
                    .collect();
                let kk = (*k).min(d.len());
                d.select_nth_unstable_by(kk - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let worst = d[..kk]
                    .iter()
                    .map(|&(_, i)| i)
                    .max_by(|&a, &b| {
                        self.set[a]
                            .cost
                            .total_cmp(&self.set[b].cost)
                            .then(b.cmp(&a))
                    })
                    .unwrap_or(0);
                if shot.cost < self.set[worst].cost {
                    self.set[worst] = shot;
                }
            }
        }
    }

    fn update(&mut self) -> Result<(), LearnError> {
        let n = self.set.len();
        if n == 0 {
            return Ok(());
        }
        let dg = self.policy.meta_dim;
        let (cmin, cmax) = self
            .set
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s.cost), b.max(s.cost))
            });
        let span = (cmax - cmin).max(1e-300);
        let nb = self.policy.features.len();
        let mut a = DMatrix::<f64>::identity(nb, nb) * self.cfg.ridge;
        let mut b = DMatrix::<f64>::zeros(nb, dg);
        for j in 0..nb {
            for d in 0..dg {
                b[(j, d)] = self.cfg.ridge * self.policy.weights[j * dg + d];
            }
        }
        for s in &self.set {
            let r = (-self.cfg.beta * (s.cost - cmin) / span).exp();
            for i in 0..nb {
                let ri = r * s.phi[i];
                for j in 0..nb {
                    a[(i, j)] += ri * s.phi[j];
                }
                for d in 0..dg {
                    b[(i, d)] += ri * s.meta[d];
                }
            }
        }
        let chol = a
            .cholesky()
            .ok_or(LearnError::Numeric("RWR normal equations"))?;
        let w = chol.solve(&b);
        if w.iter().any(|v| !v.is_finite()) {
            return Err(LearnError::Numeric("RWR weights not finite"));
        }
        for j in 0..nb {
            for d in 0..dg {
                self.policy.weights[j * dg + d] = w[(j, d)];
            }
        }
        self.sigma = (self.sigma * self.cfg.sigma_decay).max(self.cfg.sigma_min);
        Ok(())
    }
}

impl Learner for Rwr {
    fn name(&self) -> String {
        match self.cfg.shots {
            ShotSet::Window(_) => "rwr".into(),
            ShotSet::Buffer { .. } => "rwr-buffer".into(),
        }
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.policy.mean(state, meta_out);
        for (o, sc) in meta_out.iter_mut().zip(&self.cfg.sigma_scale) {
            *o += self.sigma * sc * self.rng.gaussian_f64();
        }
        Ok(())
    }
    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        let mut phi = vec![0.0; self.policy.features.len()];
        self.policy.features.features(state, &mut phi);
        let shot = Shot {
            state: state.to_vec(),
            phi,
            meta: meta.to_vec(),
            cost: outcome.cost,
        };
        self.offer(shot, outcome.accepted);
        self.since_update += 1;
        if self.since_update >= self.cfg.update_every {
            self.since_update = 0;
            self.update()?;
        }
        Ok(())
    }
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.policy.mean(state, meta_out);
        Ok(())
    }
}

/// `--rwr-set` choices.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum RwrSetArg {
    /// The most recent shots (`--rwr-window`).
    Window,
    /// A CrKR-like sample buffer (`--capacity`, local eviction, `--bandwidths`, `--accept`).
    Buffer,
}

/// RWR's flags, applied over the task's tuned [`RwrConfig`] ([`crate::options`]);
/// `--exploration-scale` (σ's scale) is shared ([`crate::SharedArgs`]).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct RwrArgs {
    /// RWR regression set.
    #[arg(long, value_enum)]
    pub rwr_set: Option<RwrSetArg>,
    /// RWR window length in shots.
    #[arg(long)]
    pub rwr_window: Option<usize>,
    /// RWR initial exploration σ₀ (times --exploration-scale).
    #[arg(long)]
    pub rwr_sigma: Option<f64>,
    /// RWR σ decay per update, in (0, 1].
    #[arg(long)]
    pub rwr_decay: Option<f64>,
    /// RWR σ floor.
    #[arg(long)]
    pub rwr_sigma_min: Option<f64>,
    /// RWR reward temperature β (>= 0).
    #[arg(long)]
    pub rwr_beta: Option<f64>,
    /// RWR shots between updates.
    #[arg(long)]
    pub rwr_update_every: Option<usize>,
    /// RWR ridge ρ toward the current weights.
    #[arg(long)]
    pub rwr_ridge: Option<f64>,
}

impl RwrArgs {
    /// The flags of this group, as typed, with whether each was given (all apply to RWR only).
    pub fn given(&self) -> [(&'static str, bool); 8] {
        [
            ("--rwr-set", self.rwr_set.is_some()),
            ("--rwr-window", self.rwr_window.is_some()),
            ("--rwr-sigma", self.rwr_sigma.is_some()),
            ("--rwr-decay", self.rwr_decay.is_some()),
            ("--rwr-sigma-min", self.rwr_sigma_min.is_some()),
            ("--rwr-beta", self.rwr_beta.is_some()),
            ("--rwr-update-every", self.rwr_update_every.is_some()),
            ("--rwr-ridge", self.rwr_ridge.is_some()),
        ]
    }

    /// Whether RWR regresses on a CrKR-like buffer (`--rwr-set buffer`).
    pub fn buffer(&self) -> bool {
        self.rwr_set == Some(RwrSetArg::Buffer)
    }

    /// These flags over a settings file's: a flag wins; `--rwr-set` also replaces the file's
    /// window.
    pub fn over(&self, file: &Self) -> Self {
        Self {
            rwr_set: self.rwr_set.or(file.rwr_set),
            rwr_window: match self.rwr_set {
                Some(_) => self.rwr_window,
                None => self.rwr_window.or(file.rwr_window),
            },
            rwr_sigma: self.rwr_sigma.or(file.rwr_sigma),
            rwr_decay: self.rwr_decay.or(file.rwr_decay),
            rwr_sigma_min: self.rwr_sigma_min.or(file.rwr_sigma_min),
            rwr_beta: self.rwr_beta.or(file.rwr_beta),
            rwr_update_every: self.rwr_update_every.or(file.rwr_update_every),
            rwr_ridge: self.rwr_ridge.or(file.rwr_ridge),
        }
    }

    /// Applies the given options to `spec.rwr`, checked. `--rwr-set buffer` takes the buffer's
    /// shape from `spec.crkr` (capacity, the k of a local eviction or 8, widths, acceptance), so
    /// CrKR's flags are applied first.
    pub fn apply(&self, spec: &mut crate::LearnerSpec) -> Result<(), OptionError> {
        let r = &mut spec.rwr;
        if let Some(v) = self.rwr_sigma {
            r.sigma0 = positive("--rwr-sigma", v)?;
        }
        if let Some(v) = self.rwr_decay {
            if !(v > 0.0 && v <= 1.0) {
                return Err(OptionError::OutOfRange {
                    flag: "--rwr-decay",
                    range: "in (0, 1]".into(),
                    got: v.to_string(),
                });
            }
            r.sigma_decay = v;
        }
        if let Some(v) = self.rwr_sigma_min {
            r.sigma_min = positive("--rwr-sigma-min", v)?;
        }
        if let Some(v) = self.rwr_beta {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(OptionError::OutOfRange {
                    flag: "--rwr-beta",
                    range: "a finite number >= 0".into(),
                    got: v.to_string(),
                });
            }
            r.beta = v;
        }
        if let Some(v) = self.rwr_update_every {
            r.update_every = at_least_one("--rwr-update-every", v)?;
        }
        if let Some(v) = self.rwr_ridge {
            r.ridge = positive("--rwr-ridge", v)?;
        }
        if let Some(w) = self.rwr_window {
            at_least_one("--rwr-window", w)?;
            if self.buffer() {
                return Err(OptionError::Conflict(
                    "--rwr-window does not apply to --rwr-set buffer".into(),
                ));
            }
            r.shots = ShotSet::Window(w);
        }
        if self.buffer() {
            let c = &spec.crkr;
            spec.rwr.shots = ShotSet::Buffer {
                capacity: c.capacity,
                k: match c.eviction {
                    metaprim_core::crkr::Eviction::LocalWorst { k } => k as usize,
                    _ => 8,
                },
                bandwidths: c.bandwidths.clone(),
                in_range_only: c.acceptance == crate::crkr::Acceptance::InRange,
            };
        }
        Ok(())
    }

    /// RWR's settings of `spec` as the flags take them (the buffer's shape is CrKR's group's,
    /// [`crate::crkr::CrkrArgs::describe`]).
    pub fn describe(spec: &crate::LearnerSpec, out: &mut Vec<(&'static str, serde_json::Value)>) {
        let r = &spec.rwr;
        match r.shots {
            ShotSet::Window(w) => out.extend([
                ("rwr-set", json(&RwrSetArg::Window)),
                ("rwr-window", json(&w)),
            ]),
            ShotSet::Buffer { .. } => out.push(("rwr-set", json(&RwrSetArg::Buffer))),
        }
        out.extend([
            ("rwr-sigma", json(&r.sigma0)),
            ("rwr-decay", json(&r.sigma_decay)),
            ("rwr-sigma-min", json(&r.sigma_min)),
            ("rwr-beta", json(&r.beta)),
            ("rwr-update-every", json(&r.update_every)),
            ("rwr-ridge", json(&r.ridge)),
        ]);
    }
}

/// RWR's tunable options for `metaprim tune` ([`crate::space`]), around the task's `cfg`:
/// `rwr-sigma` (σ₀ of the Gaussian exploration, log over 1/5 to 5 times the default),
/// `rwr-beta` (the temperature β of the reward transform exp(−β c) that weighs the regression,
/// Peters and Schaal 2008a; log over 1/10 to 10 times the default, or 0.1-100 if it is 0),
/// `rwr-decay` (σ's factor per update, linear over [0.99, 1]), `rwr-update-every` (int-log,
/// 5 to 100 shots); with the window regression set `rwr-window` (int-log, 50 to 2000 shots);
/// structural: `rwr-ridge` (log, 1e-6 to 10).
pub fn space(cfg: &RwrConfig) -> Vec<crate::space::Dim> {
    use crate::space::{Dim, Kind, Scale};
    let beta = if cfg.beta > 0.0 { cfg.beta } else { 10.0 };
    let mut dims = vec![
        Dim::scalar(
            "rwr-sigma",
            cfg.sigma0 / 5.0,
            cfg.sigma0 * 5.0,
            Scale::Log,
            Kind::Positive,
        ),
        Dim::scalar(
            "rwr-beta",
            beta / 10.0,
            beta * 10.0,
            Scale::Log,
            Kind::Bounded {
                min: 0.0,
                max: f64::MAX,
            },
        ),
        Dim::scalar(
            "rwr-decay",
            0.99,
            1.0,
            Scale::Linear,
            Kind::Bounded {
                min: f64::MIN_POSITIVE,
                max: 1.0,
            },
        ),
        Dim::count("rwr-update-every", 5.0, 100.0),
    ];
    if matches!(cfg.shots, ShotSet::Window(_)) {
        dims.push(Dim::count("rwr-window", 50.0, 2000.0));
    }
    dims.push(Dim::scalar("rwr-ridge", 1e-6, 10.0, Scale::Log, Kind::Positive).structural());
    dims
}
