//! The game's strategy level (paper sec. 3.4.1, 3.4.2): a [`Player`] chooses every throw of a
//! game from the current score; the behaviour level (any [`Learner`] that gives a variance: CrKR
//! in process or on a board) executes it. The study runner drives it: the player is the game's
//! state chooser ([`super::ThrowGame`] under [`crate::Protocol::choose_state`]), so a game's
//! throws are the runner's learning episodes.
//!
//! Per decision:
//! 1. The transition probabilities are **recomputed before every decision** (so after every
//!    throw) from the behaviour learner's current policies N(γ̄_b, σ²_b I) at the three targets'
//!    states ([`metaprim_core::strategy::transition`], Gauss–Hermite of order
//!    [`PlayerConfig::quadrature_order`]): γ̄_b and σ²_b are [`Learner::predict_with_variance`]
//!    at b's state, σ²_b times the exploration scale² (the variance of the learner's draws), and
//!    the miss rate m_b comes from the recent throws ([`MissModel`]).
//! 2. The policy is re-solved by policy iteration ([`metaprim_core::strategy::mdp`]; ties to the
//!    higher behaviour) and its behaviour at the current score is taken.
//! 3. Stand ends the game with the score. Aim at b: the learner draws meta-parameters for b's
//!    state, they are clamped into the robot's limits, thrown, and the learner observes the
//!    throw (state, meta-parameters, cost). A hit of target o adds its points (whichever target
//!    was aimed at); above 10 the game ends in a bust, worth −10; a miss changes nothing.
//!
//! The rules put no limit on the throws; [`PlayerConfig::max_throws`] is a safety cap only (a
//! capped game ends as if the player stood, and says so in [`GameRecord::capped`]).

use metaprim_core::crkr::{Eviction, VarianceMode};
use metaprim_core::strategy::mdp::TARGETS;
use metaprim_core::strategy::quadrature::GaussRule;
use metaprim_core::strategy::transition::{
    laplace_miss_rate, transition_matrix, TransitionMatrix, MAX_OUTCOMES,
};
use metaprim_core::strategy::StrategyError;
use metaprim_learners::crkr::{Acceptance, CrkrOptions, Prior};
use metaprim_learners::{ConfigError, LearnError, Learner};
use metaprim_tasks::throw_game::thrower::Thrower;
use metaprim_tasks::throw_game::ThrowError;
use metaprim_tasks::TaskError;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The strategy level's refusal as a study error (the core's [`StrategyError`], named).
pub fn strategy_error(e: StrategyError) -> LearnError {
    LearnError::Numeric(match e {
        StrategyError::NotFinite => "strategy level: a value is NaN or infinite",
        StrategyError::NonPositiveVariance => "strategy level: a behaviour's variance is not > 0",
        StrategyError::DimensionMismatch => "strategy level: a dimension is out of range",
        StrategyError::BadOrder => "strategy level: quadrature order out of range",
        StrategyError::BadProbability => {
            "strategy level: a probability or the discount is outside its range"
        }
        StrategyError::NoConvergence => "strategy level: policy iteration did not converge",
        _ => "strategy level: refused its input",
    })
}

/// A simulated throw's refusal as a study error.
pub fn throw_error(e: ThrowError) -> LearnError {
    LearnError::Task(match e {
        ThrowError::NotFinite => TaskError::NotFinite,
        ThrowError::DimensionMismatch => TaskError::DimensionMismatch,
        _ => TaskError::NoOutcome,
    })
}

/// The error of a learner that returned a NaN or infinite mean, variance or meta-parameter.
pub const NOT_FINITE: LearnError = LearnError::Numeric(
    "the behaviour learner returned a non-finite mean, variance or meta-parameter",
);

/// The tuned CrKR options of the behaviour level: what `throw-game`'s learner options default to
/// ([`CrkrBehaviourOptions::crkr_options`], through [`super::learner_defaults_for`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrkrBehaviourOptions {
    /// Kernel bandwidth on the state (target centre), in m.
    pub bandwidth_m: f64,
    /// Ridge λ (paper default 0.5).
    pub lambda: f64,
    /// Buffer capacity.
    pub capacity: usize,
    /// What to do when the buffer is full.
    pub eviction: Eviction<f64>,
    /// Variance formula.
    pub variance: VarianceMode,
    /// Multiplier of σ on both meta-parameters (m/s per unit of σ); the same on both so the
    /// draws stay isotropic, N(γ̄, σ² scale² I), as the transition integral assumes.
    pub exploration_scale: f64,
}

