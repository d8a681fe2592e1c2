//! The game's driver (paper sec. 3.4.1, 3.4.2): one game is a sequence of throws, each chosen by
//! the strategy level's policy from the current score; the behaviour level executes them.
//!
//! Per decision:
//! 1. The transition probabilities are **recomputed before every decision** (so after every
//!    throw) from the behaviour learner's current policies N(γ̄_b, σ²_b I) at the three targets'
//!    states ([`metaprim_core::strategy::transition`], Gauss–Hermite of order
//!    [`PlayerConfig::quadrature_order`]), with the empirical miss rate m_b of each behaviour's
//!    last [`PlayerConfig::miss_window`] throws (Laplace's rule, (misses + 1)/(throws + 2);
//!    the window lets the rate follow the improving learner).
//! 2. The policy is re-solved by policy iteration ([`metaprim_core::strategy::mdp`]; ties to the
//!    higher behaviour) and its behaviour at the current score is taken.
//! 3. Stand ends the game with the score. Aim at b: the learner draws meta-parameters for b's
//!    state, they are clamped into the simulation's limits, thrown, and the learner observes the
//!    throw (state, meta-parameters, cost). A hit of target o adds its points (whichever target
//!    was aimed at); above 10 the game ends in a bust, worth −10; a miss changes nothing.
//!
//! The rules put no limit on the throws; [`PlayerConfig::max_throws`] is a safety cap only (a
//! capped game ends as if the player stood, and says so in [`GameRecord::capped`]).
//!
//! The behaviour level is a [`BehaviourLearner`]; [`LearnerBehaviour`] is any [`Learner`] of the
//! registry that gives a variance, used only through that trait (so the CrKR policy can live on
//! a board: [`metaprim_learners::remote::RemoteCrkr`]); [`LearnerBehaviour::crkr`] is CrKR in process
//! ([`CrkrLearner`] at f64 or f32), [`FnLearner`] wraps closures.

use metaprim_core::crkr::{CrkrError, Eviction, VarianceMode};
use metaprim_core::strategy::mdp::{self, Behaviour, BUST_REWARD, TARGETS};
use metaprim_core::strategy::quadrature::GaussRule;
use metaprim_core::strategy::transition::{
    laplace_miss_rate, transition_matrix, TransitionMatrix, MAX_OUTCOMES,
};
use metaprim_core::strategy::StrategyError;
use metaprim_learners::crkr::{Acceptance, CrkrLearner, CrkrOptions, InitialExample, Prior};
use metaprim_learners::{LearnError, Learner, Scalar};
use metaprim_tasks::throw_game::thrower::Thrower;
#[cfg(test)]
use metaprim_tasks::throw_game::ThrowGameSim;
use metaprim_tasks::throw_game::{ThrowError, ThrowOutcome};
use metaprim_tasks::Outcome;
use std::collections::VecDeque;
use std::fmt;

/// Why a game could not be played.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum GameError {
    /// The simulation refused a throw.
    Throw(ThrowError),
    /// The strategy level refused its input (e.g. a learner's variance ≤ 0).
    Strategy(StrategyError),
    /// The CrKR learner failed.
    Crkr(CrkrError),
    /// The behaviour level's learner failed otherwise (e.g. its board link): the message.
    Learner(String),
    /// The behaviour level's learner gives no variance, which the strategy level needs.
    NoVariance,
    /// A learner returned a NaN or infinite mean, variance or meta-parameter.
    LearnerNotFinite,
    /// A configuration value is out of range (order, window, discount, cap, bandwidth, ...).
    BadConfig,
}

impl fmt::Display for GameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Throw(e) => write!(f, "throw: {e}"),
            Self::Strategy(e) => write!(f, "strategy level: {e}"),
            Self::Crkr(e) => write!(f, "CrKR: {e}"),
            Self::Learner(m) => write!(f, "behaviour learner: {m}"),
            Self::NoVariance => f.write_str("the behaviour learner gives no variance"),
            Self::LearnerNotFinite => f.write_str("learner returned a non-finite value"),
            Self::BadConfig => f.write_str("configuration out of range"),
        }
    }
}

