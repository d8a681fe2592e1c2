//! The throwing game's protocols (paper sec. 3.4):
//! - [`ThrowGame`]: the game itself on the study runner (Fig. 17-20). Each run plays G games;
//!   the strategy level ([`game::Player`]) is the run's state chooser
//!   ([`Protocol::choose_state`]): before every throw it picks the target to aim at from the
//!   score and the learner's current policies, and a game's throws are the runner's learning
//!   episodes. The run ends after its G-th game ([`crate::StateChoice::EndRun`]), with one
//!   evaluation: the run's [`GameLog`] (every game and throw, and P(intended) after the last).
//! - [`ThrowGameTask`] under [`Protocol`]: the behaviour level alone as a study (the mean policy
//!   thrown once at each target, every [`EVAL_EVERY`] throws: its landing, cost and whether it
//!   hit the intended target).
//!
//! The game's files (written by the `throw-game` command; nothing time-dependent):
//! - `curve.csv` ([`GameLog`]'s [`Evaluation::curve_rows`]), one row per throw:
//!   `run,game,throw,score_before,behaviour,outcome,cost` (`behaviour` 1..3 = the target aimed
//!   at, `outcome` 1..3 = the target hit or 0 = a miss; `throw` counts within the game, from 0);
//! - `games.csv` ([`games_csv`]), one row per game: `run,game,final_score,throws,busted`
//!   (`busted` 0/1; a bust scores −10);
//! - `probs.csv` ([`probs_csv`]), the transition matrix each decision used:
//!   `run,throw,behaviour,outcome,p` with `throw` counted over the run's games, from 0, and
//!   `outcome` 1..3 or 0 = miss;
//! - `summary.json` ([`Protocol::summary`] of [`ThrowGame`]).
//!
//! Seeds: run r's learner uses `(seed, LEARNER, r)` as every study's; the BioRob's release
//! noise of run r comes from `(seed, ROBOT_NOISE, r)` ([`robot_for`]). The strategy level draws
//! no random number.

pub mod game;

use crate::{every_points, Evaluation, Outcome, Protocol, StateChoice, StudyRecord};
use game::{strategy_error, throw_error, CrkrBehaviourOptions, GameRecord, Player, PlayerConfig};
use game::{PlayerState, Policy, Trial, NOT_FINITE};
use metaprim_core::strategy::mdp::{self, BUST_REWARD, TARGETS};
use metaprim_core::strategy::transition::TransitionMatrix;
use metaprim_core::Rng;
use metaprim_episode::derive_seed;
use metaprim_learners::{Algo, ConfigError, LearnError, Learner, LearnerSpec};
use metaprim_tasks::throw_game::biorob::BiorobSim;
use metaprim_tasks::throw_game::task::ThrowGameTask;
use metaprim_tasks::throw_game::thrower::Thrower;
use metaprim_tasks::throw_game::{ThrowGameSim, ThrowOutcome};
use metaprim_tasks::{Sample, Task, TaskError};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// The game's robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Robot {
    /// The point-mass simulation of sec. 3.4.3.
    Sim,
    /// The BioRob arm of sec. 3.4.4 (rapier2d, with its reproducibility noise).
    Biorob,
}

impl Robot {
    /// The name in `summary.json` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::Biorob => "biorob",
        }
    }
}

/// Seed stream of the BioRob's reproducibility noise, per run (beside
/// [`metaprim_episode::stream`]'s; a number of its own so it can never coincide with theirs).
pub const ROBOT_NOISE: u64 = 101;

/// The game's robot of run `r` of a study with seed `seed`: the deterministic simulation, or
/// the BioRob with its noise seeded by `derive_seed(seed, ROBOT_NOISE, r)`.
#[derive(Clone, Debug)]
pub enum GameRobot {
    /// The point mass.
    Sim(ThrowGameSim),
    /// The BioRob.
    Biorob(BiorobSim),
}

/// Run `r`'s robot (see [`GameRobot`]).
pub fn robot_for(robot: Robot, seed: u64, r: u64) -> GameRobot {
    match robot {
        Robot::Sim => GameRobot::Sim(ThrowGameSim::new()),
        Robot::Biorob => GameRobot::Biorob(BiorobSim::new(derive_seed(seed, ROBOT_NOISE, r))),
    }
}

impl GameRobot {
    /// Which robot.
    pub fn kind(&self) -> Robot {
        match self {
            Self::Sim(_) => Robot::Sim,
            Self::Biorob(_) => Robot::Biorob,
        }
    }
    fn thrower(&self) -> &dyn Thrower {
        match self {
            Self::Sim(s) => s,
            Self::Biorob(b) => b,
        }
    }
    fn thrower_mut(&mut self) -> &mut dyn Thrower {
        match self {
            Self::Sim(s) => s,
            Self::Biorob(b) => b,
        }
    }
}

/// The learner options the game's behaviour level defaults to on `robot`: CrKR at f64 with the
/// tuned [`CrkrBehaviourOptions`] (the point mass's, or [`CrkrBehaviourOptions::biorob`]).
pub fn learner_defaults_for(robot: Robot) -> LearnerSpec {
    let o = match robot {
        Robot::Sim => CrkrBehaviourOptions::default(),
        Robot::Biorob => CrkrBehaviourOptions::biorob(),
    };
    LearnerSpec {
        crkr: o.crkr_options(),
        ..LearnerSpec::own_defaults(Algo::Crkr)
    }
}