impl CrkrBehaviourOptions {
    /// The options for the BioRob ([`metaprim_tasks::throw_game::biorob`]): the state is a target's height (targets
    /// 0.3 m apart), so the bandwidth is 0.15 m (neighbouring targets again at kernel value e⁻²,
    /// as the simulation's 0.5 m for targets 1 m apart); the meta-parameters are in units of their
    /// limits, so the exploration scale is 0.15 per unit of σ (the simulation's 2 m/s against
    /// velocities of ~5–9 m/s, scaled to a range of ~1). The rest as [`Default`].
    pub fn biorob() -> Self {
        Self {
            bandwidth_m: 0.15,
            exploration_scale: 0.15,
            ..Self::default()
        }
    }
}

impl Default for CrkrBehaviourOptions {
    /// Bandwidth 0.5 m, λ = 1 (not the paper's 0.5: see the last point), capacity 24 with `LocalWorst { k: 8 }` eviction, the box
    /// variance of Algorithm 1, exploration scale 2 m/s.
    ///
    /// - The small buffer with local eviction keeps about the 8 best throws per target (a new
    ///   throw replaces the worst of its 8 nearest samples if it is better, else it is rejected),
    ///   so the cost-weighted mean follows the best throws instead of averaging every
    ///   exploratory one. At capacity 256 (little evicted within 10 games) the player hardly
    ///   improved in the sweep below (P(intended) 0.31 / 0.39 / 0.42, score 5.7 / 5.1 / 5.1).
    /// - The box variance falls with the cost of the nearby samples (instead of keeping the floor
    ///   λ of the text variance), so accuracy, and with it P^b_bb, can approach 1.
    ///
    /// Measured by a sweep (then a test of the game's driver; its velocity-weight part is now
    /// `cargo test -p metaprim-study --lib throw_game::game_tests::sweep -- --ignored
    /// --nocapture`, the options are `metaprim throw-game`'s flags) (10 seeds 11..=20, 10 games each; velocity weight 0.001; mean P(intended) over
    /// the three behaviours after games 1 / 5 / 10, mean final score of game 1 / 5 / 8-10, throws of
    /// game 1 / 5 / 10): these defaults 0.33 / 0.55 / 0.65, 7.1 / 8.0 / 10.0, 58 / 10 / 7 throws;
    /// λ = 0.1: 0.19 / 0.40 / 0.52, 0.0 / 10.0 / 10.0, 100 / 27 / 16; capacity 12, λ 0.1:
    /// 0.21 / 0.46 / 0.52; velocity weight 0.01: 0.26 / 0.46 / 0.51, 5.9 / 9.7 / 9.9, 63 / 16 / 16.
    /// (That sweep ran at λ = 0.5.)
    /// - λ = 1 instead of 0.5: the mean follows the cheap throws more strongly (the cost
    ///   regularizer λC weighs against the kernel) and the box variance explores more, so target 3
    ///   (the 3-point throw the safe strategy uses most) is learned sooner. Measured with
    ///   `metaprim throw-game --runs 10 --games 10 --seed S [--lambda 0.5]`, seeds 1 / 2 / 3: mean
    ///   throws per game over games 8-10 4.97 / 4.70 / 6.17 at λ = 1 against 7.93 / 10.13 / 6.63
    ///   at λ = 0.5; mean P(intended) over the behaviours at throw 50 0.44 / 0.50 / 0.50 against
    ///   0.47 / 0.36 / 0.45; no busts at λ = 1 (one in 100 games at 0.5, seeds 1, 2).
    fn default() -> Self {
        Self {
            bandwidth_m: 0.5,
            lambda: 1.0,
            capacity: 24,
            eviction: Eviction::LocalWorst { k: 8 },
            variance: VarianceMode::Box,
            exploration_scale: 2.0,
        }
    }
}

