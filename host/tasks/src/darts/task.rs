//! The dart task of one robot as a [`Task`] (paper sec. 3.2): state = target on the board,
//! meta-parameters `[g, τ, ψ]`, cost `c = 10 ||d − s|| + τ`, and the Kuka variant's
//! release-timing noise and drift.
//!
//! Bad input (wrong dimension, NaN) is a [`TaskError`]; a throw the simulation cannot complete
//! is [`TaskError::NoOutcome`].

use super::arm::{DartRobot, DartSetup, SecondMeta};
use super::board::{Field, BOARD_RADIUS_M};
use super::demonstration::ThrowPrimitive;
use super::physics::{simulate_throw, ThrowNoise, ThrowOutcome};
use super::DartsError;
use crate::{Outcome, Sample, Task, TaskError};
use metaprim_core::Rng;

/// Standard deviation of the Kuka's release-timing noise, s. Calibrated so that the vertical
/// impact spreads over about 10 cm (±2σ; see the test `kuka_release_noise_spreads_about_10cm`).
pub const KUKA_RELEASE_NOISE_S: f64 = 0.0015;

/// The Kuka's upward drift of the outcome over a whole run: a third of the board's diameter.
pub const KUKA_DRIFT_M: f64 = 2.0 * BOARD_RADIUS_M / 3.0;

/// The cost of paper sec. 3.2: `c = 10 ||d − s|| + τ`.
pub fn dart_cost(impact: [f64; 2], target: [f64; 2], tau: f64) -> f64 {
    10.0 * (impact[0] - target[0]).hypot(impact[1] - target[1]) + tau
}

/// One throw of the task, as the study records it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DartThrow {
    /// The meta-parameters actually used (after clamping).
    pub meta: [f64; 3],
    /// Impact `(h, v)` on the board plane, m.
    pub impact: [f64; 2],
    /// The field hit.
    pub field: Field,
    /// Cost `10 ||d − s|| + τ`.
    pub cost: f64,
    /// Whether the dart reached the wall.
    pub reached_wall: bool,
    /// Simulation steps.
    pub steps: usize,
}

/// The dart task of one robot as a [`Task`]: the state is the target `(h, v)` on the board (m,
/// from the bull), drawn uniformly on the scoring disc; the meta-parameters are `[g, τ, ψ]`, or
/// `[g, Δt_release, ψ]` for the paper's Kuka, limited as [`DartSetup::clamp_meta`] says; the one
/// demonstration is the DMP's reproduction of the human-like throw with the board point it hits
/// as its state (so C⁰ = τ = 1). For the Kuka (both variants),
/// every throw draws a release-timing error from the task's own generator (learning throws and
/// game throws from separate ones), and [`DartTask::set_drift`] (or, in a study,
/// [`Task::begin_episode`]) sets the current upward drift. The evaluation is a game of Around
/// the Clock (the study crate's `darts` protocol).
pub struct DartTask {
    setup: DartSetup,
    primitive: ThrowPrimitive,
    target: [f64; 2],
    rng: Rng,
    game_rng: Rng,
    drift_up_m: f64,
    last: Option<DartThrow>,
    demos: [Sample; 1],
    limits: [(f64, f64); 3],
    eval_every: u64,
    steps: u64,
}

static BOARD_BOUNDS: [(f64, f64); 2] = [(-BOARD_RADIUS_M, BOARD_RADIUS_M); 2];

impl DartTask {
    /// The task of `robot`, its noise drawn from a generator seeded with `noise_seed`.
    pub fn new(robot: DartRobot, noise_seed: u64) -> Result<Self, DartsError> {
        Self::with_setup(DartSetup::new(robot)?, noise_seed, 0, 10)
    }

    /// The task of `setup` in a study: learning-throw noise from `noise_seed`, game-throw noise
    /// from `game_seed`, a game every `eval_every` rollouts.
    pub fn with_setup(
        setup: DartSetup,
        noise_seed: u64,
        game_seed: u64,
        eval_every: u64,
    ) -> Result<Self, DartsError> {
        let primitive = ThrowPrimitive::imitate(&setup.demo)?;
        let limits = setup.meta_limits();
        let mut task = Self {
            setup,
            primitive,
            target: [0.0; 2],
            rng: Rng::new(noise_seed),
            game_rng: Rng::new(game_seed),
            drift_up_m: 0.0,
            last: None,
            demos: [Sample {
                state: Vec::new(),
                meta: Vec::new(),
                cost: 1.0,
            }],
            limits,
            eval_every: eval_every.max(1),
            steps: 0,
        };
        // The initial example: the demonstration's own throw, noise-free, at the point it hits.
        let g0 = task.demo_meta();
        let (t, _) = task.throw_with(g0, ThrowNoise::default(), 0)?;
        task.demos[0] = Sample {
            state: t.impact.to_vec(),
            meta: g0.to_vec(),
            cost: dart_cost(t.impact, t.impact, task.time_scale(&t.meta)),
        };
        task.last = None;
        Ok(task)
    }

    /// The fixed setup.
    pub fn setup(&self) -> &DartSetup {
        &self.setup
    }