/// One throw of a game: a row of `curve.csv`, and twelve of `probs.csv` (the matrix the
/// decision used).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GameThrow {
    /// Index of the throw within its game, from 0.
    pub throw: usize,
    /// Index of the throw over the run's games, from 0.
    pub total_throw: u64,
    /// Score before the throw, 0..=10.
    pub score_before: u8,
    /// The target aimed at, 0..3.
    pub behaviour: usize,
    /// The target hit, if any.
    pub hit: Option<usize>,
    /// The throw's cost (against the target aimed at).
    pub cost: f64,
    /// The transition probabilities the decision used: per behaviour b,
    /// `[P(hit 0 | b), P(hit 1 | b), P(hit 2 | b), P(miss | b)]`.
    pub probs: [[f64; TARGETS + 1]; TARGETS],
}

impl GameThrow {
    /// P(intended | b) of the decision's matrix.
    pub fn intended(&self, b: usize) -> f64 {
        self.probs[b][b]
    }
}

/// One game played: its record and its throws.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlayedGame {
    /// How it ended.
    pub record: GameRecord,
    /// Its throws, in order.
    pub throws: Vec<GameThrow>,
}

/// A run of the game, its one evaluation: every game, and P(intended | b) per behaviour after
/// the last game (from the learner's final policies).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GameLog {
    /// The games, in order.
    pub games: Vec<PlayedGame>,
    /// P(intended | b), b = 0..3, after the last game.
    pub final_intended: [f64; TARGETS],
}

impl GameLog {
    /// P(intended | b) the decision of throw number `k` (over the run's games) used.
    pub fn intended_at(&self, k: u64) -> Option<[f64; TARGETS]> {
        self.games
            .iter()
            .flat_map(|g| g.throws.iter())
            .find(|t| t.total_throw == k)
            .map(|t| [0, 1, 2].map(|b| t.intended(b)))
    }
}

fn outcome_code(hit: Option<usize>) -> usize {
    hit.map_or(0, |o| o + 1)
}

impl Evaluation for GameLog {
    const CURVE_HEADER: &'static str = "run,game,throw,score_before,behaviour,outcome,cost";
    /// One row per throw (module docs); the game has one learner, so no `algo` column.
    fn curve_rows(&self, _algo: &str, run: usize, out: &mut String) {
        for (g, game) in self.games.iter().enumerate() {
            for t in &game.throws {
                let _ = writeln!(
                    out,
                    "{run},{g},{},{},{},{},{:e}",
                    t.throw,
                    t.score_before,
                    t.behaviour + 1,
                    outcome_code(t.hit),
                    t.cost
                );
            }
        }
    }
}

/// The run's game log (its last evaluation; `None` for a run that has none).
fn log_of(run: &crate::RunRecord<GameLog>) -> Option<&GameLog> {
    run.evals.last().map(|(_, l)| l)
}

/// `games.csv` of a game study (module docs).
pub fn games_csv(st: &StudyRecord<GameLog>) -> String {
    let mut s = String::from("run,game,final_score,throws,busted\n");
    for (r, run) in st.runs.iter().enumerate() {
        for (g, game) in log_of(run).iter().flat_map(|l| l.games.iter()).enumerate() {
            let x = &game.record;
            let _ = writeln!(
                s,
                "{r},{g},{},{},{}",
                x.final_score,
                x.throws,
                u8::from(x.busted)
            );
        }
    }
    s
}

/// `probs.csv` of a game study (module docs): per throw, per behaviour, the miss (outcome 0)
/// then the hit of each target (1..3), to 6 decimals.
pub fn probs_csv(st: &StudyRecord<GameLog>) -> String {
    let mut s = String::from("run,throw,behaviour,outcome,p\n");
    for (r, run) in st.runs.iter().enumerate() {
        for t in log_of(run)
            .iter()
            .flat_map(|l| l.games.iter().flat_map(|g| &g.throws))
        {
            for (bb, row) in t.probs.iter().enumerate() {
                for o in 0..=TARGETS {
                    let p = if o == 0 { row[TARGETS] } else { row[o - 1] };
                    let _ = writeln!(s, "{r},{},{},{o},{p:.6}", t.total_throw, bb + 1);
                }
            }
        }
    }
    s
}

/// The decision between [`Protocol::choose_state`] and [`Protocol::observed`].
#[derive(Clone, Copy, Debug)]
struct Decision {
    b: usize,
    policy: Policy,
    drawn: [f64; 2],
    probs: TransitionMatrix<f64>,
}

/// What of a game run changes between two throws, besides the player: the score and throws of
/// the game under way and the games done.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct GameRun {
    score: u8,
    throws: Vec<GameThrow>,
    games: Vec<PlayedGame>,
}

/// What [`Task::save_state`] keeps of a [`ThrowGame`].
#[derive(Serialize, Deserialize)]
struct Saved {
    run: GameRun,
    player: PlayerState,
    noise: Option<Rng>,
}

/// The throwing game as the study runner's task (module docs): the robot, the strategy level
/// and the run's games so far. The state of a throw is the aimed target's state (the point
/// mass: its centre in m; the BioRob: its height), the meta-parameters the robot's two
/// ([`Thrower`]); every throw is a learning episode of the behaviour learner, whose
/// demonstration is γ⁰ at target 1.
pub struct ThrowGame {
    robot: GameRobot,
    player: Player,
    games: usize,
    scale: f64,
    demos: [Sample; 1],
    limits: [(f64, f64); 2],
    bounds: [(f64, f64); 1],
    run: GameRun,
    decision: Option<Decision>,
}