impl CrkrBehaviourOptions {
    /// The registry's CrKR options of these: bandwidth, λ, capacity, eviction and variance as
    /// given, the prior mean γ⁰ (the demonstration), every throw offered to the buffer
    /// ([`Acceptance::All`]: γ⁰ hits nothing, so a learner storing hits only would never start),
    /// the exploration scale on both meta-parameters, no forgetting window.
    pub fn crkr_options(&self) -> CrkrOptions {
        CrkrOptions {
            bandwidths: vec![self.bandwidth_m],
            lambda: self.lambda,
            capacity: self.capacity,
            eviction: self.eviction,
            variance: self.variance,
            prior: Prior::Initial,
            acceptance: Acceptance::All,
            exploration_scale: vec![self.exploration_scale; 2],
            max_age: None,
            bandwidth_pilot: None,
            active: None,
        }
    }
}

/// How the strategy level estimates P(miss | b), the outcome the paper's overlap integral does
/// not contain (see the core's [`metaprim_core::strategy::transition`] docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissModel {
    /// Laplace's rule over behaviour b's own last `miss_window` throws among the last
    /// 3 × `miss_window` of all (the first version). A
    /// behaviour the strategy rarely chooses keeps m_b ≈ ½ however well its policy has learned,
    /// and no behaviour gets above 1 − 1/(W + 2) (0.917 at W = 10).
    Laplace,
    /// Self-normalized importance sampling over the last `miss_window` throws of *every*
    /// behaviour: throw i, drawn from N(μ_i, v_i I) for the behaviour it was aimed at, weighs
    /// w_i = N(γ_i; γ̄_b, σ²_b I) / N(γ_i; μ_i, v_i I) for behaviour b, so m̂_b = Σ w_i miss_i /
    /// Σ w_i estimates P(miss | γ ~ p^b) with b's *current* policy from every throw that landed
    /// where b now aims (what hit or missed depends on γ only, whoever threw it). Laplace's rule
    /// over the effective sample size n = (Σ w)²/Σ w² keeps it off 0 and 1: m_b = (n m̂_b + 1) /
    /// (n + 2).
    Importance,
}

/// Options of the strategy level's player.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlayerConfig {
    /// Gauss–Hermite order per axis of the transition integral (1 to 32; default 16, error
    /// ~1e-4, see the core's transition docs).
    pub quadrature_order: usize,
    /// The miss-rate estimator (default [`MissModel::Importance`]).
    pub miss_model: MissModel,
    /// Number of recent throws the miss rate is estimated from (≥ 1; default 200): a behaviour's
    /// own for [`MissModel::Laplace`], every behaviour's for [`MissModel::Importance`].
    pub miss_window: usize,
    /// Whether a throw that hit another target than the aimed one is also given to the behaviour
    /// level as a throw at the target it hit (default true, see [`super::ThrowGame`]).
    pub relabel_hits: bool,
    /// Whether the hit outcomes, too, are measured from the throws (default false: the paper's
    /// overlap integral alone gives them). With it, behaviour b's row is the overlap row blended
    /// with the importance-sampled outcome frequencies of the recent throws under b's current
    /// policy: (n f̂_o + 2 P_overlap(o | b)) / (n + 2), n the effective sample size (as the miss
    /// rate of [`MissModel::Importance`]). The overlap integral cannot see a robot's execution
    /// noise, which moves a landing without moving the meta-parameters (BENCHMARKS, BioRob).
    pub measured_hits: bool,
    /// Discount of the MDP, (0, 1]; default 1 (the paper's undiscounted game).
    pub discount: f64,
    /// Safety cap on the throws of one game (≥ 1; default 100).
    pub max_throws: usize,
}

impl Default for PlayerConfig {
    fn default() -> Self {
        Self {
            quadrature_order: 16,
            miss_model: MissModel::Importance,
            miss_window: 200,
            relabel_hits: true,
            measured_hits: false,
            discount: 1.0,
            max_throws: 100,
        }
    }
}

/// One game: a row of `games.csv` (`run,game,final_score,throws,busted`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GameRecord {
    /// The reward: the score when standing, −10 after a bust.
    pub final_score: i32,
    /// Throws made.
    pub throws: usize,
    /// Whether the game ended in a bust.
    pub busted: bool,
    /// Whether the safety cap ended the game (module docs).
    pub capped: bool,
}