impl std::error::Error for GameError {}

impl From<ThrowError> for GameError {
    fn from(e: ThrowError) -> Self {
        Self::Throw(e)
    }
}
impl From<StrategyError> for GameError {
    fn from(e: StrategyError) -> Self {
        Self::Strategy(e)
    }
}
impl From<CrkrError> for GameError {
    fn from(e: CrkrError) -> Self {
        Self::Crkr(e)
    }
}
impl From<LearnError> for GameError {
    /// CrKR's own errors stay [`GameError::Crkr`]; the rest keep their message.
    fn from(e: LearnError) -> Self {
        match e {
            LearnError::Crkr(e) => Self::Crkr(e),
            e => Self::Learner(e.to_string()),
        }
    }
}

/// The behaviour level: one continuous policy per target, at the target's state s_x.
pub trait BehaviourLearner {
    /// The policy of aiming at `target` (state `state` = its centre in m): mean meta-parameters
    /// and the isotropic variance σ² of the draws (in (m/s)², the variance of each component),
    /// the p^b of the transition integral.
    fn policy(&mut self, target: usize, state: f64) -> Result<([f64; 2], f64), GameError>;
    /// Draws meta-parameters for a throw at `target`.
    fn sample(&mut self, target: usize, state: f64) -> Result<[f64; 2], GameError>;
    /// Learns from a throw at `target` with meta-parameters `meta` (as thrown, after clamping).
    fn observe(
        &mut self,
        target: usize,
        state: f64,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<(), GameError>;
}

/// A [`BehaviourLearner`] from three closures (policy, sample, observe), for plugging in any
/// learner without a type.
pub struct FnLearner<P, S, O> {
    /// (target, state) → (mean, variance).
    pub policy: P,
    /// (target, state) → meta-parameters.
    pub sample: S,
    /// (target, state, meta, outcome) → ().
    pub observe: O,
}

impl<P, S, O> BehaviourLearner for FnLearner<P, S, O>
where
    P: FnMut(usize, f64) -> Result<([f64; 2], f64), GameError>,
    S: FnMut(usize, f64) -> Result<[f64; 2], GameError>,
    O: FnMut(usize, f64, [f64; 2], &ThrowOutcome) -> Result<(), GameError>,
{
    fn policy(&mut self, target: usize, state: f64) -> Result<([f64; 2], f64), GameError> {
        (self.policy)(target, state)
    }
    fn sample(&mut self, target: usize, state: f64) -> Result<[f64; 2], GameError> {
        (self.sample)(target, state)
    }
    fn observe(
        &mut self,
        target: usize,
        state: f64,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<(), GameError> {
        (self.observe)(target, state, meta, outcome)
    }
}

/// Options of the CrKR behaviour level ([`LearnerBehaviour::crkr`]).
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
    /// Measured by the sweep `cargo test -p metaprim-host --lib sim::throw_game::game::sweep --
    /// --ignored --nocapture` (10 seeds 11..=20, 10 games each; velocity weight 0.001; mean P(intended) over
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

/// The demonstration CrKR starts from (Algorithm 1's preparation): (s of target 1, γ⁰, c(γ⁰)).
pub fn demonstration(robot: &dyn Thrower) -> Result<InitialExample, GameError> {
    let (g0, c0) = robot.demonstration()?;
    Ok(InitialExample {
        state: vec![robot.state(0)?],
        meta: g0.to_vec(),
        cost: c0,
    })
}

/// A [`Learner`] as the behaviour level, used through the trait only: [`Learner::sample`] draws
/// a throw, [`Learner::observe`] learns from it (every throw offered: `accepted` is true), and
/// [`Learner::predict_with_variance`] gives the policy's mean γ̄_b and σ²_b, whose product with
/// the exploration scale² is the variance of the draws, the p^b = N(γ̄_b, σ²_b scale² I) of the
/// transition integral. With CrKR in process ([`LearnerBehaviour::crkr`]) or on a board
/// ([`metaprim_learners::remote::RemoteCrkr`], where a policy is a Predict request) the game makes
/// the same calls, so a board at f32 plays the games of `--scalar f32` bit for bit.
pub struct LearnerBehaviour {
    learner: Box<dyn Learner>,
    scale: f64,
}

impl LearnerBehaviour {
    /// Wraps `learner`, whose draws are N(mean, variance × `exploration_scale`² I) (finite,
    /// > 0; the scale the learner was configured with).
    pub fn new(learner: Box<dyn Learner>, exploration_scale: f64) -> Result<Self, GameError> {
        if !(exploration_scale.is_finite() && exploration_scale > 0.0) {
            return Err(GameError::BadConfig);
        }
        Ok(Self {
            learner,
            scale: exploration_scale,
        })
    }

    /// CrKR in process at `scalar` for `robot` with the options `opts` and its own generator
    /// seeded by `seed`: [`CrkrLearner`] holding the [`demonstration`], clamping to the robot's
    /// [`Thrower::learner_limits`] as a board does.
    pub fn crkr(
        robot: &dyn Thrower,
        opts: &CrkrBehaviourOptions,
        scalar: Scalar,
        seed: u64,
    ) -> Result<Self, GameError> {
        if !(opts.exploration_scale.is_finite() && opts.exploration_scale > 0.0)
            || opts.capacity == 0
            || opts.capacity > 1 << 16
        {
            return Err(GameError::BadConfig);
        }
        let demo = [demonstration(robot)?];
        let c = opts.crkr_options();
        let limits = robot.learner_limits();
        let learner: Box<dyn Learner> = match scalar {
            Scalar::F64 => {
                Box::new(CrkrLearner::<f64>::new(&c, &demo, seed)?.with_limits(&limits)?)
            }
            Scalar::F32 => {
                Box::new(CrkrLearner::<f32>::new(&c, &demo, seed)?.with_limits(&limits)?)
            }
        };
        Self::new(learner, opts.exploration_scale)
    }

    /// The learner.
    pub fn learner(&self) -> &dyn Learner {
        &*self.learner
    }
}

impl BehaviourLearner for LearnerBehaviour {
    fn policy(&mut self, _target: usize, state: f64) -> Result<([f64; 2], f64), GameError> {
        let mut m = [0.0; 2];
        let var = self
            .learner
            .predict_with_variance(&[state], &mut m)?
            .ok_or(GameError::NoVariance)?;
        Ok((m, var * self.scale * self.scale))
    }
    fn sample(&mut self, _target: usize, state: f64) -> Result<[f64; 2], GameError> {
        let mut m = [0.0; 2];
        self.learner.sample(&[state], &mut m)?;
        Ok(m)
    }
    fn observe(
        &mut self,
        _target: usize,
        state: f64,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<(), GameError> {
        let o = Outcome {
            cost: outcome.cost,
            accepted: true,
            info: (),
        };
        self.learner.observe(&[state], &meta, &o)?;
        Ok(())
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
    /// level as a throw at the target it hit (default true, see [`Player::play_game`]).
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

/// One throw: a row of issue 12's `curve.csv` (`run,game,throw,score_before,behaviour,outcome,
/// cost`) and of `probs.csv` (the matrix the decision used).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrowRecord {
    /// Index of the throw within its game, from 0.
    pub throw: usize,
    /// Index of the throw over all games of this player, from 0.
    pub total_throw: u64,
    /// Score before the throw, 0..=10.
    pub score_before: u8,
    /// The behaviour chosen (never [`Behaviour::Stand`]: standing is no throw).
    pub behaviour: Behaviour,
    /// The meta-parameters thrown (after clamping).
    pub meta: [f64; 2],
    /// What the simulation said (cost, target hit, landing).
    pub outcome: ThrowOutcome,
    /// Score after the throw; `None` = bust.
    pub score_after: Option<u8>,
    /// The transition probabilities the decision was made with.
    pub probs: TransitionMatrix<f64>,
}

/// One game: a row of `games.csv` (`run,game,final_score,throws,busted`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
type Policy = ([f64; 2], f64);

/// A past throw as the miss-rate estimators see it.
#[derive(Clone, Copy, Debug)]
struct Trial {
    behaviour: usize,
    /// Drawn meta-parameters, as the learner handed them out: clamped to the limits, as a board
    /// clamps (a draw beyond a limit is counted at the limit, a small error of the density at
    /// the limits only).
    drawn: [f64; 2],
    /// The policy they were drawn from, N(mean, var I).
    mean: [f64; 2],
    var: f64,
    miss: bool,
    /// The target hit, if any.
    hit: Option<usize>,
}

/// Log of N(x; μ, v I) in 2-D up to the constant −ln 2π.
fn log_density(x: [f64; 2], mean: [f64; 2], var: f64) -> f64 {
    let d2 = (x[0] - mean[0]).powi(2) + (x[1] - mean[1]).powi(2);
    -0.5 * d2 / var - var.ln()
}

/// The strategy level across games: the quadrature rule and the recent throws.
pub struct Player {
    cfg: PlayerConfig,
    rule: GaussRule<f64>,
    recent: VecDeque<Trial>,
    total_throws: u64,
}

impl Player {
    /// A player with no throws yet.
    pub fn new(cfg: PlayerConfig) -> Result<Self, GameError> {
        if cfg.miss_window == 0
            || cfg.max_throws == 0
            || !(cfg.discount > 0.0 && cfg.discount <= 1.0)
        {
            return Err(GameError::BadConfig);
        }
        let rule = GaussRule::hermite(cfg.quadrature_order).map_err(|_| GameError::BadConfig)?;
        Ok(Self {
            cfg,
            rule,
            recent: VecDeque::new(),
            total_throws: 0,
        })
    }

    /// Throws made over all games so far.
    pub fn total_throws(&self) -> u64 {
        self.total_throws
    }

    /// The miss rate of behaviour `b` whose current policy is N(`mean`, `var` I) (module docs of
    /// [`MissModel`]).
    pub fn miss_rate(&self, b: usize, mean: [f64; 2], var: f64) -> f64 {
        match self.cfg.miss_model {
            MissModel::Laplace => {
                let own = self.recent.iter().filter(|t| t.behaviour == b);
                let (mut n, mut m) = (0u32, 0u32);
                for t in own.rev().take(self.cfg.miss_window) {
                    n += 1;
                    m += u32::from(t.miss);
                }
                laplace_miss_rate(m, n)
            }
            MissModel::Importance => {
                let lw: Vec<f64> = self
                    .recent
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
                for (t, l) in self.recent.iter().zip(&lw) {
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

    /// The transition probabilities from the learner's current policies and the miss rates.
    pub fn transitions(
        &self,
        robot: &dyn Thrower,
        learner: &mut dyn BehaviourLearner,
    ) -> Result<TransitionMatrix<f64>, GameError> {
        self.policies_and_transitions(robot, learner)
            .map(|(_, p)| p)
    }

    /// The learner's policy (mean, variance) per behaviour, one query each, and the
    /// transition probabilities from them.
    fn policies_and_transitions(
        &self,
        robot: &dyn Thrower,
        learner: &mut dyn BehaviourLearner,
    ) -> Result<([Policy; TARGETS], TransitionMatrix<f64>), GameError> {
        let mut pol = [([0.0; 2], 0.0); TARGETS];
        let mut means = [0.0; 2 * TARGETS];
        let mut vars = [0.0; TARGETS];
        let mut miss = [0.0; TARGETS];
        for b in 0..TARGETS {
            let (m, v) = learner.policy(b, robot.state(b)?)?;
            if !m.iter().all(|x| x.is_finite()) || !v.is_finite() {
                return Err(GameError::LearnerNotFinite);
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
        let p = transition_matrix(&means, &vars, &miss, 2, &self.rule)?;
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
        Ok((pol, TransitionMatrix::from_rows(&rows, 1e-9)?))
    }

    /// Self-normalized importance-sampled frequencies `[hit 0, hit 1, hit 2, miss]` of the
    /// recent throws under the policy N(`mean`, `var` I), and their effective sample size
    /// (`None` without throws or with a degenerate weight).
    fn outcome_frequencies(&self, mean: [f64; 2], var: f64) -> Option<(f64, [f64; TARGETS + 1])> {
        if var <= 0.0 {
            return None;
        }
        let lw: Vec<f64> = self
            .recent
            .iter()
            .map(|t| log_density(t.drawn, mean, var) - log_density(t.drawn, t.mean, t.var))
            .collect();
        let top = lw.iter().copied().reduce(f64::max)?;
        if !top.is_finite() {
            return None;
        }
        let (mut sw, mut sw2) = (0.0, 0.0);
        let mut f = [0.0; TARGETS + 1];
        for (t, l) in self.recent.iter().zip(&lw) {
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

    /// Plays one game from score 0 (module docs). Returns the game and its throws.
    ///
    /// With [`PlayerConfig::relabel_hits`], a throw aimed at b that hit another target o is
    /// also observed by the behaviour level as a throw at o, with its cost against o
    /// ([`Thrower::cost_for`]): the landing was observed either way, and it is a real sample of
    /// meta-parameters that reach o. Without it a behaviour the safe strategy seldom chooses
    /// (aim at 2: 3 + 3 + 3 + 1 reaches 10 without it) gets almost no samples of its own and
    /// its policy stays wide (BENCHMARKS, issue 12).
    pub fn play_game(
        &mut self,
        robot: &mut dyn Thrower,
        learner: &mut dyn BehaviourLearner,
    ) -> Result<(GameRecord, Vec<ThrowRecord>), GameError> {
        let mut score = 0u8;
        let mut throws = Vec::new();
        loop {
            if throws.len() >= self.cfg.max_throws {
                let game = GameRecord {
                    final_score: i32::from(score),
                    throws: throws.len(),
                    busted: false,
                    capped: true,
                };
                return Ok((game, throws));
            }
            let (policies, probs) = self.policies_and_transitions(robot, learner)?;
            let policy = mdp::policy_iteration(&probs, self.cfg.discount)?;
            let behaviour = policy
                .behaviour(score)
                .ok_or(GameError::Strategy(StrategyError::DimensionMismatch))?;
            let Some(b) = behaviour.target() else {
                let game = GameRecord {
                    final_score: i32::from(score),
                    throws: throws.len(),
                    busted: false,
                    capped: false,
                };
                return Ok((game, throws));
            };
            let state = robot.state(b)?;
            // The policy the transitions were computed from (no second query: on a board, one
            // Predict request fewer per throw).
            let (mean, var) = policies[b];
            let drawn = learner.sample(b, state)?;
            if !drawn.iter().all(|x| x.is_finite()) {
                return Err(GameError::LearnerNotFinite);
            }
            let meta = robot.clamp_meta(drawn);
            let outcome = robot.throw(b, meta)?;
            learner.observe(b, state, meta, &outcome)?;
            if let Some(o) = outcome.hit.filter(|&o| o != b && self.cfg.relabel_hits) {
                let as_o = ThrowOutcome {
                    cost: robot.cost_for(o, meta, &outcome)?,
                    ..outcome
                };
                learner.observe(o, robot.state(o)?, meta, &as_o)?;
            }
            let cap = match self.cfg.miss_model {
                // Enough to hold the last W of each behaviour in all but lopsided games.
                MissModel::Laplace => self.cfg.miss_window * TARGETS,
                MissModel::Importance => self.cfg.miss_window,
            };
            if self.recent.len() >= cap {
                self.recent.pop_front();
            }
            self.recent.push_back(Trial {
                behaviour: b,
                drawn,
                mean,
                var,
                miss: outcome.hit.is_none(),
                hit: outcome.hit,
            });
            let score_after = match outcome.hit {
                Some(o) => mdp::score_after_hit(score, o)?,
                None => Some(score),
            };
            throws.push(ThrowRecord {
                throw: throws.len(),
                total_throw: self.total_throws,
                score_before: score,
                behaviour,
                meta,
                outcome,
                score_after,
                probs,
            });
            self.total_throws += 1;
            match score_after {
                Some(s) => score = s,
                None => {
                    let game = GameRecord {
                        final_score: i32::from(BUST_REWARD),
                        throws: throws.len(),
                        busted: true,
                        capped: false,
                    };
                    return Ok((game, throws));
                }
            }
        }
    }
}
#[cfg(test)]
mod tests_access {
    pub(crate) use super::tests::crkr_runs_with as runs;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A learner that always throws the hand-computed centre velocities (ḃ_z = 0) with a tiny
    /// variance: the perfect player.
    fn perfect() -> impl BehaviourLearner {
        let v = [4.4294, 6.6441, 8.8589];
        FnLearner {
            policy: move |b: usize, _s: f64| Ok(([v[b], 0.0], 1e-4)),
            sample: move |b: usize, _s: f64| Ok([v[b], 0.0]),
            observe: |_: usize, _: f64, _: [f64; 2], _: &ThrowOutcome| Ok(()),
        }
    }

    #[test]
    fn a_perfect_player_reaches_ten_in_four_throws_once_its_miss_rates_are_known() {
        let mut sim = ThrowGameSim::new();
        let mut player = Player::new(PlayerConfig::default()).unwrap();
        let mut learner = perfect();
        let mut last = None;
        for _ in 0..6 {
            let (game, throws) = player.play_game(&mut sim, &mut learner).unwrap();
            assert!(!game.busted && !game.capped);
            for t in &throws {
                assert_eq!(t.outcome.hit, t.behaviour.target(), "a perfect throw hits");
                assert_eq!(
                    t.score_after.unwrap(),
                    t.score_before + sim.targets()[t.outcome.hit.unwrap()].points
                );
            }
            last = Some((game, throws));
        }
        let (game, throws) = last.unwrap();
        assert_eq!(game.final_score, 10);
        assert_eq!(game.throws, 4);
        let seq: Vec<_> = throws.iter().map(|t| t.behaviour).collect();
        assert_eq!(
            seq,
            [
                Behaviour::Aim3,
                Behaviour::Aim3,
                Behaviour::Aim3,
                Behaviour::Aim1
            ]
        );
    }

    /// A player whose aim-1 throw always lands on target 2 (an execution error its policy
    /// cannot show): the overlap integral keeps P(hit 2 | aim 1) near 0, the measured hits see it.
    #[test]
    fn measured_hits_see_what_the_overlap_integral_cannot() {
        let v = [6.6441, 6.6441, 8.8589];
        let off = move || FnLearner {
            policy: move |b: usize, _s: f64| Ok(([[4.4294, 6.6441, 8.8589][b], 0.0], 1e-4)),
            sample: move |b: usize, _s: f64| Ok([v[b], 0.0]),
            observe: |_: usize, _: f64, _: [f64; 2], _: &ThrowOutcome| Ok(()),
        };
        let mut p_hit_2 = [0.0; 2];
        for (k, measured_hits) in [false, true].into_iter().enumerate() {
            let cfg = PlayerConfig {
                measured_hits,
                ..PlayerConfig::default()
            };
            let mut player = Player::new(cfg).unwrap();
            let (mut sim, mut learner) = (ThrowGameSim::new(), off());
            for _ in 0..4 {
                player.play_game(&mut sim, &mut learner).unwrap();
            }
            let p = player.transitions(&sim, &mut learner).unwrap();
            let sum: f64 = p.row(0).iter().sum();
            assert!((sum - 1.0).abs() < 1e-9, "{:?}", p.row(0));
            p_hit_2[k] = p.hit(0, 1);
        }
        println!(
            "P(hit 2 | aim 1): overlap {:.3}, measured {:.3}",
            p_hit_2[0], p_hit_2[1]
        );
        assert!(p_hit_2[0] < 0.01, "{p_hit_2:?}");
        assert!(p_hit_2[1] > 0.3, "{p_hit_2:?}");
    }

    #[test]
    fn bad_config_and_learner_output_are_errors() {
        let bad = |c: PlayerConfig| Player::new(c).err();
        let d = PlayerConfig::default();
        assert_eq!(
            bad(PlayerConfig {
                quadrature_order: 0,
                ..d
            }),
            Some(GameError::BadConfig)
        );
        assert_eq!(
            bad(PlayerConfig {
                miss_window: 0,
                ..d
            }),
            Some(GameError::BadConfig)
        );
        assert_eq!(
            bad(PlayerConfig {
                discount: f64::NAN,
                ..d
            }),
            Some(GameError::BadConfig)
        );
        let mut sim = ThrowGameSim::new();
        let mut player = Player::new(d).unwrap();
        let mut nan = FnLearner {
            policy: |_: usize, _: f64| Ok(([f64::NAN, 0.0], 1.0)),
            sample: |_: usize, _: f64| Ok([1.0, 0.0]),
            observe: |_: usize, _: f64, _: [f64; 2], _: &ThrowOutcome| Ok(()),
        };
        assert_eq!(
            player.play_game(&mut sim, &mut nan).err(),
            Some(GameError::LearnerNotFinite)
        );
        let mut zero_var = FnLearner {
            policy: |_: usize, _: f64| Ok(([1.0, 0.0], 0.0)),
            sample: |_: usize, _: f64| Ok([1.0, 0.0]),
            observe: |_: usize, _: f64, _: [f64; 2], _: &ThrowOutcome| Ok(()),
        };
        assert_eq!(
            player.play_game(&mut sim, &mut zero_var).err(),
            Some(GameError::Strategy(StrategyError::NonPositiveVariance))
        );
        let o = CrkrBehaviourOptions {
            exploration_scale: 0.0,
            ..Default::default()
        };
        assert_eq!(
            LearnerBehaviour::crkr(&sim, &o, Scalar::F64, 1).err(),
            Some(GameError::BadConfig)
        );
    }

    /// A learner of the registry without a variance (the trait's default) cannot feed the
    /// strategy level; a bad exploration scale is refused.
    #[test]
    fn a_learner_without_variance_is_an_error() {
        struct Mean;
        impl Learner for Mean {
            fn name(&self) -> String {
                "mean".into()
            }
            fn sample(&mut self, _: &[f64], out: &mut [f64]) -> Result<(), LearnError> {
                out.fill(1.0);
                Ok(())
            }
            fn observe(&mut self, _: &[f64], _: &[f64], _: &Outcome) -> Result<(), LearnError> {
                Ok(())
            }
            fn predict(&mut self, _: &[f64], out: &mut [f64]) -> Result<(), LearnError> {
                out.fill(1.0);
                Ok(())
            }
        }
        assert_eq!(
            LearnerBehaviour::new(Box::new(Mean), f64::NAN).err(),
            Some(GameError::BadConfig)
        );
        let mut l = LearnerBehaviour::new(Box::new(Mean), 2.0).unwrap();
        let mut sim = ThrowGameSim::new();
        let mut player = Player::new(PlayerConfig::default()).unwrap();
        assert_eq!(
            player.play_game(&mut sim, &mut l).err(),
            Some(GameError::NoVariance)
        );
    }

    /// Plays `games` games with CrKR for each seed; per game: mean P(intended | b) over the
    /// three behaviours at the game's throws, and the final score.
    fn crkr_runs(seeds: &[u64], games: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        crkr_runs_with(seeds, games, &ThrowGameSim::new(), &Default::default())
    }

    pub(crate) fn crkr_runs_with(
        seeds: &[u64],
        games: usize,
        sim: &ThrowGameSim,
        opts: &CrkrBehaviourOptions,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut sim = *sim;
        let mut p_int = vec![0.0; games];
        let mut score = vec![0.0; games];
        let mut nthrows = vec![0.0; games];
        for &seed in seeds {
            let mut learner = LearnerBehaviour::crkr(&sim, opts, Scalar::F64, seed).unwrap();
            let mut player = Player::new(PlayerConfig::default()).unwrap();
            for g in 0..games {
                let (game, throws) = player.play_game(&mut sim, &mut learner).unwrap();
                // The probabilities after the game (what the next decision will use).
                let p = player.transitions(&sim, &mut learner).unwrap();
                p_int[g] += (0..3).map(|b| p.intended(b)).sum::<f64>() / 3.0;
                score[g] += f64::from(game.final_score);
                nthrows[g] += throws.len() as f64;
            }
        }
        let n = seeds.len() as f64;
        for v in p_int
            .iter_mut()
            .chain(score.iter_mut())
            .chain(nthrows.iter_mut())
        {
            *v /= n;
        }
        (p_int, score, nthrows)
    }

    #[test]
    fn crkr_player_improves_over_ten_games() {
        let (p, s, n) = crkr_runs(&[1, 2, 3, 4, 5], 10);
        println!("mean P(intended) after each game: {p:.3?}");
        println!("mean final score per game: {s:.2?}");
        println!("mean throws per game: {n:.1?}");
        // Measured with the first player (Laplace miss rate over a behaviour's own last 10 throws,
        // no relabelling; seeds 1..=5, λ = 1): mean P(intended) after games 1..10 0.317, 0.434, 0.501,
        // 0.550, 0.566, 0.599, 0.592, 0.574, 0.610, 0.610; mean final score 8.0, 9.6, 9.8, then
        // 10.0 in every game; throws 59.0, 13.8, 6.2, 7.6, 9.0, 8.0, 7.6, 12.0, 7.0, 6.2.
        // (At λ = 0.5: P 0.314 .. 0.560, score 6.0, 9.8, then 10.0; throws 68.4 .. 12.0.)
        // P(intended) stays below 1: Laplace's miss rate over a window of 10 is at least 1/12,
        // and the behaviour the policy rarely uses (aim at 2) keeps a wide policy.
        let last = |v: &[f64]| v[7..].iter().sum::<f64>() / 3.0;
        assert!(last(&p) > p[0] + 0.15, "P(intended) {p:?}");
        assert!(last(&s) >= 9.5 && last(&s) > s[0], "score {s:?}");
        assert!(last(&n) < 0.5 * n[0], "throws {n:?}");
    }
}

/// The tuning sweep behind [`CrkrBehaviourOptions::default`] (ignored: 70 runs of 10 games).
#[cfg(test)]
mod sweep {
    use super::*;

    #[test]
    #[ignore]
    fn sweep() {
        let d = CrkrBehaviourOptions::default();
        let mut default_score = 0.0;
        for &(w, cap, sc, lam) in &[
            (0.001, d.capacity, d.exploration_scale, d.lambda),
            (0.01, 24usize, 2.0, 0.5),
            (0.01, 24, 2.0, 0.1),
            (0.001, 24, 2.0, 0.1),
            (0.001, 12, 2.0, 0.1),
            (0.001, 24, 3.0, 0.1),
            (0.001, 256, 2.0, 0.5),
        ] {
            let sim = ThrowGameSim::new().with_velocity_weight(w).unwrap();
            let o = CrkrBehaviourOptions {
                capacity: cap,
                exploration_scale: sc,
                lambda: lam,
                ..d
            };
            let seeds: Vec<u64> = (11..21).collect();
            let (p, s, n) = super::tests_access::runs(&seeds, 10, &sim, &o);
            let late = (s[7] + s[8] + s[9]) / 3.0;
            if default_score == 0.0 {
                default_score = late;
            }
            println!(
                "w {w} cap {cap} scale {sc} lam {lam}: P {:.2} {:.2} {:.2} | score {:.1} {:.1} {late:.1} | throws {:.0} {:.0} {:.0}",
                p[0], p[4], p[9], s[0], s[4], n[0], n[4], n[9]
            );
        }
        assert!(
            default_score >= 9.5,
            "defaults: late mean score {default_score}"
        );
    }
}