impl ThrowGame {
    /// The game on `robot`: `games` games (at least 1) played by a player of `cfg`, with a
    /// behaviour learner whose draws are N(mean, variance × `exploration_scale`² I) (the scale
    /// the learner is configured with, finite and > 0).
    pub fn new(
        robot: GameRobot,
        cfg: PlayerConfig,
        games: usize,
        exploration_scale: f64,
    ) -> Result<Self, LearnError> {
        if games == 0 {
            return Err(ConfigError::EmptyStudy.into());
        }
        if !(exploration_scale.is_finite() && exploration_scale > 0.0) {
            return Err(ConfigError::OutOfRange {
                learner: "crkr",
                option: "exploration scale (finite, > 0)",
            }
            .into());
        }
        let t = robot.thrower();
        let (g0, c0) = t.demonstration().map_err(throw_error)?;
        let states = [0, 1, 2].map(|b| t.state(b));
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for s in states {
            let s = s.map_err(throw_error)?;
            lo = lo.min(s);
            hi = hi.max(s);
        }
        Ok(Self {
            demos: [Sample {
                state: vec![t.state(0).map_err(throw_error)?],
                meta: g0.to_vec(),
                cost: c0,
            }],
            limits: t.learner_limits(),
            bounds: [(lo, hi)],
            robot,
            player: Player::new(cfg)?,
            games,
            scale: exploration_scale,
            run: GameRun::default(),
            decision: None,
        })
    }

    /// The player.
    pub fn player(&self) -> &Player {
        &self.player
    }

    /// Games per run.
    pub fn games(&self) -> usize {
        self.games
    }

    /// The robot.
    pub fn robot(&self) -> Robot {
        self.robot.kind()
    }

    /// The transition probabilities the player would decide with now, from `learner`'s
    /// current policies.
    pub fn transitions(
        &self,
        learner: &mut dyn Learner,
    ) -> Result<TransitionMatrix<f64>, LearnError> {
        self.player
            .transitions(self.robot.thrower(), learner, self.scale)
    }

    /// Ends the game under way (`busted`: −10; else the score) and starts the next.
    fn end_game(&mut self, busted: bool, capped: bool) {
        let throws = std::mem::take(&mut self.run.throws);
        let record = GameRecord {
            final_score: if busted {
                i32::from(BUST_REWARD)
            } else {
                i32::from(self.run.score)
            },
            throws: throws.len(),
            busted,
            capped,
        };
        self.run.games.push(PlayedGame { record, throws });
        self.run.score = 0;
    }

    /// The target whose state is `s`.
    fn target_of(&self, s: f64) -> Option<usize> {
        (0..TARGETS).find(|&b| self.robot.thrower().state(b) == Ok(s))
    }
}

impl Task for ThrowGame {
    type Info = ThrowOutcome;

    fn name(&self) -> &'static str {
        "throw-game"
    }
    fn state_dim(&self) -> usize {
        1
    }
    fn meta_dim(&self) -> usize {
        2
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    /// One of the three targets' states, uniformly (only used outside a game: in the game the
    /// strategy level chooses).
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        let k = (rng.uniform(0.0, 3.0) as usize).min(2);
        if let (Some(o), Ok(s)) = (out.first_mut(), self.robot.thrower().state(k)) {
            *o = s;
        }
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }
    /// One throw at the target whose state is `state` (the one the strategy level chose),
    /// `meta` clamped into the robot's limits; accepted when it hit that target.
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<ThrowOutcome>, TaskError> {
        let (&[s], &[a, b]) = (state, meta) else {
            return Err(TaskError::DimensionMismatch);
        };
        if !(s.is_finite() && a.is_finite() && b.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        let target = match self.decision {
            Some(d) if self.robot.thrower().state(d.b) == Ok(s) => d.b,
            _ => self.target_of(s).ok_or(TaskError::NoOutcome)?,
        };
        let t = self.robot.thrower_mut();
        let m = t.clamp_meta([a, b]);
        let o = t.throw(target, m).map_err(|_| TaskError::NoOutcome)?;
        Ok(Outcome {
            cost: o.cost,
            accepted: o.hit == Some(target),
            info: o,
        })
    }
    fn save_state(&self) -> Option<Vec<u8>> {
        let saved = Saved {
            run: self.run.clone(),
            player: self.player.state().clone(),
            noise: match &self.robot {
                GameRobot::Sim(_) => None,
                GameRobot::Biorob(b) => Some(b.noise_rng().clone()),
            },
        };
        postcard::to_stdvec(&saved).ok()
    }
    fn restore_state(&mut self, state: &[u8]) -> Result<(), TaskError> {
        let s: Saved = postcard::from_bytes(state).map_err(|_| TaskError::Setup)?;
        match (&mut self.robot, s.noise) {
            (GameRobot::Sim(_), None) => {}
            (GameRobot::Biorob(b), Some(rng)) => b.set_noise_rng(rng),
            _ => return Err(TaskError::Setup),
        }
        self.run = s.run;
        self.player.set_state(s.player);
        self.decision = None;
        Ok(())
    }
}