/// A behaviour's policy N(mean, variance I): (mean, variance).
pub type Policy = ([f64; 2], f64);

/// A past throw as the miss-rate estimators see it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The behaviour aimed with, 0..3.
    pub behaviour: usize,
    /// Drawn meta-parameters, as the learner handed them out: clamped to the limits, as a board
    /// clamps (a draw beyond a limit is counted at the limit, a small error of the density at
    /// the limits only).
    pub drawn: [f64; 2],
    /// The mean of the policy they were drawn from, N(mean, var I).
    pub mean: [f64; 2],
    /// Its variance.
    pub var: f64,
    /// Whether the throw hit nothing.
    pub miss: bool,
    /// The target hit, if any.
    pub hit: Option<usize>,
}

/// Log of N(x; μ, v I) in 2-D up to the constant −ln 2π.
fn log_density(x: [f64; 2], mean: [f64; 2], var: f64) -> f64 {
    let d2 = (x[0] - mean[0]).powi(2) + (x[1] - mean[1]).powi(2);
    -0.5 * d2 / var - var.ln()
}

/// What of a [`Player`] changes over a run (its recent throws and its throw count): what a
/// checkpoint keeps.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlayerState {
    recent: VecDeque<Trial>,
    total_throws: u64,
}

/// The strategy level across games: the quadrature rule and the recent throws.
pub struct Player {
    cfg: PlayerConfig,
    rule: GaussRule<f64>,
    state: PlayerState,
}