    /// The fitted primitive.
    pub fn primitive(&self) -> &ThrowPrimitive {
        &self.primitive
    }

    /// The speed factor τ of clamped task meta-parameters `m`: `m[1]`, or 1 for the paper's Kuka.
    fn time_scale(&self, m: &[f64; 3]) -> f64 {
        match self.setup.robot.second_meta() {
            SecondMeta::TimeScale => m[1],
            SecondMeta::ReleaseOffset => 1.0,
        }
    }

    /// The demonstration's meta-parameters in the task's terms: `[g, 1, 0]` (τ = 1), or
    /// `[g, 0, 0]` (no release offset) for the paper's Kuka.
    pub fn demo_meta(&self) -> [f64; 3] {
        let m = self.primitive.demo_meta();
        match self.setup.robot.second_meta() {
            SecondMeta::TimeScale => m,
            SecondMeta::ReleaseOffset => [m[0], 0.0, m[2]],
        }
    }

    /// Sets the upward drift added to the outcome of the following throws, m.
    pub fn set_drift(&mut self, drift_up_m: f64) {
        self.drift_up_m = if drift_up_m.is_finite() {
            drift_up_m
        } else {
            0.0
        };
    }

    /// The last throw, if any.
    pub fn last_throw(&self) -> Option<&DartThrow> {
        self.last.as_ref()
    }

    /// Draws the per-throw noise from `rng` (Kuka: release timing; others: none) with the current
    /// drift.
    pub fn draw_noise(&self, rng: &mut Rng) -> ThrowNoise {
        if self.setup.robot.is_kuka() {
            ThrowNoise {
                release_delay_s: KUKA_RELEASE_NOISE_S * rng.gaussian_f64(),
                drift_up_m: self.drift_up_m,
            }
        } else {
            ThrowNoise::default()
        }
    }

    /// Throws at the current target with task meta-parameters `meta` (clamped first) and the
    /// given noise; `trace_every` > 0 also returns the frames (see [`simulate_throw`]). For the
    /// paper's Kuka the release offset `meta[1]` is added to the noise's release delay and the
    /// primitive runs at τ = 1.
    pub fn throw_with(
        &mut self,
        meta: [f64; 3],
        mut noise: ThrowNoise,
        trace_every: usize,
    ) -> Result<(DartThrow, ThrowOutcome), DartsError> {
        let m = self.setup.clamp_meta(meta);
        let primitive_meta = [m[0], self.time_scale(&m), m[2]];
        if self.setup.robot.second_meta() == SecondMeta::ReleaseOffset {
            noise.release_delay_s += m[1];
        }
        let mut r = self
            .primitive
            .reference(&self.setup.arm, primitive_meta, self.setup.dt_s)?;
        let out = simulate_throw(&self.setup, &mut r, m[2], noise, trace_every)?;
        let t = DartThrow {
            meta: m,
            impact: out.impact,
            field: out.field,
            cost: dart_cost(out.impact, self.target, primitive_meta[1]),
            reached_wall: out.reached_wall,
            steps: out.steps,
        };
        self.last = Some(t);
        Ok((t, out))
    }

    /// One throw at `target` with `meta` and noise from the learning (`game == false`) or the
    /// game generator; counts its simulation steps.
    pub fn throw_at(
        &mut self,
        target: &[f64],
        meta: &[f64],
        game: bool,
    ) -> Result<DartThrow, TaskError> {
        let target: [f64; 2] = target
            .try_into()
            .map_err(|_| TaskError::DimensionMismatch)?;
        let meta: [f64; 3] = meta.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        if !target.iter().chain(&meta).all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        self.target = target;
        let mut rng = if game {
            self.game_rng.clone()
        } else {
            self.rng.clone()
        };
        let noise = self.draw_noise(&mut rng);
        if game {
            self.game_rng = rng;
        } else {
            self.rng = rng;
        }
        let (t, _) = self
            .throw_with(meta, noise, 0)
            .map_err(|_| TaskError::NoOutcome)?;
        if !t.cost.is_finite() {
            return Err(TaskError::NoOutcome);
        }
        self.steps += t.steps as u64;
        Ok(t)
    }

    /// Rollouts between two games.
    pub fn eval_every(&self) -> u64 {
        self.eval_every
    }
}

impl Task for DartTask {
    type Info = DartThrow;