fn mean(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (s, n) = v
        .into_iter()
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

impl Protocol for ThrowGame {
    type Eval = GameLog;

    /// Only where the run ends: after the last game ([`StateChoice::EndRun`]), or at the budget
    /// of G × [`PlayerConfig::max_throws`] throws should every game be capped.
    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        vec![episodes]
    }
    /// The run's games and P(intended | b) from the learner's final policies.
    fn evaluate(&mut self, policy: &mut dyn Learner, _episode: u64) -> Result<GameLog, LearnError> {
        let p = self.transitions(policy)?;
        Ok(GameLog {
            games: self.run.games.clone(),
            final_intended: [p.intended(0), p.intended(1), p.intended(2)],
        })
    }
    /// The strategy level (the [`game`] module's steps 1 and 2): the transition probabilities
    /// from the learner's current policies, the policy by policy iteration, its behaviour at the
    /// score. Stand ends the game (and the run after its last game); aiming at b writes b's state.
    fn choose_state(
        &mut self,
        learner: &mut dyn Learner,
        state: &mut [f64],
    ) -> Result<StateChoice, LearnError> {
        loop {
            if self.run.games.len() >= self.games {
                return Ok(StateChoice::EndRun);
            }
            let robot = self.robot.thrower();
            let (policies, probs) = self
                .player
                .policies_and_transitions(robot, learner, self.scale)?;
            let policy = mdp::policy_iteration(&probs, self.player.config().discount)
                .map_err(strategy_error)?;
            let behaviour = policy.behaviour(self.run.score).ok_or(strategy_error(
                metaprim_core::strategy::StrategyError::DimensionMismatch,
            ))?;
            let Some(b) = behaviour.target() else {
                self.end_game(false, false);
                continue;
            };
            let s = robot.state(b).map_err(throw_error)?;
            let out = state.first_mut().ok_or(TaskError::DimensionMismatch)?;
            *out = s;
            self.decision = Some(Decision {
                b,
                // The policy the transitions were computed from (no second query: on a board,
                // one Predict request fewer per throw).
                policy: policies[b],
                drawn: [0.0; 2],
                probs,
            });
            return Ok(StateChoice::Chosen);
        }
    }
    /// Keeps the draw (the miss-rate estimators weigh it) and clamps it into the robot's limits.
    fn execute_meta(&mut self, meta: &mut [f64]) -> Result<(), LearnError> {
        let &mut [a, b] = meta else {
            return Err(TaskError::DimensionMismatch.into());
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(NOT_FINITE);
        }
        if let Some(d) = &mut self.decision {
            d.drawn = [a, b];
        }
        meta.copy_from_slice(&self.robot.thrower().clamp_meta([a, b]));
        Ok(())
    }
    /// The game's step 3 after the learner observed the throw: with
    /// [`PlayerConfig::relabel_hits`], a throw aimed at b that hit another target o is also
    /// observed by the learner as a throw at o, with its cost against o
    /// ([`Thrower::cost_for`]): the landing was observed either way, and it is a real sample of
    /// meta-parameters that reach o. Without it a behaviour the safe strategy seldom chooses
    /// (aim at 2: 3 + 3 + 3 + 1 reaches 10 without it) gets almost no samples of its own and its
    /// policy stays wide (BENCHMARKS, issue 12). The learner takes it through
    /// [`Learner::observe_hindsight`] (its episode clock, CrKR's forgetting window and width
    /// schedule, counts it too); a learner that does not take hindsight samples is refused.
    /// Then the score: a hit adds its points, above 10 is a bust; the throw cap ends a game too.
    fn observed(
        &mut self,
        learner: &mut dyn Learner,
        _state: &[f64],
        meta: &[f64],
        outcome: &Outcome<ThrowOutcome>,
    ) -> Result<(), LearnError> {
        let d = self.decision.take().ok_or(LearnError::Numeric(
            "throw-game: a throw without a decision",
        ))?;
        let &[m0, m1] = meta else {
            return Err(TaskError::DimensionMismatch.into());
        };
        let meta = [m0, m1];
        let o = outcome.info;
        let robot = self.robot.thrower();
        if let Some(hit) = o
            .hit
            .filter(|&h| h != d.b && self.player.config().relabel_hits)
        {
            let as_hit = metaprim_tasks::Outcome {
                cost: robot.cost_for(hit, meta, &o).map_err(throw_error)?,
                accepted: true,
                info: (),
            };
            let s = [robot.state(hit).map_err(throw_error)?];
            if !learner.observe_hindsight(&s, &meta, &as_hit)? {
                return Err(ConfigError::OutOfRange {
                    learner: "throw-game",
                    option:
                        "relabelled hits: the learner takes no hindsight samples (--no-relabel)",
                }
                .into());
            }
        }
        let (mean, var) = d.policy;
        let total_throw = self.player.total_throws();
        self.player.record(Trial {
            behaviour: d.b,
            drawn: d.drawn,
            mean,
            var,
            miss: o.hit.is_none(),
            hit: o.hit,
        });
        let score_after = match o.hit {
            Some(h) => mdp::score_after_hit(self.run.score, h).map_err(strategy_error)?,
            None => Some(self.run.score),
        };
        self.run.throws.push(GameThrow {
            throw: self.run.throws.len(),
            total_throw,
            score_before: self.run.score,
            behaviour: d.b,
            hit: o.hit,
            cost: o.cost,
            probs: [0, 1, 2].map(|b| {
                let mut r = [0.0; TARGETS + 1];
                r.copy_from_slice(d.probs.row(b));
                r
            }),
        });
        match score_after {
            None => self.end_game(true, false),
            Some(s) => {
                self.run.score = s;
                if self.run.throws.len() >= self.player.config().max_throws {
                    self.end_game(false, true);
                }
            }
        }
        Ok(())
    }
    /// `task`, `algo`, `robot`, `seed`, `parameters` (`runs`, `games`, `player`: quadrature
    /// order, miss window and model, relabelling, measured hits, discount, throw cap; `learner`:
    /// the learner's options), `runs` (per run: `final_score` and `throws` per game, `busts`,
    /// `final_p_intended` per behaviour 1..3 after the last game), `mean` over runs
    /// (`final_score_per_game`, `throws_per_game`, `final_p_intended`,
    /// `p_intended_at_throw_50` per behaviour, over the runs that reached 50 throws), and
    /// `paper_vs_measured`: the paper's sec. 3.4.3 claims beside the measured numbers.
    fn summary(&self, st: &StudyRecord<GameLog>) -> Value {
        let cfg = self.player.config();
        let logs: Vec<&GameLog> = st.runs.iter().filter_map(log_of).collect();
        let g = self.games;
        let per_run: Vec<Value> = logs
            .iter()
            .enumerate()
            .map(|(r, l)| {
                json!({
                    "run": r,
                    "final_score": l.games.iter().map(|x| x.record.final_score).collect::<Vec<_>>(),
                    "throws": l.games.iter().map(|x| x.record.throws).collect::<Vec<_>>(),
                    "busts": l.games.iter().filter(|x| x.record.busted).count(),
                    "final_p_intended": l.final_intended.to_vec(),
                })
            })
            .collect();
        let per_game = |f: &dyn Fn(&GameRecord) -> f64| -> Vec<f64> {
            (0..g)
                .map(|k| {
                    mean(
                        logs.iter()
                            .filter_map(|l| l.games.get(k))
                            .map(|x| f(&x.record)),
                    )
                    .unwrap_or(0.0)
                })
                .collect()
        };
        let score_per_game = per_game(&|x| f64::from(x.final_score));
        let throws_per_game = per_game(&|x| x.throws as f64);
        let final_p: Vec<f64> = (0..TARGETS)
            .map(|b| mean(logs.iter().map(|l| l.final_intended[b])).unwrap_or(0.0))
            .collect();
        let at50: Vec<[f64; 3]> = logs.iter().filter_map(|l| l.intended_at(50)).collect();
        let p50: Vec<Option<f64>> = (0..TARGETS)
            .map(|b| mean(at50.iter().map(|p| p[b])))
            .collect();
        let games_from = |first: usize, f: &dyn Fn(&GameRecord) -> f64| {
            mean(
                logs.iter()
                    .flat_map(|l| l.games.iter().skip(first).map(|x| f(&x.record))),
            )
        };
        let busts = games_from(0, &|x| f64::from(u8::from(x.busted)));
        json!({
            "task": "throw-game",
            "algo": st.label,
            "robot": self.robot().name(),
            "seed": st.spec.seed,
            "parameters": {
                "runs": st.spec.runs,
                "games": g,
                "player": {
                    "quadrature_order": cfg.quadrature_order,
                    "miss_window": cfg.miss_window,
                    "miss_model": format!("{:?}", cfg.miss_model),
                    "relabel_hits": cfg.relabel_hits,
                    "measured_hits": cfg.measured_hits,
                    "discount": cfg.discount,
                    "max_throws": cfg.max_throws,
                },
                "learner": st.spec.learner.to_json(),
            },
            "runs": per_run,
            "mean": {
                "final_score_per_game": score_per_game,
                "throws_per_game": throws_per_game,
                "final_p_intended": final_p,
                "p_intended_at_throw_50": p50,
                "runs_reaching_throw_50": at50.len(),
            },
            "paper_vs_measured": {
                "p_intended_after_50_throws": {"paper": 1.0, "measured_mean_over_behaviours":
                    mean(p50.iter().flatten().copied())},
                "fraction_of_games_scoring_10_from_game_6": {"paper": 1.0, "measured":
                    games_from(5, &|x| f64::from(u8::from(x.final_score == 10)))},
                "throws_per_game_from_game_8": {"paper": 4.0, "measured":
                    games_from(7, &|x| x.throws as f64)},
                "fraction_of_games_busted": {"paper": 0.0, "measured": busts},
            },
        })
    }
}

