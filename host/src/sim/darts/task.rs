//! The dart task of one robot as a [`Task`] (paper sec. 3.2): state = target on the board,
//! meta-parameters `[g, τ, ψ]`, cost `c = 10 ||d − s|| + τ`, and the Kuka variant's
//! release-timing noise and drift.
//!
//! Bad input (wrong dimension, NaN) is a [`TaskError`]; a throw the simulation cannot complete
//! is [`TaskError::NoOutcome`].

use super::arm::{clamp_meta, DartRobot, DartSetup};
use super::board::{Field, BOARD_RADIUS_M};
use super::demonstration::ThrowPrimitive;
use super::physics::{simulate_throw, ThrowNoise, ThrowOutcome};
use super::DartsError;
use crate::sim::{Outcome, Task, TaskError};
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
/// from the bull), drawn uniformly on the scoring disc; the meta-parameters are `[g, τ, ψ]`.
/// For the Kuka, every throw draws a release-timing error from the task's own generator, and
/// [`DartTask::set_drift`] sets the current upward drift.
pub struct DartTask {
    setup: DartSetup,
    primitive: ThrowPrimitive,
    target: [f64; 2],
    rng: Rng,
    drift_up_m: f64,
    last: Option<DartThrow>,
}

static BOARD_BOUNDS: [(f64, f64); 2] = [(-BOARD_RADIUS_M, BOARD_RADIUS_M); 2];

impl DartTask {
    /// The task of `robot`, its noise drawn from a generator seeded with `noise_seed`.
    pub fn new(robot: DartRobot, noise_seed: u64) -> Result<Self, DartsError> {
        Self::with_setup(DartSetup::new(robot)?, noise_seed)
    }

    /// The task on a given set-up (e.g. [`DartSetup::from_urdf_file`]): the primitive imitates
    /// the set-up's demonstration; the noise (if `setup.robot` is the Kuka) is drawn from a
    /// generator seeded with `noise_seed`.
    pub fn with_setup(setup: DartSetup, noise_seed: u64) -> Result<Self, DartsError> {
        let primitive = ThrowPrimitive::imitate(&setup.demo)?;
        Ok(Self {
            setup,
            primitive,
            target: [0.0; 2],
            rng: Rng::new(noise_seed),
            drift_up_m: 0.0,
            last: None,
        })
    }

    /// The fixed setup.
    pub fn setup(&self) -> &DartSetup {
        &self.setup
    }

    /// The fitted primitive.
    pub fn primitive(&self) -> &ThrowPrimitive {
        &self.primitive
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
        match self.setup.robot {
            DartRobot::Kuka => ThrowNoise {
                release_delay_s: KUKA_RELEASE_NOISE_S * rng.gaussian_f64(),
                drift_up_m: self.drift_up_m,
            },
            _ => ThrowNoise::default(),
        }
    }

    /// Throws at the current target with meta-parameters `meta` and the given noise;
    /// `trace_every` > 0 also returns the frames (see [`simulate_throw`]).
    pub fn throw_with(
        &mut self,
        meta: [f64; 3],
        noise: ThrowNoise,
        trace_every: usize,
    ) -> Result<(DartThrow, ThrowOutcome), DartsError> {
        let m = clamp_meta(&self.setup.arm, meta);
        let mut r = self
            .primitive
            .reference(&self.setup.arm, m, self.setup.dt_s)?;
        let out = simulate_throw(&self.setup, &mut r, m[2], noise, trace_every)?;
        let t = DartThrow {
            meta: m,
            impact: out.impact,
            field: out.field,
            cost: dart_cost(out.impact, self.target, m[1]),
            reached_wall: out.reached_wall,
            steps: out.steps,
        };
        self.last = Some(t);
        Ok((t, out))
    }
}

impl Task for DartTask {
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
    fn draw_state(&self, rng: &mut Rng, out: &mut [f64]) {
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
    fn reset(&mut self, state: &[f64]) -> Result<(), TaskError> {
        if state.len() != 2 {
            return Err(TaskError::DimensionMismatch);
        }
        if !state.iter().all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        self.target = [state[0], state[1]];
        Ok(())
    }
    fn run(&mut self, meta: &[f64]) -> Result<Outcome, TaskError> {
        if meta.len() != 3 {
            return Err(TaskError::DimensionMismatch);
        }
        if !meta.iter().all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        let mut rng = self.rng.clone();
        let noise = self.draw_noise(&mut rng);
        self.rng = rng;
        let (t, _) = self
            .throw_with([meta[0], meta[1], meta[2]], noise, 0)
            .map_err(|_| TaskError::NoOutcome)?;
        if !t.cost.is_finite() {
            return Err(TaskError::NoOutcome);
        }
        Ok(Outcome {
            cost: t.cost,
            in_range: t.reached_wall,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kuka_release_noise_spreads_about_10cm() {
        let mut task = DartTask::new(DartRobot::Kuka, 7).unwrap();
        let g0 = task.primitive().demo_meta();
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
        assert!(sd > 0.015 && sd < 0.04, "vertical sd {sd}");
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

    #[test]
    fn cost() {
        assert_eq!(dart_cost([0.03, 0.04], [0.0, 0.0], 1.2), 10.0 * 0.05 + 1.2);
    }

    #[test]
    fn the_task_rejects_bad_input() {
        let mut task = DartTask::new(DartRobot::Wam, 1).unwrap();
        assert_eq!(task.reset(&[0.0]), Err(TaskError::DimensionMismatch));
        assert_eq!(task.reset(&[f64::NAN, 0.0]), Err(TaskError::NotFinite));
        task.reset(&[0.0, 0.0]).unwrap();
        assert_eq!(task.run(&[0.0, 1.0]), Err(TaskError::DimensionMismatch));
        assert_eq!(
            task.run(&[0.0, f64::INFINITY, 0.0]),
            Err(TaskError::NotFinite)
        );
    }
}