    fn name(&self) -> &'static str {
        "darts"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn meta_dim(&self) -> usize {
        3
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &BOARD_BOUNDS
    }
    /// Uniform on the scoring disc (rejection sampling from its bounding square).
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        loop {
            let h = rng.uniform(-BOARD_RADIUS_M, BOARD_RADIUS_M);
            let v = rng.uniform(-BOARD_RADIUS_M, BOARD_RADIUS_M);
            if h.hypot(v) <= BOARD_RADIUS_M {
                out[0] = h;
                out[1] = v;
                return;
            }
        }
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<DartThrow>, TaskError> {
        let t = self.throw_at(state, meta, false)?;
        Ok(Outcome {
            cost: t.cost,
            accepted: t.reached_wall,
            info: t,
        })
    }
    fn begin_episode(&mut self, episode: u64, episodes: u64) {
        if self.setup.robot.is_kuka() {
            self.set_drift(KUKA_DRIFT_M * episode as f64 / episodes.max(1) as f64);
        }
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    /// The two noise generators, the drift, the target and the step counter.
    fn save_state(&self) -> Option<Vec<u8>> {
        postcard::to_stdvec(&DartState {
            rng: self.rng.clone(),
            game_rng: self.game_rng.clone(),
            drift_up_m: self.drift_up_m,
            target: self.target,
            steps: self.steps,
        })
        .ok()
    }
    fn restore_state(&mut self, state: &[u8]) -> Result<(), TaskError> {
        let s: DartState = postcard::from_bytes(state).map_err(|_| TaskError::Setup)?;
        self.rng = s.rng;
        self.game_rng = s.game_rng;
        self.drift_up_m = s.drift_up_m;
        self.target = s.target;
        self.steps = s.steps;
        Ok(())
    }
}

/// What [`DartTask::save_state`] keeps (`last`, the latest throw, is only for pictures).
#[derive(serde::Serialize, serde::Deserialize)]
struct DartState {
    rng: Rng,
    game_rng: Rng,
    drift_up_m: f64,
    target: [f64; 2],
    steps: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::darts::RELEASE_OFFSET_RANGE_S;

    #[test]
    fn kuka_release_noise_spreads_about_10cm() {
        for robot in [DartRobot::Kuka, DartRobot::KukaSpeed] {
            kuka_noise_and_drift(robot);
        }
    }

    fn kuka_noise_and_drift(robot: DartRobot) {
        let mut task = DartTask::new(robot, 7).unwrap();
        let g0 = task.demo_meta();
        let mut rng = Rng::new(3);
        let v: Vec<f64> = (0..40)
            .map(|_| {
                let n = task.draw_noise(&mut rng);
                task.throw_with(g0, n, 0).unwrap().0.impact[1]
            })
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        // ±2σ = 10 cm: σ ≈ 2.5 cm.
        assert!(sd > 0.015 && sd < 0.04, "{robot:?}: vertical sd {sd}");
        task.set_drift(KUKA_DRIFT_M);
        let (t, _) = task
            .throw_with(
                g0,
                ThrowNoise {
                    release_delay_s: 0.0,
                    drift_up_m: KUKA_DRIFT_M,
                },
                0,
            )
            .unwrap();
        let (u, _) = task.throw_with(g0, ThrowNoise::default(), 0).unwrap();
        assert!((t.impact[1] - u.impact[1] - KUKA_DRIFT_M).abs() < 1e-9);
    }

    /// The paper's Kuka aims vertically with the release timing: a later release lands higher,
    /// monotonically over ±10 ms, and these 20 ms span more than a board radius; τ stays 1 (the
    /// demonstration's cost is 10·0 + 1).
    #[test]
    fn the_release_offset_moves_the_paper_kukas_impact_vertically() {
        let mut task = DartTask::new(DartRobot::Kuka, 7).unwrap();
        let g0 = task.demo_meta();
        assert_eq!(g0[1], 0.0);
        assert_eq!(task.demonstrations()[0].cost, 1.0);
        let v: Vec<f64> = [-0.01, -0.005, 0.0, 0.005, 0.01]
            .iter()
            .map(|&dt| {
                let (t, _) = task
                    .throw_with([g0[0], dt, 0.0], ThrowNoise::default(), 0)
                    .unwrap();
                assert_eq!(t.meta[1], dt);
                assert!(t.reached_wall, "{dt}: {t:?}");
                assert_eq!(t.impact[0], 0.0);
                t.impact[1]
            })
            .collect();
        assert!(v.windows(2).all(|w| w[1] > w[0]), "{v:?}");
        assert!(v[4] - v[0] > BOARD_RADIUS_M, "{v:?}");
        // Out of range: clamped to ±50 ms.
        let (t, _) = task
            .throw_with([g0[0], 1.0, 0.0], ThrowNoise::default(), 0)
            .unwrap();
        assert_eq!(t.meta[1], RELEASE_OFFSET_RANGE_S.1);
    }

    #[test]
    fn cost() {
        assert_eq!(dart_cost([0.03, 0.04], [0.0, 0.0], 1.2), 10.0 * 0.05 + 1.2);
    }

    #[test]
    fn the_task_rejects_bad_input() {
        let mut task = DartTask::new(DartRobot::Wam, 1).unwrap();
        let g = [0.0, 1.0, 0.0];
        let cost = |r: Result<Outcome<DartThrow>, TaskError>| r.map(|o| o.cost);
        assert_eq!(
            cost(task.run(&[0.0], &g)),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            cost(task.run(&[f64::NAN, 0.0], &g)),
            Err(TaskError::NotFinite)
        );
        assert_eq!(
            cost(task.run(&[0.0, 0.0], &[0.0, 1.0])),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            cost(task.run(&[0.0, 0.0], &[0.0, f64::INFINITY, 0.0])),
            Err(TaskError::NotFinite)
        );
    }
}