/// Learning throws between two evaluations of the mean policy.
pub const EVAL_EVERY: u64 = 5;

/// The registry learner of the behaviour level alone ([`ThrowGameTask`]): the game's on the
/// point mass ([`learner_defaults_for`]).
pub fn learner_defaults() -> LearnerSpec {
    learner_defaults_for(Robot::Sim)
}

/// One evaluation: the mean policy thrown once at each target; rows
/// `algo,run,throws,target,landing_x,cost,hit` of `curve.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrowEval {
    /// Learning throws so far.
    pub throws: u64,
    /// Per target: (landing b_x in m, cost, intended target hit).
    pub per_target: [(f64, f64, bool); 3],
}

impl Evaluation for ThrowEval {
    const CURVE_HEADER: &'static str = "algo,run,throws,target,landing_x,cost,hit";
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String) {
        for (k, (x, c, h)) in self.per_target.iter().enumerate() {
            let _ = writeln!(
                out,
                "{algo},{run},{},{},{x:.6},{c:e},{}",
                self.throws,
                k + 1,
                u8::from(*h)
            );
        }
    }
}

impl Protocol for ThrowGameTask {
    type Eval = ThrowEval;

    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        every_points(episodes, EVAL_EVERY)
    }
    fn evaluate(
        &mut self,
        policy: &mut dyn Learner,
        episode: u64,
    ) -> Result<ThrowEval, LearnError> {
        let mut per_target = [(0.0, 0.0, false); 3];
        let mut meta = [0.0; 2];
        for (k, slot) in per_target.iter_mut().enumerate() {
            let s = [self.sim().targets()[k].centre_x_m];
            policy.predict(&s, &mut meta)?;
            let o = self.run(&s, &meta)?;
            *slot = (o.info.landing_x, o.cost, o.accepted);
        }
        Ok(ThrowEval {
            throws: episode,
            per_target,
        })
    }
    /// `task`, `algo`, `seed`, `parameters` (`runs`, `throws`, `learner`), `runs` (per run: the
    /// final evaluation's costs and hits per target, and the first evaluated throw count from
    /// which every target stays hit, or null) and `mean` (final cost per target, fraction of
    /// runs whose final mean policy hits every target).
    fn summary(&self, st: &StudyRecord<ThrowEval>) -> Value {
        let mut runs = Vec::new();
        let mut cost_sum = [0.0; 3];
        let mut all_hit = 0usize;
        for (r, run) in st.runs.iter().enumerate() {
            let last = run.evals.last().map(|(_, e)| *e);
            let mut since = None;
            for (j, e) in &run.evals {
                if e.per_target.iter().all(|t| t.2) {
                    since.get_or_insert(*j);
                } else {
                    since = None;
                }
            }
            if let Some(e) = last {
                for k in 0..3 {
                    cost_sum[k] += e.per_target[k].1;
                }
                if e.per_target.iter().all(|t| t.2) {
                    all_hit += 1;
                }
            }
            runs.push(json!({
                "run": r,
                "final_cost_per_target": last.map(|e| e.per_target.map(|t| t.1).to_vec()),
                "final_hit_per_target": last.map(|e| e.per_target.map(|t| t.2).to_vec()),
                "throws_until_all_targets_hit": since,
            }));
        }
        let n = st.runs.len().max(1) as f64;
        json!({
            "task": self.name(),
            "algo": st.label,
            "seed": st.spec.seed,
            "parameters": {
                "runs": st.spec.runs,
                "throws": st.spec.episodes,
                "eval_every": EVAL_EVERY,
                "learner": st.spec.learner.to_json(),
            },
            "runs": runs,
            "mean": {
                "final_cost_per_target": cost_sum.map(|c| c / n).to_vec(),
                "fraction_of_runs_hitting_all_targets": all_hit as f64 / n,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{run_one, task_info};
    use metaprim_core::Rng;
    use metaprim_learners::make_learner;
    use metaprim_tasks::throw_game::ThrowGameSim;

    /// CrKR of the registry (accepting every throw) learns to hit the targets on the task.
    #[test]
    fn registry_crkr_learns_the_behaviour_level() {
        let mut task = ThrowGameTask::new(ThrowGameSim::new()).unwrap();
        let info = task_info(&task);
        let spec = learner_defaults();
        let mut learner = make_learner(&spec, &info, 7, 8, &mut |_, _| Ok(())).unwrap();
        let mut rng = Rng::new(9);
        let rec = run_one(&mut task, learner.as_mut(), &mut rng, 300, &|_| {}).unwrap();
        let cost = |e: &ThrowEval| e.per_target.iter().map(|t| t.1).sum::<f64>();
        let first = cost(&rec.evals[0].1);
        let last = cost(&rec.evals.last().unwrap().1);
        println!("mean-policy cost over the targets: {first:.3} -> {last:.3}");
        assert!(last < 0.2 * first, "{first} -> {last}");
    }
}

#[cfg(test)]
mod game_tests {
    use super::*;
    use crate::{in_process, run_one, run_study, StudySpec};
    use metaprim_core::strategy::mdp::Behaviour;

    /// A learner with fixed means per target (`pred`), fixed draws (`draw`) and a fixed
    /// variance (`None`: none, as RWR).
    struct Fixed {
        pred: [f64; 3],
        draw: [f64; 3],
        var: Option<f64>,
        hindsight: bool,
    }

    fn target(s: &[f64]) -> usize {
        [2.0, 3.0, 4.0].iter().position(|&c| c == s[0]).unwrap()
    }

    impl Learner for Fixed {
        fn name(&self) -> String {
            "fixed".into()
        }
        fn sample(&mut self, s: &[f64], out: &mut [f64]) -> Result<(), LearnError> {
            out.copy_from_slice(&[self.draw[target(s)], 0.0]);
            Ok(())
        }
        fn observe(&mut self, _: &[f64], _: &[f64], _: &Outcome) -> Result<(), LearnError> {
            Ok(())
        }
        fn takes_hindsight(&self) -> bool {
            self.hindsight
        }
        fn predict(&mut self, s: &[f64], out: &mut [f64]) -> Result<(), LearnError> {
            out.copy_from_slice(&[self.pred[target(s)], 0.0]);
            Ok(())
        }
        fn predict_with_variance(
            &mut self,
            s: &[f64],
            out: &mut [f64],
        ) -> Result<Option<f64>, LearnError> {
            self.predict(s, out)?;
            Ok(self.var)
        }
    }

    /// The hand-computed centre velocities (ḃ_z = 0) of the point mass's three targets.
    const CENTRES: [f64; 3] = [4.4294, 6.6441, 8.8589];

    fn game(cfg: PlayerConfig, games: usize) -> ThrowGame {
        ThrowGame::new(GameRobot::Sim(ThrowGameSim::new()), cfg, games, 1.0).unwrap()
    }

    fn play(g: &mut ThrowGame, l: &mut dyn Learner) -> Result<GameLog, LearnError> {
        let budget = (g.games() * g.player().config().max_throws) as u64;
        let rec = run_one(g, l, &mut Rng::new(1), budget, &|_| {})?;
        assert_eq!(rec.evals.len(), 1);
        Ok(rec.evals[0].1.clone())
    }

    /// The perfect player (the centre velocities, a tiny variance) on the runner: every throw
    /// hits what it aims at, and once its miss rates are known it reaches 10 in four throws,
    /// 3 + 3 + 3 + 1.
    #[test]
    fn a_perfect_player_reaches_ten_in_four_throws_once_its_miss_rates_are_known() {
        let mut g = game(PlayerConfig::default(), 6);
        let mut l = Fixed {
            pred: CENTRES,
            draw: CENTRES,
            var: Some(1e-4),
            hindsight: true,
        };
        let log = play(&mut g, &mut l).unwrap();
        assert_eq!(log.games.len(), 6);
        for pg in &log.games {
            assert!(!pg.record.busted && !pg.record.capped);
            for t in &pg.throws {
                assert_eq!(t.hit, Some(t.behaviour), "a perfect throw hits");
            }
        }
        let last = log.games.last().unwrap();
        assert_eq!(last.record.final_score, 10);
        assert_eq!(last.record.throws, 4);
        let seq: Vec<usize> = last.throws.iter().map(|t| t.behaviour).collect();
        assert_eq!(
            seq,
            [
                Behaviour::Aim3,
                Behaviour::Aim3,
                Behaviour::Aim3,
                Behaviour::Aim1
            ]
            .map(|b| b.target().unwrap())
        );
    }

    /// A player whose aim-1 throw always lands on target 2 (an execution error its policy
    /// cannot show): the overlap integral keeps P(hit 2 | aim 1) near 0, the measured hits see it.
    #[test]
    fn measured_hits_see_what_the_overlap_integral_cannot() {
        let mut p_hit_2 = [0.0; 2];
        for (k, measured_hits) in [false, true].into_iter().enumerate() {
            let cfg = PlayerConfig {
                measured_hits,
                ..PlayerConfig::default()
            };
            let mut g = game(cfg, 4);
            let mut l = Fixed {
                pred: CENTRES,
                draw: [CENTRES[1], CENTRES[1], CENTRES[2]],
                var: Some(1e-4),
                hindsight: true,
            };
            play(&mut g, &mut l).unwrap();
            let p = g.transitions(&mut l).unwrap();
            let sum: f64 = p.row(0).iter().sum();
            assert!((sum - 1.0).abs() < 1e-9, "{:?}", p.row(0));
            p_hit_2[k] = p.hit(0, 1);
        }
        assert!(p_hit_2[0] < 0.01, "{p_hit_2:?}");
        assert!(p_hit_2[1] > 0.3, "{p_hit_2:?}");
    }

    /// A learner without a variance cannot feed the strategy level; NaN means, a zero variance,
    /// a bad configuration are errors, never a panic.
    #[test]
    fn bad_learners_and_configurations_are_errors() {
        let mut none = Fixed {
            pred: CENTRES,
            draw: CENTRES,
            var: None,
            hindsight: true,
        };
        let e = play(&mut game(PlayerConfig::default(), 1), &mut none).unwrap_err();
        assert!(
            matches!(e, LearnError::Config(ConfigError::NoVariance)),
            "{e}"
        );
        let mut nan = Fixed {
            pred: [f64::NAN; 3],
            draw: CENTRES,
            var: Some(1.0),
            hindsight: true,
        };
        assert!(play(&mut game(PlayerConfig::default(), 1), &mut nan).is_err());
        let mut zero = Fixed {
            pred: CENTRES,
            draw: CENTRES,
            var: Some(0.0),
            hindsight: true,
        };
        assert!(play(&mut game(PlayerConfig::default(), 1), &mut zero).is_err());
        let mut bad_draw = Fixed {
            pred: CENTRES,
            draw: [f64::INFINITY; 3],
            var: Some(1.0),
            hindsight: true,
        };
        assert!(play(&mut game(PlayerConfig::default(), 1), &mut bad_draw).is_err());
        // A learner that takes no hindsight samples: a relabelled hit is refused, and the same
        // learner plays without relabelling.
        let mut own_only = Fixed {
            pred: CENTRES,
            draw: [CENTRES[1], CENTRES[1], CENTRES[2]],
            var: Some(1e-4),
            hindsight: false,
        };
        let e = play(&mut game(PlayerConfig::default(), 2), &mut own_only).unwrap_err();
        assert!(e.to_string().contains("hindsight"), "{e}");
        let no_relabel = PlayerConfig {
            relabel_hits: false,
            ..PlayerConfig::default()
        };
        play(&mut game(no_relabel, 2), &mut own_only).unwrap();
        let d = PlayerConfig::default();
        for cfg in [
            PlayerConfig {
                quadrature_order: 0,
                ..d
            },
            PlayerConfig {
                miss_window: 0,
                ..d
            },
            PlayerConfig {
                discount: f64::NAN,
                ..d
            },
            PlayerConfig { max_throws: 0, ..d },
        ] {
            assert!(Player::new(cfg).is_err(), "{cfg:?}");
        }
        let sim = || GameRobot::Sim(ThrowGameSim::new());
        assert!(ThrowGame::new(sim(), d, 0, 1.0).is_err());
        assert!(ThrowGame::new(sim(), d, 1, 0.0).is_err());
        assert!(ThrowGame::new(sim(), d, 1, f64::NAN).is_err());
    }

    /// A reduced study on the runner with the registry's CrKR (`runs` runs x `games` games): per
    /// game the mean final score and throws, and the mean P(intended) at the first decision and
    /// after the last game.
    fn reduced(
        robot: Robot,
        cfg: PlayerConfig,
        sim: Option<ThrowGameSim>,
        seed: u64,
        runs: usize,
        games: usize,
    ) -> (f64, f64, Vec<f64>, Vec<f64>) {
        let spec = StudySpec {
            runs,
            episodes: (games * cfg.max_throws) as u64,
            seed,
            learner: learner_defaults_for(robot),
            label: None,
            settings: Default::default(),
        };
        let scale = spec.learner.crkr.exploration_scale[0];
        let make_task = move |r: u64| {
            let rb = match sim {
                Some(s) => GameRobot::Sim(s),
                None => robot_for(robot, seed, r),
            };
            ThrowGame::new(rb, cfg, games, scale)
        };
        let learners = in_process(seed, &make_task);
        let st = run_study(&spec, &make_task, &learners, &|_| {}).unwrap();
        let logs: Vec<&GameLog> = st.runs.iter().filter_map(log_of).collect();
        assert_eq!(logs.len(), runs);
        let first_p = mean(
            logs.iter()
                .flat_map(|l| (0..3).map(|b| l.games[0].throws[0].intended(b))),
        )
        .unwrap();
        let last_p = mean(logs.iter().flat_map(|l| l.final_intended)).unwrap();
        let per_game = |f: &dyn Fn(&GameRecord) -> f64| -> Vec<f64> {
            (0..games)
                .map(|g| mean(logs.iter().map(|l| f(&l.games[g].record))).unwrap())
                .collect()
        };
        (
            first_p,
            last_p,
            per_game(&|x| f64::from(x.final_score)),
            per_game(&|x| x.throws as f64),
        )
    }

    fn assert_learns(robot: Robot, seed: u64, runs: usize, games: usize) {
        let (first_p, last_p, score, throws) =
            reduced(robot, PlayerConfig::default(), None, seed, runs, games);
        println!("{robot:?}: P(intended) {first_p:.3} -> {last_p:.3}; score {score:?}; throws {throws:?}");
        assert!(last_p > first_p + 0.15, "{first_p} -> {last_p}");
        assert!(score[games - 1] >= 9.0, "{score:?}");
        // Throws per game are noisy game by game: compare the later half's mean with the first.
        let later = mean(throws[games / 2..].iter().copied()).unwrap();
        assert!(later < 0.75 * throws[0], "{later} vs {throws:?}");
    }

    /// A reduced study (4 runs x 6 games): the mean final score and the mean P(intended) over
    /// the three behaviours rise from the first game to the last (measured with the earlier
    /// driver, the same numbers: seed 3, throws 19.3, 10, 9, 9, 6.8, 13).
    #[test]
    fn reduced_study_learns() {
        assert_learns(Robot::Sim, 3, 4, 6);
    }

    /// The same on the BioRob (3 runs x 5 games, seed 2; measured with the calibrated release
    /// noise (4 %, 0.04 rad): P(intended) 0.17 -> 0.52, throws 54 -> 13.7, score 3.3 -> 10).
    #[test]
    fn reduced_biorob_study_learns() {
        assert_learns(Robot::Biorob, 2, 3, 5);
    }

    /// The velocity-weight part of the tuning sweep behind [`CrkrBehaviourOptions::default`]
    /// (ignored: 20 runs of 10 games; prints P(intended) at the first decision and after the
    /// last game, the mean final score of games 1 / 5 / 8-10 and the throws of games 1 / 5 /
    /// 10). The learner's options are swept with `metaprim throw-game`'s flags.
    #[test]
    #[ignore]
    fn sweep() {
        let cfg = PlayerConfig::default();
        for w in [0.001, 0.01] {
            let sim = ThrowGameSim::new().with_velocity_weight(w).unwrap();
            let (p0, p1, s, n) = reduced(Robot::Sim, cfg, Some(sim), 11, 10, 10);
            let late = (s[7] + s[8] + s[9]) / 3.0;
            println!(
                "w {w}: P {p0:.2} -> {p1:.2} | score {:.1} {:.1} {late:.1} | throws {:.0} {:.0} {:.0}",
                s[0], s[4], n[0], n[4], n[9]
            );
        }
    }
}