impl Player {
    /// A player with no throws yet; a miss window or throw cap of 0, a discount outside (0, 1]
    /// or a quadrature order outside 1..=32 is refused.
    pub fn new(cfg: PlayerConfig) -> Result<Self, LearnError> {
        let bad = LearnError::Config(ConfigError::OutOfRange {
            learner: "throw-game player",
            option:
                "miss window >= 1, throw cap >= 1, discount in (0, 1], quadrature order 1 to 32",
        });
        if cfg.miss_window == 0
            || cfg.max_throws == 0
            || !(cfg.discount > 0.0 && cfg.discount <= 1.0)
        {
            return Err(bad);
        }
        let rule = GaussRule::hermite(cfg.quadrature_order).map_err(|_| bad)?;
        Ok(Self {
            cfg,
            rule,
            state: PlayerState::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlayerConfig {
        &self.cfg
    }

    /// Throws made over all games so far.
    pub fn total_throws(&self) -> u64 {
        self.state.total_throws
    }

    /// What changes over a run ([`PlayerState`]).
    pub fn state(&self) -> &PlayerState {
        &self.state
    }

    /// Puts a [`Player::state`] back.
    pub fn set_state(&mut self, state: PlayerState) {
        self.state = state;
    }

    /// The miss rate of behaviour `b` whose current policy is N(`mean`, `var` I) (module docs of
    /// [`MissModel`]).
    pub fn miss_rate(&self, b: usize, mean: [f64; 2], var: f64) -> f64 {
        let recent = &self.state.recent;
        match self.cfg.miss_model {
            MissModel::Laplace => {
                let own = recent.iter().filter(|t| t.behaviour == b);
                let (mut n, mut m) = (0u32, 0u32);
                for t in own.rev().take(self.cfg.miss_window) {
                    n += 1;
                    m += u32::from(t.miss);
                }
                laplace_miss_rate(m, n)
            }
            MissModel::Importance => {
                let lw: Vec<f64> = recent
                    .iter()
                    .map(|t| log_density(t.drawn, mean, var) - log_density(t.drawn, t.mean, t.var))
                    .collect();
                let Some(top) = lw.iter().copied().reduce(f64::max) else {
                    return 0.5;
                };
                if !top.is_finite() {
                    return 0.5;
                }
                let (mut sw, mut sw2, mut smiss) = (0.0, 0.0, 0.0);
                for (t, l) in recent.iter().zip(&lw) {
                    let w = (l - top).exp();
                    sw += w;
                    sw2 += w * w;
                    if t.miss {
                        smiss += w;
                    }
                }
                let n_eff = sw * sw / sw2;
                (n_eff * smiss / sw + 1.0) / (n_eff + 2.0)
            }
        }
    }

    /// The transition probabilities from the learner's current policies and the miss rates
    /// (`scale`: the learner's exploration scale, module docs).
    pub fn transitions(
        &self,
        robot: &dyn Thrower,
        learner: &mut dyn Learner,
        scale: f64,
    ) -> Result<TransitionMatrix<f64>, LearnError> {
        self.policies_and_transitions(robot, learner, scale)
            .map(|(_, p)| p)
    }

    /// The learner's policy (mean, variance) per behaviour, one query each (a Predict request
    /// on a board), and the transition probabilities from them.
    pub fn policies_and_transitions(
        &self,
        robot: &dyn Thrower,
        learner: &mut dyn Learner,
        scale: f64,
    ) -> Result<([Policy; TARGETS], TransitionMatrix<f64>), LearnError> {
        let mut pol = [([0.0; 2], 0.0); TARGETS];
        let mut means = [0.0; 2 * TARGETS];
        let mut vars = [0.0; TARGETS];
        let mut miss = [0.0; TARGETS];
        for b in 0..TARGETS {
            let mut m = [0.0; 2];
            let var = learner
                .predict_with_variance(&[robot.state(b).map_err(throw_error)?], &mut m)?
                .ok_or(ConfigError::NoVariance)?;
            let v = var * scale * scale;
            if !m.iter().all(|x| x.is_finite()) || !v.is_finite() {
                return Err(NOT_FINITE);
            }
            pol[b] = (m, v);
            means[2 * b..2 * b + 2].copy_from_slice(&m);
            vars[b] = v;
            miss[b] = if v > 0.0 {
                self.miss_rate(b, m, v)
            } else {
                0.5
            };
        }
        let p = transition_matrix(&means, &vars, &miss, 2, &self.rule).map_err(strategy_error)?;
        if !self.cfg.measured_hits {
            return Ok((pol, p));
        }
        let mut rows = [[0.0; MAX_OUTCOMES]; TARGETS];
        for (b, row) in rows.iter_mut().enumerate() {
            let row = &mut row[..=TARGETS];
            row.copy_from_slice(p.row(b));
            let (m, v) = pol[b];
            if let Some((n, freq)) = self.outcome_frequencies(m, v) {
                for (r, f) in row.iter_mut().zip(freq) {
                    *r = (n * f + 2.0 * *r) / (n + 2.0);
                }
            }
        }
        let p = TransitionMatrix::from_rows(&rows, 1e-9).map_err(strategy_error)?;
        Ok((pol, p))
    }

    /// Self-normalized importance-sampled frequencies `[hit 0, hit 1, hit 2, miss]` of the
    /// recent throws under the policy N(`mean`, `var` I), and their effective sample size
    /// (`None` without throws or with a degenerate weight).
    fn outcome_frequencies(&self, mean: [f64; 2], var: f64) -> Option<(f64, [f64; TARGETS + 1])> {
        if var <= 0.0 {
            return None;
        }
        let recent = &self.state.recent;
        let lw: Vec<f64> = recent
            .iter()
            .map(|t| log_density(t.drawn, mean, var) - log_density(t.drawn, t.mean, t.var))
            .collect();
        let top = lw.iter().copied().reduce(f64::max)?;
        if !top.is_finite() {
            return None;
        }
        let (mut sw, mut sw2) = (0.0, 0.0);
        let mut f = [0.0; TARGETS + 1];
        for (t, l) in recent.iter().zip(&lw) {
            let w = (l - top).exp();
            sw += w;
            sw2 += w * w;
            f[t.hit.unwrap_or(TARGETS)] += w;
        }
        for x in &mut f {
            *x /= sw;
        }
        Some((sw * sw / sw2, f))
    }

    /// Records a throw made: the miss-rate estimators' window takes it (dropping the oldest
    /// beyond the window) and the throw count grows.
    pub fn record(&mut self, trial: Trial) {
        let cap = match self.cfg.miss_model {
            // Enough to hold the last W of each behaviour in all but lopsided games.
            MissModel::Laplace => self.cfg.miss_window * TARGETS,
            MissModel::Importance => self.cfg.miss_window,
        };
        let recent = &mut self.state.recent;
        if recent.len() >= cap {
            recent.pop_front();
        }
        recent.push_back(trial);
        self.state.total_throws += 1;
    }
}
